//! Collision rules: what happens at a core contact and at a hull exit (paper, Sec. II, the
//! equations for v₁′, v₂′; methods.md §1(a)).
//!
//! As in DynamO, the *interaction* ([`Rules`]) owns the parameters (ε, the rule, δ, t_c) and
//! decides which restitution applies; the *primitives* below it do the maths (contact normal,
//! normal impulse, hull-exit root) and know nothing of the rule.
//!
//! * Virtual hulls ([`Dissipation::Hull`]): core contact is elastic and marks the pair
//!   *pending*; a pending pair dissipates once, with restitution ε on its receding normal
//!   velocity, when it crosses (1+δ)a. With ε = 1 nothing is ever marked and no hull event exists.
//! * TC model ([`Dissipation::Tc`], Luding & McNamara 1998): restitution ε at contact unless
//!   either particle collided less than t_c ago.

use super::kernel::NONE;
use super::params::Dissipation;
use super::particle::{Particle, dot, sub};
use super::stats::PhaseStats;

/// Most partners a particle can be pending with at once (the list almost always holds 0 or 1).
pub const PENDING_MAX: usize = 8;

/// The pending pairs of the hull rule: per particle, the partners it is inside the hull of.
#[derive(Debug, Clone)]
pub struct PendingPairs {
    /// Partners of particle i in slots `0..count[i]` (the rest hold [`NONE`]).
    partners: Vec<[u32; PENDING_MAX]>,
    /// Number of pending partners of particle i.
    count: Vec<u8>,
}

impl PendingPairs {
    /// No pending pairs among `n` particles.
    pub fn new(n: usize) -> Self {
        PendingPairs {
            partners: vec![[NONE; PENDING_MAX]; n],
            count: vec![0; n],
        }
    }

    /// The partner slots and counts (for a checkpoint, [`super::checkpoint`]).
    pub fn contents(&self) -> (&[[u32; PENDING_MAX]], &[u8]) {
        (&self.partners, &self.count)
    }

    /// Replace the lists by saved ones for the same N; false (and nothing changed) if the
    /// lengths differ or a count exceeds [`PENDING_MAX`].
    pub fn set_contents(&mut self, partners: &[[u32; PENDING_MAX]], count: &[u8]) -> bool {
        if partners.len() != self.partners.len()
            || count.len() != self.count.len()
            || count.iter().any(|&c| c as usize > PENDING_MAX)
        {
            return false;
        }
        self.partners.copy_from_slice(partners);
        self.count.copy_from_slice(count);
        true
    }

    /// The pending partners of particle i.
    #[inline(always)]
    pub fn of(&self, i: usize) -> &[u32] {
        &self.partners[i][..self.count[i] as usize]
    }

    /// Whether (i, j) is pending.
    pub fn contains(&self, i: usize, j: usize) -> bool {
        self.of(i).contains(&(j as u32))
    }

    /// Mark (i, j) pending; false if either list is full.
    pub fn mark(&mut self, i: usize, j: usize) -> bool {
        if self.count[i] as usize == PENDING_MAX || self.count[j] as usize == PENDING_MAX {
            return false;
        }
        self.partners[i][self.count[i] as usize] = j as u32;
        self.count[i] += 1;
        self.partners[j][self.count[j] as usize] = i as u32;
        self.count[j] += 1;
        true
    }

    /// Remove (i, j) from both lists (no-op if not pending).
    pub fn unmark(&mut self, i: usize, j: usize) {
        for (a, b) in [(i, j), (j, i)] {
            let k = self.count[a] as usize;
            if let Some(s) = self.partners[a][..k].iter().position(|&x| x == b as u32) {
                self.partners[a][s] = self.partners[a][k - 1];
                self.partners[a][k - 1] = NONE;
                self.count[a] -= 1;
            }
        }
    }
}

/// The interaction: restitution, the dissipation rule and its state.
#[derive(Debug, Clone)]
pub struct Rules {
    /// Coefficient of normal restitution ε ∈ [0, 1] now (1 during the elastic equilibration).
    pub eps: f64,
    /// Which rule applies ε.
    pub dissipation: Dissipation,
    /// Squared hull diameter ((1+δ)a)² [a²].
    pub hull2: f64,
    /// TC time t_c [a√(m/T)] of the TC rule.
    pub tc_time: f64,
    /// Pending pairs of the hull rule.
    pub pending: PendingPairs,
    /// Time of each particle's last core collision (TC rule; −∞ before the first).
    pub last_collision: Vec<f64>,
}

impl Rules {
    /// Elastic rules (ε = 1) for `n` particles with hull width δ.
    pub fn new(n: usize, dissipation: Dissipation, delta: f64, tc_time: f64) -> Self {
        let hull = 1.0 + delta;
        Rules {
            eps: 1.0,
            dissipation,
            hull2: hull * hull,
            tc_time,
            pending: PendingPairs::new(n),
            last_collision: vec![f64::NEG_INFINITY; n],
        }
    }

    /// The restitution of a core contact of (lo, hi) at time t, updating the rule's state
    /// (marking the pair pending, or the TC clocks) and its counters.
    pub fn core_restitution(
        &mut self,
        lo: usize,
        hi: usize,
        t: f64,
        stats: &mut PhaseStats,
    ) -> f64 {
        if self.eps >= 1.0 {
            return 1.0;
        }
        match self.dissipation {
            Dissipation::Hull => {
                if self.pending.contains(lo, hi) {
                    stats.pending_core_hits += 1;
                    1.0
                } else if self.pending.mark(lo, hi) {
                    1.0
                } else {
                    stats.pending_overflow += 1;
                    self.eps
                }
            }
            Dissipation::Tc => {
                let last = &mut self.last_collision;
                let recent = t - last[lo] <= self.tc_time || t - last[hi] <= self.tc_time;
                last[lo] = t;
                last[hi] = t;
                if recent {
                    stats.tc_elastic += 1;
                    1.0
                } else {
                    self.eps
                }
            }
        }
    }
}

/// The geometry of a contact between two particles at the same time.
#[derive(Debug, Clone, Copy)]
pub struct Contact {
    /// Unit vector n = (r_lo − r_hi)/|r_lo − r_hi| (paper, Sec. II).
    pub normal: [f64; 3],
    /// Centre distance |r_lo − r_hi| [a].
    pub dist: f64,
    /// Normal relative velocity g·n with g = v_lo − v_hi (negative when approaching).
    pub g_n: f64,
}

impl Contact {
    /// The contact of `lo` and `hi` from their separation r = r_lo − r_hi.
    #[inline(always)]
    pub fn new(r: [f64; 3], lo: &Particle, hi: &Particle) -> Self {
        let dist = dot(r, r).sqrt();
        let normal = [r[0] / dist, r[1] / dist, r[2] / dist];
        let g_n = dot(sub(lo.v, hi.v), normal);
        Contact { normal, dist, g_n }
    }
}

/// v_lo −= s n, v_hi += s n (momentum conserving); adds the virial r_ij·Δp_lo = −s |r|.
#[inline(always)]
pub fn apply_normal_impulse(
    p: &mut [Particle],
    lo: usize,
    hi: usize,
    c: &Contact,
    s: f64,
    stats: &mut PhaseStats,
) {
    for k in 0..3 {
        p[lo].v[k] -= s * c.normal[k];
        p[hi].v[k] += s * c.normal[k];
    }
    stats.virial -= s * c.dist;
}

/// Time until a pair at separation r with relative velocity g leaves the hull: the larger root
/// of |r + g t| = (1+δ)a (`hull2` = ((1+δ)a)²), in the cancellation-free form for either sign
/// of r·g; 0 if the pair is already outside, +∞ if it does not move.
#[inline]
pub fn hull_exit_time(r: [f64; 3], g: [f64; 3], hull2: f64) -> f64 {
    let b = dot(r, g);
    let g2 = dot(g, g);
    let c = dot(r, r) - hull2;
    if c >= 0.0 {
        return 0.0;
    }
    if g2 == 0.0 {
        return f64::INFINITY;
    }
    let sq = (b * b - g2 * c).sqrt();
    if b > 0.0 {
        -c / (b + sq)
    } else {
        (sq - b) / g2
    }
}
