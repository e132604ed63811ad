//! Elastic hard-sphere references of Enskog theory (first Sonine) and the finite-size correction of
//! the self-diffusion coefficient (docs/theory.md §6). Used by the tests of the engine at ε = 1.

use super::basics::{chi, eta0_dilute, kappa0_dilute};
use serde::Serialize;
use std::f64::consts::PI;

/// Elastic Enskog transport coefficients (first Sonine), m = a = 1.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct EnskogElastic {
    /// Shear viscosity η_s = η0 [(1 + (2/5) bρ χ)²/χ + (48/(25π)) (bρ)² χ].
    pub eta_s: f64,
    /// Bulk viscosity ζ_bulk = η0 (16/(5π)) (bρ)² χ.
    pub zeta_bulk: f64,
    /// Heat conductivity λ = κ0 [(1 + (3/5) bρ χ)²/χ + (32/(25π)) (bρ)² χ].
    pub lambda: f64,
}

/// Elastic Enskog η_s, ζ_bulk, λ at volume fraction η and temperature T, with bρ = 4η
/// (docs/theory.md §6; Chapman & Cowling, first approximation).
pub fn enskog_elastic(eta: f64, temperature: f64) -> EnskogElastic {
    let c = chi(eta);
    let b_rho = 4.0 * eta;
    let eta0 = eta0_dilute(temperature);
    EnskogElastic {
        eta_s: eta0
            * ((1.0 + 0.4 * b_rho * c).powi(2) / c + 48.0 / (25.0 * PI) * b_rho * b_rho * c),
        zeta_bulk: eta0 * 16.0 / (5.0 * PI) * b_rho * b_rho * c,
        lambda: kappa0_dilute(temperature)
            * ((1.0 + 0.6 * b_rho * c).powi(2) / c + 32.0 / (25.0 * PI) * b_rho * b_rho * c),
    }
}

/// Yeh–Hummer constant ξ_EW of the cubic periodic lattice (Yeh & Hummer 2004).
pub const YEH_HUMMER_XI: f64 = 2.837297;

/// Finite-size correction of the self-diffusion coefficient in a cubic periodic box of side L
/// (Yeh & Hummer 2004): ΔD = ξ_EW T/(6π η_s L), so that D_∞ = D_N + ΔD.
pub fn yeh_hummer_correction(temperature: f64, eta_s: f64, box_length: f64) -> f64 {
    YEH_HUMMER_XI * temperature / (6.0 * PI * eta_s * box_length)
}

/// Infinite-system self-diffusion from the value D_N measured in a box of side L (Yeh–Hummer).
pub fn d_infinite(d_n: f64, temperature: f64, eta_s: f64, box_length: f64) -> f64 {
    d_n + yeh_hummer_correction(temperature, eta_s, box_length)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::theory::transport::dufty;

    #[test]
    fn chapman_cowling_forms() {
        // Expanded classic forms with y = bρχ (Chapman & Cowling, first approximation):
        // η_s/η0 = 1/χ + (4/5) bρ + (4/25)(1 + 12/π) bρ y,
        // λ/κ0  = 1/χ + (6/5) bρ + (9/25)(1 + 32/(9π)) bρ y, ζ/η0 = (16/(5π)) bρ y.
        for eta in [0.05, 0.2, 0.4] {
            let e = enskog_elastic(eta, 1.0);
            let c = chi(eta);
            let b = 4.0 * eta;
            let y = b * c;
            let eta_s = eta0_dilute(1.0) * (1.0 / c + 0.8 * b + 0.16 * (1.0 + 12.0 / PI) * b * y);
            let lambda =
                kappa0_dilute(1.0) * (1.0 / c + 1.2 * b + 0.36 * (1.0 + 32.0 / (9.0 * PI)) * b * y);
            assert!((e.eta_s - eta_s).abs() < 1e-14 * eta_s);
            assert!((e.lambda - lambda).abs() < 1e-14 * lambda);
            // The Enskog bulk viscosity of Dufty Eq. 32 at ε = 1 is the same quantity.
            let z = dufty(eta, 1.0, 1.0).zeta_b;
            assert!((e.zeta_bulk - z).abs() < 1e-14 * z);
        }
        // Dilute limit: η0, κ0.
        let e = enskog_elastic(1e-12, 1.0);
        assert!((e.eta_s / eta0_dilute(1.0) - 1.0).abs() < 1e-10);
        assert!((e.lambda / kappa0_dilute(1.0) - 1.0).abs() < 1e-10);
    }

    #[test]
    fn yeh_hummer() {
        // ΔD = 2.837297/(6π · 1 · 10) = 0.01505233 for T = η_s = 1, L = 10.
        let dd = yeh_hummer_correction(1.0, 1.0, 10.0);
        assert!((dd - 0.015_052_33).abs() < 1e-8);
        assert!((d_infinite(0.1, 1.0, 1.0, 10.0) - 0.1 - dd).abs() < 1e-15);
    }
}
