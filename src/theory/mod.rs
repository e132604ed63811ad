//! Closed-form kinetic theory and hydrodynamics (`docs/theory.md`).
//!
//! Pure functions, no I/O (the `granfluid theory` command prints them). Units m = a = T0 = 1 and
//! d = 3; where a temperature matters it is passed explicitly.
//!
//! | module | content | theory.md |
//! |---|---|---|
//! | [`basics`] | n, χ, EOS, v_th², ω_E, Γ0, ξ0², γ0, η0, κ0, Haff | §0, §2, §6 |
//! | [`crossover`] | crossover wave number q_c (Eq. eq:qc) | §1 |
//! | [`sound`] | sound speeds c1 (Eq. c1), c2 (Eq. c2), sound damping γ | §2 |
//! | [`transport`] | η_s, κ, ζ_b, D_T, ν_l of the three labelled theories | §3 |
//! | [`enskog`] | elastic Enskog η_s, ζ, λ and the Yeh–Hummer correction of D | §6 |
//! | [`diffusion`] | self-diffusion: Enskog elastic, Enskog driven, Garzó | §4 |
//! | [`structure`] | Percus–Yevick static structure factor | §6 |
//! | [`hydro`] | fluctuating hydrodynamics: S(q,ω), C_l(q,ω), poles, C_l(q,0) | §5 |
//! | [`transverse`] | transverse current C_T(q,0), C_T(q,t) for global and local pairs | — (derived in the module) |
//! | [`tails`] | mode coupling: the tail of ψ(t), the growth of D(t), the finite-box D(L, t) | — (derived in the module) |
//!
//! Each labelled theory is its own function; they are not mutually consistent (docs/theory.md, preamble).

pub mod basics;
pub mod crossover;
pub mod diffusion;
pub mod enskog;
pub mod hydro;
pub mod sound;
pub mod state;
pub mod structure;
pub mod tails;
pub mod transport;
pub mod transverse;

pub use basics::*;
pub use crossover::q_c;
pub use diffusion::{d_enskog_driven, d_enskog_elastic, d_garzo};
pub use hydro::{HydroModel, Modes};
pub use sound::{c1, c2, sound_damping};
pub use structure::s_percus_yevick;
pub use transport::{Transport, TransportTheory};

use thiserror::Error;

/// Invalid input to a theory function: every message names the parameter, its value and the
/// allowed range.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum TheoryError {
    /// A parameter lies outside the range where the theory is defined.
    #[error("invalid {name} = {value}: allowed range is {range}")]
    OutOfRange {
        /// Parameter name as the user gives it (e.g. `eta`).
        name: &'static str,
        /// The offending value, formatted.
        value: String,
        /// The allowed range in words.
        range: String,
    },
}

use crate::limits;

/// Checks η, ε and T0 against the validation table ([`crate::limits`]): η ∈ (0, 0.74),
/// ε ∈ [0, 1], T0 > 0, all finite.
pub fn validate_state(eta: f64, eps: f64, t0: f64) -> Result<(), TheoryError> {
    let err = |name, value: f64, range| TheoryError::OutOfRange {
        name,
        value: format!("{value}"),
        range,
    };
    limits::ETA_THEORY.check(eta, err)?;
    limits::EPS.check(eps, err)?;
    limits::T0.check(t0, err)?;
    Ok(())
}

/// For the tests of the closed forms against printed tables: true if `x` rounds to `printed`
/// at `decimals` decimals, |x − printed| ≤ half a unit of the last printed digit.
#[cfg(test)]
pub(crate) fn agrees(x: f64, printed: f64, decimals: i32) -> bool {
    (x - printed).abs() <= 0.5 * 10f64.powi(-decimals) * (1.0 + 1e-9)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn validation_names_option_value_and_range() {
        assert!(validate_state(0.2, 0.9, 1.0).is_ok());
        assert!(validate_state(0.2, 0.0, 1.0).is_ok());
        assert!(validate_state(0.2, 1.0, 1.0).is_ok());
        let e = validate_state(0.8, 0.9, 1.0).unwrap_err().to_string();
        assert_eq!(e, "invalid eta = 0.8: allowed range is 0 < eta < 0.74");
        let e = validate_state(0.1, 1.5, 1.0).unwrap_err().to_string();
        assert_eq!(e, "invalid eps = 1.5: allowed range is 0 ≤ eps ≤ 1");
        assert!(validate_state(f64::NAN, 0.9, 1.0).is_err());
        assert!(validate_state(0.0, 0.9, 1.0).is_err());
        assert!(validate_state(0.1, f64::NAN, 1.0).is_err());
        assert!(validate_state(0.1, 0.9, -1.0).is_err());
    }
}
