//! Transport coefficients of the granular fluid, one function per labelled theory of the paper's
//! Table DTnultable (docs/theory.md §3).
//!
//! Common definitions (paper Sec. VI): D_T = 2κ/(d n), ν_l = [2η_s(d−1)/d + ζ_b]/ρ with ρ = m n.
//! The three theories are NOT mutually consistent (different approximations, driven or undriven
//! gas); each reproduces the paper's row of that name. All coefficients scale as √T.

use super::basics::{DIM, a2_hcs, chi, eta0_dilute, kappa0_dilute, number_density};
use serde::Serialize;
use std::f64::consts::PI;

/// The labelled theories of the paper's Table DTnultable.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum TransportTheory {
    /// Brilliantov & Pöschel (BP book Eqs. 20.13, 20.30; ζ_b of Dufty Eq. 32), docs/theory.md §3a.
    Brilliantov,
    /// Dufty et al., Physica A 240, 212 (1997), Eqs. 29, 30, 32; docs/theory.md §3b.
    Dufty,
    /// Garzó et al., Physica A 376, 94 (2007), Eqs. B1, 2.2, 3.8, 2.3, 3.9; docs/theory.md §3c.
    Garzo,
}

impl TransportTheory {
    /// All theories in the order of the paper's table.
    pub const ALL: [TransportTheory; 3] = [Self::Brilliantov, Self::Dufty, Self::Garzo];

    /// Display name as in the paper ("Brilliantov et al.", …).
    pub fn name(self) -> &'static str {
        match self {
            Self::Brilliantov => "Brilliantov et al.",
            Self::Dufty => "Dufty et al.",
            Self::Garzo => "Garzó et al.",
        }
    }

    /// One-letter label used in table headers (B, D, G).
    pub fn short(self) -> &'static str {
        match self {
            Self::Brilliantov => "B",
            Self::Dufty => "D",
            Self::Garzo => "G",
        }
    }

    /// The coefficients of this theory at (η, ε, T).
    pub fn coefficients(self, eta: f64, eps: f64, temperature: f64) -> Transport {
        match self {
            Self::Brilliantov => brilliantov(eta, eps, temperature),
            Self::Dufty => dufty(eta, eps, temperature),
            Self::Garzo => garzo(eta, eps, temperature),
        }
    }
}

/// Transport coefficients of one theory at one state point (m = a = 1).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Transport {
    /// Shear viscosity η_s.
    pub eta_s: f64,
    /// Heat conductivity κ.
    pub kappa: f64,
    /// Bulk viscosity ζ_b.
    pub zeta_b: f64,
    /// Thermal diffusivity D_T = 2κ/(d n).
    pub d_t: f64,
    /// Longitudinal kinematic viscosity ν_l = [2η_s(d−1)/d + ζ_b]/(m n).
    pub nu_l: f64,
}

impl Transport {
    /// Completes η_s, κ, ζ_b with the paper's D_T and ν_l (Sec. VI).
    pub fn from_viscosities(eta: f64, eta_s: f64, kappa: f64, zeta_b: f64) -> Self {
        let n = number_density(eta);
        Transport {
            eta_s,
            kappa,
            zeta_b,
            d_t: 2.0 * kappa / (DIM * n),
            nu_l: (2.0 * eta_s * (DIM - 1.0) / DIM + zeta_b) / n,
        }
    }
}

/// Enskog bulk viscosity (Dufty et al. Eq. 32):
/// ζ_b = (2/9)(1+ε) n² a⁴ χ √(π m T) = η0 · 128/(5π) η² χ (1+ε).
pub fn zeta_b_enskog(eta: f64, eps: f64, temperature: f64) -> f64 {
    eta0_dilute(temperature) * kappa_b_star(eta, eps)
}

/// κ_b* = 128/(5π) η² χ (1+ε), the bulk viscosity in units of η0 (docs/theory.md §3b).
fn kappa_b_star(eta: f64, eps: f64) -> f64 {
    128.0 / (5.0 * PI) * eta * eta * chi(eta) * (1.0 + eps)
}

/// "Brilliantov et al." (docs/theory.md §3a): first Sonine, a2 = 0, heated dilute gas, density only
/// through 1/χ; ζ_b from Dufty Eq. 32:
/// η_s = 5√(mT/π) / [4(1+ε)(3−ε) χ a²], κ = 75√(T/(πm)) / [2(1+ε)(49−33ε) χ a²].
pub fn brilliantov(eta: f64, eps: f64, temperature: f64) -> Transport {
    let c = chi(eta);
    let root = (temperature / PI).sqrt();
    let eta_s = 5.0 * root / (4.0 * (1.0 + eps) * (3.0 - eps) * c);
    let kappa = 75.0 * root / (2.0 * (1.0 + eps) * (49.0 - 33.0 * eps) * c);
    Transport::from_viscosities(eta, eta_s, kappa, zeta_b_enskog(eta, eps, temperature))
}

/// "Dufty et al." (docs/theory.md §3b): kinetic-model Enskog structure for the undriven gas. With
/// ζ* = (5/12) χ (1−ε²) and κ_b* = 128/(5π) η² χ (1+ε):
/// - η_s/η0 = [1 − (2/5)(1+ε)(1−3ε) η χ][1 + (4/5) η χ (1+ε)]/(χ − ζ*/2) + (3/5) κ_b*
/// - κ/κ0 = (2/3)[1 + (3/5) η χ (1+ε)²(2ε−1)][1 + (6/5) η χ (1+ε)]/(χ − 2ζ*)
///   + 256/(25π) η² χ (1+ε)
/// - ζ_b = η0 κ_b*
pub fn dufty(eta: f64, eps: f64, temperature: f64) -> Transport {
    let c = chi(eta);
    let zeta_star = 5.0 / 12.0 * c * (1.0 - eps * eps);
    let kb = kappa_b_star(eta, eps);
    let eta_ratio = (1.0 - 0.4 * (1.0 + eps) * (1.0 - 3.0 * eps) * eta * c)
        * (1.0 + 0.8 * eta * c * (1.0 + eps))
        / (c - 0.5 * zeta_star)
        + 0.6 * kb;
    let kappa_ratio = 2.0 / 3.0
        * (1.0 + 0.6 * eta * c * (1.0 + eps).powi(2) * (2.0 * eps - 1.0))
        * (1.0 + 1.2 * eta * c * (1.0 + eps))
        / (c - 2.0 * zeta_star)
        + 256.0 / (25.0 * PI) * eta * eta * c * (1.0 + eps);
    Transport::from_viscosities(
        eta,
        eta0_dilute(temperature) * eta_ratio,
        kappa0_dilute(temperature) * kappa_ratio,
        eta0_dilute(temperature) * kb,
    )
}

/// "Garzó et al." (docs/theory.md §3c): dilute modified-Sonine results for the undriven gas with
/// a2 = a2_HCS; η_s and κ carry no χ, only ζ_b depends on density:
/// - ζ* = (5/12)(1−ε²)(1 + 3a2/16)
/// - ν_η* = (3−ε)(1+ε)/4 · (1 + 7a2/16), η_s/η0 = 1/(ν_η* − ζ*/2)
/// - ν_κ* = (1+ε)/3 · [1 + (33/16)(1−ε) + (947 − 579ε) a2/256], κ/κ0 = (2/3)(1 + 2a2)/(ν_κ* − 2ζ*)
/// - ζ_b = η0 · 128/(5π) η² χ (1+ε)(1 − a2/16)
pub fn garzo(eta: f64, eps: f64, temperature: f64) -> Transport {
    let a2 = a2_hcs(eps);
    let zeta_star = 5.0 / 12.0 * (1.0 - eps * eps) * (1.0 + 3.0 * a2 / 16.0);
    let nu_eta = (3.0 - eps) * (1.0 + eps) / 4.0 * (1.0 + 7.0 * a2 / 16.0);
    let nu_kappa =
        (1.0 + eps) / 3.0 * (1.0 + 33.0 / 16.0 * (1.0 - eps) + (947.0 - 579.0 * eps) * a2 / 256.0);
    let eta0 = eta0_dilute(temperature);
    Transport::from_viscosities(
        eta,
        eta0 / (nu_eta - 0.5 * zeta_star),
        kappa0_dilute(temperature) * 2.0 / 3.0 * (1.0 + 2.0 * a2) / (nu_kappa - 2.0 * zeta_star),
        eta0 * kappa_b_star(eta, eps) * (1.0 - a2 / 16.0),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::theory::agrees;

    #[test]
    fn table_of_theory_md_section_3d() {
        // All 36 values (η, ε, D_T and ν_l of B, D, G), printed with 4 decimals (≥ 4 significant
        // digits): each must agree to its printed digits.
        let rows = [
            (0.05, 0.8, [3.1929, 2.2636, 4.7052, 2.8156, 5.6181, 2.7831]),
            (0.05, 0.9, [3.5420, 2.2514, 4.0709, 2.7750, 5.0575, 2.6681]),
            (0.10, 0.8, [1.3931, 1.1305, 2.6664, 1.6897, 2.8091, 1.5296]),
            (0.10, 0.9, [1.5455, 1.1332, 2.4167, 1.7119, 2.5288, 1.4798]),
            (0.20, 0.8, [0.5164, 0.8297, 2.0271, 1.6290, 1.4045, 1.1529]),
            (0.20, 0.9, [0.5729, 0.8535, 2.0099, 1.7179, 1.2644, 1.1496]),
        ];
        for (eta, eps, v) in rows {
            for (k, theory) in TransportTheory::ALL.into_iter().enumerate() {
                let t = theory.coefficients(eta, eps, 1.0);
                let what = format!("{} eta={eta} eps={eps}", theory.name());
                assert!(agrees(t.d_t, v[2 * k], 4), "D_T {what}: {}", t.d_t);
                assert!(agrees(t.nu_l, v[2 * k + 1], 4), "nu_l {what}: {}", t.nu_l);
            }
        }
    }

    #[test]
    fn bulk_viscosity_two_forms_agree() {
        // (2/9)(1+ε) n² χ √(π m T) = η0 · 128/(5π) η² χ (1+ε).
        for (eta, eps, t) in [(0.1, 0.8, 1.0), (0.3, 0.95, 2.0)] {
            let n = number_density(eta);
            let direct = 2.0 / 9.0 * (1.0 + eps) * n * n * chi(eta) * (PI * t).sqrt();
            assert!((zeta_b_enskog(eta, eps, t) - direct).abs() < 1e-14 * direct);
        }
    }

    #[test]
    fn elastic_dilute_limits() {
        // At ε = 1, η → 0 the Brilliantov and Garzó (a2_HCS(1) = 0) η_s, κ are the dilute
        // first-Sonine η0, κ0. Dufty's kinetic (BGK-like) model has η_s → η0 but Prandtl number 1,
        // κ → (5/2) η0 = (2/3) κ0 instead of the Eucken value (15/4) η0 = κ0.
        let eta = 1e-10;
        for (theory, kappa_ratio) in [
            (TransportTheory::Brilliantov, 1.0),
            (TransportTheory::Dufty, 2.0 / 3.0),
            (TransportTheory::Garzo, 1.0),
        ] {
            let t = theory.coefficients(eta, 1.0, 1.0);
            let what = theory.name();
            assert!((t.eta_s / eta0_dilute(1.0) - 1.0).abs() < 1e-8, "{what}");
            assert!(
                (t.kappa / kappa0_dilute(1.0) - kappa_ratio).abs() < 1e-8,
                "{what}"
            );
        }
        // √T scaling.
        let a = dufty(0.2, 0.9, 1.0);
        let b = dufty(0.2, 0.9, 4.0);
        assert!((b.nu_l - 2.0 * a.nu_l).abs() < 1e-13 && (b.d_t - 2.0 * a.d_t).abs() < 1e-13);
    }
}
