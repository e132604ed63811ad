//! Momentum-conserving pair driving (paper, Sec. II; methods.md §1(b)).
//!
//! The N/2 fixed pairs (i, p(i)) are kicked one at a time at Poisson times of global rate
//! R = (N/2) f_Dr; a kick adds Δv to one partner and −Δv to the other, with Δv ~ N(0, v_Dr² I₃)
//! and v_Dr² f_Dr = ξ0², so that the noise has the paper's correlation
//! ⟨ξ_i ξ_j⟩ = ξ0² (δ_ij − δ_j,p(i)) δ(t − t′) and the total momentum is conserved at every kick.
//!
//! [`Pairing::Local`] (issue 14; the paper's "pairs of neighbouring particles", not pursued
//! there) keeps the rate and the kick distribution but pairs a uniformly drawn particle with the
//! particle nearest to it within its 3×3×3 block of cells at the time of the kick (the engine's
//! `local_pair`: closer than 2√3 cell sides, its true nearest neighbour when closer than one),
//! so that momentum is conserved on the scale of the particle spacing.

use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Exp1, StandardNormal};

/// How a kick chooses its pair.
#[derive(
    Debug,
    Clone,
    Copy,
    Default,
    PartialEq,
    Eq,
    serde::Serialize,
    serde::Deserialize,
    clap::ValueEnum,
)]
#[serde(rename_all = "lowercase")]
pub enum Pairing {
    /// One of the N/2 pairs fixed at random over the box at the start (the paper's model).
    #[default]
    Global,
    /// A uniformly drawn particle and the particle nearest to it in its 3×3×3 block of cells at
    /// the time of the kick.
    Local,
}

impl Pairing {
    /// True for the default (serialised only when not global, so that old outputs keep their bytes).
    pub fn is_global(&self) -> bool {
        *self == Pairing::Global
    }
}

/// The strength and rate of an active driving.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Drive {
    /// Driving strength ξ0² [T/(m·a√(m/T))], i.e. velocity² per unit time.
    pub xi0_sq: f64,
    /// Kicks per particle per unit time f_Dr [1/(a√(m/T))].
    pub f_dr: f64,
    /// Per-component standard deviation of a kick v_Dr = √(ξ0²/f_Dr) [√(T/m)].
    pub v_dr: f64,
    /// Global kick rate R = (N/2) f_Dr [1/(a√(m/T))].
    pub rate: f64,
}

/// The pairs, their random stream and the time of the next kick.
#[derive(Debug, Clone)]
pub struct PairDriving {
    /// The fixed pairs (i, p(i)); every particle is in exactly one (used with global pairing).
    pub pairs: Vec<[u32; 2]>,
    /// How a kick chooses its pair.
    pub pairing: Pairing,
    /// Kick times, pairs and increments, in this order of draws per kick.
    rng: ChaCha8Rng,
    /// Strength and rate, `None` when the driving is off.
    pub drive: Option<Drive>,
    /// Time of the next kick [a√(m/T)] (+∞ when off).
    pub next_kick: f64,
}

impl PairDriving {
    /// Driving switched off, with its pairs and random stream.
    pub fn new(pairs: Vec<[u32; 2]>, pairing: Pairing, rng: ChaCha8Rng) -> Self {
        PairDriving {
            pairs,
            pairing,
            rng,
            drive: None,
            next_kick: f64::INFINITY,
        }
    }

    /// Position of the kick stream in 32-bit words (for a checkpoint).
    pub fn word_pos(&self) -> u128 {
        self.rng.get_word_pos()
    }

    /// Put the driving back in a saved state: strength and rate, next kick time and the kick
    /// stream's position (its seed and stream number are the run's).
    pub fn restore(&mut self, drive: Option<Drive>, next_kick: f64, word_pos: u128) {
        self.drive = drive;
        self.next_kick = next_kick;
        self.rng.set_word_pos(word_pos);
    }

    /// Switch off.
    pub fn switch_off(&mut self) {
        self.drive = None;
        self.next_kick = f64::INFINITY;
    }

    /// Switch on (or change) with strength ξ0² and kick rate f_Dr for `n` particles; the first
    /// kick is drawn from `t_now` if the driving was off.
    pub fn switch_on(&mut self, n: usize, xi0_sq: f64, f_dr: f64, t_now: f64) {
        let was_on = self.drive.is_some();
        self.drive = Some(Drive {
            xi0_sq,
            f_dr,
            v_dr: (xi0_sq / f_dr).sqrt(),
            rate: 0.5 * n as f64 * f_dr,
        });
        if !was_on {
            self.schedule(t_now);
        }
    }

    /// Change ξ0² of an active driving, keeping f_Dr (used by the calibration).
    pub fn set_xi0_sq(&mut self, xi0_sq: f64) {
        if let Some(d) = self.drive.as_mut() {
            d.xi0_sq = xi0_sq;
            d.v_dr = (xi0_sq / d.f_dr).sqrt();
        }
    }

    /// Draw the time of the next kick after `t_now` (exponential waiting time of rate R).
    pub fn schedule(&mut self, t_now: f64) {
        if let Some(d) = &self.drive {
            let x: f64 = Exp1.sample(&mut self.rng);
            self.next_kick = t_now + x / d.rate;
        }
    }

    /// Draw one of the fixed pairs (global pairing): (a, b).
    pub fn draw_global_pair(&mut self) -> (usize, usize) {
        let k = self.rng.random_range(0..self.pairs.len());
        let [a, b] = self.pairs[k];
        (a as usize, b as usize)
    }

    /// Draw an index uniformly in 0..len (the kicked particle of local pairing).
    pub fn draw_index(&mut self, len: usize) -> usize {
        self.rng.random_range(0..len)
    }

    /// Draw the increment Δv of the kick due now (after its pair), to be applied as
    /// v_a += Δv, v_b −= Δv.
    pub fn draw_dv(&mut self) -> [f64; 3] {
        let v_dr = self.drive.as_ref().expect("kick without driving").v_dr;
        std::array::from_fn(|_| {
            let z: f64 = StandardNormal.sample(&mut self.rng);
            v_dr * z
        })
    }
}
