//! Mode coupling of the tagged particle to the transverse currents: the long-time tail of the
//! velocity autocorrelation ψ(t), the growth of the MSD's local slope D(t), and the finite-box
//! D(L, t), for the elastic fluid and for global and local pair driving (issue 14).
//!
//! # Derivation
//! At long times a tagged particle moves with the local flow, v(t) ≈ u(r(t), t), with
//! u(r) = j(r)/n0 the velocity field of the momentum density j(q) = Σ_j v_j e^{iq·r_j} (m = 1).
//! Factorising the average over the flow and over the particle's displacement (Ernst, Hauge &
//! van Leeuwen, Phys. Rev. A 4, 2055 (1971); Hansen & McDonald, *Theory of Simple Liquids*,
//! §7.9), and using that the tagged particle is one of N, ⟨j(q,t)·v_tag(0) e^{−iq·r_tag(0)}⟩ =
//! ⟨j(q,t)·j*(q,0)⟩/N:
//!
//!   ψ(t) = ⟨v(t)·v(0)⟩/3 = (2/(3 n0)) (1/V) Σ_{q≠0} C_T(q,t) F_s(q,t).
//!
//! Only the two transverse components contribute (the longitudinal one oscillates as sound and
//! averages out); q = 0 is absent because total momentum is conserved (zero in the centre-of-mass
//! frame). With C_T(q,t) = C_T(q,0) e^{−ν q² t} ([`super::transverse`]) and F_s = e^{−D q² t}, and
//! a = ν + D:
//!
//!   ψ(t) = (2/(3 n0)) (1/V) Σ_{q≠0} C_T(q,0) e^{−a q² t}.
//!
//! * **Elastic fluid**, C_T = T: ψ(t) = (2T/(3n0)) K(a t), K(s) = (1/V) Σ_{q≠0} e^{−q² s}. In the
//!   infinite box K(s) = (4πs)^{−3/2}: the classic ψ = (2T/(3n0)) [4π(ν+D) t]^{−3/2}
//!   (Alder & Wainwright 1970). The box sum factorises, K(s) = θ(s)³ − 1/V with
//!   θ(s) = (1/L) Σ_k e^{−s(2πk/L)²} (Poisson-resummed for small s); its time integral differs
//!   from the infinite box's by −ξ_EW T/(6π n0 a L) — the Yeh–Hummer correction (ξ_EW = 2.837297,
//!   the Ewald constant of the cubic lattice; checked in the tests).
//! * **Global pairs**, C_T(q,0) = T + ξ0²/(2νq²) (1 − e^{−2νq² A}) for a mode that has been driven
//!   for the age A since the driving started (the Ornstein–Uhlenbeck approach to the stationary
//!   amplitude; A = ∞ is stationary). With 1/q² (1 − e^{−2νq²A}) = ∫₀^{2νA} du e^{−q²u},
//!   the excess is ψ_ex(t) = (2/(3n0)) (ξ0²/(2ν)) ∫₀^{2νA} du K(a t + u). In the infinite box
//!   and stationary, ∫₀^∞ du (4π(at+u))^{−3/2} = 2 (4π)^{−3/2} (at)^{−1/2}: a t^{−1/2} tail, and
//!   D(t) grows like √t without bound; a box (or a finite age) cuts the growth off at
//!   t ≈ 1/(a q_min²) (or 2νA/a). In a box with stationary modes D tends to a value ∝ L.
//! * **Local pairs**, g(q) ≈ q²⟨d²⟩/6 at q d ≪ 1: a flat excess ξ0²⟨d²⟩/(12ν) adds to T, and the
//!   tail keeps the elastic t^{−3/2} form with that amplitude.
//!
//! Averaging ψ over time origins spread uniformly over the production [A1, A2] (ages counted from
//! the start of the driven relaxation) weights u ∈ [2νA1, 2νA2] linearly down to zero.
//!
//! Nothing is fitted: n0, L, T, ξ0² are the run's, ν and D come from a transport theory or from
//! the run's own ν(q) and D. The theory holds for a q ≪ 1/ℓ, i.e. t ≫ 1/(a q_hydro²), about ten
//! collision times and more; at shorter times ψ is the Enskog exponential.

use std::f64::consts::PI;

/// What the driving adds to C_T(q,0) − T (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Excess {
    /// No driving (the elastic fluid): C_T = T.
    None,
    /// The paper's global pairs, driven from age `a1` to `a2` (time origins spread uniformly
    /// over it; `a1 = a2 = f64::INFINITY` is the stationary state): excess ξ0²/(2νq²)(1 − e^{−2νq²A}).
    Global {
        /// Age of the first time origin since the driving started (end of the relaxation start).
        a1: f64,
        /// Age of the last time origin.
        a2: f64,
    },
    /// Local pairs with mean squared pair separation `d2_mean`: flat excess ξ0²⟨d²⟩/(12ν).
    Local {
        /// ⟨d²⟩ of the kicked pairs.
        d2_mean: f64,
    },
}

/// The mode-coupling model of one state point in one box (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TailModel {
    /// Number density n0.
    pub n0: f64,
    /// Box side L (`f64::INFINITY`: the infinite system).
    pub box_length: f64,
    /// Temperature T.
    pub t0: f64,
    /// Kinematic shear viscosity ν = η_s/(m n0).
    pub nu: f64,
    /// Self-diffusion coefficient D of the tagged particle's F_s(q,t) = e^{−Dq²t}.
    pub d_self: f64,
    /// Driving strength ξ0² (per particle and component).
    pub xi0_sq: f64,
    /// The driving's excess of C_T(q,0).
    pub excess: Excess,
}

/// θ(s) = (1/L) Σ_{k∈Z} e^{−s (2πk/L)²}, the one-dimensional lattice sum (Poisson-resummed,
/// (4πs)^{−1/2} Σ_m e^{−m² L²/(4s)}, for s < L²/(4π)).
#[cfg(test)]
fn theta(s: f64, l: f64) -> f64 {
    (1.0 + theta_excess(s, l)) / l
}

/// x = θ(s) L − 1 without the cancellation of θL − 1 at large s (where the direct sum's terms
/// are tiny): 2 Σ_{k≥1} e^{−s(2πk/L)²} directly, or the Poisson form minus one for small s.
fn theta_excess(s: f64, l: f64) -> f64 {
    let tail = |c: f64| {
        // 2 Σ_{k≥1} e^{−c k²}, to the last term above 1e-17 (a NaN term ends it too).
        let mut acc = 0.0;
        let mut k = 1.0f64;
        loop {
            let term = (-c * k * k).exp();
            if term.is_nan() || term < 1e-17 {
                break;
            }
            acc += 2.0 * term;
            k += 1.0;
        }
        acc
    };
    if s * 4.0 * PI > l * l {
        tail(s * (2.0 * PI / l).powi(2))
    } else {
        (1.0 + tail(l * l / (4.0 * s))) * l / (4.0 * PI * s).sqrt() - 1.0
    }
}

/// K(s) = (1/V) Σ_{q≠0} e^{−q² s} of the cubic box of side `l` (the infinite system,
/// (4πs)^{−3/2}, for `l = ∞`).
pub fn lattice_kernel(s: f64, l: f64) -> f64 {
    if s.is_nan() || l.is_nan() || s <= 0.0 || l <= 0.0 {
        return f64::NAN;
    }
    if l.is_infinite() {
        (4.0 * PI * s).powf(-1.5)
    } else {
        // (θL)³ − 1 = x(3 + 3x + x²) with x = θL − 1: exact where K is small.
        let x = theta_excess(s, l);
        x * (3.0 + x * (3.0 + x)) / (l * l * l)
    }
}

/// ∫ f(x) dx over [x0, x1] (0 < x0 < x1) by Simpson's rule in ln x with `m` (even) intervals.
fn log_simpson(f: impl Fn(f64) -> f64, x0: f64, x1: f64, m: usize) -> f64 {
    let (w0, w1) = (x0.ln(), x1.ln());
    let h = (w1 - w0) / m as f64;
    let g = |w: f64| {
        let x = w.exp();
        f(x) * x
    };
    let mut acc = g(w0) + g(w1);
    for i in 1..m {
        acc += g(w0 + h * i as f64) * if i % 2 == 1 { 4.0 } else { 2.0 };
    }
    acc * h / 3.0
}

impl TailModel {
    /// a = ν + D, the decay rate of C_T(q,t) F_s(q,t) per q².
    fn a(&self) -> f64 {
        self.nu + self.d_self
    }

    /// Largest u where K(s + u) still matters: e^{−(2π/L)² u} < 1e-13 in a box, and a cut far
    /// beyond any time of interest in the infinite system.
    fn u_cut(&self) -> f64 {
        if self.box_length.is_infinite() {
            f64::INFINITY
        } else {
            30.0 / (2.0 * PI / self.box_length).powi(2)
        }
    }

    /// ∫₀^∞ du w(u) K(s + u), w the age weight of the global excess (module docs).
    fn global_integral(&self, s: f64, a1: f64, a2: f64) -> f64 {
        let (u1, u2) = (2.0 * self.nu * a1, 2.0 * self.nu * a2);
        let l = self.box_length;
        if u2 <= 0.0 {
            return 0.0;
        }
        let w = |u: f64| {
            if u <= u1 || !u2.is_finite() {
                1.0
            } else if u >= u2 {
                0.0
            } else {
                (u2 - u) / (u2 - u1)
            }
        };
        let hi = u2.min(self.u_cut());
        if l.is_infinite() && hi.is_infinite() {
            // Stationary, infinite box: 2 (4π)^{−3/2} s^{−1/2}.
            return 2.0 * (4.0 * PI).powf(-1.5) / s.sqrt();
        }
        // u from a tiny fraction of s (the integrand is flat below s) to the cut.
        let lo = 1e-6 * s.min(hi);
        let flat = lattice_kernel(s, l) * lo; // ∫₀^lo ≈ K(s) lo
        flat + log_simpson(
            |u| w(u) * lattice_kernel(s + u, l),
            lo,
            hi.max(2.0 * lo),
            2000,
        )
    }

    /// ψ(t) of the tagged particle at time t > 0 (module docs), split into the part of the
    /// thermal currents (T) and the driving's excess: (thermal, excess).
    pub fn psi_parts(&self, t: f64) -> (f64, f64) {
        let s = self.a() * t;
        let pre = 2.0 / (3.0 * self.n0);
        let k = lattice_kernel(s, self.box_length);
        let thermal = pre * self.t0 * k;
        let excess = match self.excess {
            Excess::None => 0.0,
            Excess::Local { d2_mean } => pre * self.xi0_sq * d2_mean / (12.0 * self.nu) * k,
            Excess::Global { a1, a2 } => {
                pre * self.xi0_sq / (2.0 * self.nu) * self.global_integral(s, a1, a2)
            }
        };
        (thermal, excess)
    }

    /// ψ(t) = thermal + excess ([`Self::psi_parts`]).
    pub fn psi(&self, t: f64) -> f64 {
        let (a, b) = self.psi_parts(t);
        a + b
    }

    /// The growth of the MSD's local slope between t1 and t2, D(t2) − D(t1) = ∫ ψ dt.
    pub fn d_growth(&self, t1: f64, t2: f64) -> f64 {
        log_simpson(|t| self.psi(t), t1, t2, 400)
    }

    /// The same model in the infinite system.
    pub fn infinite(&self) -> TailModel {
        TailModel {
            box_length: f64::INFINITY,
            ..*self
        }
    }

    /// D(L, t) − D(∞, t) = ∫₀^t [ψ_L − ψ_∞] dt′: the finite-box correction of the local slope
    /// at time t (→ −ξ_EW T/(6π n0 a L) for the elastic fluid as t → ∞: Yeh–Hummer).
    pub fn box_correction(&self, t: f64) -> f64 {
        let inf = self.infinite();
        // The difference tends to a constant at small t (−(2T/(3n0))/V for the elastic fluid,
        // the missing q = 0 term): start at a small fraction of the box time L²/a.
        let t0 = 1e-6 * self.box_length * self.box_length / self.a();
        let diff = |x: f64| self.psi(x) - inf.psi(x);
        diff(t0) * t0 + log_simpson(diff, t0, t.max(2.0 * t0), 2000)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::theory::enskog::YEH_HUMMER_XI;

    #[test]
    fn box_kernel_tends_to_the_continuum_and_to_its_slowest_mode() {
        let l = 30.0;
        // Short times: K → (4πs)^{−3/2} (the box is invisible), up to the −1/V of q = 0.
        let s = 0.5;
        let rel = lattice_kernel(s, l) / (4.0 * PI * s).powf(-1.5) - 1.0;
        assert!(rel.abs() < 1e-3, "{rel}");
        // Long times: the six shells |q| = 2π/L dominate, K → 6/V e^{−(2π/L)² s}.
        // (at s = 10 (L/2π)² the next shell, 12 vectors at |q|² = 2(2π/L)², adds 2e^{-10}).
        let s = 10.0 * (l / (2.0 * PI)).powi(2);
        let six = 6.0 / l.powi(3) * (-(2.0 * PI / l).powi(2) * s).exp();
        assert!((lattice_kernel(s, l) / six - 1.0).abs() < 1e-3);
        // Both branches of θ agree at the switch.
        let s_poisson = 0.999_999 * l * l / (4.0 * PI);
        let c = s_poisson * (2.0 * PI / l).powi(2);
        let direct: f64 =
            (1.0 + 2.0 * (1..50).map(|k| (-c * (k * k) as f64).exp()).sum::<f64>()) / l;
        assert!((theta(s_poisson, l) / direct - 1.0).abs() < 1e-12);
    }

    #[test]
    fn elastic_box_correction_is_yeh_hummer() {
        // ∫₀^∞ [K_L − K_∞] gives −ξ_EW/(4πL): D(L) − D(∞) = −ξ_EW T/(6π n0 ν L) with D = 0.
        let m = TailModel {
            n0: 0.382,
            box_length: 20.0,
            t0: 1.0,
            nu: 0.9,
            d_self: 0.0,
            xi0_sq: 0.0,
            excess: Excess::None,
        };
        let t_long = 40.0 * m.box_length.powi(2) / m.nu;
        let got = m.box_correction(t_long);
        let eta_s = m.nu * m.n0;
        let yh = -YEH_HUMMER_XI * m.t0 / (6.0 * PI * eta_s * m.box_length);
        // At finite t the infinite system's tail beyond t, ∫_t^∞ ψ_∞, is still to come:
        // (2T/(3n0)) (4πν)^{−3/2} 2 t^{−1/2}.
        let rest = 2.0 * m.t0 / (3.0 * m.n0) * (4.0 * PI * m.nu).powf(-1.5) * 2.0 / t_long.sqrt();
        let want = yh + rest;
        assert!(
            (got / want - 1.0).abs() < 1e-4,
            "{got} vs Yeh-Hummer {yh} + tail {rest}"
        );
    }

    #[test]
    fn continuum_tails_have_their_closed_forms() {
        let base = TailModel {
            n0: 0.382,
            box_length: f64::INFINITY,
            t0: 1.0,
            nu: 0.9,
            d_self: 0.4,
            xi0_sq: 0.57,
            excess: Excess::None,
        };
        let t = 7.0;
        let a = base.nu + base.d_self;
        let classic = 2.0 / (3.0 * base.n0) * (4.0 * PI * a * t).powf(-1.5);
        assert!((base.psi(t) / classic - 1.0).abs() < 1e-12);
        // Stationary global pairs: ψ_ex = (2/(3n0)) ξ0²/(2ν) 2(4π)^{−3/2} (at)^{−1/2}.
        let g = TailModel {
            excess: Excess::Global {
                a1: f64::INFINITY,
                a2: f64::INFINITY,
            },
            ..base
        };
        let ex = 2.0 / (3.0 * g.n0) * g.xi0_sq / (2.0 * g.nu) * 2.0 * (4.0 * PI).powf(-1.5)
            / (a * t).sqrt();
        assert!((g.psi_parts(t).1 / ex - 1.0).abs() < 1e-12);
        // A finite age caps the excess: ∫₀^{2νA} (4π(s+u))^{−3/2} du in closed form.
        let aged = TailModel {
            excess: Excess::Global { a1: 50.0, a2: 50.0 },
            ..base
        };
        let (s, u) = (a * t, 2.0 * base.nu * 50.0);
        let closed = 2.0 * (4.0 * PI).powf(-1.5) * (1.0 / s.sqrt() - 1.0 / (s + u).sqrt());
        let ex = 2.0 / (3.0 * g.n0) * g.xi0_sq / (2.0 * g.nu) * closed;
        assert!(
            (aged.psi_parts(t).1 / ex - 1.0).abs() < 1e-5,
            "{}",
            aged.psi_parts(t).1 / ex
        );
        // D(t) of the t^{-3/2} tail: ∫ t^{−3/2} = 2(t1^{−1/2} − t2^{−1/2}).
        let grow = base.d_growth(3.0, 30.0);
        let closed = 2.0 / (3.0 * base.n0)
            * (4.0 * PI * a).powf(-1.5)
            * 2.0
            * (3f64.powf(-0.5) - 30f64.powf(-0.5));
        assert!((grow / closed - 1.0).abs() < 1e-6);
    }

    #[test]
    fn a_stationary_global_box_saturates_and_the_continuum_does_not() {
        let m = TailModel {
            n0: 0.382,
            box_length: 34.7,
            t0: 1.0,
            nu: 0.9,
            d_self: 0.45,
            xi0_sq: 0.57,
            excess: Excess::Global {
                a1: f64::INFINITY,
                a2: f64::INFINITY,
            },
        };
        let tb = m.box_length.powi(2) / (4.0 * PI * PI * m.a()); // 1/(a q_min²)
        // Beyond the box time the box tail is exponential: D stops growing ...
        let late = m.d_growth(10.0 * tb, 20.0 * tb);
        assert!(late < 1e-4 * m.d_growth(1.0, 10.0), "{late}");
        // ... while the continuum keeps its √t growth: D(4t) − D(t) = D(t) − D(t/4) · 2.
        let inf = m.infinite();
        let r = inf.d_growth(40.0, 160.0) / inf.d_growth(10.0, 40.0);
        // ψ = A t^{−1/2} + B t^{−3/2}: the √t part doubles, the thermal part halves.
        assert!(r > 1.8 && r < 2.0, "{r}");
    }
}
