//! Scalars measured on the fly during one phase: event counts, the collisional virial, energy
//! books, kinetic temperature and the Sonine coefficient a2.

use serde::{Deserialize, Serialize};

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

fn is_zero_u64(x: &u64) -> bool {
    *x == 0
}

/// Counters and integrals of one phase (reset at the start of each phase).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PhaseStats {
    /// Duration of the phase so far.
    pub duration: f64,
    /// Core collisions (contact at distance a).
    pub collisions: u64,
    /// Hull exits: the one dissipative event per contact episode (hull model).
    pub hull_exits: u64,
    /// Cell crossings.
    pub crossings: u64,
    /// Pair kicks of the driving.
    pub kicks: u64,
    /// With local pairing: Σ d² of the kicked pairs' separations (written only when non-zero).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub kick_d2_sum: f64,
    /// With local pairing: the largest separation of a kicked pair.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub kick_d_max: f64,
    /// With local pairing: kicked particles redrawn because no other particle was in their
    /// block of 3×3×3 cells.
    #[serde(default, skip_serializing_if = "is_zero_u64")]
    pub kick_redraws: u64,
    /// Hull exits executed at their core contact (merged, [`super::merge`]; included in
    /// `hull_exits`, not popped as events).
    #[serde(default, skip_serializing_if = "is_zero_u64")]
    pub merged_exits: u64,
    /// Merges refused because a candidate partner could reach a particle of the pair inside
    /// the window (or was inside a window of its own).
    #[serde(default, skip_serializing_if = "is_zero_u64")]
    pub merge_refused: u64,
    /// Merged exits undone because a kick or another particle's prediction could reach the
    /// pair inside its window (the exit then became an event of its own).
    #[serde(default, skip_serializing_if = "is_zero_u64")]
    pub windows_reopened: u64,
    /// Popped predictions found stale (partner changed since) and re-predicted.
    pub invalid: u64,
    /// Synchronisation points (rebasing, scalar samples).
    pub syncs: u64,
    /// Observer samples taken.
    pub samples: u64,
    /// Core hits of a pair that was already pending (recollisions inside the hull).
    pub pending_core_hits: u64,
    /// Core hits that found a particle's pending list full and were dissipated at contact.
    pub pending_overflow: u64,
    /// Collisions made elastic by the TC rule.
    pub tc_elastic: u64,
    /// Σ (g·n)² over core collisions: the precollisional normal velocity, whose collision
    /// average is 4T for uncorrelated Maxwellian pairs (m = 1).
    pub gn2_core: f64,
    /// Σ r_ij · Δp_i over all impulses (core and hull), for the virial pressure.
    pub virial: f64,
    /// Kinetic energy put in by kicks.
    pub e_kick: f64,
    /// Kinetic energy lost in dissipative events.
    pub e_lost: f64,
    /// ∫ E_kin dt over the phase.
    pub e_integral: f64,
    /// Kinetic energy at the start of the phase (exact sum).
    pub ekin_start: f64,
    /// Kinetic energy at the end of the phase (exact sum).
    pub ekin_end: f64,
    /// Σ a2 over synchronisation points.
    pub a2_sum: f64,
    /// Σ T over synchronisation points (for the sample variance of T).
    pub t_sum: f64,
    /// Σ T² over synchronisation points.
    pub t2_sum: f64,
    /// Number of synchronisation points averaged.
    pub scalar_samples: u64,
    /// Largest |component of the total momentum| seen at synchronisation and sample times.
    pub momentum_max_abs: f64,
    /// Largest |ΔE_kin − (E_kick − E_lost)| / E_kin seen at synchronisation points.
    pub books_max_rel: f64,
}

impl PhaseStats {
    /// Time-averaged kinetic temperature T = 2⟨E_kin⟩/(3N) (m = 1).
    pub fn temperature(&self, n: usize) -> f64 {
        2.0 * self.e_integral / (3.0 * n as f64 * self.duration)
    }

    /// Compressibility factor from the collisional virial, Z = 1 + Σ r·Δp/(3 N T t).
    pub fn z_pressure(&self, n: usize) -> f64 {
        1.0 + self.virial / (3.0 * n as f64 * self.temperature(n) * self.duration)
    }

    /// Collisions per particle per unit time, ω = 2 N_coll/(N t).
    pub fn collision_rate(&self, n: usize) -> f64 {
        2.0 * self.collisions as f64 / (n as f64 * self.duration)
    }

    /// ⟨(g·n)²⟩ over core collisions divided by its value 4T for uncorrelated Maxwellian pairs
    /// at the phase's mean temperature: 1 in equilibrium (molecular chaos at contact is exact
    /// for elastic hard spheres), below 1 when colliding pairs are correlated.
    pub fn gn2_ratio(&self, n: usize) -> f64 {
        self.gn2_core / (self.collisions as f64 * 4.0 * self.temperature(n))
    }

    /// Mean Sonine coefficient a2 = (3/5)⟨v⁴⟩/⟨v²⟩² − 1 over synchronisation points.
    pub fn a2(&self) -> f64 {
        if self.scalar_samples == 0 {
            f64::NAN
        } else {
            self.a2_sum / self.scalar_samples as f64
        }
    }

    /// Relative closure error of the energy books over the phase:
    /// |E_end − E_start − (E_kick − E_lost)| / E_start.
    pub fn energy_books_error(&self) -> f64 {
        ((self.ekin_end - self.ekin_start) - (self.e_kick - self.e_lost)).abs() / self.ekin_start
    }

    /// All events popped from the queue (collisions, hull exits other than merged ones,
    /// crossings, kicks, stale pops, syncs, samples).
    pub fn events(&self) -> u64 {
        self.collisions
            + (self.hull_exits - self.merged_exits)
            + self.crossings
            + self.kicks
            + self.invalid
            + self.syncs
            + self.samples
    }
}
