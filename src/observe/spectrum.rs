//! Spectra S(q,ω) and C_l(q,ω) from the time correlations, with the paper's convention
//! (docs/theory.md §5):
//!
//!   S(q,ω) = ∫_{−∞}^{∞} dt e^{iωt} F(q,t) = 2 ∫_0^∞ dt cos(ωt) F(q,t)   (no 1/2π),
//!
//! so that ∫ dω/(2π) S(q,ω) = F(q,0) = S(q). C_l(q,ω) is the same transform of C_l(q,t).
//!
//! Discretisation (dynasor's mirrored FFT): with samples f_k = F(kδt), k = 0 … M, and a
//! truncation window w, g_k = w(kδt) f_k is mirrored to the even sequence
//! [g_0, …, g_M, g_{M−1}, …, g_1] of length 2M, transformed with a real FFT and multiplied by δt:
//!
//!   S(ω_j) = δt [g_0 + 2 Σ_{k=1}^{M−1} g_k cos(ω_j kδt) + g_M cos(ω_j Mδt)],  ω_j = πj/(Mδt),
//!
//! j = 0 … M (the real part; the imaginary part vanishes by symmetry). The discrete sum rule
//! δω/(2π) [S_0 + 2 Σ_{j=1}^{M−1} S_j + S_M] = g_0 holds exactly, δω = π/(Mδt).
//!
//! Windows ([`Window`]): the hard truncation at the maximum lag T = Mδt (`none`, the primary,
//! unsmoothed output, with sinc ripples of width ≈ 2π/T), `hann` w(t) = ½(1 + cos(πt/T)) (no
//! ripples, resolution ≈ 4π/T), and `gaussian` w(t) = exp(−t²/(2σ²)) (a Gaussian broadening of
//! standard deviation 1/σ in ω). The window is recorded in the output metadata.

use super::error::ObserveError;
use realfft::RealFftPlanner;
use std::f64::consts::PI;

/// Truncation window applied to a correlation function before its transform.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Window {
    /// Hard truncation at the maximum lag.
    None,
    /// w(t) = ½(1 + cos(πt/T)), T the maximum lag.
    Hann,
    /// w(t) = exp(−t²/(2σ²)).
    Gaussian {
        /// σ in time units.
        sigma: f64,
    },
}

impl Window {
    /// Parse `none`, `hann` or `gaussian:SIGMA`.
    pub fn parse(s: &str) -> Result<Window, ObserveError> {
        match s {
            "none" => Ok(Window::None),
            "hann" => Ok(Window::Hann),
            _ => {
                if let Some(v) = s.strip_prefix("gaussian:") {
                    let sigma: f64 = v.parse().map_err(|_| {
                        ObserveError::range(
                            "window",
                            s,
                            "none, hann or gaussian:SIGMA with SIGMA > 0",
                        )
                    })?;
                    if sigma > 0.0 && sigma.is_finite() {
                        return Ok(Window::Gaussian { sigma });
                    }
                }
                Err(ObserveError::range(
                    "window",
                    s,
                    "none, hann or gaussian:SIGMA with SIGMA > 0",
                ))
            }
        }
    }

    /// Text form (inverse of [`Window::parse`]).
    pub fn label(&self) -> String {
        match self {
            Window::None => "none".into(),
            Window::Hann => "hann".into(),
            Window::Gaussian { sigma } => format!("gaussian:{sigma}"),
        }
    }

    /// w(t) for a maximum lag `t_max`.
    pub fn weight(&self, t: f64, t_max: f64) -> f64 {
        match *self {
            Window::None => 1.0,
            Window::Hann => 0.5 * (1.0 + (PI * t / t_max).cos()),
            Window::Gaussian { sigma } => (-0.5 * (t / sigma).powi(2)).exp(),
        }
    }
}

/// (ω_j, S(ω_j)), j = 0 … M, of the samples `f[k] = F(k·dt)`, k = 0 … M (M ≥ 1).
pub fn spectrum(f: &[f64], dt: f64, window: Window) -> (Vec<f64>, Vec<f64>) {
    let m = f.len().saturating_sub(1);
    if m == 0 {
        return (vec![0.0], vec![0.0]);
    }
    let t_max = m as f64 * dt;
    let g: Vec<f64> = f
        .iter()
        .enumerate()
        .map(|(k, v)| v * window.weight(k as f64 * dt, t_max))
        .collect();
    let mut x: Vec<f64> = Vec::with_capacity(2 * m);
    x.extend_from_slice(&g);
    x.extend(g[1..m].iter().rev());
    let mut planner = RealFftPlanner::<f64>::new();
    let r2c = planner.plan_fft_forward(2 * m);
    let mut out = r2c.make_output_vec();
    r2c.process(&mut x, &mut out)
        .expect("buffer sizes come from the plan");
    let omega = (0..=m).map(|j| PI * j as f64 / t_max).collect();
    let s = out.iter().map(|z| dt * z.re).collect();
    (omega, s)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// F(t) = exp(−Γ|t|) cos(ω0 t) has S(ω) = Γ/(Γ² + (ω−ω0)²) + Γ/(Γ² + (ω+ω0)²).
    fn damped(t: f64) -> f64 {
        (-0.5 * t).exp() * (2.0 * t).cos()
    }
    fn damped_exact(w: f64) -> f64 {
        0.5 / (0.25 + (w - 2.0).powi(2)) + 0.5 / (0.25 + (w + 2.0).powi(2))
    }

    #[test]
    fn sum_rule_is_exact() {
        let dt = 0.05;
        let f: Vec<f64> = (0..=400).map(|k| damped(k as f64 * dt)).collect();
        for w in [Window::None, Window::Hann, Window::Gaussian { sigma: 5.0 }] {
            let (om, s) = spectrum(&f, dt, w);
            let m = s.len() - 1;
            let dw = om[1] - om[0];
            let sum = s[0] + 2.0 * s[1..m].iter().sum::<f64>() + s[m];
            assert!((sum * dw / (2.0 * PI) - 1.0).abs() < 1e-12, "{w:?}");
        }
    }

    /// The window's effect on a known spectrum, F(t) = e^{−t/2} cos 2t: with a long correlation
    /// (T = 40, F(T) ≈ e⁻²⁰) all three agree with the exact Lorentzians (max error < 1 % of the
    /// peak without window, < 5 % with Hann or a Gaussian of σ = 20, which broaden by ≈ 1/T and
    /// 1/σ). Cut short, T = 1, 2, 3, 4, the maximal error relative to the peak is
    /// none 0.29, 0.12, 0.20, 0.10 and hann 0.22, 0.20, 0.46, 0.11: the hard truncation rings
    /// (negative S at T = 1), the Hann window never goes negative but broadens the peak.
    #[test]
    fn window_effect_on_a_damped_oscillation() {
        let dt = 0.01;
        let peak = damped_exact(2.0);
        let max_err = |m: usize, w: Window| {
            let f: Vec<f64> = (0..=m).map(|k| damped(k as f64 * dt)).collect();
            let (om, s) = spectrum(&f, dt, w);
            let err = om
                .iter()
                .zip(&s)
                .filter(|(o, _)| **o < 10.0)
                .map(|(o, v)| (v - damped_exact(*o)).abs())
                .fold(0.0, f64::max);
            let min = s.iter().copied().fold(f64::INFINITY, f64::min);
            (err / peak, min)
        };
        let long = 4000;
        assert!(max_err(long, Window::None).0 < 0.01);
        assert!(max_err(long, Window::Hann).0 < 0.05);
        assert!(max_err(long, Window::Gaussian { sigma: 20.0 }).0 < 0.05);
        for m in [100, 200, 300, 400] {
            let (e_none, min_none) = max_err(m, Window::None);
            let (e_hann, min_hann) = max_err(m, Window::Hann);
            println!(
                "T = {}: max |error|/peak none = {e_none:.3} (min S = {min_none:.4}), hann = {e_hann:.3} (min S = {min_hann:.4})",
                m as f64 * dt
            );
            assert!(
                e_none > 0.05 && e_hann > 0.05,
                "a short window is never exact"
            );
            assert!(min_hann > -1e-4, "Hann must not ring (T = {m})");
        }
        // Cut at T = 1 (F(T) ≈ −0.25) the hard truncation rings below zero.
        assert!(max_err(100, Window::None).1 < -0.01);
    }
}
