//! One sphere's state between events, and the events scheduled for it.
//!
//! The engine keeps particles at their *local* clocks (Lubachevsky 1991): particle i stores
//! (r_i, t_i, v_i) and is at r_i(t) = r_i + v_i (t − t_i) at any later time t, until its next
//! event changes v_i. Units: lengths in a, times in a√(m/T), velocities in √(T/m).

use super::kernel::NONE;

/// One particle at its local time: 64 bytes, one cache line (the hot data of the event loop).
#[derive(Debug, Clone, Copy, Default)]
#[repr(C, align(64))]
pub struct Particle {
    /// Position at local time `t` [a] (inside the box up to the free flight since `t`).
    pub r: [f64; 3],
    /// Local time of the last event [a√(m/T)].
    pub t: f64,
    /// Velocity [√(T/m)].
    pub v: [f64; 3],
    /// Event counter, bumped whenever the trajectory changes (lazy invalidation of predictions
    /// that involve this particle).
    pub counter: u32,
    /// Packed cell coordinates (see [`super::cells::pack`]).
    pub cell: u32,
}

impl Particle {
    /// Position at time `t` by free flight, without changing the particle.
    #[inline(always)]
    pub fn position_at(&self, t: f64) -> [f64; 3] {
        let dt = t - self.t;
        [
            self.r[0] + self.v[0] * dt,
            self.r[1] + self.v[1] * dt,
            self.r[2] + self.v[2] * dt,
        ]
    }

    /// Bring the particle to time `t` by free flight.
    #[inline(always)]
    pub fn stream_to(&mut self, t: f64) {
        let dt = t - self.t;
        for k in 0..3 {
            self.r[k] += self.v[k] * dt;
        }
        self.t = t;
    }

    /// Count a change of trajectory (invalidates every prediction made against the old one).
    #[inline(always)]
    pub fn bump(&mut self) {
        self.counter = self.counter.wrapping_add(1);
    }
}

/// What the pair event scheduled for a particle is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum PairKind {
    /// No pair event predicted.
    None,
    /// Core contact at distance a.
    Core,
    /// Exit of a pending pair through its hull at distance (1+δ)a.
    HullExit,
}

/// The two events scheduled for one particle: its next pair event and its next cell crossing.
/// The queue holds the earlier of the two.
#[derive(Debug, Clone, Copy)]
pub struct Scheduled {
    /// Time of the next pair event [a√(m/T)] (+∞ if none).
    pub t_pair: f64,
    /// Time of the next cell crossing [a√(m/T)] (+∞ for a particle at rest).
    pub t_cross: f64,
    /// The partner of the pair event ([`NONE`] if none).
    pub partner: u32,
    /// The partner's event counter when the pair event was predicted; the event is stale if
    /// the counter has moved since.
    pub partner_counter: u32,
    /// What the pair event is.
    pub kind: PairKind,
    /// Crossing direction: axis in bits 0–1, bit 2 set for the negative direction.
    pub cross_dir: u8,
}

impl Default for Scheduled {
    fn default() -> Self {
        Scheduled {
            t_pair: f64::INFINITY,
            t_cross: f64::INFINITY,
            partner: NONE,
            partner_counter: 0,
            kind: PairKind::None,
            cross_dir: 0,
        }
    }
}

impl Scheduled {
    /// Time of the earlier of the two events: the particle's key in the queue.
    #[inline(always)]
    pub fn key(&self) -> f64 {
        self.t_pair.min(self.t_cross)
    }
}

/// Scalar product of two 3-vectors.
#[inline(always)]
pub fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Difference a − b of two 3-vectors.
#[inline(always)]
pub fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
