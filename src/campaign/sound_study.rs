//! The sound-speed convergence study (issue 13): ω_max(q) and c against the lag window, from the
//! per-run C_l(q,t) files of an ensemble, with both estimators side by side.
//!
//! For each lag window T (C_l(q,t) truncated at t ≤ T, the same runs every time) and shell:
//! - **raw**: the paper's estimator, the maximum of the unwindowed transform
//!   C_l(q,ω) = δt[g_0 + 2Σ g_k cos(ωkδt) + g_M cos(ωMδt)] of each run's truncated C_l(q,t)
//!   ([`crate::observe::spectrum`]) on its own grid δω = π/T, refined by the 3-point parabola
//!   ([`crate::analysis::omega_max_with_errors`]);
//! - **fit**: the time-domain mode fit of C_l(q,t) on the same lags
//!   ([`crate::analysis::current_fit`]): ω_max of the fitted spectrum and c(q) = ω_s/q;
//!
//! and the q → 0 limits of ω_s/q and ω_max/q over q ≤ q_max ([`dispersion_with_errors`]). With
//! the state point given and F(q,t) files present ([`transport_study`]), (D_T, ν_l) by the fit of
//! the transformed, truncated F(q,t) (S(q,ω), as the paper) and by the time-domain fit of the same
//! model to F(q,t) on the same lags. All errors are jackknife errors over the runs.

use super::derived::q_curves;
use super::error::CampaignError;
use crate::analysis::{
    CurrentFitOptions, Ensemble, Estimate, HydroFitOptions, PeakOptions, SoundSpeedOptions,
    dispersion_with_errors, hydro_fit_time_with_errors, hydro_fit_with_errors,
    omega_max_with_errors, sound_speed_with_errors,
};
use crate::observe::spectrum::{Window, spectrum};
use crate::theory::transport::TransportTheory;
use std::path::PathBuf;

/// One shell at one lag window.
#[derive(Debug, Clone, PartialEq)]
pub struct ShellRow {
    /// Lag window T.
    pub lag_max: f64,
    /// Mean |q| of the shell.
    pub q: f64,
    /// Raw ω_max (peak of the unwindowed transform); Err with the reason.
    pub raw: Result<Estimate, String>,
    /// ω_max of the fitted model.
    pub fit_peak: Result<Estimate, String>,
    /// Sound pole ω_s of the fitted model.
    pub fit_pole: Result<Estimate, String>,
    /// χ²/dof of the fit (NaN if it failed).
    pub chi2_per_dof: f64,
}

/// The q → 0 limits at one lag window.
#[derive(Debug, Clone, PartialEq)]
pub struct LimitRow {
    /// Lag window T.
    pub lag_max: f64,
    /// lim ω_s/q.
    pub c_pole: Result<Estimate, String>,
    /// lim ω_max/q (fitted spectra).
    pub c_peak: Result<Estimate, String>,
    /// The paper's c: ω_max = c q through the origin over q ≤ q_max on the raw peaks (the shells
    /// whose raw peak is resolved).
    pub c_raw: Result<Estimate, String>,
    /// q range of the limit fit.
    pub q_range: (f64, f64),
}

/// Runs the study on the `cl.parquet` files `paths` (one per run) for every lag window.
pub fn sound_study(
    paths: &[PathBuf],
    lag_windows: &[f64],
    opts: &CurrentFitOptions,
    q_max: f64,
) -> Result<(Vec<ShellRow>, Vec<LimitRow>), CampaignError> {
    let curves = q_curves(paths, "t")?;
    let mut shells = Vec::new();
    let mut limits = Vec::new();
    for &lag in lag_windows {
        let mut qs = Vec::new();
        let mut ens = Vec::new();
        let (mut raw_q, mut raw_ens) = (Vec::new(), Vec::new());
        for (_, q, t, runs) in &curves {
            let (x, per_run) = truncate(t, runs, lag);
            let raw = raw_spectra(&x, &per_run).and_then(|e| {
                let r = omega_max_with_errors(&e, &PeakOptions::default())
                    .map(|(_, est)| est)
                    .map_err(|e| e.to_string());
                if r.is_ok() && *q <= q_max {
                    raw_q.push(*q);
                    raw_ens.push(e);
                }
                r
            });
            let e = Ensemble::new(x, per_run).map_err(CampaignError::Analysis)?;
            qs.push(*q);
            ens.push(e);
            shells.push(ShellRow {
                lag_max: lag,
                q: *q,
                raw,
                fit_peak: Err(String::new()),
                fit_pole: Err(String::new()),
                chi2_per_dof: f64::NAN,
            });
        }
        let first = shells.len() - qs.len();
        let sso = SoundSpeedOptions {
            q_max,
            ..Default::default()
        };
        let c_raw = sound_speed_with_errors(&raw_q, &raw_ens, &PeakOptions::default(), &sso)
            .map(|r| r.c)
            .map_err(|e| e.to_string());
        let d = dispersion_with_errors(&qs, &ens, opts, q_max)?;
        for (row, r) in shells[first..].iter_mut().zip(&d.fits) {
            match r {
                Ok((fit, peak, pole)) => {
                    row.fit_peak = Ok(*peak);
                    row.fit_pole = Ok(*pole);
                    row.chi2_per_dof = fit.chi2_per_dof();
                }
                Err(e) => {
                    row.fit_peak = Err(e.to_string());
                    row.fit_pole = Err(e.to_string());
                }
            }
        }
        limits.push(LimitRow {
            lag_max: lag,
            c_pole: d.c_pole.map_err(|e| e.to_string()),
            c_peak: d.c_peak.map_err(|e| e.to_string()),
            c_raw,
            q_range: d.q_range,
        });
    }
    Ok((shells, limits))
}

/// The lags t ≤ `lag` and the per-run values there.
fn truncate(t: &[f64], runs: &[Vec<f64>], lag: f64) -> (Vec<f64>, Vec<Vec<f64>>) {
    let keep: Vec<usize> = (0..t.len()).filter(|&k| t[k] <= lag + 1e-9).collect();
    let x = keep.iter().map(|&k| t[k]).collect();
    let per_run = runs
        .iter()
        .map(|r| keep.iter().map(|&k| r[k]).collect())
        .collect();
    (x, per_run)
}

/// The unwindowed transforms of truncated per-run C_l(q,t) on a uniform lag grid, as an
/// ensemble over ω (the input of the raw estimator).
fn raw_spectra(t: &[f64], runs: &[Vec<f64>]) -> Result<Ensemble, String> {
    if t.len() < 3 {
        return Err("fewer than 3 lags".into());
    }
    let dt = t[1] - t[0];
    let mut omega = Vec::new();
    let per_run: Vec<Vec<f64>> = runs
        .iter()
        .map(|r| {
            let (w, s) = spectrum(r, dt, Window::None);
            omega = w;
            s
        })
        .collect();
    Ensemble::new(omega, per_run).map_err(|e| e.to_string())
}

/// (D_T, ν_l) at one shell and lag window by both fits.
#[derive(Debug, Clone, PartialEq)]
pub struct TransportRow {
    /// Lag window T.
    pub lag_max: f64,
    /// Mean |q| of the shell.
    pub q: f64,
    /// (D_T, ν_l) from S(q,ω), the unwindowed transform of the truncated F(q,t).
    pub spectrum: Result<(Estimate, Estimate), String>,
    /// (D_T, ν_l) from F(q,t) in the time domain.
    pub time: Result<(Estimate, Estimate), String>,
}

/// Both (D_T, ν_l) fits on the `fqt.parquet` files `paths` at (η, ε), for every lag window and
/// shell with q ≤ q_max.
pub fn transport_study(
    paths: &[PathBuf],
    lag_windows: &[f64],
    (eta, eps): (f64, f64),
    q_max: f64,
) -> Result<Vec<TransportRow>, CampaignError> {
    let model = super::derived::hydro_model(eta, eps)?;
    let g = TransportTheory::Garzo.coefficients(eta, eps, 1.0);
    let opts = HydroFitOptions {
        initial: (g.d_t, g.nu_l),
        ..Default::default()
    };
    let curves = q_curves(paths, "t")?;
    let mut rows = Vec::new();
    for &lag in lag_windows {
        for (_, q, t, runs) in curves.iter().filter(|c| c.1 <= q_max) {
            let (x, per_run) = truncate(t, runs, lag);
            let spectrum_fit = raw_spectra(&x, &per_run).and_then(|e| {
                hydro_fit_with_errors(&model, *q, &e, &opts)
                    .map(|(_, a, b)| (a, b))
                    .map_err(|e| e.to_string())
            });
            let time = Ensemble::new(x, per_run)
                .and_then(|e| hydro_fit_time_with_errors(&model, *q, &e, &opts))
                .map(|(_, a, b)| (a, b))
                .map_err(|e| e.to_string());
            rows.push(TransportRow {
                lag_max: lag,
                q: *q,
                spectrum: spectrum_fit,
                time,
            });
        }
    }
    Ok(rows)
}
