//! Closed-form kinetic theory and hydrodynamics (`../shared/design/theory.md`).
//!
//! Pure functions, no I/O. Units m = a = T0 = 1 unless a temperature is passed explicitly.

pub mod basics;

pub use basics::*;
