//! Estimators that turn ensembles of correlation functions into the paper's derived quantities
//! (D, τ, ω_max, c, D_T, ν_l), each with two uncertainties: the least-squares (covariance) error
//! from the per-point standard errors, and a jackknife error over the independent runs.
//!
//! # Why two error bars
//! Neighbouring points of an MSD, F(q,t) or S(q,ω) come from the same trajectories and are
//! strongly correlated along t (or ω). A fit weighted by the pointwise standard errors alone treats
//! them as independent and underestimates the uncertainty (the naive covariance error). The runs
//! of an ensemble are independent, so the leave-one-out jackknife over runs
//! ([`ensemble::jackknife`]) — re-running the same estimator on every mean of n − 1 runs — gives
//! an error that includes those correlations. The tests in `tests/analysis_coverage.rs` check on
//! synthetic ensembles with correlated noise that the jackknife 1σ interval covers the truth in
//! ≈ 68 % of trials, and print how often the naive error does.
//!
//! # Conventions
//! - Data come as an [`Ensemble`]: per-run curves on a shared abscissa (t or ω). The estimators
//!   are functions of one curve (the ensemble mean) and its pointwise standard error
//!   (s/√n_runs); the `*_with_errors` functions run them on the mean and under the jackknife.
//! - Choices that depend on the data (the MSD fit window, the ω range of the hydrodynamic fit,
//!   the grid maximum and fit window of ω_max)
//!   are made once on the full ensemble and then held fixed for every jackknife resample, so that
//!   the jackknife measures the scatter of the estimate and not the jitter of a discrete choice.
//!   Weights 1/σ² are recomputed from each resample's own standard errors (the n − 1 runs): the
//!   estimator is a function of the runs, weights included. (Holding the full-ensemble weights
//!   fixed instead under-covered for D_T: pull sd 1.10 instead of ≈ 1.04 in 1000 trials.)
//! - S(q,ω) = ∫dt e^{iωt} F(q,t) with no 1/(2π) (as [`crate::theory::hydro`]).
//!
//! # Entry points for the campaign layer
//! Build one [`Ensemble`] per correlation function and state point (per q where it applies),
//! runs in the same order in every ensemble, then call:
//! - [`diffusion_with_errors`]`(&msd, &DiffusionOptions::default())` → (fit with window, D);
//! - [`tau_with_errors`]`(&f_incoh_q)` → (fit, τ);
//! - [`omega_max_with_errors`]`(&c_l_q, &PeakOptions::default())` → (fit, ω_max);
//! - [`sound_speed_with_errors`]`(&q, &c_l_per_q, &PeakOptions::default(),
//!   &SoundSpeedOptions::default())` → c, its q range and every ω_max;
//! - [`hydro_fit_with_errors`]`(&HydroModel::new(eta, eps, 1.0)?, q, &s_q,
//!   &HydroFitOptions { initial: (theory.d_t, theory.nu_l), ..Default::default() })` →
//!   (fit with ω range and χ²/dof, D_T, ν_l).
//!
//! Each [`Estimate`] carries `value`, `sigma_cov` and `sigma_jackknife`; every function returns
//! [`AnalysisError`] instead of a meaningless number.
//!
//! # Modules
//! - [`ensemble`]: [`Ensemble`], [`Estimate`], the generic [`jackknife`].
//! - [`linear`]: weighted straight-line fits (with or without intercept).
//! - [`diffusion`]: D from the MSD; Gaussian approximation and α2.
//! - [`relaxation`]: τ from F_incoh(q,τ) = 1/e; time–density superposition.
//! - [`sound`]: ω_max(q) from C_l(q,ω); the speed of sound c from ω_max = c q.
//! - [`current_fit`]: C_l(q,t) fitted by the hydrodynamic modes in the time domain; ω_max, the
//!   sound pole ω_s and the q → 0 sound speed from the fitted model (independent of the lag window).
//! - [`hydro_fit`](mod@hydro_fit): Levenberg–Marquardt fit of (D_T, ν_l) to S(q,ω), or to
//!   F(q,t) in the time domain (the exact transform of the same model).
//! - [`shear`]: the kinematic shear viscosity ν(q) from the decay of C_T(q,t).
//! - [`tail`]: the power-law tail ψ ≈ A t^{−α} of the velocity autocorrelation.

pub mod current_fit;
pub mod diffusion;
pub mod ensemble;
pub mod hydro_fit;
pub mod linear;
pub mod relaxation;
pub mod shear;
pub mod sound;
pub mod tail;

pub use current_fit::{
    CurrentFit, CurrentFitOptions, CurrentModel, Dispersion, current_fit, current_fit_with_errors,
    dispersion_with_errors, small_q_limit,
};
pub use diffusion::{
    DiffusionFit, DiffusionOptions, diffusion_fit_window, diffusion_from_msd,
    diffusion_secant_with_errors, diffusion_tail_with_errors, diffusion_window,
    diffusion_with_errors, gaussian_approximation, green_kubo, green_kubo_with_errors,
    non_gaussian_alpha2,
};
pub use ensemble::{Curve, Ensemble, Estimate, Jackknife, jackknife, mean_sem};
pub use hydro_fit::{
    HydroFit, HydroFitOptions, default_omega_fit_max, hydro_fit, hydro_fit_time,
    hydro_fit_time_with_errors, hydro_fit_with_errors,
};
pub use linear::{LineFit, fit_line};
pub use relaxation::{TauFit, superposition, tau_one_over_e, tau_with_errors};
pub use shear::{
    ShearFit, ShearOptions, shear_fit, shear_fit_window, shear_window, shear_with_errors,
};
pub use sound::{
    PeakFit, PeakOptions, SoundSpeedFit, SoundSpeedOptions, SoundSpeedResult, omega_max,
    omega_max_fixed, omega_max_with_errors, peak_window, sound_speed, sound_speed_with_errors,
};
pub use tail::{TailFit, TailOptions, tail_fit, tail_fit_window, tail_window, tail_with_errors};

use thiserror::Error;

/// Why an estimator could not produce a value. Every variant names the quantity (`"D"`, `"tau"`,
/// `"omega_max"`, `"c"`, `"D_T, nu_l"`, …) and says why.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum AnalysisError {
    /// Arrays of different lengths, non-finite values, non-positive standard errors, …
    #[error("{quantity}: bad input: {reason}")]
    BadInput {
        /// The quantity being estimated (D, tau, omega_max, …).
        quantity: &'static str,
        /// What went wrong.
        reason: String,
    },
    /// Not enough points to fit (or the converged region is too short).
    #[error("{quantity}: fit window too short: {reason}")]
    WindowTooShort {
        /// The quantity being estimated (D, tau, omega_max, …).
        quantity: &'static str,
        /// What went wrong.
        reason: String,
    },
    /// F never drops through 1/e on the grid.
    #[error("{quantity}: no 1/e crossing: {reason}")]
    NoCrossing {
        /// The quantity being estimated (D, tau, omega_max, …).
        quantity: &'static str,
        /// What went wrong.
        reason: String,
    },
    /// The maximum lies on the edge of the grid or is not a maximum of the local fit.
    #[error("{quantity}: peak not resolved: {reason}")]
    PeakNotResolved {
        /// The quantity being estimated (D, tau, omega_max, …).
        quantity: &'static str,
        /// What went wrong.
        reason: String,
    },
    /// The nonlinear fit failed or its curvature matrix is singular.
    #[error("{quantity}: fit did not converge: {reason}")]
    NotConverged {
        /// The quantity being estimated (D, tau, omega_max, …).
        quantity: &'static str,
        /// What went wrong.
        reason: String,
    },
    /// An estimator failed on one leave-one-out resample.
    // The cause is part of the message (not a `source`), because failure notes in the derived
    // tables are written with `to_string()`.
    #[error("jackknife resample {resample} (run {resample} left out): {cause}")]
    Resample {
        /// Index of the run left out.
        resample: usize,
        /// The estimator's error on that resample.
        cause: Box<AnalysisError>,
    },
}

/// The error of a Levenberg–Marquardt minimisation that did not succeed, or None if it did.
pub(crate) fn lm_failure(
    quantity: &'static str,
    report: &levenberg_marquardt::MinimizationReport<f64>,
) -> Option<AnalysisError> {
    (!report.termination.was_successful()).then(|| AnalysisError::NotConverged {
        quantity,
        reason: format!(
            "Levenberg–Marquardt stopped with {:?} after {} evaluations",
            report.termination, report.number_of_evaluations
        ),
    })
}

pub(crate) fn bad(quantity: &'static str, reason: impl Into<String>) -> AnalysisError {
    AnalysisError::BadInput {
        quantity,
        reason: reason.into(),
    }
}

/// Checks equal lengths n ≥ `min_len`, finite x and y, x strictly increasing (the σ are checked
/// by [`check_sigma`], over the whole curve or over the window an estimator uses).
pub(crate) fn check_shape(
    quantity: &'static str,
    x: &[f64],
    y: &[f64],
    sigma: &[f64],
    min_len: usize,
) -> Result<(), AnalysisError> {
    if x.len() != y.len() || x.len() != sigma.len() {
        return Err(bad(
            quantity,
            format!(
                "lengths differ: x {}, y {}, sigma {}",
                x.len(),
                y.len(),
                sigma.len()
            ),
        ));
    }
    if x.len() < min_len {
        return Err(AnalysisError::WindowTooShort {
            quantity,
            reason: format!("{} points, need at least {min_len}", x.len()),
        });
    }
    if let Some(k) = (0..x.len()).find(|&k| !(x[k].is_finite() && y[k].is_finite())) {
        return Err(bad(quantity, format!("non-finite value at index {k}")));
    }
    if x.windows(2).any(|w| w[1] <= w[0]) {
        return Err(bad(quantity, "abscissa is not strictly increasing"));
    }
    Ok(())
}

/// Checks that every σ is finite and > 0; `offset` is added to the index in the message.
pub(crate) fn check_sigma(
    quantity: &'static str,
    sigma: &[f64],
    offset: usize,
) -> Result<(), AnalysisError> {
    if let Some(k) = sigma.iter().position(|s| !(s.is_finite() && *s > 0.0)) {
        return Err(bad(
            quantity,
            format!(
                "standard error at index {} is {} (must be finite and > 0)",
                k + offset,
                sigma[k]
            ),
        ));
    }
    Ok(())
}
