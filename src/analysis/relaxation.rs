//! The relaxation time τ of the incoherent scattering function, F_incoh(q,τ) = 1/e (paper
//! Sec. III), and time–density superposition.
//!
//! τ is found by linear interpolation of ln F against ln t between the last point with F > 1/e
//! and the next one (the first crossing). On a segment starting at t = 0, ln F is interpolated
//! linearly in t instead. For an exponential on a logarithmic grid with spacing h = Δln t the
//! interpolation error in ln τ is ≤ h²/8 (e.g. 4·10⁻⁴ at 40 points per decade).
//!
//! Covariance-style error: σ_τ = τ σ_lnF / |d ln F/d ln t|, with σ_lnF = σ_F/F = e σ_F at the
//! crossing (σ_F interpolated like F) and the slope of the bracketing segment.

use super::ensemble::{Ensemble, Estimate, jackknife};
use super::{AnalysisError, check_shape, check_sigma};

const Q_TAU: &str = "tau";

/// τ with its pointwise-error uncertainty and the bracketing indices (i, i + 1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TauFit {
    /// τ: F_incoh(q, τ) = 1/e, by interpolation between the bracketing lags.
    pub tau: f64,
    /// Its error, propagated from the pointwise errors of F at the bracket.
    pub tau_err: f64,
    /// Indices (i, i + 1) of the lags that bracket the crossing.
    pub bracket: (usize, usize),
}

/// τ where F(t) first drops through 1/e (module docs). `t` strictly increasing and ≥ 0.
pub fn tau_one_over_e(t: &[f64], f: &[f64], sigma: &[f64]) -> Result<TauFit, AnalysisError> {
    check_shape(Q_TAU, t, f, sigma, 2)?;
    check_sigma(Q_TAU, sigma, 0)?;
    if t[0] < 0.0 {
        return Err(AnalysisError::BadInput {
            quantity: Q_TAU,
            reason: format!("negative time {}", t[0]),
        });
    }
    let level = (-1.0f64).exp();
    let Some(i) = (0..t.len() - 1).find(|&k| f[k] > level && f[k + 1] <= level) else {
        let reason = if f.iter().all(|&v| v > level) {
            format!("F stays above 1/e up to t = {}", t[t.len() - 1])
        } else {
            format!("F starts at {} ≤ 1/e", f[0])
        };
        return Err(AnalysisError::NoCrossing {
            quantity: Q_TAU,
            reason,
        });
    };
    let (fa, fb) = (f[i], f[i + 1]);
    if fb <= 0.0 {
        return Err(AnalysisError::BadInput {
            quantity: Q_TAU,
            reason: format!("F = {fb} ≤ 0 at t = {} next to the crossing", t[i + 1]),
        });
    }
    let (la, lb) = (fa.ln(), fb.ln());
    let w = (-1.0 - la) / (lb - la); // fraction of the way from point i to i + 1
    let sigma_f = sigma[i] + w * (sigma[i + 1] - sigma[i]);
    let sigma_lnf = sigma_f / level;
    let (tau, tau_err) = if t[i] > 0.0 {
        let (ua, ub) = (t[i].ln(), t[i + 1].ln());
        let tau = (ua + w * (ub - ua)).exp();
        let slope = (lb - la) / (ub - ua); // d ln F / d ln t
        (tau, tau * sigma_lnf / slope.abs())
    } else {
        let tau = t[i] + w * (t[i + 1] - t[i]);
        let slope = (lb - la) / (t[i + 1] - t[i]); // d ln F / d t
        (tau, sigma_lnf / slope.abs())
    };
    Ok(TauFit {
        tau,
        tau_err,
        bracket: (i, i + 1),
    })
}

/// τ from an ensemble of F_incoh(q,t) runs on times `ens.x`, with the jackknife over runs
/// (the crossing is re-located on every resample; the standard errors, which only enter the
/// covariance error, stay those of the full ensemble, so that two runs suffice).
pub fn tau_with_errors(ens: &Ensemble) -> Result<(TauFit, Estimate), AnalysisError> {
    let sem = ens.sem();
    let fit = tau_one_over_e(&ens.x, &ens.mean(), &sem)?;
    let jk = jackknife(&[ens], |c| {
        Ok(vec![tau_one_over_e(&ens.x, &c[0].mean, &sem)?.tau])
    })?;
    Ok((
        fit,
        Estimate {
            value: fit.tau,
            sigma_cov: fit.tau_err,
            sigma_jackknife: jk.sigma[0],
        },
    ))
}

/// Time–density superposition: the scaled times t/τ, to plot F_incoh(q, t/τ) of several state
/// points on one axis.
pub fn superposition(t: &[f64], tau: f64) -> Vec<f64> {
    t.iter().map(|v| v / tau).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crossing_errors() {
        let t = [0.0, 2.0, 3.0];
        let s = [0.01; 3];
        let e = tau_one_over_e(&t, &[1.0, 0.9, 0.8], &s).unwrap_err();
        assert!(matches!(e, AnalysisError::NoCrossing { .. }), "{e}");
        assert!(e.to_string().starts_with("tau: no 1/e crossing"));
        // Linear-in-t segment from t = 0: exact for an exponential.
        let f: Vec<f64> = t.iter().map(|v: &f64| (-v / 1.5).exp()).collect();
        let fit = tau_one_over_e(&t, &f, &s).unwrap();
        assert!((fit.tau - 1.5).abs() < 1e-12);
        assert_eq!(superposition(&[3.0], 1.5), vec![2.0]);
    }
}
