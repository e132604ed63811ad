//! Self-diffusion from the mean-square displacement, the Gaussian approximation of F_incoh and
//! the non-Gaussian parameter α2.
//!
//! The paper's D = lim_{t→∞} ⟨Δr²(t)⟩/(6t) is obtained "via a linear fit to ⟨Δr²(t)⟩ at long
//! times": ⟨Δr²⟩ = 6 D t + b on a window [t_start, t_end], D = slope/6. The intercept b absorbs
//! the ballistic offset (for a velocity autocorrelation decaying as e^{−t/τ_v},
//! ⟨Δr²⟩ = 6D[t − τ_v(1 − e^{−t/τ_v})] → 6D(t − τ_v)), so the window only needs the local slope to
//! have converged, not ⟨Δr²⟩/t.
//!
//! # Window choice ([`diffusion_window`])
//! 1. Reference slope s_ref: weighted line fit over the last `tail_fraction` of the points.
//! 2. Local slopes s_k = (y_{k+m} − y_k)/(t_{k+m} − t_k) (secants across m = `stencil` points,
//!    i.e. d⟨Δr²⟩/dt; on a log grid this is (1/t) d⟨Δr²⟩/d ln t), with
//!    σ_k = √(σ_k² + σ_{k+m}²)/(t_{k+m} − t_k) for a single curve, and for an ensemble
//!    ([`diffusion_with_errors`]) the standard error of the per-run secants, which accounts for
//!    the correlation of neighbouring points.
//! 3. Walking back from the last secant, a secant is accepted if
//!    |s_k − s_ref| ≤ `rel_tol`·|s_ref| + `n_sigma`·σ_k; the walk stops at two rejected secants
//!    in a row (a single one is taken as noise). t_start = t_k of the earliest accepted secant,
//!    t_end is the last point.
//!
//! For the crossover above, s(t) = 6D(1 − e^{−t/τ_v}), so with exact data the default
//! rel_tol = 1e-2 starts the window at ≈ 4 τ_v. With noisy data it starts where the remaining
//! curvature drops below the noise of the local slope; the weighted fit leans on the precise early
//! points of the window, which leaves a small bias (−0.24 σ in the calibration test,
//! `tests/analysis_coverage.rs`). Smaller `n_sigma` reduces it at the price of shorter windows.

use super::ensemble::{Ensemble, Estimate, jackknife, mean_sem};
use super::linear::fit_line;
use super::{AnalysisError, check_shape, check_sigma};

const Q_D: &str = "D";

/// Parameters of the automatic window (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DiffusionOptions {
    /// Relative tolerance on the local slope (default 1e-2).
    pub rel_tol: f64,
    /// Allowance for statistical noise in units of the secant's standard error (default 2).
    pub n_sigma: f64,
    /// Points spanned by one secant (default 3).
    pub stencil: usize,
    /// Fraction of the points, counted from the end, for the reference slope (default 0.25).
    pub tail_fraction: f64,
    /// Minimum number of points in the window (default 6).
    pub min_points: usize,
}

impl Default for DiffusionOptions {
    fn default() -> Self {
        DiffusionOptions {
            rel_tol: 1e-2,
            n_sigma: 2.0,
            stencil: 3,
            tail_fraction: 0.25,
            min_points: 6,
        }
    }
}

/// D from a linear fit of the MSD on a window.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DiffusionFit {
    /// D = slope/6.
    pub d: f64,
    /// Covariance error of D (pointwise σ, correlations ignored).
    pub d_err: f64,
    /// Intercept b of ⟨Δr²⟩ = 6Dt + b.
    pub intercept: f64,
    /// Index range [start, end) of the fitted points.
    pub window: (usize, usize),
    /// (t_start, t_end): first and last fitted time.
    pub t_window: (f64, f64),
    /// χ²/dof of the line fit.
    pub chi2_per_dof: f64,
}

/// The automatic fit window [start, end) of the MSD (module docs).
///
/// The secant errors σ_k here treat the points as independent, which overstates them for
/// positively correlated data (and so lets the window start early); [`diffusion_with_errors`]
/// uses the standard error of the per-run secants instead.
pub fn diffusion_window(
    t: &[f64],
    msd: &[f64],
    sigma: &[f64],
    opts: &DiffusionOptions,
) -> Result<(usize, usize), AnalysisError> {
    let m = opts.stencil.max(1);
    let secant_sigma =
        |k: usize| (sigma[k].powi(2) + sigma[k + m].powi(2)).sqrt() / (t[k + m] - t[k]);
    window(t, msd, sigma, &secant_sigma, opts)
}

/// [`diffusion_window`] with the secant standard error σ_k given by `secant_sigma(k)` for the
/// secant from point k to point k + stencil.
fn window(
    t: &[f64],
    msd: &[f64],
    sigma: &[f64],
    secant_sigma: &dyn Fn(usize) -> f64,
    opts: &DiffusionOptions,
) -> Result<(usize, usize), AnalysisError> {
    check_shape(Q_D, t, msd, sigma, opts.min_points.max(opts.stencil + 2))?;
    check_sigma(Q_D, sigma, 0)?;
    let n = t.len();
    let m = opts.stencil.max(1);
    let n_tail = ((n as f64 * opts.tail_fraction).round() as usize).clamp(3, n);
    let tail = n - n_tail;
    let reference = fit_line(Q_D, &t[tail..], &msd[tail..], &sigma[tail..], false)?.slope;
    if reference.is_nan() || reference <= 0.0 {
        return Err(AnalysisError::BadInput {
            quantity: Q_D,
            reason: format!("long-time slope of the MSD is {reference}, not positive"),
        });
    }
    // Walk back from the last secant while the slopes agree with the reference; an isolated
    // disagreeing secant (noise) is tolerated, two in a row end the window.
    let mut start = n - m; // no secant accepted yet: only the last m points
    let mut misses = 0;
    for k in (0..n - m).rev() {
        let s = (msd[k + m] - msd[k]) / (t[k + m] - t[k]);
        if (s - reference).abs() > opts.rel_tol * reference + opts.n_sigma * secant_sigma(k) {
            misses += 1;
            if misses == 2 {
                break;
            }
        } else {
            misses = 0;
            start = k;
        }
    }
    if n - start < opts.min_points {
        return Err(AnalysisError::WindowTooShort {
            quantity: Q_D,
            reason: format!(
                "local slope converged (rel_tol {}) only over the last {} points, need {}",
                opts.rel_tol,
                n - start,
                opts.min_points
            ),
        });
    }
    Ok((start, n))
}

/// Weighted line fit ⟨Δr²⟩ = 6Dt + b on the given window [start, end).
pub fn diffusion_fit_window(
    t: &[f64],
    msd: &[f64],
    sigma: &[f64],
    window: (usize, usize),
) -> Result<DiffusionFit, AnalysisError> {
    let (a, b) = window;
    if !(a < b && b <= t.len()) {
        return Err(AnalysisError::BadInput {
            quantity: Q_D,
            reason: format!("window {a}..{b} outside 0..{}", t.len()),
        });
    }
    let f = fit_line(Q_D, &t[a..b], &msd[a..b], &sigma[a..b], false)?;
    Ok(DiffusionFit {
        d: f.slope / 6.0,
        d_err: f.slope_err() / 6.0,
        intercept: f.intercept,
        window,
        t_window: (t[a], t[b - 1]),
        chi2_per_dof: f.chi2_per_dof(),
    })
}

/// D from one MSD curve with its standard errors: automatic window, then the line fit.
pub fn diffusion_from_msd(
    t: &[f64],
    msd: &[f64],
    sigma: &[f64],
    opts: &DiffusionOptions,
) -> Result<DiffusionFit, AnalysisError> {
    let window = diffusion_window(t, msd, sigma, opts)?;
    diffusion_fit_window(t, msd, sigma, window)
}

/// D from an ensemble of MSD runs on times `ens.x`: the window chosen on the mean, with the
/// secant errors σ_k taken as the standard error of the per-run secants (so that the
/// correlation of neighbouring points is accounted for), the line fit on the mean, and the
/// jackknife over runs with that window and the full ensemble's weights held fixed.
pub fn diffusion_with_errors(
    ens: &Ensemble,
    opts: &DiffusionOptions,
) -> Result<(DiffusionFit, Estimate), AnalysisError> {
    let (t, mean, sem) = (&ens.x, ens.mean(), ens.sem());
    let m = opts.stencil.max(1);
    let n_runs = ens.n_runs() as f64;
    let secant_sigma = |k: usize| {
        let dt = t[k + m] - t[k];
        let secants: Vec<f64> = ens.runs.iter().map(|r| (r[k + m] - r[k]) / dt).collect();
        let bar = secants.iter().sum::<f64>() / n_runs;
        let ss: f64 = secants.iter().map(|s| (s - bar).powi(2)).sum();
        (ss / (n_runs - 1.0) / n_runs).sqrt()
    };
    let w = window(t, &mean, &sem, &secant_sigma, opts)?;
    fit_on_window(ens, &mean, &sem, w)
}

/// The line fit on `window` with the jackknife over runs. The weights stay those of the full
/// ensemble: re-estimating them from n − 1 runs adds noise and is impossible for n = 2 (the
/// paper's N = 200000 ensembles).
fn fit_on_window(
    ens: &Ensemble,
    mean: &[f64],
    sem: &[f64],
    window: (usize, usize),
) -> Result<(DiffusionFit, Estimate), AnalysisError> {
    let fit = diffusion_fit_window(&ens.x, mean, sem, window)?;
    let jk = jackknife(&[ens], |c| {
        Ok(vec![
            diffusion_fit_window(&ens.x, &c[0].mean, sem, window)?.d,
        ])
    })?;
    let estimate = Estimate {
        value: fit.d,
        sigma_cov: fit.d_err,
        sigma_jackknife: jk.sigma[0],
    };
    Ok((fit, estimate))
}

/// D on the reference window alone (the last `tail_fraction` of the lags, at least 3 points),
/// with the jackknife over runs: the fallback when the local slope has not converged to
/// `rel_tol` anywhere before the end of the data (slow long-time tails of the velocity
/// autocorrelation, or ensembles so precise that every secant disagrees by more than its
/// error). The window is reported, so the caller can say which rule was used.
pub fn diffusion_tail_with_errors(
    ens: &Ensemble,
    opts: &DiffusionOptions,
) -> Result<(DiffusionFit, Estimate), AnalysisError> {
    let (t, mean, sem) = (&ens.x, ens.mean(), ens.sem());
    let n = t.len();
    let n_tail = ((n as f64 * opts.tail_fraction).round() as usize).clamp(3, n);
    fit_on_window(ens, &mean, &sem, (n - n_tail, n))
}

/// D at a fixed window [t1, t2]: the secant [⟨Δr²(t2)⟩ − ⟨Δr²(t1)⟩]/(6(t2 − t1)) between the
/// lags nearest to t1 and t2 (issue 14: with a slow tail of ψ the local slope keeps growing and
/// any D is a property of its window, so a window fixed in time units compares boxes and
/// pairings). The estimator is linear in the runs: its jackknife error is their standard error.
/// Returns ((t1, t2) of the lags used, D).
pub fn diffusion_secant_with_errors(
    ens: &Ensemble,
    t1: f64,
    t2: f64,
) -> Result<((f64, f64), Estimate), AnalysisError> {
    let t = &ens.x;
    let nearest = |x: f64| {
        (0..t.len())
            .min_by(|&a, &b| (t[a] - x).abs().total_cmp(&(t[b] - x).abs()))
            .unwrap_or(0)
    };
    let (a, b) = (nearest(t1), nearest(t2));
    if t.is_empty() || b <= a {
        return Err(AnalysisError::WindowTooShort {
            quantity: "D_secant",
            reason: format!("no two distinct lags near t = {t1} and {t2}"),
        });
    }
    let per_run: Vec<f64> = ens
        .runs
        .iter()
        .map(|r| (r[b] - r[a]) / (6.0 * (t[b] - t[a])))
        .collect();
    let (m, s) = mean_sem(&per_run);
    Ok((
        (t[a], t[b]),
        Estimate {
            value: m,
            sigma_cov: s,
            sigma_jackknife: s,
        },
    ))
}

/// The running Green–Kubo integral ∫₀^{t_k} ψ(t′) dt′ of the velocity autocorrelation ψ on the
/// lags `t` (t[0] = 0, increasing, at least 3). For the ensemble averages
/// ⟨Δr²(t)⟩ = 6∫₀^t (t − s) ψ(s) ds, so the integral at t is (1/6) d⟨Δr²⟩/dt, the MSD's local
/// slope, and D = lim_{t→∞} of it. Each interval [t_k, t_{k+1}] is integrated exactly over the
/// parabola through t_{k−1}, t_k, t_{k+1} (t₀, t₁, t₂ for the first): a linear rule of third
/// order. On the MSD's ladder (10 lags per decade, steps of 26 % of t) an exponential ψ with
/// decay time 0.7 (that of a dense fluid's collision time) integrates to 0.37 % of its exact
/// value (the trapezoid rule: 0.9 %); a denser ladder (`lags_per_decade`) shrinks this like h³.
pub fn green_kubo(t: &[f64], psi: &[f64]) -> Result<Vec<f64>, AnalysisError> {
    check_shape("D_GK", t, psi, psi, 3)?;
    if t[0] != 0.0 {
        return Err(AnalysisError::BadInput {
            quantity: "D_GK",
            reason: format!("the lags must start at t = 0, not {}", t[0]),
        });
    }
    let mut out = vec![0.0; t.len()];
    for k in 0..t.len() - 1 {
        let i = k.max(1) - 1;
        out[k + 1] = out[k] + parabola_integral(&t[i..i + 3], &psi[i..i + 3], t[k], t[k + 1]);
    }
    Ok(out)
}

/// ∫_a^b of the parabola through the three points (x, y), in Newton form about x₀ (coordinates
/// shifted by a for accuracy).
fn parabola_integral(x: &[f64], y: &[f64], a: f64, b: f64) -> f64 {
    let (x0, x1, x2) = (x[0] - a, x[1] - a, x[2] - a);
    let h = b - a;
    let f01 = (y[1] - y[0]) / (x1 - x0);
    let f12 = (y[2] - y[1]) / (x2 - x1);
    let f012 = (f12 - f01) / (x2 - x0);
    // ∫_0^h (u − x0) du and ∫_0^h (u − x0)(u − x1) du.
    let lin = h * h / 2.0 - x0 * h;
    let quad = h * h * h / 3.0 - (x0 + x1) * h * h / 2.0 + x0 * x1 * h;
    y[0] * h + f01 * lin + f012 * quad
}

/// D_GK = ∫₀^{t_end} ψ dt ([`green_kubo`]) of an ensemble of ψ curves on `ens.x` up to its last
/// lag t_end, with the jackknife over runs (the estimator is linear, so its jackknife error is
/// the standard error of the per-run integrals; both are reported). Returns (t_end, estimate).
pub fn green_kubo_with_errors(ens: &Ensemble) -> Result<(f64, Estimate), AnalysisError> {
    let last = |y: &[f64]| green_kubo(&ens.x, y).map(|g| g[g.len() - 1]);
    let per_run: Vec<f64> = ens.runs.iter().map(|r| last(r)).collect::<Result<_, _>>()?;
    let n = per_run.len() as f64;
    let bar = per_run.iter().sum::<f64>() / n;
    let ss: f64 = per_run.iter().map(|v| (v - bar).powi(2)).sum();
    let jk = jackknife(&[ens], |c| Ok(vec![last(&c[0].mean)?]))?;
    let estimate = Estimate {
        value: jk.estimate[0],
        sigma_cov: if n > 1.0 {
            (ss / (n - 1.0) / n).sqrt()
        } else {
            f64::NAN
        },
        sigma_jackknife: jk.sigma[0],
    };
    Ok((ens.x[ens.x.len() - 1], estimate))
}

/// Gaussian approximation of the incoherent scattering function, Eq. (Eq:Gaussian):
/// F_incoh(q,t) ≈ exp(−q²⟨Δr²(t)⟩/6), for each MSD value.
pub fn gaussian_approximation(q: f64, msd: &[f64]) -> Vec<f64> {
    msd.iter().map(|m| (-q * q * m / 6.0).exp()).collect()
}

/// Non-Gaussian parameter in three dimensions, α2(t) = 3⟨Δr⁴⟩/(5⟨Δr²⟩²) − 1 (zero for Gaussian
/// displacements); NaN where ⟨Δr²⟩ = 0.
pub fn non_gaussian_alpha2(msd: &[f64], r4: &[f64]) -> Vec<f64> {
    msd.iter()
        .zip(r4)
        .map(|(m2, m4)| {
            if *m2 == 0.0 {
                f64::NAN
            } else {
                3.0 * m4 / (5.0 * m2 * m2) - 1.0
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaussian_helpers() {
        // Gaussian displacements: ⟨Δr⁴⟩ = (5/3)⟨Δr²⟩² → α2 = 0.
        let msd = [0.5, 2.0];
        let r4: Vec<f64> = msd.iter().map(|m| 5.0 / 3.0 * m * m).collect();
        for a in non_gaussian_alpha2(&msd, &r4) {
            assert!(a.abs() < 1e-15);
        }
        assert!(non_gaussian_alpha2(&[0.0], &[0.0])[0].is_nan());
        let g = gaussian_approximation(2.0, &[0.0, 1.5]);
        assert_eq!(g[0], 1.0);
        assert!((g[1] - (-1.0f64).exp()).abs() < 1e-15);
    }

    /// ψ = T e^{−t/τ} on a ladder of 10 lags per decade from 10⁻³ to 30τ: the integral reaches
    /// Tτ within 5·10⁻³ relative (measured 3.7·10⁻³), at every lag within 5·10⁻³ Tτ of the
    /// exact running integral; a parabola is integrated exactly; a ladder not starting at 0 is
    /// refused.
    #[test]
    fn green_kubo_integrates_an_exponential() {
        let tau = 0.7;
        let mut t = vec![0.0];
        t.extend((0..=46).map(|j| 1e-3 * 10f64.powf(j as f64 / 10.0)));
        let psi: Vec<f64> = t.iter().map(|x| (-x / tau).exp()).collect();
        let g = green_kubo(&t, &psi).unwrap();
        let exact = tau * (1.0 - (-t[t.len() - 1] / tau).exp());
        let rel = (g[g.len() - 1] / exact - 1.0).abs();
        assert!(rel < 5e-3, "relative error {rel:e}");
        for (x, gk) in t.iter().zip(&g) {
            let e = tau * (1.0 - (-x / tau).exp());
            assert!((gk - e).abs() < 5e-3 * tau, "t = {x}: {gk} vs {e}");
        }
        let p: Vec<f64> = t.iter().map(|x| 1.0 + 2.0 * x - 0.3 * x * x).collect();
        let g = green_kubo(&t, &p).unwrap();
        let x = t[t.len() - 1];
        let e = x + x * x - 0.1 * x * x * x;
        assert!(
            (g[g.len() - 1] - e).abs() < 1e-9 * e.abs(),
            "{} vs {e}",
            g[g.len() - 1]
        );
        assert!(green_kubo(&t[1..], &psi[1..]).is_err());
    }

    #[test]
    fn too_short_window_is_reported() {
        // Never linear: MSD ∝ t², slopes keep growing.
        let t: Vec<f64> = (1..=20).map(|k| k as f64).collect();
        let y: Vec<f64> = t.iter().map(|v| v * v).collect();
        let s = vec![1e-6; 20];
        let e = diffusion_from_msd(&t, &y, &s, &DiffusionOptions::default()).unwrap_err();
        assert!(
            matches!(e, AnalysisError::WindowTooShort { quantity: "D", .. }),
            "{e}"
        );
    }
}
