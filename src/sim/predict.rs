//! Prediction (methods.md §1(c)): when each particle's next pair event and next cell crossing
//! happen, and the queue that orders them. Pair times come from the kernel ([`super::kernel`])
//! for core contacts and from [`super::rules::hull_exit_time`] for pending pairs; crossings
//! from the particle's straight flight to its cell's walls.

use super::cells::unpack;
use super::engine::Engine;
use super::kernel::{NONE, Probe, Scan};
use super::particle::{PairKind, sub};
use super::rules::hull_exit_time;

impl Engine {
    #[inline(always)]
    pub(super) fn schedule(&mut self, i: usize) {
        let k = self.scheduled[i].key();
        self.queue.update(i, k);
    }

    /// Rebuild the queue from every particle's key and the global slot (at set-up and at
    /// synchronisation points).
    pub(super) fn rebuild_queue(&mut self) {
        let mut sum = 0.0;
        let mut cnt = 0usize;
        for i in 0..self.n {
            let k = self.scheduled[i].key();
            self.queue_keys[i] = k;
            if k.is_finite() {
                sum += k - self.t_now;
                cnt += 1;
            }
        }
        self.queue_keys[self.n] = self.next_global();
        // Calendar bucket width: about two events per bucket (speed.md; 0.5–4 measured flat).
        let mean = if cnt > 0 { sum / cnt as f64 } else { 1.0 };
        let width = (2.0 * mean / self.n as f64).max(1e-12);
        self.queue.rebuild(&self.queue_keys, width);
    }

    /// Predict the next pair event of i from the current time: core collisions with everyone
    /// in the 27 surrounding cells and hull exits of pending pairs.
    pub(super) fn predict_pair(&mut self, i: usize) {
        // A candidate inside a merged exit's window shows its post-exit line: reopen every such
        // window among the candidates and predict again ([`super::merge`]).
        while let (ncand, true) = self.predict_pair_at(i, self.t_now) {
            let q = &self.particles[i];
            if !self.reopen_within_reach(ncand, q.position_at(self.t_now), q.v) {
                break;
            }
        }
    }

    /// [`Engine::predict_pair`] from time t ≥ the current time, with i on its line at t (a
    /// merged hull exit predicts from the exit, [`super::merge`]); returns the number of
    /// candidates gathered into `candidates` and whether one of them has a clock after t.
    pub(super) fn predict_pair_at(&mut self, i: usize, t: f64) -> (usize, bool) {
        let ri = self.particles[i].position_at(t);
        let vi = self.particles[i].v;
        let ncand = self
            .cells
            .gather27(self.particles[i].cell, &mut self.candidates);
        self.prefetch_candidates(ncand);
        let Scan {
            dt,
            partner: j,
            future,
        } = self.scan_candidates(i, ncand, ri, vi, t);
        let mut best = dt;
        let mut partner = j;
        let mut kind = if dt.is_finite() {
            PairKind::Core
        } else {
            PairKind::None
        };
        for &k in self.rules.pending.of(i) {
            let pk = &self.particles[k as usize];
            let r = self.geom.separation(ri, pk.position_at(t));
            let dth = hull_exit_time(r, sub(vi, pk.v), self.rules.hull2);
            if dth < best {
                best = dth;
                partner = k;
                kind = PairKind::HullExit;
            }
        }
        let e = &mut self.scheduled[i];
        if kind == PairKind::None {
            e.t_pair = f64::INFINITY;
            e.partner = NONE;
            e.kind = PairKind::None;
        } else {
            e.t_pair = t + best;
            e.partner = partner;
            e.partner_counter = self.particles[partner as usize].counter;
            e.kind = kind;
        }
        (ncand, future)
    }

    /// Ask for the records of the first `ncand` gathered candidates at once, before the kernel
    /// reads them (in large boxes each is a cache miss; no effect on results).
    #[inline(always)]
    pub(super) fn prefetch_candidates(&self, ncand: usize) {
        for &j in &self.candidates[..ncand] {
            super::cells::prefetch(&self.particles[j as usize]);
        }
    }

    /// Earliest core collision of i (at `ri`, `vi`, time `t`) with the first `ncand` gathered
    /// candidates: time from now, partner, and whether a candidate's clock is after t.
    #[inline(always)]
    pub(super) fn scan_candidates(
        &self,
        i: usize,
        ncand: usize,
        ri: [f64; 3],
        vi: [f64; 3],
        t: f64,
    ) -> Scan {
        let probe = Probe {
            i: i as u32,
            r: ri,
            v: vi,
            t,
        };
        self.kernel
            .scan(&self.particles, &self.candidates[..ncand], probe, self.geom)
    }

    /// Predict the next cell crossing of i.
    pub(super) fn predict_cross(&mut self, i: usize) {
        let (best, dir) = self.next_crossing(i);
        let e = &mut self.scheduled[i];
        // Never before now, nor before the particle's own clock (a merge window's, whose
        // position at the exit may sit on a wall by round-off).
        e.t_cross = best.max(self.t_now).max(self.particles[i].t);
        e.cross_dir = dir;
    }

    /// Time and direction (axis in bits 0–1, bit 2 for negative) of i's next cell-wall crossing
    /// on its present line (+∞ at rest).
    #[inline(always)]
    pub(super) fn next_crossing(&self, i: usize) -> (f64, u8) {
        let q = &self.particles[i];
        let (cx, cy, cz) = unpack(q.cell);
        let cc = [cx, cy, cz];
        let side = self.cells.side;
        let mut best = f64::INFINITY;
        let mut dir = 0u8;
        for k in 0..3 {
            let v = q.v[k];
            if v == 0.0 {
                continue;
            }
            let (wall, neg) = if v > 0.0 {
                ((cc[k] + 1) as f64 * side, 0)
            } else {
                (cc[k] as f64 * side, 4)
            };
            let tk = q.t + (wall - q.r[k]) / v;
            if tk < best {
                best = tk;
                dir = k as u8 | neg;
            }
        }
        (best, dir)
    }
}
