//! Basics of the dense hard-sphere gas: density, Carnahan–Starling contact value, the paper's
//! equation of state, the Enskog collision frequency and the driving strength (theory.md §0, §6).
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
    number_density(eta) * temperature * (1.0 + 2.0 * (1.0 + eps) * eta * chi(eta))
}

/// Enskog collision frequency per particle, ω_E = 4π χ n a² √(T/(π m)) (paper, Sec. V).
pub fn omega_e(eta: f64, temperature: f64) -> f64 {
    4.0 * PI * chi(eta) * number_density(eta) * (temperature / PI).sqrt()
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
/// t0 = 6/[(1 − ε²) ω_E(T0) (1 + 3 a2_HCS/16)] (theory.md §6).
pub fn haff_t0(eta: f64, eps: f64, t0_temperature: f64) -> f64 {
    6.0 / ((1.0 - eps * eps) * omega_e(eta, t0_temperature) * (1.0 + 3.0 * a2_hcs(eps) / 16.0))
}

/// Haff's law T(t) = T0/(1 + t/t0)².
pub fn haff_temperature(eta: f64, eps: f64, t0_temperature: f64, t: f64) -> f64 {
    let t0 = haff_t0(eta, eps, t0_temperature);
    t0_temperature / (1.0 + t / t0).powi(2)
}

/// Elastic Enskog self-diffusion coefficient D_E = 3/(8 n a² χ) √(T/(π m)) (theory.md §4).
pub fn d_enskog(eta: f64, temperature: f64) -> f64 {
    3.0 / (8.0 * number_density(eta) * chi(eta)) * (temperature / PI).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol * b.abs()
    }

    #[test]
    fn anchors_of_theory_md_section_0() {
        // (η, n, χ, dχ/dη, (n/χ)∂χ/∂n, ω_E) printed in theory.md §0, six digits.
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
        }
    }

    #[test]
    fn pressure_and_dissipation_anchors() {
        // (ε, η, p, Γ0) of theory.md §0.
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
}
