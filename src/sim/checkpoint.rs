//! The engine's state at a synchronisation point, for checkpoints (issue 16).
//!
//! A checkpoint is taken only right after a synchronisation point ([`super::systems`]): there
//! every particle has been streamed to the clock, every time has been rebased to 0 and the queue
//! has just been rebuilt from the scheduled events. The queue is then a function of the keys
//! alone (both queues pop by (key, index)), so [`EngineState`] stores what the next event needs
//! (particles, scheduled events, image counters, the cells' occupants in their order, pending
//! hull pairs, TC clocks, the kick stream's position, the clocks of the global events, the
//! energy books and the phase statistics) and [`Engine::restore`] rebuilds the rest (box, cell
//! geometry, pairing, kernel) from the run's parameters and the queue from the keys, exactly as
//! the synchronisation point did. A restored engine continues bit for bit like the one that was
//! saved (`tests/checkpoint.rs`).

use super::drive::Drive;
use super::engine::{Engine, SyncMark, SyncSample};
use super::error::SimError;
use super::params::SimParams;
use super::particle::PairKind;
use super::rules::PENDING_MAX;
use super::stats::PhaseStats;
use super::systems::EnergyBooks;
use serde::{Deserialize, Serialize};

/// Everything of an [`Engine`] that is not rebuilt from its [`SimParams`], stored per column.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EngineState {
    /// Number of spheres N (checked on restore).
    pub n: usize,
    /// Positions at the local clocks [a].
    pub r: Vec<[f64; 3]>,
    /// Local clocks (all 0 at a synchronisation point) [a√(m/T)].
    pub t_local: Vec<f64>,
    /// Velocities [√(T/m)].
    pub v: Vec<[f64; 3]>,
    /// Event counters.
    pub counter: Vec<u32>,
    /// Packed cells.
    pub cell: Vec<u32>,
    /// Scheduled pair-event times.
    pub t_pair: Vec<f64>,
    /// Scheduled crossing times.
    pub t_cross: Vec<f64>,
    /// Pair-event partners.
    pub partner: Vec<u32>,
    /// Partners' counters at prediction time.
    pub partner_counter: Vec<u32>,
    /// Pair-event kinds (0 none, 1 core, 2 hull exit).
    pub kind: Vec<u8>,
    /// Crossing directions.
    pub cross_dir: Vec<u8>,
    /// Periodic image counters.
    pub images: Vec<[i32; 3]>,
    /// Cells per axis (checked on restore).
    pub cells_m: u32,
    /// The cells' slots, occupants in their order.
    pub cell_slots: Vec<u32>,
    /// Occupants per cell.
    pub cell_count: Vec<u8>,
    /// Restitution now.
    pub eps: f64,
    /// Pending hull partners per particle.
    pub pending_partners: Vec<[u32; PENDING_MAX]>,
    /// Number of pending partners per particle.
    pub pending_count: Vec<u8>,
    /// Last core collision per particle (TC rule).
    pub last_collision: Vec<f64>,
    /// Position of the kick stream in 32-bit words (high, low 64 bits).
    pub kick_word_pos: [u64; 2],
    /// The driving, if on.
    pub drive: Option<Drive>,
    /// Next kick on the clock.
    pub next_kick: f64,
    /// The clock.
    pub t_now: f64,
    /// Start of the phase on the clock.
    pub t_origin: f64,
    /// End of the current `run` stretch on the clock.
    pub t_end: f64,
    /// Next synchronisation point on the clock.
    pub next_sync: f64,
    /// Next sample on the clock.
    pub next_sample: f64,
    /// Next sample as phase time.
    pub next_sample_phase: f64,
    /// Energy books (E_kin, flush time, phase-start E_kin).
    pub books: [f64; 3],
    /// Phase statistics so far.
    pub stats: PhaseStats,
    /// Synchronisation points recorded but not yet taken.
    pub timeline: Option<Vec<SyncSample>>,
    /// Cumulative statistics at the last synchronisation point.
    pub last_sync: SyncMark,
}

fn kind_code(k: PairKind) -> u8 {
    match k {
        PairKind::None => 0,
        PairKind::Core => 1,
        PairKind::HullExit => 2,
    }
}

fn kind_of(c: u8) -> Result<PairKind, SimError> {
    match c {
        0 => Ok(PairKind::None),
        1 => Ok(PairKind::Core),
        2 => Ok(PairKind::HullExit),
        _ => Err(SimError::Checkpoint(format!("unknown pair-event kind {c}"))),
    }
}

impl Engine {
    /// Whether the engine stands right after a synchronisation point (or at the very start):
    /// the only moments its state can be saved.
    pub fn at_sync_point(&self) -> bool {
        self.t_now == 0.0 && self.particles.iter().all(|p| p.t == 0.0)
    }

    /// The state to checkpoint; `None` unless [`Engine::at_sync_point`].
    pub fn save_state(&self) -> Option<EngineState> {
        if !self.at_sync_point() {
            return None;
        }
        let p = &self.particles;
        let s = &self.scheduled;
        let wp = self.driving.word_pos();
        let (slots, count) = self.cells.contents();
        let (partners, pcount) = self.rules.pending.contents();
        Some(EngineState {
            n: self.n,
            r: p.iter().map(|q| q.r).collect(),
            t_local: p.iter().map(|q| q.t).collect(),
            v: p.iter().map(|q| q.v).collect(),
            counter: p.iter().map(|q| q.counter).collect(),
            cell: p.iter().map(|q| q.cell).collect(),
            t_pair: s.iter().map(|e| e.t_pair).collect(),
            t_cross: s.iter().map(|e| e.t_cross).collect(),
            partner: s.iter().map(|e| e.partner).collect(),
            partner_counter: s.iter().map(|e| e.partner_counter).collect(),
            kind: s.iter().map(|e| kind_code(e.kind)).collect(),
            cross_dir: s.iter().map(|e| e.cross_dir).collect(),
            images: self.images.clone(),
            cells_m: self.cells.m,
            cell_slots: slots.to_vec(),
            cell_count: count.to_vec(),
            eps: self.rules.eps,
            pending_partners: partners.to_vec(),
            pending_count: pcount.to_vec(),
            last_collision: self.rules.last_collision.clone(),
            kick_word_pos: [(wp >> 64) as u64, wp as u64],
            drive: self.driving.drive,
            next_kick: self.driving.next_kick,
            t_now: self.t_now,
            t_origin: self.t_origin,
            t_end: self.t_end,
            next_sync: self.next_sync,
            next_sample: self.next_sample,
            next_sample_phase: self.next_sample_phase,
            books: [
                self.books.ekin,
                self.books.t_flushed,
                self.books.ekin_phase_start,
            ],
            stats: self.stats.clone(),
            timeline: self.timeline.clone(),
            last_sync: self.last_sync,
        })
    }

    /// An engine for `params` in the saved state `s`: the box, cells, pairing and kernel are
    /// rebuilt from `params`, everything else is taken from `s`, and the queue is rebuilt from
    /// the scheduled events as at the synchronisation point where `s` was taken. Refused: a
    /// state of another N or cell grid, or one with inconsistent lengths.
    pub fn restore(params: &SimParams, s: &EngineState) -> Result<Engine, SimError> {
        let n = params.n;
        let bad = |what: &str| {
            Err(SimError::Checkpoint(format!(
                "the saved state does not fit the run: {what}"
            )))
        };
        if s.n != n {
            return bad(&format!("it has n = {}, the run n = {n}", s.n));
        }
        let lens = [
            s.r.len(),
            s.t_local.len(),
            s.v.len(),
            s.counter.len(),
            s.cell.len(),
            s.t_pair.len(),
            s.t_cross.len(),
            s.partner.len(),
            s.partner_counter.len(),
            s.kind.len(),
            s.cross_dir.len(),
            s.images.len(),
            s.pending_partners.len(),
            s.pending_count.len(),
            s.last_collision.len(),
        ];
        if lens.iter().any(|&l| l != n) {
            return bad("a per-particle column has the wrong length");
        }
        // Positions, velocities and images through the ordinary set-up (which also checks the
        // cell geometry); the predictions it makes are replaced below.
        let start = super::StartState {
            pos: s.r.clone(),
            vel: Some(s.v.clone()),
            images: Some(s.images.clone()),
        };
        let mut e = Engine::assemble(params, Some(&start), false)?;
        if e.cells.m != s.cells_m || !e.cells.set_contents(&s.cell_slots, &s.cell_count) {
            return bad("its cell grid differs from the run's");
        }
        if !e
            .rules
            .pending
            .set_contents(&s.pending_partners, &s.pending_count)
        {
            return bad("its pending lists are malformed");
        }
        for i in 0..n {
            let q = &mut e.particles[i];
            q.r = s.r[i];
            q.t = s.t_local[i];
            q.v = s.v[i];
            q.counter = s.counter[i];
            q.cell = s.cell[i];
            let ev = &mut e.scheduled[i];
            ev.t_pair = s.t_pair[i];
            ev.t_cross = s.t_cross[i];
            ev.partner = s.partner[i];
            ev.partner_counter = s.partner_counter[i];
            ev.kind = kind_of(s.kind[i])?;
            ev.cross_dir = s.cross_dir[i];
        }
        e.rules.eps = s.eps;
        e.rules.last_collision.copy_from_slice(&s.last_collision);
        e.driving.restore(
            s.drive,
            s.next_kick,
            ((s.kick_word_pos[0] as u128) << 64) | s.kick_word_pos[1] as u128,
        );
        e.t_now = s.t_now;
        e.t_origin = s.t_origin;
        e.t_end = s.t_end;
        e.next_sync = s.next_sync;
        e.next_sample = s.next_sample;
        e.next_sample_phase = s.next_sample_phase;
        e.books = EnergyBooks {
            ekin: s.books[0],
            t_flushed: s.books[1],
            ekin_phase_start: s.books[2],
        };
        e.stats = s.stats.clone();
        e.timeline = s.timeline.clone();
        e.last_sync = s.last_sync;
        // As at the end of the synchronisation point, then the loop's own update.
        e.rebuild_queue();
        e.update_global();
        Ok(e)
    }
}
