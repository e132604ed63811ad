//! Derived quantities of a campaign (paper, Secs. III, IV, VI) with both error bars:
//! D from the MSD, τ(q) from F_incoh(q,τ) = 1/e, ω_max(q) of C_l(q,ω), the speed of sound c from
//! ω_max = c q, and the hydrodynamic fit of (D_T, ν_l) to S(q,ω) at every q — each next to the
//! theory it is compared with in the paper. Written to `tables/derived.parquet` and
//! `tables/derived.md` by `campaign tables`.
//!
//! The estimators are those of [`crate::analysis`]: each value comes from the ensemble mean with a
//! least-squares (covariance) error and a jackknife error over the independent runs; the jackknife
//! one is the error to quote (the covariance one ignores the correlation of neighbouring points).
//! Spectra are fitted unwindowed (`window = "none"`). An estimator that cannot produce a value
//! (no 1/e crossing within the lags, unresolved peak, …) leaves a row with NaN and its reason.

use super::error::CampaignError;
use super::reduce::complete_runs;
use super::spec::Campaign;
use super::store::Store;
use crate::analysis::{
    AnalysisError, DiffusionOptions, Ensemble, Estimate, HydroFitOptions, PeakOptions,
    SoundSpeedOptions, diffusion_tail_with_errors, diffusion_with_errors, hydro_fit_with_errors,
    omega_max_with_errors, sound_speed_with_errors, tau_with_errors,
};
use crate::theory::hydro::HydroModel;
use crate::theory::transport::TransportTheory;
use crate::theory::{diffusion, sound};
use granfluid_io::{ColumnData, Table};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// One derived value.
#[derive(Debug, Clone, PartialEq)]
pub struct Derived {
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
    pub n_runs: usize,
    /// Fit window / range, or why there is no value.
    pub note: String,
}

fn nan_est() -> Estimate {
    Estimate {
        value: f64::NAN,
        sigma_cov: f64::NAN,
        sigma_jackknife: f64::NAN,
    }
}

/// Per-q curves of one observable over the runs: (q_target, mean q, abscissa, per-run values).
type QCurves = Vec<(f64, f64, Vec<f64>, Vec<Vec<f64>>)>;

fn str_col<'a>(t: &'a Table, name: &str) -> Option<&'a [String]> {
    match t.column(name)? {
        ColumnData::Str(v) => Some(v),
        _ => None,
    }
}

/// Read `stem.parquet` of every run and split it into per-q curves (rows with `window` ≠ "none"
/// are skipped). `x` is the abscissa column (t or omega).
fn q_curves(paths: &[PathBuf], x: &str) -> Result<QCurves, CampaignError> {
    let mut out: QCurves = Vec::new();
    for (r, p) in paths.iter().enumerate() {
        let (t, _) = granfluid_io::read_parquet(p)?;
        let shape = |m: &str| {
            CampaignError::Table(granfluid_io::IoError::Shape(format!(
                "{}: {m}",
                p.display()
            )))
        };
        let (qt, qm, xs, v) = (
            t.f64_column("q_target")
                .ok_or_else(|| shape("no q_target"))?,
            t.f64_column("q").ok_or_else(|| shape("no q"))?,
            t.f64_column(x).ok_or_else(|| shape(&format!("no {x}")))?,
            t.f64_column("value").ok_or_else(|| shape("no value"))?,
        );
        let win = str_col(&t, "window");
        let mut k = 0;
        for row in 0..t.rows() {
            if win.is_some_and(|w| w[row] != "none") {
                continue;
            }
            let slot = match out.iter().position(|c| c.0 == qt[row]) {
                Some(s) => s,
                None if r == 0 => {
                    out.push((qt[row], qm[row], Vec::new(), Vec::new()));
                    out.len() - 1
                }
                None => return Err(shape("q shells differ between runs")),
            };
            let c = &mut out[slot];
            if c.3.len() <= r {
                c.3.push(Vec::new());
            }
            if r == 0 {
                c.2.push(xs[row]);
            }
            c.3[r].push(v[row]);
            k += 1;
        }
        let _ = k;
    }
    Ok(out)
}

/// Compute every derived quantity the campaign's observables allow.
pub fn derive(c: &Campaign, results: &Path) -> Result<Vec<Derived>, CampaignError> {
    let mut rows = Vec::new();
    for &eta in &c.eta {
        for &eps in &c.eps {
            rows.extend(derive_point(c, results, eta, eps)?);
        }
    }
    Ok(rows)
}

/// The derived quantities of one state point (empty with fewer than two complete runs).
pub fn derive_point(
    c: &Campaign,
    results: &Path,
    eta: f64,
    eps: f64,
) -> Result<Vec<Derived>, CampaignError> {
    let store = Store::new(results, c);
    let mut rows = Vec::new();
    {
        {
            let runs = complete_runs(&store, c, eta, eps);
            let n = runs.len();
            if n < 2 {
                return Ok(rows);
            }
            let has = |stem: &str| {
                runs[0]
                    .1
                    .files
                    .iter()
                    .any(|f| f.name == format!("{stem}.parquet"))
            };
            let paths = |stem: &str| -> Vec<PathBuf> {
                runs.iter()
                    .map(|(t, _)| store.run_dir(t).join(format!("{stem}.parquet")))
                    .collect()
            };
            let mut push = |quantity: &str,
                            (q_target, q): (f64, f64),
                            r: Result<(Estimate, String), String>| {
                let (est, note) = r.unwrap_or_else(|e| (nan_est(), e));
                rows.push(Derived {
                    eta,
                    eps,
                    quantity: quantity.into(),
                    q_target,
                    q,
                    est,
                    n_runs: n,
                    note,
                });
            };
            let none = (f64::NAN, f64::NAN);
            if has("msd") {
                let mut t = Vec::new();
                let mut per_run = Vec::new();
                for p in paths("msd") {
                    let (tab, _) = granfluid_io::read_parquet(&p)?;
                    t = tab.f64_column("t").unwrap_or_default().to_vec();
                    per_run.push(tab.f64_column("msd").unwrap_or_default().to_vec());
                }
                // Drop the t = 0 point (MSD = 0 exactly, zero error).
                let keep: Vec<usize> = (0..t.len()).filter(|&k| t[k] > 0.0).collect();
                let x: Vec<f64> = keep.iter().map(|&k| t[k]).collect();
                let runs_v: Vec<Vec<f64>> = per_run
                    .iter()
                    .map(|r| keep.iter().map(|&k| r[k]).collect())
                    .collect();
                let opts = DiffusionOptions::default();
                let r = Ensemble::new(x, runs_v)
                    .and_then(|e| match diffusion_with_errors(&e, &opts) {
                        Ok((f, est)) => Ok((f, est, "")),
                        // No converged window: fit the last quarter of the lags and say so.
                        Err(AnalysisError::WindowTooShort { .. }) => diffusion_tail_with_errors(
                            &e, &opts,
                        )
                        .map(|(f, est)| {
                            (
                                f,
                                est,
                                " (last quarter of the lags: local slope not within 1 % anywhere)",
                            )
                        }),
                        Err(other) => Err(other),
                    })
                    .map(|(f, est, how)| {
                        (
                            est,
                            format!(
                                "fit window t = [{:.3}, {:.3}]{how}, chi2/dof = {:.2}",
                                f.t_window.0, f.t_window.1, f.chi2_per_dof
                            ),
                        )
                    })
                    .map_err(|e| e.to_string());
                push("D", none, r);
            }
            if has("fs") {
                for (qt, q, x, v) in q_curves(&paths("fs"), "t")? {
                    let r = Ensemble::new(x, v)
                        .and_then(|e| tau_with_errors(&e))
                        .map(|(_, est)| (est, String::new()))
                        .map_err(|e| e.to_string());
                    push("tau", (qt, q), r);
                }
            }
            if has("clw") {
                let curves = q_curves(&paths("clw"), "omega")?;
                let mut qs = Vec::new();
                let mut ens = Vec::new();
                for (qt, q, x, v) in curves {
                    match Ensemble::new(x, v) {
                        Ok(e) => {
                            let r = omega_max_with_errors(&e, &PeakOptions::default())
                                .map(|(_, est)| (est, String::new()))
                                .map_err(|e| e.to_string());
                            if r.is_ok() {
                                qs.push(q);
                                ens.push(e);
                            }
                            push("omega_max", (qt, q), r);
                        }
                        Err(e) => push("omega_max", (qt, q), Err(e.to_string())),
                    }
                }
                let opts = SoundSpeedOptions::default();
                let r = sound_speed_with_errors(&qs, &ens, &PeakOptions::default(), &opts)
                    .map(|s| {
                        (
                            s.c,
                            format!(
                                "omega_max = c q through the origin over q = [{:.3}, {:.3}] ({} q)",
                                s.fit.q_range.0, s.fit.q_range.1, s.fit.n_q
                            ),
                        )
                    })
                    .map_err(|e| e.to_string());
                push("c", none, r);
            }
            if has("sqw") {
                let model = HydroModel::new(eta, eps, 1.0).map_err(|e| CampaignError::Option {
                    name: "state point".into(),
                    value: format!("eta = {eta}, eps = {eps}"),
                    range: e.to_string(),
                })?;
                let g = TransportTheory::Garzo.coefficients(eta, eps, 1.0);
                for (qt, q, x, v) in q_curves(&paths("sqw"), "omega")? {
                    let opts = HydroFitOptions {
                        initial: (g.d_t, g.nu_l),
                        ..Default::default()
                    };
                    match Ensemble::new(x, v)
                        .and_then(|e| hydro_fit_with_errors(&model, q, &e, &opts))
                    {
                        Ok((fit, dt, nu)) => {
                            let note = format!(
                                "omega = [{:.3}, {:.3}], chi2/dof = {:.2}",
                                fit.omega_range.0, fit.omega_range.1, fit.chi2_per_dof
                            );
                            push("D_T", (qt, q), Ok((dt, note.clone())));
                            push("nu_l", (qt, q), Ok((nu, note)));
                        }
                        Err(e) => {
                            push("D_T", (qt, q), Err(e.to_string()));
                            push("nu_l", (qt, q), Err(e.to_string()));
                        }
                    }
                }
            }
        }
    }
    Ok(rows)
}

fn pm(e: &Estimate) -> String {
    if e.value.is_finite() {
        format!("{:.4} ± {:.4}", e.value, e.sigma_jackknife)
    } else {
        "–".into()
    }
}

/// Write `tables/derived.parquet` and `tables/derived.md`; returns the files written (none if the
/// campaign measures no observable).
pub fn write_derived(c: &Campaign, results: &Path) -> Result<Vec<PathBuf>, CampaignError> {
    let rows = derive(c, results)?;
    if rows.is_empty() {
        return Ok(Vec::new());
    }
    let store = Store::new(results, c);
    let dir = store.tables_dir();
    let col = |f: &dyn Fn(&Derived) -> f64| rows.iter().map(f).collect::<Vec<f64>>();
    let tab = Table::new()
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
        .u64("n_runs", rows.iter().map(|r| r.n_runs as u64).collect())
        .str("note", rows.iter().map(|r| r.note.clone()).collect());
    let p1 = dir.join("derived.parquet");
    granfluid_io::write_parquet(
        &p1,
        &tab,
        &[
            ("granfluid.campaign".into(), c.name.clone()),
            ("granfluid.errors".into(), "sigma_jackknife: leave-one-out over runs (quote this); sigma_cov: least squares with pointwise SEM".into()),
        ],
    )?;
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# {} — derived quantities (value ± jackknife error over runs)\n",
        c.name
    );
    for &eta in &c.eta {
        for &eps in &c.eps {
            let sel: Vec<&Derived> = rows
                .iter()
                .filter(|r| r.eta == eta && r.eps == eps)
                .collect();
            if sel.is_empty() {
                continue;
            }
            let _ = writeln!(md, "## η = {eta}, ε = {eps} ({} runs)\n", sel[0].n_runs);
            for r in sel.iter().filter(|r| r.quantity == "D") {
                let _ = writeln!(
                    md,
                    "- D = {} (covariance error {:.4}; {}); Enskog elastic {:.4}, Enskog driven {:.4}, Garzó {:.4}",
                    pm(&r.est),
                    r.est.sigma_cov,
                    r.note,
                    diffusion::d_enskog_elastic(eta, 1.0),
                    diffusion::d_enskog_driven(eta, eps, 1.0),
                    diffusion::d_garzo(eta, eps, 1.0)
                );
            }
            for r in sel.iter().filter(|r| r.quantity == "c") {
                let _ = writeln!(
                    md,
                    "- c = {} ({}); Eq. c1: {:.4}, Eq. c2: {:.4}",
                    pm(&r.est),
                    r.note,
                    sound::c1(eta, eps, 1.0),
                    sound::c2(eta, eps, 1.0)
                );
            }
            let th: Vec<String> = [
                TransportTheory::Brilliantov,
                TransportTheory::Dufty,
                TransportTheory::Garzo,
            ]
            .iter()
            .map(|t| {
                let k = t.coefficients(eta, eps, 1.0);
                format!("{}: D_T = {:.4}, ν_l = {:.4}", t.name(), k.d_t, k.nu_l)
            })
            .collect();
            let _ = writeln!(md, "- theory: {}\n", th.join("; "));
            let mut qs: Vec<f64> = sel
                .iter()
                .filter(|r| r.q_target.is_finite())
                .map(|r| r.q_target)
                .collect();
            qs.sort_by(|a, b| a.partial_cmp(b).expect("finite"));
            qs.dedup();
            if !qs.is_empty() {
                let _ = writeln!(md, "| q bin | q (collective) | τ | ω_max | D_T | ν_l |");
                let _ = writeln!(md, "|---|---|---|---|---|---|");
                for q in qs {
                    let find =
                        |name: &str| sel.iter().find(|r| r.quantity == name && r.q_target == q);
                    let get = |name: &str| find(name).map_or("".into(), |r| pm(&r.est));
                    let qc = find("omega_max")
                        .or(find("D_T"))
                        .map_or("".into(), |r| format!("{:.3}", r.q));
                    let _ = writeln!(
                        md,
                        "| {q} | {qc} | {} | {} | {} | {} |",
                        get("tau"),
                        get("omega_max"),
                        get("D_T"),
                        get("nu_l")
                    );
                }
                let _ = writeln!(md);
            }
        }
    }
    let p2 = dir.join("derived.md");
    granfluid_io::write_atomic(&p2, md.as_bytes())?;
    Ok(vec![p1, p2])
}
