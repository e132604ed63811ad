//! The kinematic shear viscosity ν(q) from the transverse current C_T(q,t) (issue 14; the paper
//! does not measure it).
//!
//! Linear hydrodynamics gives C_T(q,t) = C_T(q,0) e^{−ν q² t} for the driven fluid as for the
//! elastic one: the driving changes the amplitude, not the decay ([`crate::theory::transverse`]).
//! At times shorter than a few collision times the decay is kinetic (free streaming,
//! C_T ≈ T(1 − q²Tt²/2 …) for the ideal gas), so the fit starts at `t_min`.
//!
//! # Estimator ([`shear_fit`])
//! A weighted line fit of ln C_T against t over the window [t_min, t_end]: slope = −ν q²,
//! σ(ln C_T) = σ/C_T. t_end is the last lag before C_T first falls below `floor` × C_T(t_min)
//! (default e⁻², two e-folds) or its relative error exceeds `max_rel_err` (default 0.1, where the
//! bias of the logarithm, ≈ σ²/2C², stays below 0.5 %). At least `min_points` lags.
//! The window is chosen on the full ensemble and kept for the jackknife resamples
//! ([`shear_with_errors`]).

use super::ensemble::{Ensemble, Estimate, jackknife};
use super::linear::fit_line;
use super::{AnalysisError, check_shape, check_sigma};

const Q_NU: &str = "nu_T";

/// Parameters of the ν(q) fit (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShearOptions {
    /// Start of the window (time units); the caller passes a few collision times.
    pub t_min: f64,
    /// The window ends before C_T(t) < floor · C_T(t_min) (default e⁻²).
    pub floor: f64,
    /// … or before σ/C_T > max_rel_err (default 0.1).
    pub max_rel_err: f64,
    /// Fewest lags in the window (default 4).
    pub min_points: usize,
}

impl ShearOptions {
    /// Defaults with the window starting at `t_min`.
    pub fn starting_at(t_min: f64) -> ShearOptions {
        ShearOptions {
            t_min,
            floor: (-2.0f64).exp(),
            max_rel_err: 0.1,
            min_points: 4,
        }
    }
}

/// The fitted decay of one C_T(q,t) curve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShearFit {
    /// ν = −slope/q².
    pub nu: f64,
    /// Its covariance error.
    pub nu_err: f64,
    /// The amplitude A of A e^{−ν q² t} (C_T(q,0) of the hydrodynamic mode).
    pub amplitude: f64,
    /// Index range [start, end) of the fitted lags.
    pub window: (usize, usize),
    /// χ²/dof of the line fit.
    pub chi2_per_dof: f64,
}

/// The window [start, end) of [`shear_fit`] on one curve (module docs).
pub fn shear_window(
    t: &[f64],
    c: &[f64],
    sigma: &[f64],
    opts: &ShearOptions,
) -> Result<(usize, usize), AnalysisError> {
    check_shape(Q_NU, t, c, sigma, 2)?;
    let Some(start) = t.iter().position(|&x| x >= opts.t_min) else {
        return Err(AnalysisError::BadInput {
            quantity: Q_NU,
            reason: format!("no lag at or after t_min = {}", opts.t_min),
        });
    };
    let c0 = c[start];
    if c0 <= 0.0 {
        return Err(AnalysisError::BadInput {
            quantity: Q_NU,
            reason: format!("C_T = {c0} ≤ 0 at t_min = {}", t[start]),
        });
    }
    let end = (start..t.len())
        .find(|&k| c[k] < opts.floor * c0 || sigma[k] > opts.max_rel_err * c[k])
        .unwrap_or(t.len());
    if end - start < opts.min_points {
        return Err(AnalysisError::WindowTooShort {
            quantity: Q_NU,
            reason: format!(
                "{} lags from t = {} before C_T falls below {:.3} C_T(t_min) or its relative error exceeds {}; need {}",
                end - start,
                t[start],
                opts.floor,
                opts.max_rel_err,
                opts.min_points
            ),
        });
    }
    Ok((start, end))
}

/// ν from ln C_T(q,t) = ln A − ν q² t on `window` (module docs).
pub fn shear_fit_window(
    t: &[f64],
    c: &[f64],
    sigma: &[f64],
    q: f64,
    window: (usize, usize),
) -> Result<ShearFit, AnalysisError> {
    let (a, b) = window;
    check_sigma(Q_NU, &sigma[a..b], 0)?;
    if c[a..b].iter().any(|&v| v <= 0.0) {
        return Err(AnalysisError::BadInput {
            quantity: Q_NU,
            reason: "C_T ≤ 0 inside the window".into(),
        });
    }
    let y: Vec<f64> = c[a..b].iter().map(|v| v.ln()).collect();
    let s: Vec<f64> = (a..b).map(|k| sigma[k] / c[k]).collect();
    let f = fit_line(Q_NU, &t[a..b], &y, &s, false)?;
    let q2 = q * q;
    Ok(ShearFit {
        nu: -f.slope / q2,
        nu_err: f.slope_err() / q2,
        amplitude: f.intercept.exp(),
        window,
        chi2_per_dof: f.chi2_per_dof(),
    })
}

/// [`shear_window`] then [`shear_fit_window`].
pub fn shear_fit(
    t: &[f64],
    c: &[f64],
    sigma: &[f64],
    q: f64,
    opts: &ShearOptions,
) -> Result<ShearFit, AnalysisError> {
    let w = shear_window(t, c, sigma, opts)?;
    shear_fit_window(t, c, sigma, q, w)
}

/// ν(q) of an ensemble of C_T(q,t) runs: the window and weights from the full ensemble, the
/// jackknife over runs with both held fixed.
pub fn shear_with_errors(
    ens: &Ensemble,
    q: f64,
    opts: &ShearOptions,
) -> Result<(ShearFit, Estimate), AnalysisError> {
    let (mean, sem) = (ens.mean(), ens.sem());
    let fit = shear_fit(&ens.x, &mean, &sem, q, opts)?;
    let jk = jackknife(&[ens], |c| {
        Ok(vec![
            shear_fit_window(&ens.x, &c[0].mean, &sem, q, fit.window)?.nu,
        ])
    })?;
    Ok((
        fit,
        Estimate {
            value: fit.nu,
            sigma_cov: fit.nu_err,
            sigma_jackknife: jk.sigma[0],
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An exact exponential with a kinetic (Gaussian) start: ν recovered to 10⁻¹⁰ from t_min on;
    /// a window that is too short is reported.
    #[test]
    fn recovers_the_decay_rate_after_the_kinetic_start() {
        let (q, nu, a) = (0.3, 0.8, 5.0);
        let t: Vec<f64> = (0..200).map(|k| 0.1 * k as f64).collect();
        let c: Vec<f64> = t
            .iter()
            .map(|&x| {
                if x < 1.0 {
                    a * (-q * q * x * x).exp()
                } else {
                    a * (-nu * q * q * x).exp()
                }
            })
            .collect();
        let s = vec![1e-3; t.len()];
        let f = shear_fit(&t, &c, &s, q, &ShearOptions::starting_at(1.0)).unwrap();
        assert!((f.nu / nu - 1.0).abs() < 1e-10, "{}", f.nu);
        assert!((f.amplitude / a - 1.0).abs() < 1e-9);
        let short = ShearOptions::starting_at(19.7);
        assert!(matches!(
            shear_fit(&t, &c, &s, q, &short),
            Err(AnalysisError::WindowTooShort { .. })
        ));
    }
}
