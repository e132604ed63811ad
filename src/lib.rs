//! # granfluid
//!
//! Event-driven molecular dynamics (EDMD) of driven inelastic hard spheres and the hydrodynamic
//! correlation functions of their steady state, after Vollmayr-Lee, Aspelmeier & Zippelius,
//! *Hydrodynamic correlation functions of a driven granular fluid in steady state* ("the paper").
//!
//! ## Units
//! Mass m = 1, diameter a = 1, and the target temperature T = 1 (k_B = 1), so time is measured in
//! a·√(m/T). Every quantity in the library is in these units.
//!
//! ## Glossary (names used in the code, as in the paper)
//! | name | symbol | meaning |
//! |---|---|---|
//! | `eta` | η | volume fraction, η = Nπa³/(6V) |
//! | `eps` | ε | coefficient of normal restitution, (g·n)' = −ε (g·n) |
//! | `delta` | δ | relative width of the virtual hull: dissipation at (1+δ)a |
//! | `xi0_sq` | ξ0² | driving strength: ⟨ξ_i^α(t) ξ_j^β(t')⟩ = ξ0²(δ_ij − δ_j,p(i)) δ_αβ δ(t−t') |
//! | `f_dr` | f_Dr | kick rate per particle |
//! | `v_dr` | v_Dr | per-component standard deviation of one kick, v_Dr² f_Dr = ξ0² |
//! | `omega_e` | ω_E | Enskog collision frequency per particle, 4πχna²√(T/(πm)) |
//! | `chi` | χ | Carnahan–Starling pair correlation at contact, (1−η/2)/(1−η)³ |
//! | `z_pressure` | Z | compressibility factor p/(nT) from the collisional virial |
//! | `a2` | a2 | Sonine coefficient, (3/5)⟨v⁴⟩/⟨v²⟩² − 1 |
//! | `t_eq`, `t_relax`, `t_run` | | durations of elastic equilibration, relaxation, production |
//! | `ct`, `C_T0` | C_T(q,t), C_T(q,0) | transverse current correlation per component, ⟨j_T(q,t)·j_T*(q,0)⟩/N |
//! | `nu`, `nu_T` | ν, ν(q) | kinematic shear viscosity η_s/(mn), and its value from the decay of C_T(q,t) |
//! | `vacf`, `psi` | ψ(t) | velocity autocorrelation ⟨v(t)·v(0)⟩/3; D_GK = ∫ψ dt |
//! | `psi_alpha`, `psi_A` | α, A | the tail ψ ≈ A t^{−α} |
//! | `pairing` | p(i) | global: partners fixed at random over the box (the paper's); local: the nearest neighbour at the kick |
//!
//! ## Layers
//! - [`analysis`]: estimators with covariance and jackknife errors (D, τ, ω_max, c, D_T, ν_l).
//! - [`campaign`]: ensembles of runs, the results folder, reduction and tables.
//! - [`limits`]: the allowed range of every input, written once.
//! - [`render`]: every Markdown table and text rendering of theory values.
//! - [`schema`]: the row types of the tables written and read back (one definition each).
//! - [`sim`]: the EDMD engine (no I/O, no threads, no allocation in the event loop).
//! - [`theory`]: closed forms of kinetic theory and hydrodynamics.
//! - [`observe`]: correlation functions on the fly (MSD, F_incoh, F(q,t), C_l(q,t), S(q), spectra)
//!   and their tidy tables.

// Index loops over the three Cartesian components read like the formulas they implement.
#![allow(clippy::needless_range_loop)]
#![warn(missing_docs)]

pub mod analysis;
pub mod campaign;
pub mod extxyz;
pub mod limits;
pub mod observe;
pub mod paper;
pub mod provenance;
pub mod render;
pub mod schema;
pub mod sim;
pub mod theory;
