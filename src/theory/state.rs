//! Every closed-form prediction at one state point (η, ε) with T0 = 1, and the paper's grid of
//! state points: what `granfluid theory` prints and what the tables and the report compare with.

use super::basics::{
    a2_hcs, chi, dchi_deta, dissipation_rate, gamma0, n_dlnchi_dn, number_density, omega_e,
    pressure, temperature_relaxation_rate, v_th2, xi0_sq,
};
use super::diffusion::{
    ENSKOG_DRIVEN_NOTE, GARZO_D_NOTE, d_enskog_driven, d_enskog_elastic, d_garzo,
};
use super::enskog::{EnskogElastic, enskog_elastic};
use super::sound::{c1, c2, sound_damping};
use super::transport::TransportTheory;
use super::{TheoryError, q_c, validate_state};
use serde::Serialize;

/// The paper's grid of volume fractions.
pub const PAPER_ETAS: [f64; 3] = [0.05, 0.1, 0.2];
/// The paper's grid of restitution coefficients.
pub const PAPER_EPSS: [f64; 2] = [0.8, 0.9];

/// One labelled transport theory at a state point, with the sound damping γ it implies.
#[derive(Debug, Clone, Serialize)]
pub struct TransportRow {
    /// Name as in the paper ("Brilliantov et al.", …).
    pub theory: &'static str,
    /// Shear viscosity η_s.
    pub eta_s: f64,
    /// Heat conductivity κ.
    pub kappa: f64,
    /// Bulk viscosity ζ_b.
    pub zeta_b: f64,
    /// Thermal diffusivity D_T.
    pub d_t: f64,
    /// Longitudinal viscosity ν_l.
    pub nu_l: f64,
    /// Sound damping γ of ω_s = ±c1 q − iγq² with this ν_l (null at ε = 1, where it diverges).
    pub sound_damping: Option<f64>,
}

/// Self-diffusion predictions (docs/theory.md §4) with their caveats.
#[derive(Debug, Clone, Serialize)]
pub struct DiffusionRow {
    /// Elastic Enskog D_E.
    pub enskog_elastic: f64,
    /// Driven Enskog D_E·2/(1+ε).
    pub enskog_driven: f64,
    /// Garzó (reconstructed form).
    pub garzo: f64,
    /// Caveats on the cited forms.
    pub notes: [&'static str; 2],
}

/// Every closed-form quantity at one state point (m = a = T0 = 1).
#[derive(Debug, Clone, Serialize)]
pub struct StatePoint {
    /// Volume fraction η.
    pub eta: f64,
    /// Restitution coefficient ε.
    pub eps: f64,
    /// Temperature T0.
    pub t0: f64,
    /// Number density n.
    pub n: f64,
    /// Carnahan–Starling χ.
    pub chi: f64,
    /// dχ/dη.
    pub dchi_deta: f64,
    /// (n/χ)∂χ/∂n.
    pub n_dlnchi_dn: f64,
    /// Pressure p = nT[1 + 2(1+ε)ηχ].
    pub p: f64,
    /// v_th² = (1/m)(∂p/∂n)_T.
    pub v_th2: f64,
    /// Enskog collision frequency ω_E.
    pub omega_e: f64,
    /// Dissipation rate Γ0.
    pub dissipation_rate: f64,
    /// Temperature relaxation rate 3Γ0/(2T0).
    pub temperature_relaxation_rate: f64,
    /// Driving strength ξ0².
    pub xi0_sq: f64,
    /// γ0 = (1−ε²)/(2d).
    pub gamma0: f64,
    /// Sonine a2 of the homogeneous cooling state (used by Garzó).
    pub a2_hcs: f64,
    /// Crossover wave number q_c (Eq. eq:qc).
    pub q_c: f64,
    /// Sound speed of Eq. (c1).
    pub c1: f64,
    /// Sound speed of Eq. (c2).
    pub c2: f64,
    /// The three labelled transport theories.
    pub transport: Vec<TransportRow>,
    /// Self-diffusion predictions.
    pub self_diffusion: DiffusionRow,
    /// Elastic Enskog references (ε = 1) at this η.
    pub enskog_elastic: EnskogElastic,
}

impl StatePoint {
    /// Evaluates everything at (η, ε) with T0 = 1, after validating the input.
    pub fn new(eta: f64, eps: f64) -> Result<Self, TheoryError> {
        let t0 = 1.0;
        validate_state(eta, eps, t0)?;
        let transport = TransportTheory::ALL
            .into_iter()
            .map(|theory| {
                let t = theory.coefficients(eta, eps, t0);
                TransportRow {
                    theory: theory.name(),
                    eta_s: t.eta_s,
                    kappa: t.kappa,
                    zeta_b: t.zeta_b,
                    d_t: t.d_t,
                    nu_l: t.nu_l,
                    sound_damping: (eps < 1.0).then(|| sound_damping(eta, eps, t0, t.nu_l)),
                }
            })
            .collect();
        Ok(StatePoint {
            eta,
            eps,
            t0,
            n: number_density(eta),
            chi: chi(eta),
            dchi_deta: dchi_deta(eta),
            n_dlnchi_dn: n_dlnchi_dn(eta),
            p: pressure(eta, eps, t0),
            v_th2: v_th2(eta, eps, t0),
            omega_e: omega_e(eta, t0),
            dissipation_rate: dissipation_rate(eta, eps, t0),
            temperature_relaxation_rate: temperature_relaxation_rate(eta, eps, t0),
            xi0_sq: xi0_sq(eta, eps, t0),
            gamma0: gamma0(eps),
            a2_hcs: a2_hcs(eps),
            q_c: q_c(eta, eps),
            c1: c1(eta, eps, t0),
            c2: c2(eta, eps, t0),
            transport,
            self_diffusion: DiffusionRow {
                enskog_elastic: d_enskog_elastic(eta, t0),
                enskog_driven: d_enskog_driven(eta, eps, t0),
                garzo: d_garzo(eta, eps, t0),
                notes: [ENSKOG_DRIVEN_NOTE, GARZO_D_NOTE],
            },
            enskog_elastic: enskog_elastic(eta, t0),
        })
    }
}

/// The paper's grid, η-major (η = 0.05, 0.1, 0.2; ε = 0.8, 0.9).
pub fn paper_grid() -> Result<Vec<StatePoint>, TheoryError> {
    let mut points = Vec::new();
    for eta in PAPER_ETAS {
        for eps in PAPER_EPSS {
            points.push(StatePoint::new(eta, eps)?);
        }
    }
    Ok(points)
}
