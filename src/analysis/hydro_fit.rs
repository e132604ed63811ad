//! Weighted nonlinear least-squares fit of the thermal diffusivity D_T and the longitudinal
//! viscosity ν_l to the dynamic structure factor S(q,ω) at one q (paper Sec. VI), with the model
//! of Eqs. (S8fitnumerator, S8fitdenominator), [`HydroModel::s_closed`]; everything else (EOS,
//! ω_E, γ0, ξ0²) is fixed by theory. The data must follow the model's convention
//! S(q,ω) = ∫dt e^{iωt} F(q,t) with no 1/(2π) and F(q,0) = S(q) per particle
//! ([`crate::theory::hydro`]).
//!
//! # Method
//! - Minimise χ² = Σ_i [(S_model(q, ω_i; D_T, ν_l) − S_i)/σ_i]² over the points with
//!   `omega_min` ≤ ω_i ≤ ω_fit_max, with Levenberg–Marquardt (`levenberg-marquardt` crate) in the
//!   parameters x = (ln D_T, ln ν_l), so both stay positive. The Jacobian is by central
//!   differences in x (step 1e-6).
//! - Starting point: the best point of a 9 × 9 grid in (ln D_T, ln ν_l) spanning a factor 10 either
//!   side of `initial` (skipped when `scan` is false, as in the jackknife resamples, which start
//!   from the full fit).
//! - Upper end of the ω range: `omega_fit_max` if given; otherwise the largest grid ω at which S
//!   is still ≥ `peak_fraction` (default 0.02) × max S. This keeps the informative peaks and
//!   drops the far tail where S is small and dominated by noise; it needs no theory input.
//! - Covariance of (D_T, ν_l): (J^T W J)^{-1} with the Jacobian converted to the linear
//!   parameters at the optimum, unscaled (σ taken as known). χ²/dof with dof = n − 2.
//! - Jackknife ([`hydro_fit_with_errors`]): the ω range of the full-ensemble fit is held fixed;
//!   each leave-one-out mean is refitted, weighted with its own standard errors, starting from the
//!   full fit.

use super::ensemble::{Ensemble, Estimate, jackknife};
use super::{AnalysisError, check_shape, check_sigma};
use crate::theory::hydro::HydroModel;
use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::storage::Owned;
use nalgebra::{DVector, Dyn, Matrix2, OMatrix, U2, Vector2};

const Q_FIT: &str = "D_T, nu_l";

/// Options of [`hydro_fit`] (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HydroFitOptions {
    /// Starting (D_T, ν_l), e.g. a theory's prediction (default (1, 1)).
    pub initial: (f64, f64),
    /// Search a 9 × 9 log grid around `initial` first (default true).
    pub scan: bool,
    /// Lowest ω used (default 0: negative ω, which repeat the positive ones as S is even, are
    /// left out so that no point counts twice).
    pub omega_min: f64,
    /// Highest ω used; `None` (default) for the `peak_fraction` rule.
    pub omega_fit_max: Option<f64>,
    /// Fraction of the peak of S defining the default ω_fit_max (default 0.02).
    pub peak_fraction: f64,
    /// Maximal number of residual evaluations of Levenberg–Marquardt (default 2000).
    pub patience: usize,
}

impl Default for HydroFitOptions {
    fn default() -> Self {
        HydroFitOptions {
            initial: (1.0, 1.0),
            scan: true,
            omega_min: 0.0,
            omega_fit_max: None,
            peak_fraction: 0.02,
            patience: 2000,
        }
    }
}

/// Result of one hydrodynamic fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HydroFit {
    /// Thermal diffusivity D_T = 2κ/(d n) (paper, Sec. V).
    pub d_t: f64,
    /// Longitudinal viscosity ν_l (paper, Sec. V).
    pub nu_l: f64,
    /// √cov of D_T.
    pub d_t_err: f64,
    /// √cov of ν_l.
    pub nu_l_err: f64,
    /// Covariance of (D_T, ν_l), (J^T W J)^{-1}.
    pub covariance: [[f64; 2]; 2],
    /// χ² = Σ ((S_data − S_fit)/σ)² at the optimum.
    pub chi2: f64,
    /// Degrees of freedom, points − 2.
    pub dof: usize,
    /// χ²/dof.
    pub chi2_per_dof: f64,
    /// The ω range actually used (first and last fitted grid point); for
    /// [`hydro_fit_time`] the lag range.
    pub omega_range: (f64, f64),
    /// Number of ω points fitted.
    pub n_points: usize,
    /// Residual evaluations used by Levenberg–Marquardt.
    pub evaluations: usize,
}

/// Default ω_fit_max: the largest ω with S(ω) ≥ `fraction` × max S (module docs).
pub fn default_omega_fit_max(omega: &[f64], s: &[f64], fraction: f64) -> f64 {
    let peak = s.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    (0..omega.len())
        .rev()
        .find(|&k| s[k] >= fraction * peak)
        .map_or(f64::NAN, |k| omega[k])
}

struct Problem<'a> {
    model: &'a HydroModel,
    q: f64,
    /// Fit F(q,t) on the lags `omega` instead of S(q,ω) on the frequencies.
    time_domain: bool,
    omega: &'a [f64],
    s: &'a [f64],
    sigma: &'a [f64],
    x: Vector2<f64>,
}

impl Problem<'_> {
    fn residuals_at(&self, x: &Vector2<f64>) -> DVector<f64> {
        let (d_t, nu_l) = (x[0].exp(), x[1].exp());
        DVector::from_iterator(
            self.omega.len(),
            (0..self.omega.len()).map(|i| {
                let m = if self.time_domain {
                    self.model.f_time(self.q, self.omega[i], d_t, nu_l)
                } else {
                    self.model.s_closed(self.q, self.omega[i], d_t, nu_l)
                };
                (m - self.s[i]) / self.sigma[i]
            }),
        )
    }

    fn chi2_at(&self, x: &Vector2<f64>) -> f64 {
        self.residuals_at(x).norm_squared()
    }
}

impl LeastSquaresProblem<f64, Dyn, U2> for Problem<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, U2>;
    type ParameterStorage = Owned<f64, U2>;

    fn set_params(&mut self, x: &Vector2<f64>) {
        self.x = *x;
    }

    fn params(&self) -> Vector2<f64> {
        self.x
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        let r = self.residuals_at(&self.x);
        r.iter().all(|v| v.is_finite()).then_some(r)
    }

    fn jacobian(&self) -> Option<OMatrix<f64, Dyn, U2>> {
        let h = 1e-6;
        let mut j = OMatrix::<f64, Dyn, U2>::zeros(self.omega.len());
        for p in 0..2 {
            let mut up = self.x;
            let mut down = self.x;
            up[p] += h;
            down[p] -= h;
            let col = (self.residuals_at(&up) - self.residuals_at(&down)) / (2.0 * h);
            j.set_column(p, &col);
        }
        j.iter().all(|v| v.is_finite()).then_some(j)
    }
}

/// Fits (D_T, ν_l) to S(q,ω) on the grid `omega` with pointwise standard errors `sigma`
/// (module docs).
pub fn hydro_fit(
    model: &HydroModel,
    q: f64,
    omega: &[f64],
    s: &[f64],
    sigma: &[f64],
    opts: &HydroFitOptions,
) -> Result<HydroFit, AnalysisError> {
    check_shape(Q_FIT, omega, s, sigma, 3)?;
    let w_hi = opts
        .omega_fit_max
        .unwrap_or_else(|| default_omega_fit_max(omega, s, opts.peak_fraction));
    fit_range(
        model,
        q,
        omega,
        s,
        sigma,
        opts,
        (opts.omega_min, w_hi),
        false,
    )
}

/// Fits (D_T, ν_l) to F(q,t) in the time domain on the lags `t` (all of them) with pointwise
/// standard errors: the model is [`HydroModel::f_time`], the exact transform of the same closed
/// form, so the result does not depend on a truncation or window of F(q,t) the way a fit of
/// the transformed S(q,ω) does (issue 13). `opts.initial`, `scan` and `patience` apply; the
/// ω options do not. The reported `omega_range` is the lag range.
pub fn hydro_fit_time(
    model: &HydroModel,
    q: f64,
    t: &[f64],
    f: &[f64],
    sigma: &[f64],
    opts: &HydroFitOptions,
) -> Result<HydroFit, AnalysisError> {
    check_shape(Q_FIT, t, f, sigma, 3)?;
    fit_range(
        model,
        q,
        t,
        f,
        sigma,
        opts,
        (f64::NEG_INFINITY, f64::INFINITY),
        true,
    )
}

/// The fit on the points with lo ≤ x ≤ hi, of S(q,ω) or (time_domain) F(q,t).
#[allow(clippy::too_many_arguments)]
fn fit_range(
    model: &HydroModel,
    q: f64,
    omega: &[f64],
    s: &[f64],
    sigma: &[f64],
    opts: &HydroFitOptions,
    (w_lo, w_hi): (f64, f64),
    time_domain: bool,
) -> Result<HydroFit, AnalysisError> {
    let (d0, n0) = opts.initial;
    if !(q > 0.0 && d0 > 0.0 && n0 > 0.0) {
        return Err(AnalysisError::BadInput {
            quantity: Q_FIT,
            reason: format!("need q > 0 and a positive initial guess, got q = {q}, {d0}, {n0}"),
        });
    }
    let used: Vec<usize> = (0..omega.len())
        .filter(|&k| omega[k] >= w_lo && omega[k] <= w_hi)
        .collect();
    if used.len() < 3 {
        return Err(AnalysisError::WindowTooShort {
            quantity: Q_FIT,
            reason: format!(
                "{} points in ω ∈ [{w_lo}, {w_hi}], need at least 3",
                used.len()
            ),
        });
    }
    let (a, b) = (used[0], used[used.len() - 1] + 1);
    check_sigma(Q_FIT, &sigma[a..b], a)?;
    let mut problem = Problem {
        model,
        q,
        time_domain,
        omega: &omega[a..b],
        s: &s[a..b],
        sigma: &sigma[a..b],
        x: Vector2::new(d0.ln(), n0.ln()),
    };
    if opts.scan {
        let centre = problem.x;
        let mut best = (problem.chi2_at(&centre), centre);
        let steps = 10f64.ln() / 4.0;
        for i in -4..=4 {
            for j in -4..=4 {
                let x = centre + Vector2::new(i as f64 * steps, j as f64 * steps);
                let c = problem.chi2_at(&x);
                if c < best.0 {
                    best = (c, x);
                }
            }
        }
        problem.x = best.1;
    }
    let (problem, report) = LevenbergMarquardt::new()
        .with_patience(opts.patience)
        .minimize(problem);
    if let Some(e) = super::lm_failure(Q_FIT, &report) {
        return Err(e);
    }
    let x = problem.x;
    let (d_t, nu_l) = (x[0].exp(), x[1].exp());
    let Some(mut j) = problem.jacobian() else {
        return Err(AnalysisError::NotConverged {
            quantity: Q_FIT,
            reason: "non-finite Jacobian at the optimum".into(),
        });
    };
    // ∂r/∂D_T = (∂r/∂ln D_T)/D_T, likewise for ν_l.
    for (p, v) in [(0, d_t), (1, nu_l)] {
        let col = j.column(p) / v;
        j.set_column(p, &col);
    }
    let curvature: Matrix2<f64> = j.transpose() * &j;
    let Some(cov) = curvature.try_inverse() else {
        return Err(AnalysisError::NotConverged {
            quantity: Q_FIT,
            reason: "singular curvature matrix J^T W J (parameters not determined)".into(),
        });
    };
    let chi2 = problem.chi2_at(&x);
    let n = b - a;
    Ok(HydroFit {
        d_t,
        nu_l,
        d_t_err: cov[(0, 0)].max(0.0).sqrt(),
        nu_l_err: cov[(1, 1)].max(0.0).sqrt(),
        covariance: [[cov[(0, 0)], cov[(0, 1)]], [cov[(1, 0)], cov[(1, 1)]]],
        chi2,
        dof: n - 2,
        chi2_per_dof: chi2 / (n - 2) as f64,
        omega_range: (omega[a], omega[b - 1]),
        n_points: n,
        evaluations: report.number_of_evaluations,
    })
}

/// (D_T, ν_l) from an ensemble of S(q,ω) runs on `ens.x` = ω, with the jackknife over runs
/// (ω range of the full fit held fixed; resamples start from the full fit).
pub fn hydro_fit_with_errors(
    model: &HydroModel,
    q: f64,
    ens: &Ensemble,
    opts: &HydroFitOptions,
) -> Result<(HydroFit, Estimate, Estimate), AnalysisError> {
    let fit = hydro_fit(model, q, &ens.x, &ens.mean(), &ens.sem(), opts)?;
    let resample_opts = HydroFitOptions {
        omega_min: fit.omega_range.0,
        omega_fit_max: Some(fit.omega_range.1),
        ..*opts
    };
    with_jackknife(fit, ens, &resample_opts, |x, y, s, o| {
        hydro_fit(model, q, x, y, s, o)
    })
}

/// (D_T, ν_l) from an ensemble of F(q,t) runs on `ens.x` = t ([`hydro_fit_time`]), with the
/// jackknife over runs (resamples start from the full fit).
pub fn hydro_fit_time_with_errors(
    model: &HydroModel,
    q: f64,
    ens: &Ensemble,
    opts: &HydroFitOptions,
) -> Result<(HydroFit, Estimate, Estimate), AnalysisError> {
    let fit = hydro_fit_time(model, q, &ens.x, &ens.mean(), &ens.sem(), opts)?;
    with_jackknife(fit, ens, opts, |x, y, s, o| {
        hydro_fit_time(model, q, x, y, s, o)
    })
}

/// The full fit with the jackknife of `refit` over the runs of `ens`; each resample starts from
/// the full fit without the scan.
fn with_jackknife(
    fit: HydroFit,
    ens: &Ensemble,
    opts: &HydroFitOptions,
    refit: impl Fn(&[f64], &[f64], &[f64], &HydroFitOptions) -> Result<HydroFit, AnalysisError>,
) -> Result<(HydroFit, Estimate, Estimate), AnalysisError> {
    let resample_opts = HydroFitOptions {
        initial: (fit.d_t, fit.nu_l),
        scan: false,
        ..*opts
    };
    let jk = jackknife(&[ens], |c| {
        let f = refit(&ens.x, &c[0].mean, &c[0].sem, &resample_opts)?;
        Ok(vec![f.d_t, f.nu_l])
    })?;
    Ok((
        fit,
        Estimate {
            value: fit.d_t,
            sigma_cov: fit.d_t_err,
            sigma_jackknife: jk.sigma[0],
        },
        Estimate {
            value: fit.nu_l,
            sigma_cov: fit.nu_l_err,
            sigma_jackknife: jk.sigma[1],
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_spectrum_is_recovered() {
        let model = HydroModel::new(0.1, 0.9, 1.0).unwrap();
        let (q, d_t, nu_l) = (0.5, 1.7, 0.9);
        let omega: Vec<f64> = (0..80).map(|k| 0.05 * k as f64).collect();
        let s: Vec<f64> = omega
            .iter()
            .map(|&w| model.s_closed(q, w, d_t, nu_l))
            .collect();
        let sigma: Vec<f64> = s.iter().map(|v| 0.01 * v).collect();
        let fit = hydro_fit(&model, q, &omega, &s, &sigma, &HydroFitOptions::default()).unwrap();
        assert!((fit.d_t / d_t - 1.0).abs() < 1e-6, "{fit:?}");
        assert!((fit.nu_l / nu_l - 1.0).abs() < 1e-6, "{fit:?}");
        assert!(fit.chi2_per_dof < 1e-8);
        assert!(fit.d_t_err > 0.0 && fit.nu_l_err > 0.0);
    }

    #[test]
    fn exact_time_correlation_is_recovered() {
        let model = HydroModel::new(0.2, 0.9, 1.0).unwrap();
        let (q, d_t, nu_l) = (0.3, 2.4, 1.8);
        let t: Vec<f64> = (0..60).map(|k| 0.5 * k as f64).collect();
        let f: Vec<f64> = t.iter().map(|&x| model.f_time(q, x, d_t, nu_l)).collect();
        let sigma = vec![1e-3; t.len()];
        let fit = hydro_fit_time(&model, q, &t, &f, &sigma, &HydroFitOptions::default()).unwrap();
        assert!((fit.d_t / d_t - 1.0).abs() < 1e-5, "{fit:?}");
        assert!((fit.nu_l / nu_l - 1.0).abs() < 1e-5, "{fit:?}");
    }

    #[test]
    fn errors_name_the_quantity() {
        let model = HydroModel::new(0.1, 0.9, 1.0).unwrap();
        let omega: Vec<f64> = (0..20).map(|k| 0.1 * k as f64).collect();
        let s: Vec<f64> = omega
            .iter()
            .map(|&w| model.s_closed(0.5, w, 1.0, 1.0))
            .collect();
        let sigma = vec![1e-3; 20];
        let narrow = HydroFitOptions {
            omega_fit_max: Some(0.15),
            ..Default::default()
        };
        let e = hydro_fit(&model, 0.5, &omega, &s, &sigma, &narrow).unwrap_err();
        assert!(matches!(e, AnalysisError::WindowTooShort { .. }));
        assert!(
            e.to_string().starts_with("D_T, nu_l: fit window too short"),
            "{e}"
        );
        let e = hydro_fit(&model, 0.0, &omega, &s, &sigma, &Default::default()).unwrap_err();
        assert!(matches!(e, AnalysisError::BadInput { .. }), "{e}");
        // A zero standard error inside the fitted range is rejected, with its index.
        let mut bad_sigma = sigma.clone();
        bad_sigma[3] = 0.0;
        let e = hydro_fit(&model, 0.5, &omega, &s, &bad_sigma, &Default::default()).unwrap_err();
        assert!(e.to_string().contains("index 3"), "{e}");
    }

    #[test]
    fn default_omega_range_follows_the_peak_fraction() {
        let omega = [0.0, 1.0, 2.0, 3.0, 4.0];
        let s = [1.0, 0.5, 0.03, 0.01, 0.025];
        // Largest ω with S ≥ 0.02 × max: ω = 4 (the tail point 0.025 counts).
        assert_eq!(default_omega_fit_max(&omega, &s, 0.02), 4.0);
        assert_eq!(default_omega_fit_max(&omega, &s, 0.1), 1.0);
    }
}
