//! The schema of the tables granfluid writes and reads back: one row type per table, turned
//! into a [`Table`] and back in this module only, so that a writer and its readers cannot drift
//! apart.
//!
//! Per-run tables, one typed result per observable ([`ObservableRows`]), each after the run's
//! identity columns (eta, eps, n, seed, run) of [`RunMeta`]:
//!
//! | file | rows | one row per |
//! |---|---|---|
//! | `msd` | [`MsdRow`] | lag |
//! | `vacf` | [`VacfRow`] | lag (0 and the MSD's ladder) |
//! | `fs`, `fqt`, `cl`, `ct` | [`CorrelationRows`] | q shell and lag |
//! | `sq` | [`StaticRow`] | q shell |
//! | `sqw`, `clw`, `ctw` | [`SpectrumRows`] | q shell, window and ω |
//!
//! The observation layer ([`crate::observe`]) fills these types; only this module turns them
//! into [`Table`]s.
//!
//! `tables/derived.parquet` ([`DerivedRow`]): the derived quantities of a campaign (paper,
//! Secs. III, IV, VI), one row per (η, ε, quantity, q shell), with both error bars; written by
//! `campaign tables` ([`crate::campaign::derived`]) and read by the paper's figures and report.

use crate::analysis::Estimate;
use granfluid_io::Table;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Identity of a run, written as the first columns of every per-run table.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RunMeta {
    /// Volume fraction η.
    pub eta: f64,
    /// Restitution ε.
    pub eps: f64,
    /// Number of particles N.
    pub n: usize,
    /// Seed of the run.
    pub seed: u64,
    /// Run index within an ensemble (0 for a single run).
    pub run: u64,
}

/// The column of the spectra (`sqw`, `clw`, `ctw`) that names the window function of each
/// spectrum (`none`, `hann`, `gaussian:SIGMA`). Not `window`, a reserved word of SQL.
pub const WINDOW_COLUMN: &str = "window_fn";

/// The window column of a spectrum table: [`WINDOW_COLUMN`], or `window` in files of
/// granfluid ≤ 0.1 (the committed ensembles of earlier sessions).
pub fn window_column(t: &Table) -> Option<&[String]> {
    t.str_column(WINDOW_COLUMN)
        .or_else(|| t.str_column("window"))
}

/// The identity columns of [`RunMeta`], in the order every per-run table starts with.
pub const IDENTITY_COLUMNS: [&str; 5] = ["eta", "eps", "n", "seed", "run"];

impl RunMeta {
    /// A table with the identity columns repeated over `rows` rows.
    pub fn table(&self, rows: usize) -> Table {
        let [eta, eps, n, seed, run] = IDENTITY_COLUMNS;
        Table::new()
            .f64(eta, vec![self.eta; rows])
            .f64(eps, vec![self.eps; rows])
            .u64(n, vec![self.n as u64; rows])
            .u64(seed, vec![self.seed; rows])
            .u64(run, vec![self.run; rows])
    }
}

/// The typed result of one observable of one run (the rows of its per-run table).
#[derive(Debug, Clone, PartialEq)]
pub enum ObservableRows {
    /// `msd`: ⟨Δr²⟩, ⟨Δr⁴⟩, α₂ per lag.
    Msd(Vec<MsdRow>),
    /// `vacf`: ψ(τ) per lag.
    Vacf(Vec<VacfRow>),
    /// `fs`, `fqt`, `cl`: a time correlation per shell and lag.
    Correlation(CorrelationRows),
    /// `sq`: S(q) per shell.
    Static(Vec<StaticRow>),
    /// `sqw`, `clw`: a spectrum per shell, window and ω.
    Spectrum(SpectrumRows),
}

impl ObservableRows {
    /// Number of rows.
    pub fn len(&self) -> usize {
        match self {
            ObservableRows::Msd(r) => r.len(),
            ObservableRows::Vacf(r) => r.len(),
            ObservableRows::Correlation(r) => r.len(),
            ObservableRows::Static(r) => r.len(),
            ObservableRows::Spectrum(r) => r.omega.len(),
        }
    }

    /// True without rows.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The table: the identity columns of `identity` first (left out with None, for stores
    /// whose hive-style folders `eta=…/eps=…/run=…` already carry them), then the rows.
    pub fn into_table(self, identity: Option<&RunMeta>) -> Table {
        let n = self.len();
        let head = identity.map_or_else(Table::new, |m| m.table(n));
        match self {
            ObservableRows::Msd(r) => MsdRow::table(&r, head),
            ObservableRows::Vacf(r) => VacfRow::table(&r, head),
            ObservableRows::Correlation(r) => r.into_table(head),
            ObservableRows::Static(r) => StaticRow::table(&r, head),
            ObservableRows::Spectrum(r) => r.into_table(head),
        }
    }
}

/// One row of `msd`: per lag `t`, `n_origins` (time origins averaged), `msd` = ⟨Δr²⟩ (paper,
/// Eq. msd) and `r4` = ⟨Δr⁴⟩; the table adds `alpha2` ([`MsdRow::alpha2`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MsdRow {
    /// Lag.
    pub t: f64,
    /// Time origins averaged.
    pub n_origins: u64,
    /// ⟨Δr²(t)⟩.
    pub msd: f64,
    /// ⟨Δr⁴(t)⟩.
    pub r4: f64,
}

impl MsdRow {
    /// The non-Gaussian parameter α₂ = 3⟨Δr⁴⟩/(5⟨Δr²⟩²) − 1 (0 for Gaussian displacements).
    pub fn alpha2(&self) -> f64 {
        3.0 * self.r4 / (5.0 * self.msd * self.msd) - 1.0
    }

    fn table(rows: &[MsdRow], head: Table) -> Table {
        let col = |f: fn(&MsdRow) -> f64| rows.iter().map(f).collect::<Vec<f64>>();
        head.f64("t", col(|r| r.t))
            .u64("n_origins", rows.iter().map(|r| r.n_origins).collect())
            .f64("msd", col(|r| r.msd))
            .f64("r4", col(|r| r.r4))
            .f64("alpha2", col(MsdRow::alpha2))
    }
}

/// One row of `vacf`: per lag `t`, `n_origins` and `value` = ψ(t) = ⟨v_i(t)·v_i(0)⟩/3
/// ([`crate::observe::selfpart`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VacfRow {
    /// Lag.
    pub t: f64,
    /// Time origins averaged.
    pub n_origins: u64,
    /// ψ(t).
    pub value: f64,
}

impl VacfRow {
    fn table(rows: &[VacfRow], head: Table) -> Table {
        head.f64("t", rows.iter().map(|r| r.t).collect())
            .u64("n_origins", rows.iter().map(|r| r.n_origins).collect())
            .f64("value", rows.iter().map(|r| r.value).collect())
    }
}

/// The shell columns `q_target`, `q`, `n_vectors` of `keys`, appended to `head`.
fn shell_columns(head: Table, keys: &[ShellKey]) -> Table {
    head.f64("q_target", keys.iter().map(|s| s.q_target).collect())
        .f64("q", keys.iter().map(|s| s.q).collect())
        .u64("n_vectors", keys.iter().map(|s| s.n_vectors).collect())
}

/// One row of `sq`: per shell, `n_samples` (samples averaged), `value` = S(q) = F(q, 0) and
/// `stderr` (standard error over the shell's vectors).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StaticRow {
    /// The shell.
    pub shell: ShellKey,
    /// Samples averaged.
    pub n_samples: u64,
    /// S(q).
    pub value: f64,
    /// Standard error of `value` over the shell's vectors.
    pub stderr: f64,
}

impl StaticRow {
    fn table(rows: &[StaticRow], head: Table) -> Table {
        let keys: Vec<ShellKey> = rows.iter().map(|r| r.shell).collect();
        shell_columns(head, &keys)
            .u64("n_samples", rows.iter().map(|r| r.n_samples).collect())
            .f64("value", rows.iter().map(|r| r.value).collect())
            .f64("stderr", rows.iter().map(|r| r.stderr).collect())
    }
}

/// The rows of `sqw`, `clw`: per shell, `window_fn` ([`WINDOW_COLUMN`]: label of the window
/// applied before the transform) and `omega`, the spectrum `value` (paper, Eqs. for S(q,ω) and
/// C_l(q,ω), no 1/2π). Only ω ≥ 0 is stored: the spectra of the real, even correlation
/// functions are even in ω, S(q,−ω) = S(q,ω). The static structure factor is their integral,
/// S(q) = F(q,0) = (1/π)∫₀^∞ S(q,ω) dω (also in `sq`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SpectrumRows {
    shell: Vec<ShellKey>,
    window: Vec<String>,
    omega: Vec<f64>,
    value: Vec<f64>,
}

impl SpectrumRows {
    /// Append one spectrum of `shell` under `window`: `value[k]` at `omega[k]`.
    pub fn push_spectrum(&mut self, shell: ShellKey, window: &str, omega: &[f64], value: &[f64]) {
        assert_eq!(omega.len(), value.len());
        let n = omega.len();
        self.shell.extend(std::iter::repeat_n(shell, n));
        self.window
            .extend(std::iter::repeat_n(window.to_string(), n));
        self.omega.extend_from_slice(omega);
        self.value.extend_from_slice(value);
    }

    fn into_table(self, head: Table) -> Table {
        shell_columns(head, &self.shell)
            .str(WINDOW_COLUMN, self.window)
            .f64("omega", self.omega)
            .f64("value", self.value)
    }
}

/// A table that lacks a column of its schema (or has it with another type).
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error(
    "no column {column:?} of type {kind} (was the table written by this version of granfluid?)"
)]
pub struct MissingColumn {
    /// The column.
    pub column: &'static str,
    /// Its type in the schema.
    pub kind: &'static str,
}

/// The q shell a row of a correlation table belongs to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShellKey {
    /// Requested |q|.
    pub q_target: f64,
    /// Mean |q| of the shell's vectors.
    pub q: f64,
    /// Number of vectors averaged.
    pub n_vectors: u64,
}

/// The rows of a time-correlation table (F_incoh `fs`, F `fqt`, C_l `cl`), per q shell and lag.
///
/// Columns after the identity columns: `q_target`, `q`, `n_vectors`, `t` (lag), `n_origins`
/// (time origins averaged), `value` + i·`im` (the correlation), and for the collective
/// functions `stderr` (standard error of `value` over the shell's vectors).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CorrelationRows {
    shell: Vec<ShellKey>,
    t: Vec<f64>,
    n_origins: Vec<u64>,
    value: Vec<f64>,
    im: Vec<f64>,
    stderr: Vec<f64>,
}

impl CorrelationRows {
    /// Append the value `value + i·im` at lag `t` of `shell`, averaged over `n_origins` origins.
    pub fn push(&mut self, shell: ShellKey, t: f64, n_origins: u64, value: f64, im: f64) {
        self.shell.push(shell);
        self.t.push(t);
        self.n_origins.push(n_origins);
        self.value.push(value);
        self.im.push(im);
    }

    /// [`CorrelationRows::push`] with the standard error of `value` over the vectors.
    pub fn push_with_error(
        &mut self,
        shell: ShellKey,
        t: f64,
        n_origins: u64,
        (value, im): (f64, f64),
        stderr: f64,
    ) {
        self.push(shell, t, n_origins, value, im);
        self.stderr.push(stderr);
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// True without rows.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// The table: `head` (the identity columns, one value per row) followed by the columns
    /// above; `stderr` only when every row has one.
    fn into_table(self, head: Table) -> Table {
        let with_err = !self.stderr.is_empty();
        assert!(!with_err || self.stderr.len() == self.t.len());
        let t = shell_columns(head, &self.shell)
            .f64("t", self.t)
            .u64("n_origins", self.n_origins)
            .f64("value", self.value)
            .f64("im", self.im);
        if with_err {
            t.f64("stderr", self.stderr)
        } else {
            t
        }
    }
}

/// File stem of the per-run time series of the scalars ([`timeseries_table`]).
pub const TIMESERIES: &str = "timeseries";

/// The value columns of `timeseries` (what an ensemble averages; `phase` and `t` are keys).
pub const TIMESERIES_VALUES: [&str; 4] = ["temperature", "a2", "z_pressure", "collision_rate"];

/// `timeseries.parquet` of a run: one row per synchronisation point of every phase, `phase`
/// (`equilibration`, `relaxation`, `production`), `t` (time since the phase's start), the
/// instantaneous `temperature` and `a2` of the velocities, and `z_pressure` and
/// `collision_rate` over the interval since the previous point ([`crate::sim::SyncSample`]).
/// It shows when a run has reached its steady state.
pub fn timeseries_table(
    head: Table,
    rows: &[(crate::sim::Phase, crate::sim::SyncSample)],
) -> Table {
    let col = |f: fn(&crate::sim::SyncSample) -> f64| rows.iter().map(|(_, s)| f(s)).collect();
    head.str(
        "phase",
        rows.iter().map(|(p, _)| p.name().to_string()).collect(),
    )
    .f64("t", col(|s| s.t))
    .f64("temperature", col(|s| s.temperature))
    .f64("a2", col(|s| s.a2))
    .f64("z_pressure", col(|s| s.z_pressure))
    .f64("collision_rate", col(|s| s.collision_rate))
}

/// One row of `tables/derived.parquet`.
///
/// Columns: `eta`, `eps` (f64), `quantity` (string: `D`, `tau`, `omega_max`, `c`, `D_T`,
/// `nu_l`, …), `unit` (string, [`crate::provenance::quantity_unit`]), `q_target` (requested
/// |q|; NaN in memory and null in the file for D and c), `q` (mean |q| of the shell's vectors),
/// `value`, `sigma_cov` (least squares with the pointwise SEM), `sigma_jackknife`
/// (leave-one-out over runs: the error to quote), `n_runs` (u64), `note` (fit window or why
/// there is no value).
#[derive(Debug, Clone, PartialEq)]
pub struct DerivedRow {
    /// Volume fraction.
    pub eta: f64,
    /// Restitution.
    pub eps: f64,
    /// `D`, `tau`, `omega_max`, `c`, `D_T` or `nu_l`.
    pub quantity: String,
    /// Requested |q| of the shell (NaN for D and c).
    pub q_target: f64,
    /// Mean |q| of the shell's vectors (they differ between the self and the collective part,
    /// which cap the vectors differently).
    pub q: f64,
    /// The estimate (NaN if the estimator failed).
    pub est: Estimate,
    /// Runs used.
    pub n_runs: u64,
    /// Fit window / range, or why there is no value.
    pub note: String,
}

impl DerivedRow {
    /// The file's key–value metadata on its two error bars.
    pub const ERRORS: &'static str = "sigma_jackknife: leave-one-out over runs (quote this); sigma_cov: least squares with pointwise SEM";

    /// The rows as a table, in row order.
    pub fn to_table(rows: &[DerivedRow]) -> Table {
        let col = |f: &dyn Fn(&DerivedRow) -> f64| rows.iter().map(f).collect::<Vec<f64>>();
        Table::new()
            .f64("eta", col(&|r| r.eta))
            .f64("eps", col(&|r| r.eps))
            .str(
                "quantity",
                rows.iter().map(|r| r.quantity.clone()).collect(),
            )
            .str(
                "unit",
                rows.iter()
                    .map(|r| crate::provenance::quantity_unit(&r.quantity).to_string())
                    .collect(),
            )
            .f64("q_target", col(&|r| r.q_target))
            .f64("q", col(&|r| r.q))
            .f64("value", col(&|r| r.est.value))
            .f64("sigma_cov", col(&|r| r.est.sigma_cov))
            .f64("sigma_jackknife", col(&|r| r.est.sigma_jackknife))
            .u64("n_runs", rows.iter().map(|r| r.n_runs).collect())
            .str("note", rows.iter().map(|r| r.note.clone()).collect())
    }

    /// The rows of a table written by [`DerivedRow::to_table`].
    pub fn from_table(t: &Table) -> Result<Vec<DerivedRow>, MissingColumn> {
        let f = |column| {
            t.f64_column(column).ok_or(MissingColumn {
                column,
                kind: "f64",
            })
        };
        let s = |column| {
            t.str_column(column).ok_or(MissingColumn {
                column,
                kind: "string",
            })
        };
        let (eta, eps, q_target, q) = (f("eta")?, f("eps")?, f("q_target")?, f("q")?);
        let (value, sigma_cov, sigma_jk) = (f("value")?, f("sigma_cov")?, f("sigma_jackknife")?);
        let (quantity, note) = (s("quantity")?, s("note")?);
        let n_runs = t.u64_column("n_runs").ok_or(MissingColumn {
            column: "n_runs",
            kind: "u64",
        })?;
        Ok((0..t.rows())
            .map(|i| DerivedRow {
                eta: eta[i],
                eps: eps[i],
                quantity: quantity[i].clone(),
                q_target: q_target[i],
                q: q[i],
                est: Estimate {
                    value: value[i],
                    sigma_cov: sigma_cov[i],
                    sigma_jackknife: sigma_jk[i],
                },
                n_runs: n_runs[i],
                note: note[i].clone(),
            })
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derived_rows_round_trip_through_a_table() {
        let rows = vec![
            DerivedRow {
                eta: 0.2,
                eps: 0.9,
                quantity: "D".into(),
                q_target: f64::NAN,
                q: f64::NAN,
                est: Estimate {
                    value: 0.5,
                    sigma_cov: 0.01,
                    sigma_jackknife: 0.02,
                },
                n_runs: 10,
                note: "window 2–8".into(),
            },
            DerivedRow {
                eta: 0.2,
                eps: 0.9,
                quantity: "tau".into(),
                q_target: 1.0,
                q: 1.01,
                est: Estimate {
                    value: 3.0,
                    sigma_cov: 0.1,
                    sigma_jackknife: 0.2,
                },
                n_runs: 10,
                note: String::new(),
            },
        ];
        let back = DerivedRow::from_table(&DerivedRow::to_table(&rows)).unwrap();
        assert_eq!(back.len(), 2);
        assert_eq!(back[1], rows[1]);
        assert!(back[0].q.is_nan() && back[0].est == rows[0].est && back[0].note == rows[0].note);
        let e = DerivedRow::from_table(&Table::new().f64("eta", vec![0.1])).unwrap_err();
        assert_eq!(e.column, "eps");
    }
}
