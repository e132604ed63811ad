//! Basics of the dense hard-sphere gas: density, Carnahan–Starling contact value, the paper's
//! equation of state, the Enskog collision frequency and the driving strength (docs/theory.md §0, §6).
//!
//! Mass m = 1 and diameter a = 1 throughout; temperatures are passed explicitly where they matter.

use std::f64::consts::PI;

/// Number density n = 6η/π (a = 1).
pub fn number_density(eta: f64) -> f64 {
    6.0 * eta / PI
}

/// Carnahan–Starling pair correlation at contact, χ = (1 − η/2)/(1 − η)³ (paper, Sec. V).
pub fn chi(eta: f64) -> f64 {
    (1.0 - 0.5 * eta) / (1.0 - eta).powi(3)
}

/// dχ/dη = (5/2 − η)/(1 − η)⁴.
pub fn dchi_deta(eta: f64) -> f64 {
    (2.5 - eta) / (1.0 - eta).powi(4)
}

/// (n/χ) ∂χ/∂n = (η/χ) dχ/dη.
pub fn n_dlnchi_dn(eta: f64) -> f64 {
    eta * dchi_deta(eta) / chi(eta)
}

/// Carnahan–Starling compressibility factor of the elastic fluid,
/// Z = p/(nT) = (1 + η + η² − η³)/(1 − η)³ = 1 + 4ηχ.
pub fn z_carnahan_starling(eta: f64) -> f64 {
    (1.0 + eta + eta * eta - eta.powi(3)) / (1.0 - eta).powi(3)
}

/// Pressure of the paper's equation of state (BP Eq. 17.29), p = n T [1 + 2(1+ε) η χ].
pub fn pressure(eta: f64, eps: f64, temperature: f64) -> f64 {
    number_density(eta) * temperature * z_eos(eta, eps)
}

/// Compressibility factor of the same equation of state, p/(nT) = 1 + 2(1+ε)ηχ.
pub fn z_eos(eta: f64, eps: f64) -> f64 {
    1.0 + 2.0 * (1.0 + eps) * eta * chi(eta)
}

/// Enskog collision frequency per particle, ω_E = 4π χ n a² √(T/(π m)) (paper, Sec. V).
pub fn omega_e(eta: f64, temperature: f64) -> f64 {
    4.0 * PI * chi(eta) * number_density(eta) * (temperature / PI).sqrt()
}

/// Enskog mean free path ℓ = v̄/ω_E with the mean speed v̄ = √(8T/(π m)): the length below which
/// the fluid is not hydrodynamic (ℓ = 2.07 / 0.904 / 0.335 at η = 0.05 / 0.1 / 0.2, T = 1);
/// independent of T.
pub fn mean_free_path(eta: f64, temperature: f64) -> f64 {
    (8.0 * temperature / PI).sqrt() / omega_e(eta, temperature)
}

/// Driving strength that holds the temperature T in the Enskog approximation,
/// ξ0² = (1 − ε²) ω_E T/(3m) (methods.md §1(b); Γ0 = m ξ0²).
pub fn xi0_sq(eta: f64, eps: f64, temperature: f64) -> f64 {
    (1.0 - eps * eps) * omega_e(eta, temperature) * temperature / 3.0
}

/// Sonine coefficient a2 of the homogeneous cooling state (van Noije & Ernst, d = 3),
/// a2 = 16(1−ε)(1−2ε²)/[81 − 17ε + 30ε²(1−ε)].
pub fn a2_hcs(eps: f64) -> f64 {
    16.0 * (1.0 - eps) * (1.0 - 2.0 * eps * eps)
        / (81.0 - 17.0 * eps + 30.0 * eps * eps * (1.0 - eps))
}

/// Haff time t0 of free cooling, T(t) = T0/(1 + t/t0)², with
/// t0 = 6/[(1 − ε²) ω_E(T0) (1 + 3 a2_HCS/16)] (docs/theory.md §6).
pub fn haff_t0(eta: f64, eps: f64, t0_temperature: f64) -> f64 {
    6.0 / ((1.0 - eps * eps) * omega_e(eta, t0_temperature) * (1.0 + 3.0 * a2_hcs(eps) / 16.0))
}

/// Haff's law T(t) = T0/(1 + t/t0)².
pub fn haff_temperature(eta: f64, eps: f64, t0_temperature: f64, t: f64) -> f64 {
    let t0 = haff_t0(eta, eps, t0_temperature);
    t0_temperature / (1.0 + t / t0).powi(2)
}

/// Elastic Enskog self-diffusion coefficient D_E = 3/(8 n a² χ) √(T/(π m)) (docs/theory.md §4).
pub fn d_enskog(eta: f64, temperature: f64) -> f64 {
    3.0 / (8.0 * number_density(eta) * chi(eta)) * (temperature / PI).sqrt()
}

/// Dimension of space; the paper works in d = 3.
pub const DIM: f64 = 3.0;

/// Squared isothermal "thermal velocity" v_th² = (1/m)(∂p/∂n)_T of the paper's equation of state
/// (Sec. V, after Eq. c1), with the FULL density derivative including χ's (docs/theory.md §2):
/// v_th² = (T/m){1 + 2(1+ε)[2ηχ + η² dχ/dη]}.
pub fn v_th2(eta: f64, eps: f64, temperature: f64) -> f64 {
    temperature * (1.0 + 2.0 * (1.0 + eps) * (2.0 * eta * chi(eta) + eta * eta * dchi_deta(eta)))
}

/// γ0 = (1 − ε²)/(2d) (paper, after Eq. S8fitnumerator).
pub fn gamma0(eps: f64) -> f64 {
    (1.0 - eps * eps) / (2.0 * DIM)
}

/// Mean dissipation rate of the stationary state, Γ0 = 2 T0 ω_E γ0 = T0 ω_E (1 − ε²)/3
/// (paper, Sec. V with ν_coll = ω_E; docs/theory.md §0). Equals m ξ0² (driving balances dissipation).
pub fn dissipation_rate(eta: f64, eps: f64, t0: f64) -> f64 {
    2.0 * t0 * omega_e(eta, t0) * gamma0(eps)
}

/// Temperature relaxation rate 3Γ0/(2T0) = 3 γ0 ω_E = ω_E (1 − ε²)/2 (docs/theory.md §0): the rate at
/// which a homogeneous temperature fluctuation relaxes to T0.
pub fn temperature_relaxation_rate(eta: f64, eps: f64, t0: f64) -> f64 {
    3.0 * gamma0(eps) * omega_e(eta, t0)
}

/// Dilute elastic shear viscosity (first Sonine), η0 = (5/16) a⁻² √(mT/π) (docs/theory.md §0).
pub fn eta0_dilute(temperature: f64) -> f64 {
    5.0 / 16.0 * (temperature / PI).sqrt()
}

/// Dilute elastic heat conductivity (first Sonine), κ0 = (75/64) a⁻² √(T/(πm)) (docs/theory.md §0).
pub fn kappa0_dilute(temperature: f64) -> f64 {
    75.0 / 64.0 * (temperature / PI).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol * b.abs()
    }

    #[test]
    fn anchors_of_theory_md_section_0() {
        // (η, n, χ, dχ/dη, (n/χ)∂χ/∂n, ω_E) printed in docs/theory.md §0, six digits.
        let rows = [
            (0.05, 0.095493, 1.137192, 3.007957, 0.132254, 0.769910),
            (0.10, 0.190986, 1.303155, 3.657979, 0.280702, 1.764544),
            (0.20, 0.381972, 1.757812, 5.615234, 0.638889, 4.760350),
        ];
        for (eta, n, c, dc, nl, w) in rows {
            assert!(close(number_density(eta), n, 5e-6));
            assert!(close(chi(eta), c, 5e-7));
            assert!(close(dchi_deta(eta), dc, 5e-7));
            assert!(close(n_dlnchi_dn(eta), nl, 5e-6));
            assert!(close(omega_e(eta, 1.0), w, 5e-6));
            // ℓ = √(8/π)/ω_E, independent of T (both scale as √T).
            let l = (8.0 / PI).sqrt() / w;
            assert!(close(mean_free_path(eta, 1.0), l, 5e-6));
            assert!(close(mean_free_path(eta, 2.5), l, 5e-6));
        }
    }

    #[test]
    fn pressure_and_dissipation_anchors() {
        // (ε, η, p, Γ0) of docs/theory.md §0.
        let rows = [
            (0.8, 0.05, 0.115040, 0.092389),
            (0.9, 0.20, 0.892262, 0.301489),
        ];
        for (eps, eta, p, g0) in rows {
            assert!(close(pressure(eta, eps, 1.0), p, 5e-6));
            assert!(close(xi0_sq(eta, eps, 1.0), g0, 5e-6));
        }
        assert!(close(a2_hcs(0.8), -0.012577, 5e-5));
        assert!(close(a2_hcs(0.9), -0.014560, 5e-5));
        // CS identity Z = 1 + 4ηχ.
        for eta in [0.1, 0.3, 0.45] {
            assert!(close(
                z_carnahan_starling(eta),
                1.0 + 4.0 * eta * chi(eta),
                1e-14
            ));
        }
    }

    #[test]
    fn v_th2_and_relaxation_anchors() {
        // (ε, η, p, v_th², Γ0, 3Γ0/(2T0)) of docs/theory.md §0, six digits.
        let rows = [
            (0.8, 0.05, 0.115040, 1.436461, 0.092389, 0.138584),
            (0.8, 0.10, 0.280584, 2.069959, 0.211745, 0.317618),
            (0.8, 0.20, 0.865405, 4.339844, 0.571242, 0.856863),
            (0.9, 0.05, 0.116126, 1.460709, 0.048761, 0.073141),
            (0.9, 0.10, 0.285562, 2.129401, 0.111754, 0.167632),
            (0.9, 0.20, 0.892262, 4.525391, 0.301489, 0.452233),
        ];
        // Printed with 6 decimals: agree to half a unit of the last digit.
        let agrees = |x: f64, printed: f64| (x - printed).abs() <= 5.000_001e-7;
        for (eps, eta, p, v2, g0, rate) in rows {
            assert!(agrees(pressure(eta, eps, 1.0), p));
            assert!(agrees(v_th2(eta, eps, 1.0), v2));
            assert!(agrees(dissipation_rate(eta, eps, 1.0), g0));
            assert!(agrees(temperature_relaxation_rate(eta, eps, 1.0), rate));
            // Γ0 = m ξ0² and 3Γ0/(2T0) = 3γ0 ω_E.
            assert!(close(
                xi0_sq(eta, eps, 1.0),
                dissipation_rate(eta, eps, 1.0),
                1e-14
            ));
            let r = temperature_relaxation_rate(eta, eps, 1.0);
            assert!(close(1.5 * dissipation_rate(eta, eps, 1.0), r, 1e-14));
        }
    }

    #[test]
    fn v_th2_is_the_derivative_of_the_pressure() {
        // Central difference of p(n) at fixed T; relative truncation error ~ h² ≈ 1e-10.
        for (eta, eps) in [(0.05, 0.8), (0.2, 0.9), (0.4, 1.0)] {
            let h = 1e-5;
            let dp_deta = (pressure(eta + h, eps, 1.0) - pressure(eta - h, eps, 1.0)) / (2.0 * h);
            let dp_dn = dp_deta * PI / 6.0;
            assert!(close(v_th2(eta, eps, 1.0), dp_dn, 1e-8));
        }
    }

    #[test]
    fn dilute_references() {
        assert!(close(gamma0(0.8), 0.06, 1e-14));
        assert!(close(eta0_dilute(1.0), 0.176_309_2, 1e-6));
        assert!(close(kappa0_dilute(1.0), 0.661_159_7, 1e-6));
        // Both scale as √T.
        assert!(close(eta0_dilute(4.0), 2.0 * eta0_dilute(1.0), 1e-14));
    }
}
