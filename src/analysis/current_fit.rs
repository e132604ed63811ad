//! The longitudinal current correlation C_l(q,t) fitted in the time domain by the modes of linear
//! hydrodynamics, and ω_max(q), the sound frequency and the speed of sound taken from the fitted
//! model (paper Secs. IV and V). Unlike the peak of a transformed, truncated C_l(q,t)
//! ([`super::sound`]), the fit does not depend on the lag window once C_l(q,t) has decayed into
//! its noise: lags past the decay add only noise to χ², not a sinc ripple or a broadening.
//!
//! # The model ([`CurrentModel`])
//! In the linear Langevin system of Sec. V (three fields δn, u, δT at each q, [`crate::theory::hydro`])
//! every correlation function is a sum over the three modes, a sound pair ω = ±ω_s − iΓ and a
//! purely relaxing heat mode with rate γ_h:
//!
//! C_l(q,t) = e^{−Γt} (a_s cos ω_s t + b_s sin ω_s t) + a_h e^{−γ_h t},   t ≥ 0.
//!
//! Number conservation fixes one amplitude exactly: C_l = −∂_t²F(q,t)/q² with ∂_t F = 0 at t = 0
//! and t → ∞, so ∫_0^∞ C_l dt = 0, i.e. C_l(q, ω = 0) = 0, which gives
//! a_h = −γ_h (a_s Γ + b_s ω_s)/(Γ² + ω_s²). The fit has five parameters (Γ, ω_s, γ_h, a_s, b_s):
//! [`CurrentModel::SoundHeat`], the default. [`CurrentModel::Oscillator`] drops the heat mode
//! (a damped harmonic oscillator, b_s = −a_s Γ/ω_s from the same constraint; three parameters),
//! whose spectrum ω²/((ω0² − ω²)² + 4Γ²ω²) peaks exactly at ω0 = √(ω_s² + Γ²).
//!
//! # Spectrum and ω_max
//! The model's C_l(q,ω) = 2 Re ∫_0^∞ dt e^{iωt} C_l(q,t) (no 1/2π, as [`crate::theory::hydro`]) is
//! closed-form ([`CurrentFit::spectrum`]); ω_max is its maximum over ω > 0, located on a grid of
//! 401 points over [0, 4ω0] and refined by golden-section search (to ≈ 1e-8 relative: the
//! maximum is flat, so its position is known to about √(machine ε)). The sound
//! speed at one q is the real part of the sound pole over q, c(q) = ω_s/q ([`CurrentFit::omega_s`]).
//!
//! # Method
//! - Weighted least squares χ² = Σ_i [(C_model(t_i) − C_i)/σ_i]² over `t_min` ≤ t_i ≤ `t_max`
//!   (default: every lag, t = 0 included).
//! - Variable projection: for given nonlinear parameters (ln Γ, ln ω_s, ln γ_h) the amplitudes
//!   follow from a weighted linear least-squares problem, so only the nonlinear ones are searched:
//!   a scan of 9 ω_s (a factor 0.5 … 2 around the first-zero estimate), 9 Γ/ω_s (0.02 … 2) and 7
//!   γ_h/Γ (0.03 … 30) gives the start, then Levenberg–Marquardt (`levenberg-marquardt` crate,
//!   central-difference Jacobian, step 1e-6) refines it.
//! - Covariance error: (JᵀWJ)⁻¹ of all parameters at the optimum, propagated to ω_max and ω_s by
//!   central differences; the jackknife over runs ([`current_fit_with_errors`]) refits every
//!   leave-one-out mean (same lag range, starting from the full fit) and is the error to quote:
//!   neighbouring lags are strongly correlated.
//!
//! Accuracy (`tests/current_fit.rs`): on synthetic ensembles drawn from the model with noise
//! correlated in time, ω_max and c(q) are unbiased to < 0.5 % and the jackknife 1σ interval
//! covers the truth in ≈ 68 % of trials; on data the model cannot produce exactly (an extra slow
//! mode, a non-exponential short-time decay) the bias is reported there.

use super::ensemble::{Ensemble, Estimate, jackknife};
use super::{AnalysisError, check_shape, check_sigma};
use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::storage::Owned;
use nalgebra::{DMatrix, DVector, Dyn, Matrix2};

const Q_FIT: &str = "C_l fit";

/// The mode content of the fitted C_l(q,t) (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum CurrentModel {
    /// Damped oscillator: sound pair only (Γ, ω_s, a_s).
    Oscillator,
    /// Sound pair and heat mode (Γ, ω_s, γ_h, a_s, b_s); the default.
    #[default]
    #[value(name = "sound+heat")]
    SoundHeat,
}

impl CurrentModel {
    /// Name in tables and notes.
    pub fn name(&self) -> &'static str {
        match self {
            CurrentModel::Oscillator => "oscillator",
            CurrentModel::SoundHeat => "sound+heat",
        }
    }

    fn n_nonlinear(&self) -> usize {
        match self {
            CurrentModel::Oscillator => 2,
            CurrentModel::SoundHeat => 3,
        }
    }

    fn n_linear(&self) -> usize {
        match self {
            CurrentModel::Oscillator => 1,
            CurrentModel::SoundHeat => 2,
        }
    }
}

/// Options of [`current_fit`] (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CurrentFitOptions {
    /// The model (default [`CurrentModel::SoundHeat`]).
    pub model: CurrentModel,
    /// Smallest lag fitted (default 0).
    pub t_min: f64,
    /// Largest lag fitted (default: the last).
    pub t_max: f64,
    /// Scan for the starting point (default true; resamples start from the full fit instead).
    pub scan: bool,
    /// Start (ln Γ, ln ω_s, ln γ_h) when `scan` is false.
    pub start: Option<[f64; 3]>,
    /// Maximal residual evaluations of Levenberg–Marquardt (default 2000).
    pub patience: usize,
}

impl Default for CurrentFitOptions {
    fn default() -> Self {
        CurrentFitOptions {
            model: CurrentModel::default(),
            t_min: 0.0,
            t_max: f64::INFINITY,
            scan: true,
            start: None,
            patience: 2000,
        }
    }
}

/// The fitted modes of C_l(q,t) at one q.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CurrentFit {
    /// The model fitted.
    pub model: CurrentModel,
    /// Sound damping rate Γ (the sound poles are ±ω_s − iΓ).
    pub gamma_s: f64,
    /// Sound frequency ω_s (real part of the sound pole).
    pub omega_s: f64,
    /// Heat-mode rate γ_h (NaN for the oscillator).
    pub gamma_h: f64,
    /// Amplitudes (a_s, b_s, a_h).
    pub amplitudes: [f64; 3],
    /// Peak position ω_max of the model's C_l(q,ω).
    pub omega_max: f64,
    /// Covariance error of ω_max.
    pub omega_max_err: f64,
    /// Covariance error of ω_s.
    pub omega_s_err: f64,
    /// χ² at the optimum.
    pub chi2: f64,
    /// Degrees of freedom (points − parameters).
    pub dof: usize,
    /// The lags fitted: first and last.
    pub t_range: (f64, f64),
    /// Number of lags fitted.
    pub n_points: usize,
    /// Nonlinear parameters at the optimum (ln Γ, ln ω_s, ln γ_h), the start of a refit.
    pub nonlinear: [f64; 3],
}

impl CurrentFit {
    /// χ²/dof (NaN for dof = 0).
    pub fn chi2_per_dof(&self) -> f64 {
        if self.dof == 0 {
            f64::NAN
        } else {
            self.chi2 / self.dof as f64
        }
    }

    /// The model C_l(q,t).
    pub fn value(&self, t: f64) -> f64 {
        mode_sum(self.gamma_s, self.omega_s, self.gamma_h, self.amplitudes, t)
    }

    /// The model C_l(q,ω) = 2 Re ∫_0^∞ dt e^{iωt} C_l(q,t).
    pub fn spectrum(&self, omega: f64) -> f64 {
        spectrum(
            self.gamma_s,
            self.omega_s,
            self.gamma_h,
            self.amplitudes,
            omega,
        )
    }
}

/// C_l(t) of the mode sum (module docs); no heat mode when γ_h is NaN.
fn mode_sum(gs: f64, ws: f64, gh: f64, amp: [f64; 3], t: f64) -> f64 {
    let [a, b, h] = amp;
    let heat = if gh.is_finite() {
        h * (-gh * t).exp()
    } else {
        0.0
    };
    (-gs * t).exp() * (a * (ws * t).cos() + b * (ws * t).sin()) + heat
}

/// C_l(ω) of the mode sum (module docs).
fn spectrum(gs: f64, ws: f64, gh: f64, amp: [f64; 3], w: f64) -> f64 {
    let [a, b, h] = amp;
    let (p, m) = (w + ws, w - ws);
    let (dp, dm) = (gs * gs + p * p, gs * gs + m * m);
    let cos_part = 0.5 * (gs / dp + gs / dm);
    let sin_part = 0.5 * (p / dp - m / dm);
    let heat = if gh.is_finite() {
        h * gh / (gh * gh + w * w)
    } else {
        0.0
    };
    2.0 * (a * cos_part + b * sin_part + heat)
}

/// The maximum of the spectrum over ω > 0 (module docs); None when it lies at ω = 0 or beyond
/// 4ω0 (no propagating peak).
fn spectrum_peak(gs: f64, ws: f64, gh: f64, amp: [f64; 3]) -> Option<f64> {
    let w0 = (gs * gs + ws * ws).sqrt();
    let f = |w: f64| spectrum(gs, ws, gh, amp, w);
    let n = 400;
    let h = 4.0 * w0 / n as f64;
    let k = (0..=n)
        .max_by(|&i, &j| f(i as f64 * h).total_cmp(&f(j as f64 * h)))
        .unwrap_or(0);
    if k == 0 || k == n || !w0.is_finite() {
        return None;
    }
    // Golden-section search on [ω_{k−1}, ω_{k+1}].
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let (mut lo, mut hi) = ((k - 1) as f64 * h, (k + 1) as f64 * h);
    let (mut x1, mut x2) = (hi - g * (hi - lo), lo + g * (hi - lo));
    let (mut f1, mut f2) = (f(x1), f(x2));
    while hi - lo > 1e-12 * w0 {
        if f1 > f2 {
            hi = x2;
            x2 = x1;
            f2 = f1;
            x1 = hi - g * (hi - lo);
            f1 = f(x1);
        } else {
            lo = x1;
            x1 = x2;
            f1 = f2;
            x2 = lo + g * (hi - lo);
            f2 = f(x2);
        }
    }
    Some(0.5 * (lo + hi))
}

/// The data of one fit and its variable projection.
struct Problem<'a> {
    model: CurrentModel,
    t: &'a [f64],
    c: &'a [f64],
    w: Vec<f64>,
    /// Nonlinear parameters (ln Γ, ln ω_s[, ln γ_h]).
    x: DVector<f64>,
}

impl Problem<'_> {
    /// The basis functions φ_j(t_i) of the amplitudes for nonlinear parameters x.
    fn basis(&self, x: &DVector<f64>) -> DMatrix<f64> {
        let x = x.map(clamp_log);
        let (gs, ws) = (x[0].exp(), x[1].exp());
        let n = self.t.len();
        match self.model {
            CurrentModel::Oscillator => DMatrix::from_fn(n, 1, |i, _| {
                let t = self.t[i];
                (-gs * t).exp() * ((ws * t).cos() - gs / ws * (ws * t).sin())
            }),
            CurrentModel::SoundHeat => {
                let gh = x[2].exp();
                let d = gs * gs + ws * ws;
                DMatrix::from_fn(n, 2, |i, j| {
                    let t = self.t[i];
                    let (e, eh) = ((-gs * t).exp(), (-gh * t).exp());
                    if j == 0 {
                        e * (ws * t).cos() - gh * gs / d * eh
                    } else {
                        e * (ws * t).sin() - gh * ws / d * eh
                    }
                })
            }
        }
    }

    /// Weighted linear least squares of the amplitudes at x; None if singular.
    fn amplitudes(&self, x: &DVector<f64>) -> Option<DVector<f64>> {
        let phi = self.basis(x);
        if !phi.iter().all(|v| v.is_finite()) {
            return None;
        }
        let mut a = phi;
        let mut y = DVector::from_column_slice(self.c);
        for i in 0..self.t.len() {
            let s = self.w[i].sqrt();
            a.row_mut(i).scale_mut(s);
            y[i] *= s;
        }
        a.svd(true, true).solve(&y, 1e-13).ok()
    }

    fn residuals_at(&self, x: &DVector<f64>) -> Option<DVector<f64>> {
        let amp = self.amplitudes(x)?;
        let model = self.basis(x) * amp;
        let r = DVector::from_iterator(
            self.t.len(),
            (0..self.t.len()).map(|i| (model[i] - self.c[i]) * self.w[i].sqrt()),
        );
        r.iter().all(|v| v.is_finite()).then_some(r)
    }

    fn chi2_at(&self, x: &DVector<f64>) -> f64 {
        self.residuals_at(x)
            .map_or(f64::INFINITY, |r| r.norm_squared())
    }
}

impl LeastSquaresProblem<f64, Dyn, Dyn> for Problem<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, x: &DVector<f64>) {
        self.x.copy_from(x);
    }

    fn params(&self) -> DVector<f64> {
        self.x.clone()
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        // A trial step into a region where the amplitudes are undetermined gets a large, finite
        // cost, so that Levenberg–Marquardt rejects it and shortens the step.
        Some(
            self.residuals_at(&self.x)
                .unwrap_or_else(|| DVector::from_element(self.t.len(), 1e100_f64.sqrt())),
        )
    }

    fn jacobian(&self) -> Option<DMatrix<f64>> {
        let h = 1e-6;
        let k = self.x.len();
        let mut j = DMatrix::<f64>::zeros(self.t.len(), k);
        for p in 0..k {
            let (mut up, mut down) = (self.x.clone(), self.x.clone());
            up[p] += h;
            down[p] -= h;
            let col = (self.residuals_at(&up)? - self.residuals_at(&down)?) / (2.0 * h);
            j.set_column(p, &col);
        }
        j.iter().all(|v| v.is_finite()).then_some(j)
    }
}

/// A first guess of ω_s: π/2 over the first zero crossing of C_l(t) (C_l ≈ cos ω_s t early on),
/// or 2π over the whole window if C_l never changes sign.
fn first_zero_guess(t: &[f64], c: &[f64]) -> f64 {
    for i in 1..t.len() {
        if c[i - 1] > 0.0 && c[i] <= 0.0 {
            let tz = t[i - 1] + (t[i] - t[i - 1]) * c[i - 1] / (c[i - 1] - c[i]);
            if tz > 0.0 {
                return 0.5 * std::f64::consts::PI / tz;
            }
        }
    }
    2.0 * std::f64::consts::PI / t[t.len() - 1].max(1e-9)
}

/// Log-rates are kept within ±40 (rates e^{±40}) so that no product of them overflows.
fn clamp_log(x: f64) -> f64 {
    x.clamp(-40.0, 40.0)
}

/// Full parameter vector (ln Γ, ln ω_s[, ln γ_h], amplitudes) → (Γ, ω_s, γ_h, [a_s, b_s, a_h]).
fn unpack(model: CurrentModel, p: &[f64]) -> (f64, f64, f64, [f64; 3]) {
    let (gs, ws) = (clamp_log(p[0]).exp(), clamp_log(p[1]).exp());
    match model {
        CurrentModel::Oscillator => {
            let a = p[2];
            (gs, ws, f64::NAN, [a, -a * gs / ws, 0.0])
        }
        CurrentModel::SoundHeat => {
            let gh = clamp_log(p[2]).exp();
            let (a, b) = (p[3], p[4]);
            let h = -gh * (a * gs + b * ws) / (gs * gs + ws * ws);
            (gs, ws, gh, [a, b, h])
        }
    }
}

/// Fits the mode sum to C_l(q,t) on the lags `t` with pointwise standard errors `sigma`
/// (module docs).
pub fn current_fit(
    t: &[f64],
    c_l: &[f64],
    sigma: &[f64],
    opts: &CurrentFitOptions,
) -> Result<CurrentFit, AnalysisError> {
    check_shape(Q_FIT, t, c_l, sigma, 4)?;
    let used: Vec<usize> = (0..t.len())
        .filter(|&k| t[k] >= opts.t_min && t[k] <= opts.t_max)
        .collect();
    let model = opts.model;
    let n_par = model.n_nonlinear() + model.n_linear();
    if used.len() < n_par + 2 {
        return Err(AnalysisError::WindowTooShort {
            quantity: Q_FIT,
            reason: format!(
                "{} lags in t ∈ [{}, {}], need at least {}",
                used.len(),
                opts.t_min,
                opts.t_max,
                n_par + 2
            ),
        });
    }
    let (a, b) = (used[0], used[used.len() - 1] + 1);
    check_sigma(Q_FIT, &sigma[a..b], a)?;
    let (ts, cs) = (&t[a..b], &c_l[a..b]);
    let mut problem = Problem {
        model,
        t: ts,
        c: cs,
        w: sigma[a..b].iter().map(|s| 1.0 / (s * s)).collect(),
        x: DVector::zeros(model.n_nonlinear()),
    };
    let start = match (opts.scan, opts.start) {
        (false, Some(s)) => DVector::from_column_slice(&s[..model.n_nonlinear()]),
        _ => {
            let w_guess = first_zero_guess(ts, cs);
            let mut best = (f64::INFINITY, DVector::zeros(model.n_nonlinear()));
            let heat_steps: Vec<f64> = match model {
                CurrentModel::Oscillator => vec![0.0],
                CurrentModel::SoundHeat => {
                    (0..7).map(|k| 0.03 * 10f64.powf(k as f64 / 2.0)).collect()
                }
            };
            for i in 0..9 {
                let ws = w_guess * 2f64.powf((i as f64 - 4.0) / 4.0);
                for j in 0..9 {
                    let gs = ws * 0.02 * 100f64.powf(j as f64 / 8.0);
                    for &hr in &heat_steps {
                        let mut x = DVector::from_vec(vec![gs.ln(), ws.ln()]);
                        if model == CurrentModel::SoundHeat {
                            x = DVector::from_vec(vec![gs.ln(), ws.ln(), (hr * gs).ln()]);
                        }
                        let c = problem.chi2_at(&x);
                        if c < best.0 {
                            best = (c, x);
                        }
                    }
                }
            }
            best.1
        }
    };
    problem.x = start;
    let (problem, report) = LevenbergMarquardt::new()
        .with_patience(opts.patience)
        .minimize(problem);
    if let Some(e) = super::lm_failure(Q_FIT, &report) {
        return Err(e);
    }
    let x = problem.x.clone();
    let Some(amp) = problem.amplitudes(&x) else {
        return Err(AnalysisError::NotConverged {
            quantity: Q_FIT,
            reason: "singular amplitude fit at the optimum".into(),
        });
    };
    let chi2 = problem.chi2_at(&x);
    // Full parameter vector and its covariance (JᵀWJ)⁻¹ by central differences.
    let p: Vec<f64> = x.iter().chain(amp.iter()).cloned().collect();
    let value_at = |p: &[f64], t: f64| {
        let (gs, ws, gh, am) = unpack(model, p);
        mode_sum(gs, ws, gh, am, t)
    };
    let h = 1e-6;
    let mut jac = DMatrix::<f64>::zeros(ts.len(), n_par);
    for k in 0..n_par {
        let step = h * p[k].abs().max(1.0);
        let (mut up, mut dn) = (p.clone(), p.clone());
        up[k] += step;
        dn[k] -= step;
        for i in 0..ts.len() {
            jac[(i, k)] =
                (value_at(&up, ts[i]) - value_at(&dn, ts[i])) / (2.0 * step) * problem.w[i].sqrt();
        }
    }
    let cov = (jac.transpose() * &jac).try_inverse();
    let (gs, ws, gh, am) = unpack(model, &p);
    let Some(w_max) = spectrum_peak(gs, ws, gh, am) else {
        return Err(AnalysisError::PeakNotResolved {
            quantity: Q_FIT,
            reason: format!(
                "the fitted spectrum has no peak at ω > 0 (ω_s = {ws:.4}, Γ = {gs:.4}: overdamped)"
            ),
        });
    };
    // Propagate the covariance to ω_max and ω_s.
    let (mut w_err, mut ws_err) = (f64::NAN, f64::NAN);
    if let Some(cov) = cov {
        let mut grad = DVector::<f64>::zeros(n_par);
        let mut ok = true;
        // Steps: 1e-4 on the log-rates (a relative change of 1e-4 of Γ, ω_s, γ_h), 1e-4 of the
        // largest amplitude on the amplitudes, so that the peak moves by ≫ its search tolerance.
        let amp_scale = p[model.n_nonlinear()..]
            .iter()
            .fold(0.0_f64, |m, v| m.max(v.abs()))
            .max(f64::MIN_POSITIVE);
        for k in 0..n_par {
            let step = if k < model.n_nonlinear() {
                1e-4
            } else {
                1e-4 * amp_scale
            };
            let (mut up, mut dn) = (p.clone(), p.clone());
            up[k] += step;
            dn[k] -= step;
            let peak = |q: &[f64]| {
                let (a, b, c, d) = unpack(model, q);
                spectrum_peak(a, b, c, d)
            };
            match (peak(&up), peak(&dn)) {
                (Some(u), Some(d)) => grad[k] = (u - d) / (2.0 * step),
                _ => ok = false,
            }
        }
        if ok {
            w_err = (grad.transpose() * &cov * &grad)[(0, 0)].max(0.0).sqrt();
        }
        // ω_s = e^{p1}: dω_s/dp1 = ω_s.
        ws_err = ws * cov[(1, 1)].max(0.0).sqrt();
    }
    let n = ts.len();
    let mut nonlinear = [f64::NAN; 3];
    nonlinear[..x.len()].copy_from_slice(x.as_slice());
    Ok(CurrentFit {
        model,
        gamma_s: gs,
        omega_s: ws,
        gamma_h: gh,
        amplitudes: am,
        omega_max: w_max,
        omega_max_err: w_err,
        omega_s_err: ws_err,
        chi2,
        dof: n - n_par,
        t_range: (ts[0], ts[n - 1]),
        n_points: n,
        nonlinear,
    })
}

/// The fit of the ensemble mean with jackknife errors of ω_max and ω_s over the runs
/// (`ens.x` = t): each leave-one-out mean is refitted on the same lags, weighted with its own
/// standard errors, starting from the full fit. Returns (fit, ω_max, ω_s).
pub fn current_fit_with_errors(
    ens: &Ensemble,
    opts: &CurrentFitOptions,
) -> Result<(CurrentFit, Estimate, Estimate), AnalysisError> {
    let fit = current_fit(&ens.x, &ens.mean(), &ens.sem(), opts)?;
    let resample = CurrentFitOptions {
        scan: false,
        start: Some(fit.nonlinear),
        t_min: fit.t_range.0,
        t_max: fit.t_range.1,
        ..*opts
    };
    let jk = jackknife(&[ens], |c| {
        let f = current_fit(&ens.x, &c[0].mean, &c[0].sem, &resample)?;
        Ok(vec![f.omega_max, f.omega_s])
    })?;
    Ok((
        fit,
        Estimate {
            value: fit.omega_max,
            sigma_cov: fit.omega_max_err,
            sigma_jackknife: jk.sigma[0],
        },
        Estimate {
            value: fit.omega_s,
            sigma_cov: fit.omega_s_err,
            sigma_jackknife: jk.sigma[1],
        },
    ))
}

/// The q → 0 limit of a dispersion ratio v(q) (c(q) = ω_s/q, or ω_max/q): the weighted fit
/// v(q) = c + b q² over the given q, as (c, σ_c, b). Both ratios approach the adiabatic sound
/// speed with corrections of order q² in hydrodynamics (Γ ∝ q²). With one q the value itself is
/// returned, σ its error and b = 0.
pub fn small_q_limit(
    q: &[f64],
    v: &[f64],
    sigma: &[f64],
) -> Result<(f64, f64, f64), AnalysisError> {
    check_shape("c(q -> 0)", q, v, sigma, 1)?;
    check_sigma("c(q -> 0)", sigma, 0)?;
    if q.len() == 1 {
        return Ok((v[0], sigma[0], 0.0));
    }
    // Weighted normal equations of v = c + b q².
    let mut m = Matrix2::<f64>::zeros();
    let mut r = nalgebra::Vector2::<f64>::zeros();
    for k in 0..q.len() {
        let w = 1.0 / (sigma[k] * sigma[k]);
        let x = q[k] * q[k];
        m += Matrix2::new(1.0, x, x, x * x) * w;
        r += nalgebra::Vector2::new(1.0, x) * (w * v[k]);
    }
    let Some(inv) = m.try_inverse() else {
        return Err(AnalysisError::BadInput {
            quantity: "c(q -> 0)",
            reason: "singular fit of c + b q² (repeated q?)".into(),
        });
    };
    let p = inv * r;
    Ok((p[0], inv[(0, 0)].max(0.0).sqrt(), p[1]))
}

/// Result of [`dispersion_with_errors`].
#[derive(Debug, Clone, PartialEq)]
pub struct Dispersion {
    /// Per q: the fit, ω_max and ω_s with both errors, or why the fit failed (every q given,
    /// also outside the range).
    pub fits: Vec<Result<(CurrentFit, Estimate, Estimate), AnalysisError>>,
    /// q → 0 limit of c(q) = ω_s/q ([`small_q_limit`]): the hydrodynamic sound speed.
    pub c_pole: Result<Estimate, AnalysisError>,
    /// q → 0 limit of ω_max(q)/q from the fitted spectra.
    pub c_peak: Result<Estimate, AnalysisError>,
    /// Smallest and largest q in the limit fits.
    pub q_range: (f64, f64),
    /// Number of q in the limit fits.
    pub n_q: usize,
}

/// Fits C_l(q,t) at every q (`c_l[j]` at `q[j]`, runs in the same order) and takes the q → 0
/// limits of ω_s/q and ω_max/q over q ≤ `q_max` (weighted by the covariance errors), with the
/// jackknife refitting every q and both limits on each leave-one-out resample of the runs. A
/// shell whose fit fails, or whose covariance error is not finite and positive, is left out of
/// the limits (its error stays in `fits`); the two limits fail independently. Errors only for
/// inconsistent input.
pub fn dispersion_with_errors(
    q: &[f64],
    c_l: &[Ensemble],
    opts: &CurrentFitOptions,
    q_max: f64,
) -> Result<Dispersion, AnalysisError> {
    const Q_LIM: &str = "c(q -> 0)";
    if q.len() != c_l.len() {
        return Err(AnalysisError::BadInput {
            quantity: Q_LIM,
            reason: format!("{} wave numbers but {} ensembles", q.len(), c_l.len()),
        });
    }
    let fits: Vec<_> = c_l
        .iter()
        .map(|e| current_fit_with_errors(e, opts))
        .collect();
    let usable = |f: &CurrentFit| {
        [f.omega_s_err, f.omega_max_err]
            .iter()
            .all(|s| s.is_finite() && *s > 0.0)
    };
    let used: Vec<usize> = (0..q.len())
        .filter(|&k| q[k] <= q_max && fits[k].as_ref().is_ok_and(|f| usable(&f.0)))
        .collect();
    let full: Vec<CurrentFit> = used
        .iter()
        .filter_map(|k| fits[*k].as_ref().ok().map(|f| f.0))
        .collect();
    let qs: Vec<f64> = used.iter().map(|&k| q[k]).collect();
    // One limit: `value` and `error` of a fit at q, divided by q, extrapolated with c + b q².
    let limit = |f: &[CurrentFit], value: fn(&CurrentFit) -> (f64, f64)| {
        let v: Vec<f64> = f.iter().zip(&qs).map(|(f, q)| value(f).0 / q).collect();
        let s: Vec<f64> = f.iter().zip(&qs).map(|(f, q)| value(f).1 / q).collect();
        small_q_limit(&qs, &v, &s).map(|r| (r.0, r.1))
    };
    let pole = |f: &CurrentFit| (f.omega_s, f.omega_s_err);
    let peak = |f: &CurrentFit| (f.omega_max, f.omega_max_err);
    let with_jackknife = |value: fn(&CurrentFit) -> (f64, f64)| -> Result<Estimate, AnalysisError> {
        if used.is_empty() {
            return Err(AnalysisError::WindowTooShort {
                quantity: Q_LIM,
                reason: format!("no wave number ≤ q_max = {q_max} with a usable fit"),
            });
        }
        let (c, c_err) = limit(&full, value)?;
        let ens: Vec<&Ensemble> = used.iter().map(|&k| &c_l[k]).collect();
        let jk = jackknife(&ens, |curves| {
            let refits = curves
                .iter()
                .zip(&ens)
                .zip(&full)
                .map(|((c, e), f)| {
                    let o = CurrentFitOptions {
                        scan: false,
                        start: Some(f.nonlinear),
                        t_min: f.t_range.0,
                        t_max: f.t_range.1,
                        ..*opts
                    };
                    current_fit(&e.x, &c.mean, &c.sem, &o)
                })
                .collect::<Result<Vec<_>, _>>()?;
            Ok(vec![limit(&refits, value)?.0])
        })?;
        Ok(Estimate {
            value: c,
            sigma_cov: c_err,
            sigma_jackknife: jk.sigma[0],
        })
    };
    let q_lo = qs.iter().copied().fold(f64::INFINITY, f64::min);
    let q_hi = qs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    Ok(Dispersion {
        c_pole: with_jackknife(pole),
        c_peak: with_jackknife(peak),
        q_range: (q_lo, q_hi),
        n_q: used.len(),
        fits,
    })
}
