//! The event-driven engine (Lubachevsky 1991 with the refinements of methods.md §1(c)).
//!
//! * Local clocks: particle i stores (r_i, t_i, v_i); r_i(t) = r_i + v_i (t − t_i).
//! * One scheduled event per particle, the earlier of its next pair event (core collision or hull
//!   exit, with the partner's event counter at prediction time for lazy invalidation) and its next
//!   cell crossing. Crossings do not change trajectories, so they bump no counter; entering a cell
//!   scans only the 9 newly adjacent cells.
//! * Global events (pair kick, synchronisation point, observer sample, end of phase) share one
//!   extra queue slot, so the queue always yields the true next event.
//! * Virtual hulls (methods.md §1(a)): core contact is elastic and marks the pair pending; a
//!   pending pair dissipates once, with restitution ε on its receding normal velocity, when it
//!   crosses (1+δ)a. With ε = 1 nothing is ever marked and no hull event exists.
//! * Stable event detection (Bannerman et al. 2014): an overlapping, approaching pair collides
//!   now (t = 0); an overlapping, receding pair is left alone; no event time is ever negative.
//! * Synchronisation points every `sync_dt`: all particles are streamed to now and every time is
//!   rebased to 0, so precision does not decay in long runs; scalars are sampled there.
//!
//! No allocation happens in the event loop.

use super::cells::{CellList, unpack};
use super::error::SimError;
use super::init;
use super::kernel::{Kernel, NONE};
use super::observer::{Observer, Snapshot};
use super::params::{Dissipation, KernelKind, QueueKind, SimParams};
use super::queue::{CalendarQueue, Queue, TreeQueue};
use super::stats::PhaseStats;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Exp1, StandardNormal};

/// Most partners a particle can be pending with at once (the list almost always holds 0 or 1).
pub const PENDING_MAX: usize = 8;
const KIND_NONE: u8 = 0;
const KIND_CORE: u8 = 1;
const KIND_HULL: u8 = 2;

/// Random stream numbers (one ChaCha stream per purpose, all from the run's seed).
pub mod stream {
    /// Lattice sites and vacancies.
    pub const PLACEMENT: u64 = 1;
    /// Maxwell velocities.
    pub const VELOCITIES: u64 = 2;
    /// The fixed pairing p(i) of the driving.
    pub const PAIRING: u64 = 3;
    /// Kick times, pairs and increments.
    pub const KICKS: u64 = 4;
}

/// One particle at its local time: 64 bytes, one cache line.
#[derive(Debug, Clone, Copy, Default)]
#[repr(C, align(64))]
pub struct Particle {
    /// Position at local time `t` (inside the box up to the free flight since `t`).
    pub r: [f64; 3],
    /// Local time of the last event.
    pub t: f64,
    /// Velocity.
    pub v: [f64; 3],
    /// Event counter, bumped whenever the trajectory changes.
    pub counter: u32,
    /// Packed cell coordinates.
    pub cell: u32,
}

/// The scheduled events of one particle.
#[derive(Debug, Clone, Copy)]
struct Event {
    t_pair: f64,
    t_cross: f64,
    partner: u32,
    partner_counter: u32,
    kind: u8,
    /// Axis in bits 0–1, bit 2 set for the negative direction.
    cross_dir: u8,
}

impl Default for Event {
    fn default() -> Self {
        Event {
            t_pair: f64::INFINITY,
            t_cross: f64::INFINITY,
            partner: NONE,
            partner_counter: 0,
            kind: KIND_NONE,
            cross_dir: 0,
        }
    }
}

/// Pair driving (methods.md §1(b)): Poisson kicks of one fixed pair at a time, global rate
/// R = (N/2) f_Dr, opposite Gaussian increments of per-component deviation v_Dr.
#[derive(Debug, Clone)]
struct Drive {
    xi0_sq: f64,
    f_dr: f64,
    v_dr: f64,
    rate: f64,
}

/// The engine: state, cells, queue and the rules of the dynamics.
pub struct Engine {
    n: usize,
    l: f64,
    inv_l: f64,
    hull2: f64,
    eps: f64,
    dissipation: Dissipation,
    tc_time: f64,
    sync_dt: f64,
    p: Vec<Particle>,
    ev: Vec<Event>,
    img: Vec<[i32; 3]>,
    cells: CellList,
    queue: Queue,
    keys: Vec<f64>,
    pend: Vec<[u32; PENDING_MAX]>,
    npend: Vec<u8>,
    t_last: Vec<f64>,
    pairs: Vec<[u32; 2]>,
    rng_kick: ChaCha8Rng,
    drive: Option<Drive>,
    t_now: f64,
    t_origin: f64,
    t_end: f64,
    next_kick: f64,
    next_sync: f64,
    next_sample: f64,
    next_sample_phase: f64,
    ekin: f64,
    t_mark: f64,
    cand: Vec<u32>,
    snap_pos: Vec<[f64; 3]>,
    snap_unw: Vec<[f64; 3]>,
    snap_vel: Vec<[f64; 3]>,
    stats: PhaseStats,
    books_base: (f64, f64, f64),
    kernel: Kernel,
}

#[inline(always)]
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

impl Engine {
    /// Set up N spheres on an FCC lattice with random vacancies, Maxwell velocities with zero
    /// total momentum rescaled to T = 1 exactly, the fixed pairing, the cell list and all
    /// predictions. The engine starts elastic (ε = 1) without driving; call
    /// [`Engine::set_dynamics`] to switch on restitution and driving.
    pub fn new(params: &SimParams) -> Result<Engine, SimError> {
        params.validate()?;
        let n = params.n;
        let l = params.box_side();
        let hull = 1.0 + params.delta;
        let cells = cell_list(params)?;
        let seeded = |s| {
            let mut r = ChaCha8Rng::seed_from_u64(params.seed);
            r.set_stream(s);
            r
        };
        let positions = init::fcc_positions(n, l, &mut seeded(stream::PLACEMENT))?;
        let velocities = init::maxwell_velocities(n, 1.0, &mut seeded(stream::VELOCITIES));
        let pairs = init::random_pairs(n, &mut seeded(stream::PAIRING));
        let queue = match params.queue {
            QueueKind::Tree => Queue::Tree(TreeQueue::new(n + 1)),
            QueueKind::Calendar => Queue::Calendar(CalendarQueue::new(n + 1, 1.0 / n as f64)),
        };
        let mut e = Engine {
            n,
            l,
            inv_l: 1.0 / l,
            hull2: hull * hull,
            eps: 1.0,
            dissipation: params.dissipation,
            tc_time: params.tc_time,
            sync_dt: params.sync_dt,
            p: vec![Particle::default(); n],
            ev: vec![Event::default(); n],
            img: vec![[0; 3]; n],
            cand: vec![0; cells.buffer_len()],
            cells,
            queue,
            keys: vec![f64::INFINITY; n + 1],
            pend: vec![[NONE; PENDING_MAX]; n],
            npend: vec![0; n],
            t_last: vec![f64::NEG_INFINITY; n],
            pairs,
            rng_kick: seeded(stream::KICKS),
            drive: None,
            t_now: 0.0,
            t_origin: 0.0,
            t_end: f64::INFINITY,
            next_kick: f64::INFINITY,
            next_sync: params.sync_dt,
            next_sample: f64::INFINITY,
            next_sample_phase: f64::INFINITY,
            ekin: 0.0,
            t_mark: 0.0,
            snap_pos: Vec::new(),
            snap_unw: Vec::new(),
            snap_vel: Vec::new(),
            stats: PhaseStats::default(),
            books_base: (0.0, 0.0, 0.0),
            kernel: select_kernel(params.kernel, n)?,
        };
        for i in 0..n {
            let c = e.cells.cell_of(&positions[i]);
            e.p[i] = Particle {
                r: positions[i],
                t: 0.0,
                v: velocities[i],
                counter: 0,
                cell: c,
            };
            e.cells.insert(c, i as u32);
        }
        e.ekin = e.kinetic_energy();
        for i in 0..n {
            e.predict_pair(i);
            e.predict_cross(i);
        }
        e.rebuild_queue();
        Ok(e)
    }

    /// Check that the parameters can be realised (valid ranges, a box that holds the cell list,
    /// a lattice without overlap) without building the engine.
    pub fn check_feasible(params: &SimParams) -> Result<(), SimError> {
        params.validate()?;
        cell_list(params)?;
        init::fcc_cells(params.n, params.box_side()).map(|_| ())
    }

    /// Number of particles.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Box side L.
    pub fn box_side(&self) -> f64 {
        self.l
    }

    /// The fixed driving pairs (p(i) of the paper).
    pub fn pairs(&self) -> &[[u32; 2]] {
        &self.pairs
    }

    /// Current restitution ε.
    pub fn eps(&self) -> f64 {
        self.eps
    }

    /// Current driving strength ξ0² (0 when driving is off).
    pub fn xi0_sq(&self) -> f64 {
        self.drive.as_ref().map_or(0.0, |d| d.xi0_sq)
    }

    /// Current kick rate per particle f_Dr (0 when driving is off).
    pub fn f_dr(&self) -> f64 {
        self.drive.as_ref().map_or(0.0, |d| d.f_dr)
    }

    /// The prediction kernel in use.
    pub fn kernel(&self) -> Kernel {
        self.kernel
    }

    /// Statistics of the current phase.
    pub fn stats(&self) -> &PhaseStats {
        &self.stats
    }

    /// Set restitution and driving (`None` = no driving). Takes effect from now; predictions do
    /// not depend on ε, so nothing is re-predicted.
    pub fn set_dynamics(&mut self, eps: f64, drive: Option<(f64, f64)>) -> Result<(), SimError> {
        if !(0.0..=1.0).contains(&eps) {
            return Err(SimError::range("eps", eps, "0 ≤ eps ≤ 1"));
        }
        self.eps = eps;
        match drive {
            None => {
                self.drive = None;
                self.next_kick = f64::INFINITY;
            }
            Some((xi0_sq, f_dr)) => {
                if self.n % 2 == 1 {
                    return Err(SimError::range(
                        "n",
                        self.n,
                        "an even n when pair driving is on",
                    ));
                }
                if !(f_dr > 0.0 && f_dr.is_finite()) {
                    return Err(SimError::range("f_dr", f_dr, "f_dr > 0"));
                }
                if !(xi0_sq >= 0.0 && xi0_sq.is_finite()) {
                    return Err(SimError::range("xi0_sq", xi0_sq, "xi0_sq ≥ 0"));
                }
                let rate = 0.5 * self.n as f64 * f_dr;
                let was_on = self.drive.is_some();
                self.drive = Some(Drive {
                    xi0_sq,
                    f_dr,
                    v_dr: (xi0_sq / f_dr).sqrt(),
                    rate,
                });
                if !was_on {
                    self.schedule_kick();
                }
            }
        }
        self.update_global();
        Ok(())
    }

    /// Change ξ0² of an active driving, keeping f_Dr (used by the calibration).
    pub fn set_xi0_sq(&mut self, xi0_sq: f64) {
        if let Some(d) = self.drive.as_mut() {
            d.xi0_sq = xi0_sq;
            d.v_dr = (xi0_sq / d.f_dr).sqrt();
        }
    }

    /// Exact kinetic energy Σ v²/2 (m = 1), O(N).
    pub fn kinetic_energy(&self) -> f64 {
        0.5 * self.p.iter().map(|q| dot(q.v, q.v)).sum::<f64>()
    }

    /// Kinetic temperature now, 2E/(3N).
    pub fn temperature_now(&self) -> f64 {
        2.0 * self.kinetic_energy() / (3.0 * self.n as f64)
    }

    /// Total momentum Σ v (m = 1).
    pub fn momentum(&self) -> [f64; 3] {
        let mut s = [0.0; 3];
        for q in &self.p {
            for k in 0..3 {
                s[k] += q.v[k];
            }
        }
        s
    }

    /// Start a new phase: reset the statistics and make `t = 0` the phase origin.
    pub fn begin_phase(&mut self) {
        self.t_origin = self.t_now;
        self.stats = PhaseStats::default();
        self.ekin = self.kinetic_energy();
        self.t_mark = self.t_now;
        self.stats.ekin_start = self.ekin;
        self.books_base = (self.ekin, 0.0, 0.0);
    }

    /// Run the current phase for `duration` more time units, feeding the observers at their
    /// requested phase times. Returns at phase time (elapsed so far) + `duration`.
    pub fn run(&mut self, duration: f64, observers: &mut [&mut dyn Observer]) {
        self.t_end = self.t_now + duration;
        self.refresh_sample_time(observers);
        self.update_global();
        loop {
            let (t, i) = self.queue.min();
            debug_assert!(
                t >= self.t_now,
                "event time {t} before the clock {}",
                self.t_now
            );
            if i == self.n {
                if self.next_sample <= t {
                    self.take_sample(observers);
                } else if self.next_kick <= t {
                    self.kick(t);
                } else if self.next_sync <= t {
                    self.sync(t);
                } else {
                    // End of the run.
                    self.advance_clock(t);
                    break;
                }
                self.update_global();
                continue;
            }
            let e = self.ev[i];
            if e.t_cross <= e.t_pair {
                self.cross(i, e);
            } else {
                self.pair_event(i, e);
            }
        }
        self.flush_energy(self.t_now);
        self.stats.duration = self.t_now - self.t_origin;
        self.stats.ekin_end = self.kinetic_energy();
        self.t_end = f64::INFINITY;
        self.update_global();
    }

    #[inline(always)]
    fn advance_clock(&mut self, t: f64) {
        self.t_now = t;
    }

    fn update_global(&mut self) {
        let tg = self
            .next_kick
            .min(self.next_sync)
            .min(self.next_sample)
            .min(self.t_end);
        self.keys[self.n] = tg;
        self.queue.update(self.n, tg);
    }

    fn refresh_sample_time(&mut self, observers: &[&mut dyn Observer]) {
        let s = observers
            .iter()
            .filter_map(|o| o.next_sample_time())
            .fold(f64::INFINITY, f64::min);
        self.next_sample_phase = s;
        self.next_sample = if s.is_finite() {
            self.t_origin + s
        } else {
            f64::INFINITY
        };
        // A sample requested for the past (or now) is taken now.
        if self.next_sample < self.t_now {
            self.next_sample = self.t_now;
        }
    }

    fn schedule_kick(&mut self) {
        if let Some(d) = &self.drive {
            let x: f64 = Exp1.sample(&mut self.rng_kick);
            self.next_kick = self.t_now + x / d.rate;
        }
    }

    #[inline(always)]
    fn schedule(&mut self, i: usize) {
        let e = &self.ev[i];
        let k = e.t_pair.min(e.t_cross);
        self.queue.update(i, k);
    }

    /// Bring particle i to time t (free flight).
    #[inline(always)]
    fn stream_to(&mut self, i: usize, t: f64) {
        let q = &mut self.p[i];
        let dt = t - q.t;
        for k in 0..3 {
            q.r[k] += q.v[k] * dt;
        }
        q.t = t;
    }

    /// Position of particle i at time t without changing it.
    #[inline(always)]
    fn pos_at(&self, i: usize, t: f64) -> [f64; 3] {
        let q = &self.p[i];
        let dt = t - q.t;
        [
            q.r[0] + q.v[0] * dt,
            q.r[1] + q.v[1] * dt,
            q.r[2] + q.v[2] * dt,
        ]
    }

    /// Minimum-image separation r_i − r_j of two particles that are both at time `t`.
    #[inline(always)]
    fn separation(&self, ri: [f64; 3], rj: [f64; 3]) -> [f64; 3] {
        let mut d = [0.0; 3];
        for k in 0..3 {
            let x = ri[k] - rj[k];
            d[k] = x - self.l * (x * self.inv_l).round_ties_even();
        }
        d
    }

    /// Predict the next pair event of i from the current time: core collisions with everyone
    /// in the 27 surrounding cells and hull exits of pending pairs.
    fn predict_pair(&mut self, i: usize) {
        let t = self.t_now;
        let ri = self.pos_at(i, t);
        let vi = self.p[i].v;
        let ncand = self.cells.gather27(self.p[i].cell, &mut self.cand);
        let (dt, j) = self.scan_candidates(i, ncand, ri, vi, t);
        let mut best = dt;
        let mut partner = j;
        let mut kind = if dt.is_finite() { KIND_CORE } else { KIND_NONE };
        for s in 0..self.npend[i] as usize {
            let k = self.pend[i][s];
            let dth = self.hull_exit_time(ri, vi, k as usize, t);
            if dth < best {
                best = dth;
                partner = k;
                kind = KIND_HULL;
            }
        }
        let e = &mut self.ev[i];
        if kind == KIND_NONE {
            e.t_pair = f64::INFINITY;
            e.partner = NONE;
            e.kind = KIND_NONE;
        } else {
            e.t_pair = t + best;
            e.partner = partner;
            e.partner_counter = self.p[partner as usize].counter;
            e.kind = kind;
        }
    }

    /// Earliest core collision of i (at `ri`, `vi`, time `t`) with the first `ncand` gathered
    /// candidates: (time from now, partner).
    #[inline(always)]
    fn scan_candidates(
        &self,
        i: usize,
        ncand: usize,
        ri: [f64; 3],
        vi: [f64; 3],
        t: f64,
    ) -> (f64, u32) {
        self.kernel.scan(
            &self.p,
            &self.cand[..ncand],
            i as u32,
            ri,
            vi,
            t,
            self.l,
            self.inv_l,
        )
    }

    /// Time until the pending pair (i, k) leaves the hull: the larger root of |r + g t| = (1+δ)a,
    /// in the cancellation-free form for either sign of r·g.
    #[inline]
    fn hull_exit_time(&self, ri: [f64; 3], vi: [f64; 3], k: usize, t: f64) -> f64 {
        let r = self.separation(ri, self.pos_at(k, t));
        let vk = self.p[k].v;
        let g = [vi[0] - vk[0], vi[1] - vk[1], vi[2] - vk[2]];
        let b = dot(r, g);
        let g2 = dot(g, g);
        let c = dot(r, r) - self.hull2;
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

    /// Predict the next cell crossing of i.
    fn predict_cross(&mut self, i: usize) {
        let q = &self.p[i];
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
        let e = &mut self.ev[i];
        e.t_cross = best.max(self.t_now);
        e.cross_dir = dir;
    }

    /// Cell crossing of particle i.
    fn cross(&mut self, i: usize, e: Event) {
        let t = e.t_cross;
        self.t_now = t;
        self.stats.crossings += 1;
        let axis = (e.cross_dir & 3) as usize;
        let sign = if e.cross_dir & 4 != 0 { -1 } else { 1 };
        let old = self.p[i].cell;
        let coord = [unpack(old).0, unpack(old).1, unpack(old).2][axis];
        let new = self.cells.step(old, axis, sign);
        if sign > 0 && coord == self.cells.m - 1 {
            self.p[i].r[axis] -= self.l;
            self.img[i][axis] += 1;
        } else if sign < 0 && coord == 0 {
            self.p[i].r[axis] += self.l;
            self.img[i][axis] -= 1;
        }
        self.cells.remove(old, i as u32);
        self.cells.insert(new, i as u32);
        self.p[i].cell = new;
        // Only the newly adjacent layer can hold new partners.
        let ri = self.pos_at(i, t);
        let vi = self.p[i].v;
        let ncand = self.cells.gather9(new, axis, sign, &mut self.cand);
        let (dt, j) = self.scan_candidates(i, ncand, ri, vi, t);
        if t + dt < self.ev[i].t_pair {
            let ev = &mut self.ev[i];
            ev.t_pair = t + dt;
            ev.partner = j;
            ev.partner_counter = self.p[j as usize].counter;
            ev.kind = KIND_CORE;
        }
        self.predict_cross(i);
        self.schedule(i);
    }

    /// A popped pair event of i: execute it if still valid, else re-predict i.
    fn pair_event(&mut self, i: usize, e: Event) {
        let t = e.t_pair;
        self.t_now = t;
        let j = e.partner as usize;
        if self.p[j].counter != e.partner_counter {
            self.stats.invalid += 1;
            self.predict_pair(i);
            self.schedule(i);
            return;
        }
        self.stream_to(i, t);
        self.stream_to(j, t);
        let (lo, hi) = if i < j { (i, j) } else { (j, i) };
        if e.kind == KIND_CORE {
            self.core_collision(lo, hi, t);
        } else {
            self.hull_exit(lo, hi, t);
        }
        self.p[lo].counter = self.p[lo].counter.wrapping_add(1);
        self.p[hi].counter = self.p[hi].counter.wrapping_add(1);
        for k in [lo, hi] {
            self.predict_pair(k);
            self.predict_cross(k);
            self.schedule(k);
        }
    }

    fn is_pending(&self, i: usize, j: usize) -> bool {
        self.pend[i][..self.npend[i] as usize].contains(&(j as u32))
    }

    /// Mark (i, j) pending; false if either list is full.
    fn mark_pending(&mut self, i: usize, j: usize) -> bool {
        if self.npend[i] as usize == PENDING_MAX || self.npend[j] as usize == PENDING_MAX {
            return false;
        }
        self.pend[i][self.npend[i] as usize] = j as u32;
        self.npend[i] += 1;
        self.pend[j][self.npend[j] as usize] = i as u32;
        self.npend[j] += 1;
        true
    }

    fn unmark_pending(&mut self, i: usize, j: usize) {
        for (a, b) in [(i, j), (j, i)] {
            let k = self.npend[a] as usize;
            if let Some(s) = self.pend[a][..k].iter().position(|&x| x == b as u32) {
                self.pend[a][s] = self.pend[a][k - 1];
                self.pend[a][k - 1] = NONE;
                self.npend[a] -= 1;
            }
        }
    }

    /// Core contact of (lo, hi), both streamed to t (paper Eqs. for v1', v2' with restitution e).
    fn core_collision(&mut self, lo: usize, hi: usize, t: f64) {
        self.stats.collisions += 1;
        let r = self.separation(self.p[lo].r, self.p[hi].r);
        let dist = dot(r, r).sqrt();
        let nrm = [r[0] / dist, r[1] / dist, r[2] / dist];
        let (vl, vh) = (self.p[lo].v, self.p[hi].v);
        let gn = dot([vl[0] - vh[0], vl[1] - vh[1], vl[2] - vh[2]], nrm);
        let e = if self.eps >= 1.0 {
            1.0
        } else {
            match self.dissipation {
                Dissipation::Hull => {
                    if self.is_pending(lo, hi) {
                        self.stats.pending_core_hits += 1;
                        1.0
                    } else if self.mark_pending(lo, hi) {
                        1.0
                    } else {
                        self.stats.pending_overflow += 1;
                        self.eps
                    }
                }
                Dissipation::Tc => {
                    let recent =
                        t - self.t_last[lo] <= self.tc_time || t - self.t_last[hi] <= self.tc_time;
                    self.t_last[lo] = t;
                    self.t_last[hi] = t;
                    if recent {
                        self.stats.tc_elastic += 1;
                        1.0
                    } else {
                        self.eps
                    }
                }
            }
        };
        self.apply_normal_impulse(lo, hi, nrm, 0.5 * (1.0 + e) * gn, dist, t);
        if e < 1.0 {
            self.lose_energy(0.25 * (1.0 - e * e) * gn * gn, t);
        }
    }

    /// Hull exit of the pending pair (lo, hi): g_n → ε g_n on the receding normal velocity.
    fn hull_exit(&mut self, lo: usize, hi: usize, t: f64) {
        self.stats.hull_exits += 1;
        self.unmark_pending(lo, hi);
        let r = self.separation(self.p[lo].r, self.p[hi].r);
        let dist = dot(r, r).sqrt();
        let nrm = [r[0] / dist, r[1] / dist, r[2] / dist];
        let (vl, vh) = (self.p[lo].v, self.p[hi].v);
        let gn = dot([vl[0] - vh[0], vl[1] - vh[1], vl[2] - vh[2]], nrm);
        if gn > 0.0 && self.eps < 1.0 {
            self.apply_normal_impulse(lo, hi, nrm, 0.5 * (1.0 - self.eps) * gn, dist, t);
            self.lose_energy(0.25 * (1.0 - self.eps * self.eps) * gn * gn, t);
        }
    }

    /// v_lo −= s n, v_hi += s n; adds the virial r_ij·Δp_lo = −s |r|.
    #[inline(always)]
    fn apply_normal_impulse(
        &mut self,
        lo: usize,
        hi: usize,
        nrm: [f64; 3],
        s: f64,
        dist: f64,
        _t: f64,
    ) {
        for k in 0..3 {
            self.p[lo].v[k] -= s * nrm[k];
            self.p[hi].v[k] += s * nrm[k];
        }
        self.stats.virial -= s * dist;
    }

    #[inline(always)]
    fn lose_energy(&mut self, de: f64, t: f64) {
        self.flush_energy(t);
        self.ekin -= de;
        self.stats.e_lost += de;
    }

    #[inline(always)]
    fn flush_energy(&mut self, t: f64) {
        self.stats.e_integral += self.ekin * (t - self.t_mark);
        self.t_mark = t;
    }

    /// One pair kick at time t: v_a += Δv, v_b −= Δv with Δv ~ N(0, v_Dr² I₃).
    fn kick(&mut self, t: f64) {
        self.t_now = t;
        self.stats.kicks += 1;
        let v_dr = self.drive.as_ref().expect("kick without driving").v_dr;
        let k = self.rng_kick.random_range(0..self.pairs.len());
        let [a, b] = self.pairs[k];
        let (a, b) = (a as usize, b as usize);
        let dv: [f64; 3] = std::array::from_fn(|_| {
            let z: f64 = StandardNormal.sample(&mut self.rng_kick);
            v_dr * z
        });
        self.stream_to(a, t);
        self.stream_to(b, t);
        let g = [
            self.p[a].v[0] - self.p[b].v[0],
            self.p[a].v[1] - self.p[b].v[1],
            self.p[a].v[2] - self.p[b].v[2],
        ];
        let gain = dot(g, dv) + dot(dv, dv);
        for k in 0..3 {
            self.p[a].v[k] += dv[k];
            self.p[b].v[k] -= dv[k];
        }
        self.flush_energy(t);
        self.ekin += gain;
        self.stats.e_kick += gain;
        // Both counters first, so that neither prediction records a stale counter of the other.
        self.p[a].counter = self.p[a].counter.wrapping_add(1);
        self.p[b].counter = self.p[b].counter.wrapping_add(1);
        for k in [a, b] {
            self.predict_pair(k);
            self.predict_cross(k);
            self.schedule(k);
        }
        self.schedule_kick();
    }

    /// Synchronisation point: stream everyone to t, sample the scalars, rebase all times to 0.
    fn sync(&mut self, t: f64) {
        self.t_now = t;
        self.stats.syncs += 1;
        self.flush_energy(t);
        let (mut v2, mut v4, mut mom) = (0.0, 0.0, [0.0; 3]);
        for i in 0..self.n {
            self.stream_to(i, t);
            let v = self.p[i].v;
            let s = dot(v, v);
            v2 += s;
            v4 += s * s;
            for k in 0..3 {
                mom[k] += v[k];
            }
        }
        let nf = self.n as f64;
        let exact = 0.5 * v2;
        // Books: kinetic energy change since the phase start against kicks minus losses.
        let (e0, _, _) = self.books_base;
        let books = ((exact - e0) - (self.stats.e_kick - self.stats.e_lost)).abs() / e0;
        self.stats.books_max_rel = self.stats.books_max_rel.max(books);
        self.ekin = exact;
        let temp = v2 / (3.0 * nf);
        self.stats.t_sum += temp;
        self.stats.t2_sum += temp * temp;
        self.stats.a2_sum += 0.6 * (v4 / nf) / (v2 / nf).powi(2) - 1.0;
        self.stats.scalar_samples += 1;
        self.note_momentum(mom);
        // Rebase.
        for i in 0..self.n {
            self.p[i].t = 0.0;
            let e = &mut self.ev[i];
            e.t_pair -= t;
            e.t_cross -= t;
            self.t_last[i] -= t;
        }
        self.next_kick -= t;
        self.t_origin -= t;
        self.t_end -= t;
        self.next_sample -= t;
        self.t_mark = 0.0;
        self.t_now = 0.0;
        self.next_sync = self.sync_dt;
        self.rebuild_queue();
    }

    fn note_momentum(&mut self, mom: [f64; 3]) {
        let m = mom.iter().fold(0.0f64, |a, &x| a.max(x.abs()));
        self.stats.momentum_max_abs = self.stats.momentum_max_abs.max(m);
    }

    fn rebuild_queue(&mut self) {
        let mut sum = 0.0;
        let mut cnt = 0usize;
        for i in 0..self.n {
            let k = self.ev[i].t_pair.min(self.ev[i].t_cross);
            self.keys[i] = k;
            if k.is_finite() {
                sum += k - self.t_now;
                cnt += 1;
            }
        }
        self.keys[self.n] = self
            .next_kick
            .min(self.next_sync)
            .min(self.next_sample)
            .min(self.t_end);
        // Calendar bucket width: about two events per bucket (speed.md; 0.5–4 measured flat).
        let mean = if cnt > 0 { sum / cnt as f64 } else { 1.0 };
        let width = (2.0 * mean / self.n as f64).max(1e-12);
        self.queue.rebuild(&self.keys, width);
    }

    fn take_sample(&mut self, observers: &mut [&mut dyn Observer]) {
        let t = self.next_sample;
        self.t_now = t;
        self.stats.samples += 1;
        if self.snap_pos.len() != self.n {
            self.snap_pos = vec![[0.0; 3]; self.n];
            self.snap_unw = vec![[0.0; 3]; self.n];
            self.snap_vel = vec![[0.0; 3]; self.n];
        }
        let mut mom = [0.0; 3];
        for i in 0..self.n {
            let r = self.pos_at(i, t);
            let v = self.p[i].v;
            for k in 0..3 {
                self.snap_unw[i][k] = r[k] + self.img[i][k] as f64 * self.l;
                let x = r[k] - self.l * (r[k] * self.inv_l).floor();
                self.snap_pos[i][k] = if x >= self.l { x - self.l } else { x };
                mom[k] += v[k];
            }
            self.snap_vel[i] = v;
        }
        self.note_momentum(mom);
        let s = self.next_sample_phase;
        let snap = Snapshot {
            t: s,
            box_l: self.l,
            pos: &self.snap_pos,
            unwrapped: &self.snap_unw,
            vel: &self.snap_vel,
        };
        for o in observers.iter_mut() {
            if o.next_sample_time() == Some(s) {
                o.observe(&snap);
            }
        }
        self.refresh_sample_time(observers);
    }

    /// Smallest pair distance over all neighbouring pairs now, O(N) (diagnostic).
    pub fn min_pair_distance(&mut self) -> f64 {
        let t = self.t_now;
        let mut dmin = f64::INFINITY;
        let mut buf = vec![0u32; self.cells.buffer_len()];
        for i in 0..self.n {
            let ri = self.pos_at(i, t);
            let nc = self.cells.gather27(self.p[i].cell, &mut buf);
            for &j in &buf[..nc] {
                if (j as usize) <= i {
                    continue;
                }
                let d = self.separation(ri, self.pos_at(j as usize, t));
                dmin = dmin.min(dot(d, d).sqrt());
            }
        }
        dmin
    }

    /// Check that every particle sits in its logical cell (up to round-off), O(N) (diagnostic).
    pub fn cells_consistent(&self) -> bool {
        let side = self.cells.side;
        (0..self.n).all(|i| {
            let r = self.pos_at(i, self.t_now);
            let (cx, cy, cz) = unpack(self.p[i].cell);
            [cx, cy, cz].iter().zip(r.iter()).all(|(&c, &x)| {
                let lo = c as f64 * side;
                x >= lo - 1e-9 && x <= lo + side + 1e-9
            }) && self.cells.occupants(self.p[i].cell).contains(&(i as u32))
        })
    }

    /// Velocities of all particles (a copy).
    pub fn velocities(&self) -> Vec<[f64; 3]> {
        self.p.iter().map(|q| q.v).collect()
    }

    /// Unwrapped positions of all particles now, r_i(t) + L·image_i (a copy), O(N).
    pub fn positions_now(&self) -> Vec<[f64; 3]> {
        (0..self.n)
            .map(|i| {
                let r = self.pos_at(i, self.t_now);
                std::array::from_fn(|k| r[k] + self.img[i][k] as f64 * self.l)
            })
            .collect()
    }
}

/// The kernel for a requested kind: AVX-512 when asked for (or `auto`) and available.
fn select_kernel(kind: KernelKind, n: usize) -> Result<Kernel, SimError> {
    #[cfg(target_arch = "x86_64")]
    {
        let fits = n < (1 << 28);
        match kind {
            KernelKind::Scalar => Ok(Kernel::Scalar),
            KernelKind::Auto if Kernel::avx512_available() && fits => Ok(Kernel::Avx512),
            KernelKind::Auto => Ok(Kernel::Scalar),
            KernelKind::Avx512 if Kernel::avx512_available() && fits => Ok(Kernel::Avx512),
            KernelKind::Avx512 => Err(SimError::Infeasible(
                "kernel = avx512 needs a processor with AVX-512F/VL and n < 2^28; use kernel = auto or scalar".into(),
            )),
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = n;
        match kind {
            KernelKind::Avx512 => Err(SimError::Infeasible(
                "kernel = avx512 is only available on x86_64".into(),
            )),
            _ => Ok(Kernel::Scalar),
        }
    }
}

/// The cell list for the parameters' box, or an error that says how to fix the input.
fn cell_list(params: &SimParams) -> Result<CellList, SimError> {
    let l = params.box_side();
    let hull = 1.0 + params.delta;
    CellList::new(l, hull).ok_or_else(|| {
        SimError::Infeasible(format!(
            "box side L = {l:.4} (n = {}, eta = {}) must hold between 3 and 1023 cells of side (1+delta)a = {hull}: \
             use n ≥ {} at this eta",
            params.n,
            params.eta,
            (params.eta * 6.0 / std::f64::consts::PI * (3.0 * hull).powi(3)).ceil() as u64
        ))
    })
}
