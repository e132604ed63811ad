//! The schema of the tables granfluid writes and reads back: one row type per table, turned
//! into a [`Table`] and back in this module only, so that a writer and its readers cannot drift
//! apart.
//!
//! Per-run correlation tables `fs`, `fqt`, `cl` ([`CorrelationRows`]): one row per q shell
//! and lag, after the run's identity columns (eta, eps, n, seed, run).
//!
//! `tables/derived.parquet` ([`DerivedRow`]): the derived quantities of a campaign (paper,
//! Secs. III, IV, VI), one row per (η, ε, quantity, q shell), with both error bars; written by
//! `campaign tables` ([`crate::campaign::derived`]) and read by the paper's figures and report.

use crate::analysis::Estimate;
use granfluid_io::Table;
use thiserror::Error;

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
    pub fn into_table(self, head: Table) -> Table {
        let with_err = !self.stderr.is_empty();
        assert!(!with_err || self.stderr.len() == self.t.len());
        let t = head
            .f64("q_target", self.shell.iter().map(|s| s.q_target).collect())
            .f64("q", self.shell.iter().map(|s| s.q).collect())
            .u64(
                "n_vectors",
                self.shell.iter().map(|s| s.n_vectors).collect(),
            )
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

/// One row of `tables/derived.parquet`.
///
/// Columns: `eta`, `eps` (f64), `quantity` (string: `D`, `tau`, `omega_max`, `c`, `D_T`,
/// `nu_l`), `q_target` (requested |q|, NaN for D and c), `q` (mean |q| of the shell's vectors),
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
