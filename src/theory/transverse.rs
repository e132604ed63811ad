//! Transverse current fluctuations of the driven fluid in linear fluctuating hydrodynamics
//! (issue 14): the equal-time C_T(q,0), the decay of C_T(q,t), for global and local pairs.
//!
//! # Derivation
//! The transverse momentum density j_T(q,t) = Σ_j (e·v_j) e^{iq·r_j} (e ⊥ q, m = 1) obeys, in
//! linear hydrodynamics with the paper's two noises (Sec. V, Eq. 5 and the noise of Eq. 7),
//!
//!   ∂_t j_T = −ν q² j_T + ζ_int + ζ_ext,
//!
//! with ν = η_s/(m n0) the kinematic shear viscosity. Collisions conserve momentum, so the
//! inelasticity does not damp j_T; only the shear stress does. The noises:
//! - internal (thermal), ⟨ζ_int ζ_int*⟩ = 2ν q² N T0 δ(t − t′), the fluctuation–dissipation
//!   partner of the damping; alone it gives equipartition, C_T(q,0) = T0;
//! - external (the pair kicks, methods.md §1b). A kick of pair (i, p(i)) by ±Δv adds
//!   Δv_e (e^{iq·r_i} − e^{iq·r_p(i)}) to j_T, of mean square 2 v_Dr² (1 − cos q·d), d = r_i − r_p(i).
//!   Pairs are kicked at rate f_Dr each, N/2 of them, and v_Dr² f_Dr = ξ0², so
//!   ⟨ζ_ext ζ_ext*⟩ = N ξ0² g(q) δ(t − t′) with g(q) = 1 − ⟨cos q·d⟩ over the pairs.
//!   * **Global pairs** (the paper's model: partners fixed at random over the box): d is
//!     uniform, ⟨cos q·d⟩ = 0 for every q ≠ 0 of the box's lattice, g = 1: white noise with
//!     no q² factor, though total momentum (q = 0) is conserved.
//!   * **Local pairs** (partners within a distance of order a): g(q) = 1 − ⟨sin(qd)/(qd)⟩ for
//!     isotropic d, ≈ q²⟨d²⟩/6 at small q: the noise conserves momentum locally, like the
//!     internal one.
//!
//! The stationary Ornstein–Uhlenbeck variance per component is (noise)/(2 × damping rate):
//!
//!   C_T(q,0) = ⟨|j_T|²⟩/N = T0 + ξ0² g(q)/(2 ν q²),
//!
//! and in the same linear theory C_T(q,t) = C_T(q,0) e^{−ν q² t}. For global pairs the excess
//! ξ0²/(2ν q²) grows without bound as q → 0 (only the box cuts it off at q = 2π/L); for local
//! pairs it tends to the constant ξ0²⟨d²⟩/(12ν). The slowest mode needs ≈ 1/(2ν q_min²) to
//! reach its stationary amplitude.
//!
//! The longitudinal counterpart, C_l(q,0), is [`super::hydro::HydroModel::cl_static`]: the same
//! kicks feed the sound mode, which loses the energy to viscosity and to the coupling with the
//! fast temperature relaxation, so its excess is smaller but also ∝ 1/q².

/// How the driving picks the partner of a kicked particle ([`pair_factor`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Pairing {
    /// Partners fixed at random over the whole box (the paper's model): g(q) = 1.
    Global,
    /// Partners at a fixed separation |d| = `d` in an isotropic direction (e.g. d = 1 for
    /// neighbours at contact); a distribution of separations is [`pair_factor_local`].
    LocalShell {
        /// Pair separation |d|.
        d: f64,
    },
}

/// g(q) = 1 − ⟨cos q·d⟩ of the pairing (module docs): 1 for global pairs, 1 − sin(qd)/(qd) for
/// pairs at a fixed separation |d| with isotropic direction.
pub fn pair_factor(pairing: Pairing, q: f64) -> f64 {
    match pairing {
        Pairing::Global => 1.0,
        Pairing::LocalShell { d } => pair_factor_local(q, &[d]),
    }
}

/// g(q) = 1 − ⟨sin(q d)/(q d)⟩ averaged over the pair separations `d` (isotropic directions).
pub fn pair_factor_local(q: f64, d: &[f64]) -> f64 {
    let sinc = |x: f64| {
        if x.abs() < 1e-4 {
            1.0 - x * x / 6.0
        } else {
            x.sin() / x
        }
    };
    1.0 - d.iter().map(|&r| sinc(q * r)).sum::<f64>() / d.len() as f64
}

/// The equal-time transverse current per component, C_T(q,0) = T0 + ξ0² g(q)/(2 ν q²), for the
/// temperature `t0`, the driving's `xi0_sq` (per particle and component, v_Dr² f_Dr; the paper's
/// is [`crate::theory::xi0_sq`] at the target temperature) and the kinematic shear viscosity `nu`.
pub fn ct_static(t0: f64, xi0_sq: f64, nu: f64, pairing: Pairing, q: f64) -> f64 {
    t0 + xi0_sq * pair_factor(pairing, q) / (2.0 * nu * q * q)
}

/// C_T(q,t) = C_T(q,0) e^{−ν q² t} of the linear theory (module docs).
pub fn ct_time(t0: f64, xi0_sq: f64, nu: f64, pairing: Pairing, q: f64, t: f64) -> f64 {
    ct_static(t0, xi0_sq, nu, pairing, q) * (-nu * q * q * t).exp()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::theory::basics::xi0_sq;

    #[test]
    fn elastic_is_equipartition_and_global_excess_is_one_over_q2() {
        let xi = xi0_sq(0.2, 1.0, 1.0);
        assert_eq!(xi, 0.0);
        for q in [0.1, 0.5, 2.0] {
            assert_eq!(ct_static(1.0, xi, 0.5, Pairing::Global, q), 1.0);
        }
        // η = 0.2, ε = 0.8: ξ0² = 0.571242 (docs/theory.md §0); ν = 0.5.
        let xi = xi0_sq(0.2, 0.8, 1.0);
        let ex = ct_static(1.0, xi, 0.5, Pairing::Global, 0.2) - 1.0;
        assert!((ex - 0.571242 / (2.0 * 0.5 * 0.04)).abs() < 1e-4, "{ex}");
        let ex2 = ct_static(1.0, xi, 0.5, Pairing::Global, 0.4) - 1.0;
        assert!((ex / ex2 - 4.0).abs() < 1e-12);
    }

    #[test]
    fn local_pairs_have_a_flat_excess_at_small_q() {
        // g(q) → q² d²/6, so the excess tends to ξ0² d²/(12 ν).
        let p = Pairing::LocalShell { d: 1.0 };
        let xi = xi0_sq(0.2, 0.8, 1.0);
        let flat = xi / (12.0 * 0.5);
        for q in [1e-3, 1e-2] {
            let ex = ct_static(1.0, xi, 0.5, p, q) - 1.0;
            assert!((ex / flat - 1.0).abs() < 1e-4, "q = {q}: {ex} vs {flat}");
        }
        // Large q: g → 1, the local and global noises agree.
        assert!((pair_factor(p, 400.0) - 1.0).abs() < 1e-2);
        let t = ct_time(1.0, xi, 0.5, p, 0.3, 2.0);
        let e = ct_static(1.0, xi, 0.5, p, 0.3) * (-0.5f64 * 0.09 * 2.0).exp();
        assert!((t - e).abs() < 1e-12);
    }
}
