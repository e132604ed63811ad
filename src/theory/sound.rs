//! Sound speeds and sound damping of the driven granular fluid (paper Sec. V, Eqs. c1, c2;
//! docs/theory.md §2).

use super::basics::{DIM, dissipation_rate, n_dlnchi_dn, number_density, pressure, v_th2};

/// Sound speed in the inelastic regime D_T q² ≪ 3Γ0/(2T0), paper Eq. (c1):
/// c² = v_th² − (2p0/(3 m n0)) [1 + (n0/χ)∂χ/∂n], with the full v_th² of
/// [`v_th2`]. Returns c (NaN if c² < 0, which does not happen for
/// η < 0.74).
pub fn c1(eta: f64, eps: f64, t0: f64) -> f64 {
    c1_squared(eta, eps, t0).sqrt()
}

fn c1_squared(eta: f64, eps: f64, t0: f64) -> f64 {
    let n0 = number_density(eta);
    v_th2(eta, eps, t0) - 2.0 * pressure(eta, eps, t0) / (3.0 * n0) * (1.0 + n_dlnchi_dn(eta))
}

/// Adiabatic sound speed of the regime D_T q² ≫ 3Γ0/(2T0), paper Eq. (c2):
/// c² = v_s² = v_th² + 2p0²/(d m T0 n0²).
pub fn c2(eta: f64, eps: f64, t0: f64) -> f64 {
    let n0 = number_density(eta);
    let p0 = pressure(eta, eps, t0);
    (v_th2(eta, eps, t0) + 2.0 * p0 * p0 / (DIM * t0 * n0 * n0)).sqrt()
}

/// Sound damping γ of the inelastic regime, ω_s = ±c1 q − iγ q² (paper, equation after Eq. c1):
/// 2γ = ν_l + (4 p0 T0/(3 Γ0 m n0)) ( [1 + (n0/χ)∂χ/∂n]/3 + p0/(d T0 n0) ).
///
/// Diverges as ε → 1 (Γ0 → 0): the expansion needs c q ≪ 3Γ0/(2T0). `nu_l` is the longitudinal
/// viscosity of whichever transport theory (or fit) is used.
pub fn sound_damping(eta: f64, eps: f64, t0: f64, nu_l: f64) -> f64 {
    let n0 = number_density(eta);
    let p0 = pressure(eta, eps, t0);
    let g0 = dissipation_rate(eta, eps, t0);
    let two_gamma = nu_l
        + 4.0 * p0 * t0 / (3.0 * g0 * n0) * ((1.0 + n_dlnchi_dn(eta)) / 3.0 + p0 / (DIM * t0 * n0));
    0.5 * two_gamma
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::theory::agrees;

    #[test]
    fn examples_of_theory_md_section_2() {
        // Printed with 4 decimals (≥ 4 significant digits): must agree to the printed digits.
        assert!(agrees(c1(0.05, 0.8, 1.0), 0.7260, 4));
        assert!(agrees(c2(0.05, 0.8, 1.0), 1.5505, 4));
        assert!(agrees(c1(0.2, 0.9, 1.0), 1.4047, 4));
        assert!(agrees(c2(0.2, 0.9, 1.0), 2.8571, 4));
        // The trap of docs/theory.md §2: with the full χ derivative c1 ≈ 1.37 at η = 0.2, ε = 0.8,
        // not ≈ 1.03.
        assert!((c1(0.2, 0.8, 1.0) - 1.37).abs() < 0.01);
    }

    #[test]
    fn speeds_scale_with_sqrt_temperature_and_order() {
        for (eta, eps) in [(0.05, 0.8), (0.1, 0.9), (0.2, 1.0)] {
            assert!((c2(eta, eps, 4.0) - 2.0 * c2(eta, eps, 1.0)).abs() < 1e-13);
            assert!((c1(eta, eps, 4.0) - 2.0 * c1(eta, eps, 1.0)).abs() < 1e-13);
            // c1 < v_th < c2.
            assert!(c1(eta, eps, 1.0) < v_th2(eta, eps, 1.0).sqrt());
            assert!(v_th2(eta, eps, 1.0).sqrt() < c2(eta, eps, 1.0));
        }
        // Elastic dilute limit: c2² → 5T/(3m) (ideal gas, γ = 5/3).
        assert!((c2(1e-9, 1.0, 1.0).powi(2) - 5.0 / 3.0).abs() < 1e-7);
    }
}
