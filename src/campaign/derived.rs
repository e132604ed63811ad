//! Derived quantities of a campaign (paper, Secs. III, IV, VI) with both error bars:
//! D from the MSD, τ(q) from F_incoh(q,τ) = 1/e, ω_max(q) of C_l(q,ω), the speed of sound c from
//! ω_max = c q, and the hydrodynamic fit of (D_T, ν_l) to S(q,ω) at every q — each next to the
//! theory it is compared with in the paper. From C_l(q,t) in the time domain
//! ([`crate::analysis::current_fit`], independent of the lag window): `omega_max_fit` (peak of the
//! fitted spectrum) and `c_q` = ω_s/q (the sound pole) at every q, and their q → 0 limits
//! `c_peak_fit` and `c_fit` (c + b q² over the shells with q ℓ ≤ [`HYDRO_QL`], [`sound_q_max`]);
//! from F(q,t) in the time domain
//! (the exact transform of the S(q,ω) model, [`crate::analysis::hydro_fit_time`]) `D_T_time`
//! and `nu_l_time` at every q ≤ [`SOUND_Q_MAX`]. With `vacf`, `D_GK` = ∫₀^t ψ dt to the last lag
//! (Green–Kubo, [`crate::analysis::green_kubo`]), next to D, and the tail exponent `psi_alpha`
//! and amplitude `psi_A` of ψ ≈ A t^{−α} ([`crate::analysis::tail`], from [`TAIL_START`]
//! collision times). With `msd`, `D_secant` is D at the fixed window [t_last/[`SECANT_SPAN`],
//! t_last] (the MSD's secant), next to the automatic window's D. With `ct`, `C_T0` = C_T(q,0) at
//! every shell and `nu_T` = ν(q) from the decay of C_T(q,t) ([`crate::analysis::shear`]) at
//! q ≤ [`SOUND_Q_MAX`]. Written to `tables/derived.parquet` and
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
    AnalysisError, CurrentFitOptions, DiffusionOptions, Ensemble, Estimate, HydroFitOptions,
    PeakOptions, ShearOptions, SoundSpeedOptions, TailOptions, diffusion_secant_with_errors,
    diffusion_tail_with_errors, diffusion_with_errors, dispersion_with_errors,
    green_kubo_with_errors, hydro_fit_time_with_errors, hydro_fit_with_errors,
    omega_max_with_errors, shear_with_errors, sound_speed_with_errors, tail_with_errors,
    tau_with_errors,
};
use crate::render;
use crate::schema::DerivedRow;
use crate::theory::hydro::HydroModel;
use crate::theory::transport::TransportTheory;
use std::path::{Path, PathBuf};

/// Largest q of the time-domain fits of F(q,t) and of the raw c (a·q ≤ 1).
pub const SOUND_Q_MAX: f64 = 1.0;

/// The hydrodynamic criterion of the q → 0 limits `c_fit`, `c_peak_fit`: shells with
/// q ℓ ≤ `HYDRO_QL`, ℓ the Enskog mean free path ([`crate::theory::mean_free_path`]).
/// With the whole range a·q ≤ 1 the elastic limit at η = 0.1 read 1.993 ± 0.008 against the
/// adiabatic 1.932 (+3.1 %, 32 runs of N = 10⁴; q ℓ up to 0.9, where the Burnett dispersion
/// is no longer c + b q²), with q ℓ ≤ 0.5 it reads within 1 % of it (results/paper/report.md).
pub const HYDRO_QL: f64 = 0.5;

/// `D_secant` is the MSD's secant over [t_last/`SECANT_SPAN`, t_last] (t_last: the last lag).
pub const SECANT_SPAN: f64 = 5.0;

/// The tail fit of ψ(t) (`psi_alpha`, `psi_A`) starts `TAIL_START` collision times 1/ω_E in
/// (t ≥ 1.7 at η = 0.2). The Enskog exponential e^{−t/τ_v}, τ_v = D_E/T ≈ 1.5/ω_E, is then
/// e^{−5.3} ≈ 0.5 % of ψ(0), below the measured ψ(1.7) ≈ 2 %: at η = 0.2 the elastic ψ already
/// decays as a power (t^{−2} over t = 1 … 4, results/diffusion/tables.md) from t ≈ 1 on. The
/// fitted α is an effective exponent of the window, box cut-off included: compare it with the
/// mode-coupling curve fitted on the same lags ([`crate::paper::diffusion`]).
pub const TAIL_START: f64 = 8.0;

/// Fewest shells for the q → 0 limit c + b q².
pub const SOUND_MIN_SHELLS: usize = 3;

/// Every quantity `tables/derived` can hold, in the order of the table (each documented with
/// its unit in [`crate::provenance`]).
pub const QUANTITIES: [&str; 18] = [
    "D",
    "D_secant",
    "D_GK",
    "psi_alpha",
    "psi_A",
    "tau",
    "omega_max",
    "c",
    "omega_max_fit",
    "c_q",
    "c_fit",
    "c_peak_fit",
    "D_T",
    "nu_l",
    "D_T_time",
    "nu_l_time",
    "C_T0",
    "nu_T",
];

/// Largest q of the q → 0 limits of the sound speed at η: min(1, `HYDRO_QL`/ℓ).
pub fn sound_q_max(eta: f64) -> f64 {
    SOUND_Q_MAX.min(HYDRO_QL / crate::theory::mean_free_path(eta, 1.0))
}

/// The hydrodynamic model of a state point, with a campaign error naming it.
pub(crate) fn hydro_model(eta: f64, eps: f64) -> Result<HydroModel, CampaignError> {
    HydroModel::new(eta, eps, 1.0).map_err(|e| CampaignError::Option {
        name: "state point".into(),
        value: format!("eta = {eta}, eps = {eps}"),
        range: e.to_string(),
    })
}

fn nan_est() -> Estimate {
    Estimate {
        value: f64::NAN,
        sigma_cov: f64::NAN,
        sigma_jackknife: f64::NAN,
    }
}

/// Per-q curves of one observable over the runs: (q_target, mean q, abscissa, per-run values).
pub type QCurves = Vec<(f64, f64, Vec<f64>, Vec<Vec<f64>>)>;

/// Read `stem.parquet` of every run and split it into per-q curves (rows with `window` ≠ "none"
/// are skipped). `x` is the abscissa column (t or omega).
pub fn q_curves(paths: &[PathBuf], x: &str) -> Result<QCurves, CampaignError> {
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
        let win = crate::schema::window_column(&t);
        let mut k = 0;
        for row in 0..t.rows() {
            if win.is_some_and(|w| w[row] != "none") {
                continue;
            }
            let slot = match out.iter().position(|c| c.0 == qt[row]) {
                // The same request must select the same vectors in every run (runs made with
                // other shell rules, e.g. bins before pure shells, are not one ensemble).
                Some(s) if out[s].1 != qm[row] => {
                    return Err(shape(&format!(
                        "q_target = {} has q = {} here but {} in the first run: shells differ between runs",
                        qt[row], qm[row], out[s].1
                    )));
                }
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

/// The lag column `t` (of the last run) and column `value` of every run of a table without
/// shells (`msd`, `vacf`).
fn lag_curves(paths: &[PathBuf], value: &str) -> Result<(Vec<f64>, Vec<Vec<f64>>), CampaignError> {
    let mut t = Vec::new();
    let mut per_run = Vec::new();
    for p in paths {
        let (tab, _) = granfluid_io::read_parquet(p)?;
        t = tab.f64_column("t").unwrap_or_default().to_vec();
        per_run.push(tab.f64_column(value).unwrap_or_default().to_vec());
    }
    Ok((t, per_run))
}

/// Compute every derived quantity the campaign's observables allow.
pub fn derive(c: &Campaign, results: &Path) -> Result<Vec<DerivedRow>, CampaignError> {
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
) -> Result<Vec<DerivedRow>, CampaignError> {
    let store = Store::new(results, c);
    let runs = complete_runs(&store, c, eta, eps)?;
    derive_runs(&store, eta, eps, &runs, None)
}

/// The observable (per-run table stem) each derived quantity is computed from.
pub fn source_of(quantity: &str) -> Option<&'static str> {
    Some(match quantity {
        "D" | "D_secant" => "msd",
        "D_GK" | "psi_alpha" | "psi_A" => "vacf",
        "C_T0" | "nu_T" => "ct",
        "tau" => "fs",
        "omega_max" | "c" => "clw",
        "omega_max_fit" | "c_q" | "c_fit" | "c_peak_fit" => "cl",
        "D_T_time" | "nu_l_time" => "fqt",
        "D_T" | "nu_l" => "sqw",
        _ => return None,
    })
}

/// The derived quantities of one state point from the given complete runs (empty with fewer
/// than two). With `only`, just the observables those quantities come from are read and fitted
/// ([`source_of`]): what an accuracy target needs after each batch ([`super::target`]).
pub fn derive_runs(
    store: &Store,
    eta: f64,
    eps: f64,
    runs: &[(super::plan::Task, super::store::RunRecord)],
    only: Option<&[&str]>,
) -> Result<Vec<DerivedRow>, CampaignError> {
    let mut rows = Vec::new();
    {
        {
            let n = runs.len();
            if n < 2 {
                return Ok(rows);
            }
            let has = |stem: &str| {
                only.is_none_or(|q| q.iter().any(|&x| source_of(x) == Some(stem)))
                    && runs[0]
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
                rows.push(DerivedRow {
                    eta,
                    eps,
                    quantity: quantity.into(),
                    q_target,
                    q,
                    est,
                    n_runs: n as u64,
                    note,
                });
            };
            let none = (f64::NAN, f64::NAN);
            if has("msd") {
                let (t, per_run) = lag_curves(&paths("msd"), "msd")?;
                // Drop the t = 0 point (MSD = 0 exactly, zero error).
                let keep: Vec<usize> = (0..t.len()).filter(|&k| t[k] > 0.0).collect();
                let x: Vec<f64> = keep.iter().map(|&k| t[k]).collect();
                let runs_v: Vec<Vec<f64>> = per_run
                    .iter()
                    .map(|r| keep.iter().map(|&k| r[k]).collect())
                    .collect();
                let opts = DiffusionOptions::default();
                let ens = Ensemble::new(x, runs_v);
                // D at the fixed window [t_last/SECANT_SPAN, t_last] (issue 14).
                let secant = ens
                    .as_ref()
                    .map_err(|e| e.clone())
                    .and_then(|e| {
                        let t_last = e.x.last().copied().unwrap_or(0.0);
                        diffusion_secant_with_errors(e, t_last / SECANT_SPAN, t_last)
                    })
                    .map(|((a, b), est)| {
                        (
                            est,
                            format!("secant of the MSD between the lags t = {a:.3} and {b:.3}"),
                        )
                    })
                    .map_err(|e| e.to_string());
                let r = ens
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
                push("D_secant", none, secant);
            }
            if has("vacf") {
                let (t, per_run) = lag_curves(&paths("vacf"), "value")?;
                let ens = Ensemble::new(t, per_run);
                let r = ens
                    .as_ref()
                    .map_err(|e| e.clone())
                    .and_then(green_kubo_with_errors)
                    .map(|(t_end, est)| {
                        (
                            est,
                            format!("Green-Kubo: integral of psi from 0 to t = {t_end:.3} (third-order rule on the lags)"),
                        )
                    })
                    .map_err(|e| e.to_string());
                push("D_GK", none, r);
                // The power-law tail ψ ≈ A t^{-α} from TAIL_START collision times on.
                let opts = TailOptions::starting_at(TAIL_START / crate::theory::omega_e(eta, 1.0));
                match ens.and_then(|e| tail_with_errors(&e, &opts).map(|r| (r, e.x))) {
                    Ok(((f, alpha, amp), t)) => {
                        let note = format!(
                            "psi = A t^-alpha on t = [{:.3}, {:.3}] (from {TAIL_START} collision times to psi < {} sigma), chi2/dof = {:.2}",
                            t[f.window.0],
                            t[f.window.1 - 1],
                            opts.n_sigma,
                            f.chi2_per_dof
                        );
                        push("psi_alpha", none, Ok((alpha, note.clone())));
                        push("psi_A", none, Ok((amp, note)));
                    }
                    Err(e) => {
                        push("psi_alpha", none, Err(e.to_string()));
                        push("psi_A", none, Err(e.to_string()));
                    }
                }
            }
            if has("ct") {
                // ν(q) from the decay of C_T(q,t), from three collision times on (kinetic
                // start), at the hydrodynamic shells; C_T(q,0) at every shell.
                let opts = ShearOptions::starting_at(3.0 / crate::theory::omega_e(eta, 1.0));
                for (qt, q, x, v) in q_curves(&paths("ct"), "t")? {
                    let tx = x.clone();
                    let ens = Ensemble::new(x, v);
                    let c0 = ens.as_ref().map_err(|e| e.to_string()).and_then(|e| {
                        let (m, s) = (e.mean(), e.sem());
                        if e.x[0] == 0.0 {
                            Ok((
                                Estimate {
                                    value: m[0],
                                    sigma_cov: s[0],
                                    sigma_jackknife: s[0],
                                },
                                "ensemble mean of C_T(q,0), standard error over runs".to_string(),
                            ))
                        } else {
                            Err("no lag 0".to_string())
                        }
                    });
                    push("C_T0", (qt, q), c0);
                    if q <= SOUND_Q_MAX {
                        let r = ens
                            .and_then(|e| shear_with_errors(&e, q, &opts))
                            .map(|(f, est)| {
                                (
                                    est,
                                    format!(
                                        "ln C_T = ln A - nu q^2 t on t = [{:.2}, {:.2}], A = {:.4}, chi2/dof = {:.2}",
                                        tx[f.window.0],
                                        tx[f.window.1 - 1],
                                        f.amplitude,
                                        f.chi2_per_dof
                                    ),
                                )
                            })
                            .map_err(|e| e.to_string());
                        push("nu_T", (qt, q), r);
                    }
                }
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
            if has("cl") {
                // The time-domain mode fit of C_l(q,t) (analysis::current_fit): ω_max and the
                // sound pole at every q, and their q → 0 limits over q ≤ 1 (issue 13).
                let curves = q_curves(&paths("cl"), "t")?;
                let mut qs = Vec::new();
                let mut keys = Vec::new();
                let mut ens = Vec::new();
                for (qt, q, x, v) in curves {
                    match Ensemble::new(x, v) {
                        Ok(e) => {
                            qs.push(q);
                            keys.push((qt, q));
                            ens.push(e);
                        }
                        Err(e) => {
                            push("omega_max_fit", (qt, q), Err(e.to_string()));
                            push("c_q", (qt, q), Err(e.to_string()));
                        }
                    }
                }
                let opts = CurrentFitOptions::default();
                let q_lim = sound_q_max(eta);
                match dispersion_with_errors(&qs, &ens, &opts, q_lim) {
                    Ok(d) => {
                        for (r, &key) in d.fits.iter().zip(&keys) {
                            let (fit, peak, pole) = match r {
                                Ok(f) => f,
                                Err(e) => {
                                    push("omega_max_fit", key, Err(e.to_string()));
                                    push("c_q", key, Err(e.to_string()));
                                    continue;
                                }
                            };
                            let note = format!(
                                "{} fit of C_l(q,t) over t = [{:.2}, {:.2}], chi2/dof = {:.2}",
                                opts.model.name(),
                                fit.t_range.0,
                                fit.t_range.1,
                                fit.chi2_per_dof()
                            );
                            push("omega_max_fit", key, Ok((*peak, note.clone())));
                            let per_q = |e: &Estimate| Estimate {
                                value: e.value / key.1,
                                sigma_cov: e.sigma_cov / key.1,
                                sigma_jackknife: e.sigma_jackknife / key.1,
                            };
                            push("c_q", key, Ok((per_q(pole), note)));
                        }
                        let note = format!(
                            "q -> 0 limit c + b q^2 over q = [{:.3}, {:.3}] ({} q; rule q l <= {HYDRO_QL}: q <= {q_lim:.3})",
                            d.q_range.0, d.q_range.1, d.n_q
                        );
                        let few = d.n_q < SOUND_MIN_SHELLS;
                        let limit = |r: Result<Estimate, AnalysisError>, what: &str| {
                            if few {
                                return Err(format!(
                                    "{what}: only {} usable shell(s) with q l <= {HYDRO_QL} (q <= {q_lim:.3}, mean free path {:.3}), need {SOUND_MIN_SHELLS}: the box is too small for the hydrodynamic limit",
                                    d.n_q,
                                    crate::theory::mean_free_path(eta, 1.0)
                                ));
                            }
                            r.map(|e| (e, format!("{what}: {note}")))
                                .map_err(|e| e.to_string())
                        };
                        push("c_fit", none, limit(d.c_pole, "omega_s/q"));
                        push("c_peak_fit", none, limit(d.c_peak, "omega_max/q"));
                    }
                    Err(e) => {
                        for &key in &keys {
                            push("omega_max_fit", key, Err(e.to_string()));
                            push("c_q", key, Err(e.to_string()));
                        }
                        push("c_fit", none, Err(e.to_string()));
                        push("c_peak_fit", none, Err(e.to_string()));
                    }
                }
            }
            // (D_T, ν_l): from F(q,t) in the time domain (hydro_fit_time, issue 13: the same
            // model, free of the truncation of F(q,t)) at q ≤ SOUND_Q_MAX, and from S(q,ω) at
            // every q (the paper's fit).
            let transport: [(&str, &str, bool, [&str; 2]); 2] = [
                ("fqt", "t", true, ["D_T_time", "nu_l_time"]),
                ("sqw", "omega", false, ["D_T", "nu_l"]),
            ];
            for (stem, abscissa, time_domain, names) in transport {
                if !has(stem) {
                    continue;
                }
                let model = hydro_model(eta, eps)?;
                let g = TransportTheory::Garzo.coefficients(eta, eps, 1.0);
                let opts = HydroFitOptions {
                    initial: (g.d_t, g.nu_l),
                    ..Default::default()
                };
                for (qt, q, x, v) in q_curves(&paths(stem), abscissa)? {
                    if time_domain && q > SOUND_Q_MAX {
                        continue;
                    }
                    let fit = Ensemble::new(x, v).and_then(|e| {
                        if time_domain {
                            hydro_fit_time_with_errors(&model, q, &e, &opts)
                        } else {
                            hydro_fit_with_errors(&model, q, &e, &opts)
                        }
                    });
                    match fit {
                        Ok((fit, dt, nu)) => {
                            let (a, b, c) =
                                (fit.omega_range.0, fit.omega_range.1, fit.chi2_per_dof);
                            let note = if time_domain {
                                format!("F(q,t) over t = [{a:.2}, {b:.2}], chi2/dof = {c:.2}")
                            } else {
                                format!("omega = [{a:.3}, {b:.3}], chi2/dof = {c:.2}")
                            };
                            push(names[0], (qt, q), Ok((dt, note.clone())));
                            push(names[1], (qt, q), Ok((nu, note)));
                        }
                        Err(e) => {
                            push(names[0], (qt, q), Err(e.to_string()));
                            push(names[1], (qt, q), Err(e.to_string()));
                        }
                    }
                }
            }
        }
    }
    Ok(rows)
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
    let p1 = dir.join("derived.parquet");
    let mut meta = c.provenance();
    meta.push(("granfluid.errors".into(), DerivedRow::ERRORS.into()));
    crate::provenance::write_table(&p1, "derived", &DerivedRow::to_table(&rows), &meta)?;
    let md = render::derived_md(&c.name, &c.eta, &c.eps, &rows);
    let p2 = dir.join("derived.md");
    granfluid_io::write_atomic(&p2, md.as_bytes())?;
    Ok(vec![p1, p2])
}
