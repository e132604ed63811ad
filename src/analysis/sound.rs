//! The peak position ω_max(q) of the longitudinal current correlation C_l(q,ω) and the speed of
//! sound c from ω_max = c q (paper Sec. IV and Table cvalues).
//!
//! # ω_max ([`omega_max`])
//! The largest grid value of C_l inside the search range, refined by a weighted least-squares
//! polynomial in u = (ω − ω_k)/Δω through the `points` grid points centred on it: by default the
//! parabola y = p0 + p1 u + p2 u² through the top three points, ω_max = ω_k − Δω p1/(2p2); with
//! `cubic` a cubic through ≥ 5 points, whose maximum is the root of p1 + 2p2 u + 3p3 u² = 0 with
//! negative curvature. With `top_fraction` = f the window grows to all contiguous points with
//! C_l ≥ f × max (for peaks much wider than the grid spacing, where a fixed handful of points sees
//! only noise). The covariance error follows from the covariance of the coefficients
//! with the pointwise σ (implicit differentiation of that root). A maximum on the first or last
//! grid point of the range is an error (the peak is not resolved).
//!
//! Bias (measured on the damped-oscillator spectrum ω²Γ/((ω0² − ω²)² + ω²Γ²) over grid
//! offsets, `tests/analysis_estimators.rs`): a parabola cannot follow the asymmetry of the peak,
//! which shifts its vertex systematically by O(Δω²): at Δω = Γ/10 by 2–3 % of Δω with 3 points,
//! 9–11 % with 5 points; at Γ/40 by < 1 % with 3 points. The cubic on 5 points has no systematic
//! shift (mean over grid offsets ≈ 1 % of Δω at Γ/10) but a worst case of 7 % of Δω at Γ/10,
//! < 0.5 % at Γ/40. With precise data (statistical error of a few % of Δω) a 5-point parabola
//! is biased by several σ; use 3 points, the cubic, or a finer grid (`tests/analysis_coverage.rs`).
//! For noisy spectra on a common ω grid whose peaks are much wider than the spacing,
//! `PeakOptions { points: 5, cubic: true, top_fraction: Some(0.9), .. }` is what the calibration
//! test of c uses.
//!
//! Errors: in [`omega_max_with_errors`] the grid maximum and the window are those of the full
//! ensemble and are held fixed for the jackknife resamples.
//!
//! # c ([`sound_speed`])
//! A weighted linear fit of ω_max(q) over q_min ≤ q ≤ q_max. Default: through the origin
//! (ω_max = c q, as the dispersion must vanish at q = 0), q_max = 1.0 (a·q ≤ 1: the paper sees
//! linear dispersion at small q and deviations at larger q, more so for denser systems);
//! `intercept = true` fits ω_max = c q + ω_0 instead. The q range actually used is reported.
//! [`sound_speed_with_errors`] weights the fit with the covariance errors of ω_max and refits
//! everything (every ω_max and c) on each leave-one-out resample of all q at once.

use super::ensemble::{Ensemble, Estimate, jackknife};
use super::linear::fit_line;
use super::{AnalysisError, check_shape, check_sigma};
use nalgebra::{Matrix4, Vector4};

const Q_PEAK: &str = "omega_max";
const Q_C: &str = "c";

/// Options of [`omega_max`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeakOptions {
    /// Odd number of points of the local fit, ≥ 3 (default 3; the minimum with `top_fraction`).
    pub points: usize,
    /// Search range [lo, hi] in ω (default [0, ∞)).
    pub search: (f64, f64),
    /// Fit a cubic instead of a parabola (needs `points` ≥ 5; default false).
    pub cubic: bool,
    /// Widen the window to all contiguous points with C_l ≥ `top_fraction` × the grid maximum
    /// (`points` is then the minimum), so that it adapts to the width of the peak; default None.
    pub top_fraction: Option<f64>,
}

impl Default for PeakOptions {
    fn default() -> Self {
        PeakOptions {
            points: 3,
            search: (0.0, f64::INFINITY),
            cubic: false,
            top_fraction: None,
        }
    }
}

/// The refined peak of C_l(q,ω).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeakFit {
    /// Position ω_max of the maximum of C_l(q,ω).
    pub omega_max: f64,
    /// Covariance error from the pointwise σ.
    pub omega_max_err: f64,
    /// Height of the local fit at its maximum.
    pub height: f64,
    /// Index of the largest grid value.
    pub index: usize,
    /// Local grid spacing Δω used to scale the local fit.
    pub grid_spacing: f64,
    /// The fitted points: index range [first, last).
    pub window: (usize, usize),
}

/// Peak of a spectrum `c_l` on the grid `omega` with pointwise standard errors (module docs).
pub fn omega_max(
    omega: &[f64],
    c_l: &[f64],
    sigma: &[f64],
    opts: &PeakOptions,
) -> Result<PeakFit, AnalysisError> {
    let (k, window) = peak_window(omega, c_l, sigma, opts)?;
    let fit = omega_max_fixed(omega, c_l, sigma, k, window, opts.cubic)?;
    if fit.omega_max < omega[window.0] || fit.omega_max > omega[window.1 - 1] {
        return Err(AnalysisError::PeakNotResolved {
            quantity: Q_PEAK,
            reason: format!(
                "maximum of the local fit at ω = {} outside the fitted points {}..{}",
                fit.omega_max,
                omega[window.0],
                omega[window.1 - 1]
            ),
        });
    }
    Ok(fit)
}

/// The grid maximum k and the window [first, last) of the local fit (module docs).
pub fn peak_window(
    omega: &[f64],
    c_l: &[f64],
    sigma: &[f64],
    opts: &PeakOptions,
) -> Result<(usize, (usize, usize)), AnalysisError> {
    // σ is checked only where it is used (C_l(q, 0) = 0 exactly, with zero error).
    check_shape(Q_PEAK, omega, c_l, sigma, 3)?;
    let p = opts.points;
    if p < 3 || p.is_multiple_of(2) {
        return Err(AnalysisError::BadInput {
            quantity: Q_PEAK,
            reason: format!("points = {p}, must be odd and ≥ 3"),
        });
    }
    let inside: Vec<usize> = (0..omega.len())
        .filter(|&k| omega[k] >= opts.search.0 && omega[k] <= opts.search.1)
        .collect();
    let (Some(&lo), Some(&hi)) = (inside.first(), inside.last()) else {
        return Err(AnalysisError::PeakNotResolved {
            quantity: Q_PEAK,
            reason: "no grid point in the search range".into(),
        });
    };
    let k = (lo..=hi)
        .max_by(|&a, &b| c_l[a].total_cmp(&c_l[b]))
        .unwrap_or(lo);
    if k == lo || k == hi {
        return Err(AnalysisError::PeakNotResolved {
            quantity: Q_PEAK,
            reason: format!(
                "maximum at the edge of the search range (ω = {}, range {}..{})",
                omega[k], omega[lo], omega[hi]
            ),
        });
    }
    // Window of p points centred on k, shifted to stay inside the grid ...
    let half = p / 2;
    let mut first = k.saturating_sub(half).min(omega.len().saturating_sub(p));
    let mut last = (first + p).min(omega.len());
    // ... widened to the contiguous top of the peak, C_l ≥ top_fraction × C_l(ω_k).
    if let Some(f) = opts.top_fraction {
        let level = f * c_l[k];
        while first > lo && c_l[first - 1] >= level {
            first -= 1;
        }
        while last <= hi && c_l[last] >= level {
            last += 1;
        }
    }
    if opts.cubic && p < 5 {
        return Err(AnalysisError::BadInput {
            quantity: Q_PEAK,
            reason: format!("a cubic needs at least 5 points, got {p}"),
        });
    }
    Ok((k, (first, last)))
}

/// The local polynomial fit (parabola, or cubic with `cubic`) on the fixed window
/// [first, last) around the grid point k, scaled by the grid spacing at k. Accepts a maximum up to
/// one grid spacing outside the window (a jackknife resample may move it there; [`omega_max`]
/// itself requires it inside).
pub fn omega_max_fixed(
    omega: &[f64],
    c_l: &[f64],
    sigma: &[f64],
    k: usize,
    window: (usize, usize),
    cubic: bool,
) -> Result<PeakFit, AnalysisError> {
    check_shape(Q_PEAK, omega, c_l, sigma, 3)?;
    let (first, last) = window;
    let n_coef = if cubic { 4 } else { 3 };
    if !(first < k && k + 1 < last && last <= omega.len() && last - first >= n_coef) {
        return Err(AnalysisError::BadInput {
            quantity: Q_PEAK,
            reason: format!("window {first}..{last} around index {k} unusable"),
        });
    }
    check_sigma(Q_PEAK, &sigma[first..last], first)?;
    let dw = 0.5 * (omega[k + 1] - omega[k - 1]);
    let mut ata = Matrix4::<f64>::zeros();
    let mut aty = Vector4::<f64>::zeros();
    for j in first..last {
        let u = (omega[j] - omega[k]) / dw;
        let row = Vector4::new(1.0, u, u * u, if cubic { u * u * u } else { 0.0 });
        let w = 1.0 / (sigma[j] * sigma[j]);
        ata += row * row.transpose() * w;
        aty += row * (w * c_l[j]);
    }
    if !cubic {
        ata[(3, 3)] = 1.0; // the cubic coefficient is fixed at 0
    }
    let Some(cov) = ata.try_inverse() else {
        return Err(AnalysisError::PeakNotResolved {
            quantity: Q_PEAK,
            reason: "singular local polynomial fit".into(),
        });
    };
    let mut coef = cov * aty;
    let mut cov = cov;
    if !cubic {
        coef[3] = 0.0;
        for i in 0..4 {
            cov[(3, i)] = 0.0;
            cov[(i, 3)] = 0.0;
        }
    }
    let (u_lo, u_hi) = (
        (omega[first] - omega[k]) / dw,
        (omega[last - 1] - omega[k]) / dw,
    );
    // Stationary points: p1 + 2 p2 u + 3 p3 u² = 0; the maximum has p'' = 2 p2 + 6 p3 u < 0.
    let (p1, p2, p3) = (coef[1], coef[2], coef[3]);
    let roots: Vec<f64> = if p3 == 0.0 {
        vec![-p1 / (2.0 * p2)]
    } else {
        let disc = 4.0 * p2 * p2 - 12.0 * p3 * p1;
        if disc < 0.0 {
            vec![]
        } else {
            let sq = disc.sqrt();
            vec![(-2.0 * p2 + sq) / (6.0 * p3), (-2.0 * p2 - sq) / (6.0 * p3)]
        }
    };
    let Some(u_star) = roots
        .into_iter()
        .filter(|&u| u.is_finite() && 2.0 * p2 + 6.0 * p3 * u < 0.0)
        .filter(|&u| u >= u_lo - 1.0 && u <= u_hi + 1.0)
        .min_by(|a, b| a.abs().total_cmp(&b.abs()))
    else {
        return Err(AnalysisError::PeakNotResolved {
            quantity: Q_PEAK,
            reason: format!(
                "local fit around ω = {} has no maximum inside the fitted points",
                omega[k]
            ),
        });
    };
    // Implicit differentiation of g(u; p) = p1 + 2 p2 u + 3 p3 u² = 0.
    let dg_du = 2.0 * p2 + 6.0 * p3 * u_star;
    let grad = -Vector4::new(0.0, 1.0, 2.0 * u_star, 3.0 * u_star * u_star) / dg_du;
    let var_u = (grad.transpose() * cov * grad)[(0, 0)];
    Ok(PeakFit {
        omega_max: omega[k] + dw * u_star,
        omega_max_err: dw * var_u.max(0.0).sqrt(),
        height: coef[0] + u_star * (p1 + u_star * (p2 + u_star * p3)),
        index: k,
        grid_spacing: dw,
        window,
    })
}

/// ω_max from an ensemble of C_l(q,ω) runs on `ens.x` = ω, with the jackknife over runs: the
/// grid maximum and the window of the full-ensemble fit are held fixed, each resample is refitted
/// there with its own standard errors (re-locating the grid maximum per resample would make the
/// estimate jump between grid points, which the jackknife does not handle).
pub fn omega_max_with_errors(
    ens: &Ensemble,
    opts: &PeakOptions,
) -> Result<(PeakFit, Estimate), AnalysisError> {
    let sem = ens.sem();
    let fit = omega_max(&ens.x, &ens.mean(), &sem, opts)?;
    let jk = jackknife(&[ens], |c| {
        let f = omega_max_fixed(
            &ens.x, &c[0].mean, &c[0].sem, fit.index, fit.window, opts.cubic,
        )?;
        Ok(vec![f.omega_max])
    })?;
    Ok((
        fit,
        Estimate {
            value: fit.omega_max,
            sigma_cov: fit.omega_max_err,
            sigma_jackknife: jk.sigma[0],
        },
    ))
}

/// Options of [`sound_speed`] (module docs for the defaults).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SoundSpeedOptions {
    /// Smallest q used (default 0).
    pub q_min: f64,
    /// Largest q used (default 1.0).
    pub q_max: f64,
    /// Fit ω_max = c q + ω_0 instead of ω_max = c q (default false).
    pub intercept: bool,
}

impl Default for SoundSpeedOptions {
    fn default() -> Self {
        SoundSpeedOptions {
            q_min: 0.0,
            q_max: 1.0,
            intercept: false,
        }
    }
}

/// The speed of sound from ω_max(q).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SoundSpeedFit {
    /// Speed of sound c, the slope of ω_max(q) = c q (+ ω_0).
    pub c: f64,
    /// Least-squares error from the given σ of ω_max.
    pub c_err: f64,
    /// (ω_0, its error) when fitted with an intercept.
    pub intercept: Option<(f64, f64)>,
    /// Smallest and largest q actually used.
    pub q_range: (f64, f64),
    /// Number of q used.
    pub n_q: usize,
    /// χ²/dof of the line fit (NaN for dof = 0).
    pub chi2_per_dof: f64,
}

/// Weighted linear fit of ω_max(q) (module docs). `q` strictly increasing.
pub fn sound_speed(
    q: &[f64],
    omega_max: &[f64],
    sigma: &[f64],
    opts: &SoundSpeedOptions,
) -> Result<SoundSpeedFit, AnalysisError> {
    check_shape(Q_C, q, omega_max, sigma, 1)?;
    check_sigma(Q_C, sigma, 0)?;
    let used: Vec<usize> = (0..q.len())
        .filter(|&k| q[k] >= opts.q_min && q[k] <= opts.q_max)
        .collect();
    let need = if opts.intercept { 3 } else { 2 };
    if used.len() < need {
        return Err(AnalysisError::WindowTooShort {
            quantity: Q_C,
            reason: format!(
                "{} wave numbers in [{}, {}], need {need}",
                used.len(),
                opts.q_min,
                opts.q_max
            ),
        });
    }
    let pick = |v: &[f64]| used.iter().map(|&k| v[k]).collect::<Vec<f64>>();
    let (qs, ws, ss) = (pick(q), pick(omega_max), pick(sigma));
    let f = fit_line(Q_C, &qs, &ws, &ss, !opts.intercept)?;
    Ok(SoundSpeedFit {
        c: f.slope,
        c_err: f.slope_err(),
        intercept: opts.intercept.then(|| (f.intercept, f.intercept_err())),
        q_range: (qs[0], qs[qs.len() - 1]),
        n_q: qs.len(),
        chi2_per_dof: f.chi2_per_dof(),
    })
}

/// Result of [`sound_speed_with_errors`].
#[derive(Debug, Clone, PartialEq)]
pub struct SoundSpeedResult {
    /// The line fit (q range used, χ²/dof, optional intercept).
    pub fit: SoundSpeedFit,
    /// c with its least-squares and jackknife errors.
    pub c: Estimate,
    /// ω_max at every q (all of them, also outside the fitted range).
    pub peaks: Vec<(PeakFit, Estimate)>,
}

/// ω_max at every q and c, all with jackknife errors, from C_l(q,ω) ensembles that share their
/// runs (`c_l[j]` at wave number `q[j]`, abscissa ω). The line fit of c is weighted with the
/// covariance errors of ω_max; `c.sigma_cov` is its least-squares error with those weights
/// (correlations along ω and between different q ignored), `c.sigma_jackknife` refits every
/// ω_max (in its fixed window, see [`omega_max_with_errors`]) and c on every leave-one-out
/// resample of all q at once, with the weights recomputed from the resample. (Weighting with the
/// jackknife errors of ω_max instead, held fixed in the resamples, under-covered: pull sd 1.2.)
pub fn sound_speed_with_errors(
    q: &[f64],
    c_l: &[Ensemble],
    peak: &PeakOptions,
    opts: &SoundSpeedOptions,
) -> Result<SoundSpeedResult, AnalysisError> {
    if q.len() != c_l.len() {
        return Err(AnalysisError::BadInput {
            quantity: Q_C,
            reason: format!("{} wave numbers but {} ensembles", q.len(), c_l.len()),
        });
    }
    let peaks = c_l
        .iter()
        .map(|e| omega_max_with_errors(e, peak))
        .collect::<Result<Vec<_>, _>>()?;
    let w: Vec<f64> = peaks.iter().map(|p| p.1.value).collect();
    let s: Vec<f64> = peaks.iter().map(|p| p.1.sigma_cov).collect();
    let fit = sound_speed(q, &w, &s, opts)?;
    let used: Vec<usize> = (0..q.len())
        .filter(|&k| q[k] >= opts.q_min && q[k] <= opts.q_max)
        .collect();
    let ens: Vec<&Ensemble> = used.iter().map(|&k| &c_l[k]).collect();
    let qu: Vec<f64> = used.iter().map(|&k| q[k]).collect();
    let fixed: Vec<&PeakFit> = used.iter().map(|&k| &peaks[k].0).collect();
    let jk = jackknife(&ens, |curves| {
        let refits = curves
            .iter()
            .zip(&ens)
            .zip(&fixed)
            .map(|((c, e), f)| {
                omega_max_fixed(&e.x, &c.mean, &c.sem, f.index, f.window, peak.cubic)
            })
            .collect::<Result<Vec<PeakFit>, _>>()?;
        let wm: Vec<f64> = refits.iter().map(|p| p.omega_max).collect();
        let sm: Vec<f64> = refits.iter().map(|p| p.omega_max_err).collect();
        Ok(vec![sound_speed(&qu, &wm, &sm, opts)?.c])
    })?;
    let c = Estimate {
        value: fit.c,
        sigma_cov: fit.c_err,
        sigma_jackknife: jk.sigma[0],
    };
    Ok(SoundSpeedResult { fit, c, peaks })
}
