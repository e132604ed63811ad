//! The long-time tail of the velocity autocorrelation ψ(t) ≈ A t^{−α} (issue 14): the exponent
//! α that tells how the driving couples the tagged particle to the hydrodynamic modes — 3/2 for
//! momentum conserved locally (the elastic fluid, local pairs), 1/2 for the global pairs' white
//! noise on stationary long-wavelength modes, in between while they are still growing
//! ([`crate::theory::tails`]).
//!
//! # Estimator ([`tail_fit`])
//! A weighted line fit of ln ψ against ln t on the window [t_min, t_end]: slope = −α,
//! σ(ln ψ) = σ/ψ. The window starts at the first lag ≥ `t_min` (the caller passes many collision
//! times: the kinetic, exponential part of ψ must be over) and ends before the first lag beyond
//! `t_max` or where ψ < `n_sigma` σ (default 3: the logarithm's bias σ²/2ψ² is then below
//! 0.06 in ln ψ, a sixth of its error σ/ψ). It must span at least `min_decades` of t (default 1) and `min_points` lags.
//! The window is chosen on the full ensemble and held fixed for the jackknife
//! ([`tail_with_errors`]); neighbouring lags are correlated, so only the jackknife error is
//! meaningful (the covariance error is reported for comparison).

use super::ensemble::{Ensemble, Estimate, jackknife};
use super::linear::fit_line;
use super::{AnalysisError, check_shape, check_sigma};

const Q_TAIL: &str = "psi_tail";

/// Parameters of the tail fit (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TailOptions {
    /// Start of the window (time units).
    pub t_min: f64,
    /// Latest lag of the window (default ∞: the last lag).
    pub t_max: f64,
    /// The window ends before ψ < n_sigma · σ (default 3).
    pub n_sigma: f64,
    /// The window must span t_end/t_start ≥ 10^min_decades (default 1).
    pub min_decades: f64,
    /// Fewest lags (default 5).
    pub min_points: usize,
}

impl TailOptions {
    /// Defaults with the window starting at `t_min`.
    pub fn starting_at(t_min: f64) -> TailOptions {
        TailOptions {
            t_min,
            t_max: f64::INFINITY,
            n_sigma: 3.0,
            min_decades: 1.0,
            min_points: 5,
        }
    }
}

/// A power law fitted to one ψ(t) curve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TailFit {
    /// α of ψ = A t^{−α}.
    pub exponent: f64,
    /// Its covariance error.
    pub exponent_err: f64,
    /// A (ψ at t = 1 on the fitted line).
    pub amplitude: f64,
    /// Covariance error of ln A (the intercept).
    pub ln_amplitude_err: f64,
    /// Index range [start, end) of the fitted lags.
    pub window: (usize, usize),
    /// χ²/dof of the line fit.
    pub chi2_per_dof: f64,
}

/// The window [start, end) of [`tail_fit`] on one curve (module docs).
pub fn tail_window(
    t: &[f64],
    psi: &[f64],
    sigma: &[f64],
    opts: &TailOptions,
) -> Result<(usize, usize), AnalysisError> {
    check_shape(Q_TAIL, t, psi, sigma, 2)?;
    let Some(start) = t.iter().position(|&x| x >= opts.t_min && x > 0.0) else {
        return Err(AnalysisError::BadInput {
            quantity: Q_TAIL,
            reason: format!("no lag at or after t_min = {}", opts.t_min),
        });
    };
    let end = (start..t.len())
        .find(|&k| t[k] > opts.t_max || psi[k] < opts.n_sigma * sigma[k])
        .unwrap_or(t.len());
    let short = |why: String| {
        Err(AnalysisError::WindowTooShort {
            quantity: Q_TAIL,
            reason: why,
        })
    };
    if end - start < opts.min_points {
        return short(format!(
            "{} lags from t = {} before psi < {} sigma; need {}",
            end - start,
            t[start],
            opts.n_sigma,
            opts.min_points
        ));
    }
    let decades = (t[end - 1] / t[start]).log10();
    if decades < opts.min_decades {
        return short(format!(
            "t = [{:.3}, {:.3}] spans {decades:.2} decades before psi < {} sigma; need {}",
            t[start],
            t[end - 1],
            opts.n_sigma,
            opts.min_decades
        ));
    }
    Ok((start, end))
}

/// ln ψ = ln A − α ln t on `window` (module docs).
pub fn tail_fit_window(
    t: &[f64],
    psi: &[f64],
    sigma: &[f64],
    window: (usize, usize),
) -> Result<TailFit, AnalysisError> {
    let (a, b) = window;
    check_sigma(Q_TAIL, &sigma[a..b], 0)?;
    if psi[a..b].iter().any(|&v| v <= 0.0) {
        return Err(AnalysisError::BadInput {
            quantity: Q_TAIL,
            reason: "psi ≤ 0 inside the window".into(),
        });
    }
    let x: Vec<f64> = t[a..b].iter().map(|v| v.ln()).collect();
    let y: Vec<f64> = psi[a..b].iter().map(|v| v.ln()).collect();
    let s: Vec<f64> = (a..b).map(|k| sigma[k] / psi[k]).collect();
    let f = fit_line(Q_TAIL, &x, &y, &s, false)?;
    Ok(TailFit {
        exponent: -f.slope,
        exponent_err: f.slope_err(),
        amplitude: f.intercept.exp(),
        ln_amplitude_err: f.intercept_err(),
        window,
        chi2_per_dof: f.chi2_per_dof(),
    })
}

/// [`tail_window`] then [`tail_fit_window`].
pub fn tail_fit(
    t: &[f64],
    psi: &[f64],
    sigma: &[f64],
    opts: &TailOptions,
) -> Result<TailFit, AnalysisError> {
    let w = tail_window(t, psi, sigma, opts)?;
    tail_fit_window(t, psi, sigma, w)
}

/// α and A of an ensemble of ψ(t) runs: the window and weights from the full ensemble, the
/// jackknife over runs with both held fixed. Returns (fit, α, A).
pub fn tail_with_errors(
    ens: &Ensemble,
    opts: &TailOptions,
) -> Result<(TailFit, Estimate, Estimate), AnalysisError> {
    let (mean, sem) = (ens.mean(), ens.sem());
    let fit = tail_fit(&ens.x, &mean, &sem, opts)?;
    let jk = jackknife(&[ens], |c| {
        let f = tail_fit_window(&ens.x, &c[0].mean, &sem, fit.window)?;
        Ok(vec![f.exponent, f.amplitude])
    })?;
    let alpha = Estimate {
        value: fit.exponent,
        sigma_cov: fit.exponent_err,
        sigma_jackknife: jk.sigma[0],
    };
    let amp = Estimate {
        value: fit.amplitude,
        sigma_cov: fit.amplitude * fit.ln_amplitude_err,
        sigma_jackknife: jk.sigma[1],
    };
    Ok((fit, alpha, amp))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ladder() -> Vec<f64> {
        // 10 lags per decade from 0.1 to 100, as the self part's log lags.
        (0..=30)
            .map(|k| 0.1 * 10f64.powf(k as f64 / 10.0))
            .collect()
    }

    #[test]
    fn recovers_the_exponent_after_the_kinetic_start() {
        let t = ladder();
        // Exponential start, then 0.02 t^{-3/2}.
        let psi: Vec<f64> = t
            .iter()
            .map(|&x| (-x / 0.2).exp() + 0.02 * x.powf(-1.5))
            .collect();
        let s: Vec<f64> = psi.iter().map(|v| 1e-4 * v).collect();
        let f = tail_fit(&t, &psi, &s, &TailOptions::starting_at(3.0)).unwrap();
        assert!((f.exponent - 1.5).abs() < 1e-4, "{}", f.exponent);
        assert!((f.amplitude / 0.02 - 1.0).abs() < 1e-3);
        // The noise floor ends the window; less than a decade left is an error.
        let noisy: Vec<f64> = psi.iter().map(|_| 2e-4).collect();
        let e = tail_fit(&t, &psi, &noisy, &TailOptions::starting_at(3.0));
        assert!(
            matches!(e, Err(AnalysisError::WindowTooShort { .. })),
            "{e:?}"
        );
    }

    #[test]
    fn jackknife_error_covers_the_scatter_of_synthetic_runs() {
        // 12 runs of A t^{-1} with independent Gaussian noise σ0 per lag (a deterministic LCG):
        // the jackknife σ(α) must match the scatter of α over 40 such ensembles within 35 %.
        let t = ladder();
        let mut state = 12345u64;
        let mut gauss = move || {
            let mut u = || {
                state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                ((state >> 11) as f64 + 0.5) / (1u64 << 53) as f64
            };
            let (a, b) = (u(), u());
            (-2.0 * a.ln()).sqrt() * (2.0 * std::f64::consts::PI * b).cos()
        };
        let (mut alphas, mut sigmas) = (Vec::new(), Vec::new());
        for _ in 0..40 {
            let runs: Vec<Vec<f64>> = (0..12)
                .map(|_| t.iter().map(|&x| 0.05 / x + 2e-3 * gauss()).collect())
                .collect();
            let ens = Ensemble::new(t.clone(), runs).unwrap();
            let (_, a, _) = tail_with_errors(&ens, &TailOptions::starting_at(1.0)).unwrap();
            alphas.push(a.value);
            sigmas.push(a.sigma_jackknife);
        }
        let n = alphas.len() as f64;
        let bar = alphas.iter().sum::<f64>() / n;
        let sd = (alphas.iter().map(|a| (a - bar).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        let mean_sigma = sigmas.iter().sum::<f64>() / n;
        assert!(
            (bar - 1.0).abs() < 3.0 * sd / n.sqrt() + 0.01,
            "mean α {bar} ± {sd}"
        );
        assert!(
            (mean_sigma / sd - 1.0).abs() < 0.35,
            "jackknife {mean_sigma} vs scatter {sd}"
        );
    }
}
