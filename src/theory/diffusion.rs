//! Self-diffusion coefficient D of a tagged sphere (docs/theory.md §4; the paper's Fig. Dofeta, for
//! which the paper prints no numbers). m = a = 1.
//!
//! Three predictions, as labelled in the paper's figure:
//! - [`d_enskog_elastic`]: Enskog, elastic, D_E = 3/(8 n a² χ) √(T/(πm)) = 3T/(2 m ω_E).
//! - [`d_enskog_driven`]: Enskog for the driven inelastic gas at leading order,
//!   D = 3T/[(1+ε) m ω_E] = D_E · 2/(1+ε). This is the project's reading of "Eq. (5) of
//!   Fiege et al."; the cited equation itself was not available.
//! - [`d_garzo`]: Garzó (modified Sonine with the HCS a2, Enskog-extended by 1/χ),
//!   D = D0 · 4/[(1+ε)² χ (1 + 3a2/16)], D0 = 3/(8 n a²) √(T/(πm)). The exact form of the cited
//!   Eq. (2.10) could not be read; this is a reconstruction ([`GARZO_D_NOTE`]). Treat its
//!   deviation from the Enskog forms as uncertain at the level of the a2 correction (≲ 0.3 % for
//!   0.8 ≤ ε ≤ 0.9) and of the 4/(1+ε)² vs 2/(1+ε) structure, which differ by the factor
//!   2/(1+ε): 5 % at ε = 0.9, 11 % at ε = 0.8.

use super::basics::{a2_hcs, chi, d_enskog, number_density, omega_e};
use std::f64::consts::PI;

/// Caveat attached to [`d_garzo`] wherever it is printed.
pub const GARZO_D_NOTE: &str = "Garzó D: reconstructed form D0·4/[(1+ε)²χ(1+3a2/16)]; the cited \
Eq. (2.10) could not be read, treat as uncertain (docs/theory.md §4)";

/// Caveat attached to [`d_enskog_driven`] wherever it is printed.
pub const ENSKOG_DRIVEN_NOTE: &str = "Enskog driven D = D_E·2/(1+ε): the project's reading of \
Eq. (5) of Fiege et al. (docs/theory.md §4)";

/// Elastic Enskog self-diffusion D_E = 3/(8 n a² χ) √(T/(πm)) (docs/theory.md §4; same as
/// [`d_enskog`]).
pub fn d_enskog_elastic(eta: f64, temperature: f64) -> f64 {
    d_enskog(eta, temperature)
}

/// Enskog self-diffusion of the driven inelastic gas at leading order, D = 3T/[(1+ε) m ω_E]
/// = D_E · 2/(1+ε) (docs/theory.md §4, see [`ENSKOG_DRIVEN_NOTE`]).
pub fn d_enskog_driven(eta: f64, eps: f64, temperature: f64) -> f64 {
    3.0 * temperature / ((1.0 + eps) * omega_e(eta, temperature))
}

/// Garzó's self-diffusion, D = D0 · 4/[(1+ε)² χ (1 + 3 a2_HCS/16)] with the dilute
/// D0 = 3/(8 n a²) √(T/(πm)) (docs/theory.md §4). Uncertain form: see [`GARZO_D_NOTE`].
pub fn d_garzo(eta: f64, eps: f64, temperature: f64) -> f64 {
    let d0 = 3.0 / (8.0 * number_density(eta)) * (temperature / PI).sqrt();
    d0 * 4.0 / ((1.0 + eps).powi(2) * chi(eta) * (1.0 + 3.0 * a2_hcs(eps) / 16.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn enskog_forms_agree_and_elastic_limits() {
        for eta in [0.05, 0.1, 0.2, 0.4] {
            let de = d_enskog_elastic(eta, 1.0);
            // D_E = 3T/(2 m ω_E): two forms of the same expression.
            assert!((de - 1.5 / omega_e(eta, 1.0)).abs() < 1e-14 * de);
            // All three coincide at ε = 1 (a2_HCS(1) = 0).
            assert!((d_enskog_driven(eta, 1.0, 1.0) - de).abs() < 1e-14 * de);
            assert!((d_garzo(eta, 1.0, 1.0) - de).abs() < 1e-14 * de);
            // Driven: factor 2/(1+ε).
            assert!((d_enskog_driven(eta, 0.8, 1.0) - de / 0.9).abs() < 1e-14 * de);
        }
        // √T scaling.
        assert!((d_garzo(0.1, 0.9, 4.0) - 2.0 * d_garzo(0.1, 0.9, 1.0)).abs() < 1e-14);
        // The documented size of the a2 correction, |3a2/16| ≤ 0.3 % for ε in [0.8, 0.9].
        for eps in [0.8, 0.9] {
            assert!((3.0 * a2_hcs(eps) / 16.0).abs() < 3e-3);
        }
    }
}
