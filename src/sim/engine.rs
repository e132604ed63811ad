//! The engine's state and its event loop (Lubachevsky 1991 with the refinements of methods.md
//! §1(c)): [`Engine::run`] pops the next event and dispatches it to the module that knows its
//! physics — [`super::events`] (crossings, pair events, kicks), [`super::systems`] (samples,
//! synchronisation points) — while [`super::predict`] schedules what comes next.
//!
//! * Local clocks ([`super::particle`]): particle i stores (r_i, t_i, v_i).
//! * One scheduled event per particle, the earlier of its next pair event (core collision or hull
//!   exit, with the partner's event counter at prediction time for lazy invalidation) and its next
//!   cell crossing. Crossings do not change trajectories, so they bump no counter; entering a cell
//!   scans only the 9 newly adjacent cells.
//! * Global events (pair kick, synchronisation point, observer sample, end of phase) share one
//!   extra queue slot, so the queue always yields the true next event.
//! * Collision rules in [`super::rules`], driving in [`super::drive`], synchronisation, sampling
//!   and energy books in [`super::systems`], periodic geometry in [`super::geometry`].
//! * Stable event detection (Bannerman et al. 2014): an overlapping, approaching pair collides
//!   now (t = 0); an overlapping, receding pair is left alone; no event time is ever negative.
//!
//! No allocation happens in the event loop.

use super::cells::CellList;
use super::drive::PairDriving;
use super::error::SimError;
use super::geometry::PeriodicBox;
use super::init;
use super::kernel::Kernel;
use super::observer::Observer;
use super::params::{QueueKind, SimParams};
use super::particle::{Particle, Scheduled, dot};
use super::queue::{CalendarQueue, Queue, TreeQueue};
use super::rules::Rules;
use super::stats::PhaseStats;
use super::systems::{EnergyBooks, SnapshotBuffers};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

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

/// The engine: state, cells, queue and the rules of the dynamics. Times are in a√(m/T) and
/// measured from the last synchronisation point (see [`super::systems`]).
pub struct Engine {
    /// Number of spheres N.
    pub(super) n: usize,
    /// The periodic box (side L [a]).
    pub(super) geom: PeriodicBox,
    /// Restitution, dissipation rule and its state (pending pairs, TC clocks).
    pub(super) rules: Rules,
    /// Interval between synchronisation points [a√(m/T)].
    pub(super) sync_dt: f64,
    /// The particles at their local clocks.
    pub(super) particles: Vec<Particle>,
    /// The pair event and cell crossing scheduled for each particle.
    pub(super) scheduled: Vec<Scheduled>,
    /// Periodic image counters: the unwrapped position is r + L·image.
    pub(super) images: Vec<[i32; 3]>,
    /// The cell list (cell side ≥ (1+δ)a).
    pub(super) cells: CellList,
    /// The event queue: slot i < N for particle i, slot N for the next global event.
    pub(super) queue: Queue,
    /// The queue keys, kept for rebuilding the queue at synchronisation points [a√(m/T)].
    pub(super) queue_keys: Vec<f64>,
    /// The pair driving (pairs, kick stream, next kick time).
    pub(super) driving: PairDriving,
    /// The clock: time of the event being processed [a√(m/T)].
    pub(super) t_now: f64,
    /// Start of the current phase on the clock [a√(m/T)] (negative after rebases).
    pub(super) t_origin: f64,
    /// End of the current `run` call on the clock [a√(m/T)] (+∞ between calls).
    pub(super) t_end: f64,
    /// Next synchronisation point on the clock [a√(m/T)].
    pub(super) next_sync: f64,
    /// Next observer sample on the clock [a√(m/T)] (+∞ when no observer wants one).
    pub(super) next_sample: f64,
    /// The same sample time as phase time, exactly as the observer asked for it.
    pub(super) next_sample_phase: f64,
    /// Running kinetic energy and its integral.
    pub(super) books: EnergyBooks,
    /// Scratch list of candidate partners gathered from the cells.
    pub(super) candidates: Vec<u32>,
    /// Buffers of the observers' snapshots.
    pub(super) snapshot: SnapshotBuffers,
    /// Counters and integrals of the current phase.
    pub(super) stats: PhaseStats,
    /// The pair-prediction kernel.
    pub(super) kernel: Kernel,
    /// The scalars at every synchronisation point, when recorded ([`Engine::record_timeline`]).
    pub(super) timeline: Option<Vec<SyncSample>>,
    /// The cumulative phase statistics at the last synchronisation point (for the intervals).
    pub(super) last_sync: SyncMark,
    /// Asked at every synchronisation point whether to pause there ([`Engine::set_pause_check`]).
    pub(super) pause_check: Option<PauseCheck>,
    /// Execute hull exits at their core contact where possible ([`super::merge`]).
    pub(super) merge_exits: bool,
    /// What undoes each particle's merged exit while its window is open ([`super::merge`]).
    pub(super) windows: Vec<super::merge::ExitWindow>,
}

/// A test asked at every synchronisation point: true pauses the run there ([`RunEnd::Paused`]).
pub type PauseCheck = Box<dyn FnMut() -> bool + Send>;

/// How a call of [`Engine::run`] or [`Engine::resume`] ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunEnd {
    /// The stretch is done: the clock is at its end.
    Finished,
    /// Paused right after a synchronisation point because the pause check said so; the state
    /// can be saved ([`Engine::save_state`]) and [`Engine::resume`] continues the stretch.
    Paused,
}

/// The scalars of one synchronisation point: the instantaneous T and a2 of the velocities, and
/// Z and the collision rate over the interval since the previous point (or the phase start).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SyncSample {
    /// Phase time of the point [τ].
    pub t: f64,
    /// T = m⟨v²⟩/3 now [k_B T].
    pub temperature: f64,
    /// a2 = (3/5)⟨v⁴⟩/⟨v²⟩² − 1 now.
    pub a2: f64,
    /// Z = 1 + Σ r·Δp/(3 N T Δt) over the interval, T its mean temperature.
    pub z_pressure: f64,
    /// ω = 2 N_coll/(N Δt) over the interval [1/τ].
    pub collision_rate: f64,
}

/// Cumulative phase statistics at a synchronisation point.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct SyncMark {
    /// Phase time.
    pub t: f64,
    /// Core collisions.
    pub collisions: u64,
    /// Collisional virial Σ r·Δp.
    pub virial: f64,
    /// ∫ E_kin dt.
    pub e_integral: f64,
}

/// Largest core overlap of a given start configuration that is taken for round-off [a].
pub const OVERLAP_TOLERANCE: f64 = 1e-9;

/// A configuration to start a run from ([`Engine::from_configuration`]): positions [a], and
/// optionally velocities and image counters (r_unwrapped = r + L·image).
#[derive(Debug, Clone, PartialEq)]
pub struct StartState {
    /// Positions (folded into the box on start).
    pub pos: Vec<[f64; 3]>,
    /// Velocities; `None`: Maxwell at T = 1 from the run's seed.
    pub vel: Option<Vec<[f64; 3]>>,
    /// Image counters; `None`: zero.
    pub images: Option<Vec<[i32; 3]>>,
}

impl Engine {
    /// Set up N spheres on an FCC lattice with random vacancies, Maxwell velocities with zero
    /// total momentum rescaled to T = 1 exactly, the fixed pairing, the cell list and all
    /// predictions. The engine starts elastic (ε = 1) without driving; call
    /// [`Engine::set_dynamics`] to switch on restitution and driving.
    pub fn new(params: &SimParams) -> Result<Engine, SimError> {
        Engine::assemble(params, None, true)
    }

    /// Set up the engine from a given configuration instead of the lattice (`simulate --from`):
    /// its positions (folded into the box), velocities (Maxwell at T = 1 from the seed where
    /// `None`) and image counters (zero where `None`), with the pairing, cells and predictions
    /// of [`Engine::new`]. Refused: a count other than N, and two cores that overlap (more than
    /// round-off, 10⁻⁹ a), named by their indices.
    pub fn from_configuration(params: &SimParams, start: &StartState) -> Result<Engine, SimError> {
        Engine::assemble(params, Some(start), true)
    }

    /// The set-up of [`Engine::new`] (`from` = `None`) and [`Engine::from_configuration`];
    /// `check_overlap` = false skips the overlap test (a restored checkpoint).
    pub(super) fn assemble(
        params: &SimParams,
        from: Option<&StartState>,
        check_overlap: bool,
    ) -> Result<Engine, SimError> {
        params.validate()?;
        let n = params.n;
        let l = params.box_side();
        let cells = CellList::for_params(params)?;
        let seeded = |s| {
            let mut r = ChaCha8Rng::seed_from_u64(params.seed);
            r.set_stream(s);
            r
        };
        let (positions, velocities, images) = match from {
            None => (
                init::fcc_positions(n, l, &mut seeded(stream::PLACEMENT))?,
                init::maxwell_velocities(n, 1.0, &mut seeded(stream::VELOCITIES)),
                vec![[0; 3]; n],
            ),
            Some(s) => {
                if s.pos.len() != n
                    || s.vel.as_ref().is_some_and(|v| v.len() != n)
                    || s.images.as_ref().is_some_and(|v| v.len() != n)
                {
                    return Err(SimError::Infeasible(format!(
                        "the configuration has {} positions, the run n = {n}",
                        s.pos.len()
                    )));
                }
                let fold = |x: f64| {
                    let y = x.rem_euclid(l);
                    if y >= l { 0.0 } else { y }
                };
                let pos = s.pos.iter().map(|r| r.map(fold)).collect();
                let vel = s.vel.clone().unwrap_or_else(|| {
                    init::maxwell_velocities(n, 1.0, &mut seeded(stream::VELOCITIES))
                });
                (
                    pos,
                    vel,
                    s.images.clone().unwrap_or_else(|| vec![[0; 3]; n]),
                )
            }
        };
        let pairs = init::random_pairs(n, &mut seeded(stream::PAIRING));
        let queue = match params.queue {
            QueueKind::Tree => Queue::Tree(TreeQueue::new(n + 1)),
            QueueKind::Calendar => Queue::Calendar(CalendarQueue::new(n + 1, 1.0 / n as f64)),
        };
        let mut e = Engine {
            n,
            geom: PeriodicBox::new(l),
            rules: Rules::new(n, params.dissipation, params.delta, params.tc_time),
            sync_dt: params.sync_dt,
            particles: super::memory::filled(n, Particle::default()),
            scheduled: super::memory::filled(n, Scheduled::default()),
            images,
            candidates: vec![0; cells.buffer_len()],
            cells,
            queue,
            queue_keys: vec![f64::INFINITY; n + 1],
            driving: PairDriving::new(pairs, params.pairing, seeded(stream::KICKS)),
            t_now: 0.0,
            t_origin: 0.0,
            t_end: f64::INFINITY,
            next_sync: params.sync_dt,
            next_sample: f64::INFINITY,
            next_sample_phase: f64::INFINITY,
            books: EnergyBooks::default(),
            snapshot: SnapshotBuffers::default(),
            stats: PhaseStats::default(),
            kernel: Kernel::select(params.kernel, n)?,
            timeline: None,
            last_sync: SyncMark::default(),
            pause_check: None,
            merge_exits: params.merge_exits,
            windows: vec![super::merge::ExitWindow::default(); n],
        };
        for i in 0..n {
            let c = e.cells.cell_of(&positions[i]);
            e.particles[i] = Particle {
                r: positions[i],
                t: 0.0,
                v: velocities[i],
                counter: 0,
                cell: c,
            };
            e.cells.insert(c, i as u32);
        }
        if from.is_some()
            && check_overlap
            && let Some((i, j, d)) = e.closest_pair()
            && d < 1.0 - OVERLAP_TOLERANCE
        {
            return Err(SimError::Infeasible(format!(
                "spheres {i} and {j} of the configuration overlap: their distance is {d} a < a = 1 \
                 (by more than the tolerance {OVERLAP_TOLERANCE:e} a)"
            )));
        }
        e.books.ekin = e.kinetic_energy();
        for i in 0..n {
            e.predict_pair(i);
            e.predict_cross(i);
        }
        e.rebuild_queue();
        Ok(e)
    }

    /// Record the scalars at every synchronisation point from now on ([`SyncSample`]); off by
    /// default (the run pipeline switches it on for `timeseries.parquet`).
    pub fn record_timeline(&mut self) {
        self.timeline.get_or_insert_with(Vec::new);
    }

    /// The synchronisation points recorded since the last call (phase times of their phase).
    pub fn take_timeline(&mut self) -> Vec<SyncSample> {
        self.timeline
            .as_mut()
            .map(std::mem::take)
            .unwrap_or_default()
    }

    /// Check that the parameters can be realised (valid ranges, a box that holds the cell list,
    /// a lattice without overlap) without building the engine.
    pub fn check_feasible(params: &SimParams) -> Result<(), SimError> {
        params.validate()?;
        CellList::for_params(params)?;
        init::fcc_cells(params.n, params.box_side()).map(|_| ())
    }

    /// Number of particles.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Box side L.
    pub fn box_side(&self) -> f64 {
        self.geom.side
    }

    /// The fixed driving pairs (p(i) of the paper).
    pub fn pairs(&self) -> &[[u32; 2]] {
        &self.driving.pairs
    }

    /// Current restitution ε.
    pub fn eps(&self) -> f64 {
        self.rules.eps
    }

    /// Current driving strength ξ0² (0 when driving is off).
    pub fn xi0_sq(&self) -> f64 {
        self.driving.drive.as_ref().map_or(0.0, |d| d.xi0_sq)
    }

    /// Current kick rate per particle f_Dr (0 when driving is off).
    pub fn f_dr(&self) -> f64 {
        self.driving.drive.as_ref().map_or(0.0, |d| d.f_dr)
    }

    /// The prediction kernel in use.
    pub fn kernel(&self) -> Kernel {
        self.kernel
    }

    /// Statistics of the current phase.
    pub fn stats(&self) -> &PhaseStats {
        &self.stats
    }

    /// Set restitution and driving (`None` = no driving; `Some((ξ0², f_Dr))`). Takes effect from
    /// now; predictions do not depend on ε, so nothing is re-predicted. The ranges are those of
    /// [`SimParams::validate`].
    pub fn set_dynamics(&mut self, eps: f64, drive: Option<(f64, f64)>) -> Result<(), SimError> {
        SimParams::check_eps(eps)?;
        self.rules.eps = eps;
        match drive {
            None => self.driving.switch_off(),
            Some((xi0_sq, f_dr)) => {
                SimParams::check_driving(self.n, Some(f_dr), Some(xi0_sq))?;
                self.driving.switch_on(self.n, xi0_sq, f_dr, self.t_now);
            }
        }
        self.update_global();
        Ok(())
    }

    /// Change ξ0² of an active driving, keeping f_Dr (used by the calibration).
    pub fn set_xi0_sq(&mut self, xi0_sq: f64) {
        self.driving.set_xi0_sq(xi0_sq);
    }

    /// Exact kinetic energy Σ v²/2 (m = 1), O(N).
    pub fn kinetic_energy(&self) -> f64 {
        0.5 * self.particles.iter().map(|q| dot(q.v, q.v)).sum::<f64>()
    }

    /// Kinetic temperature now, 2E/(3N).
    pub fn temperature_now(&self) -> f64 {
        2.0 * self.kinetic_energy() / (3.0 * self.n as f64)
    }

    /// Total momentum Σ v (m = 1).
    pub fn momentum(&self) -> [f64; 3] {
        let mut s = [0.0; 3];
        for q in &self.particles {
            for k in 0..3 {
                s[k] += q.v[k];
            }
        }
        s
    }

    /// Velocities of all particles (a copy).
    pub fn velocities(&self) -> Vec<[f64; 3]> {
        self.particles.iter().map(|q| q.v).collect()
    }

    /// Unwrapped positions of all particles now, r_i(t) + L·image_i (a copy), O(N).
    pub fn positions_now(&self) -> Vec<[f64; 3]> {
        (0..self.n)
            .map(|i| {
                let r = self.particles[i].position_at(self.t_now);
                std::array::from_fn(|k| self.geom.unwrap(r[k], self.images[i][k]))
            })
            .collect()
    }

    /// Start a new phase: reset the statistics and make `t = 0` the phase origin.
    pub fn begin_phase(&mut self) {
        self.t_origin = self.t_now;
        self.stats = PhaseStats::default();
        self.last_sync = SyncMark::default();
        let ekin = self.kinetic_energy();
        self.books = EnergyBooks {
            ekin,
            t_flushed: self.t_now,
            ekin_phase_start: ekin,
        };
        self.stats.ekin_start = ekin;
    }

    /// Ask `check` at every synchronisation point whether to pause there (`None`: never).
    pub fn set_pause_check(&mut self, check: Option<PauseCheck>) {
        self.pause_check = check;
    }

    /// Run the current phase for `duration` more time units, feeding the observers at their
    /// requested phase times. Returns at phase time (elapsed so far) + `duration`, or earlier,
    /// right after a synchronisation point, if the pause check asks for it.
    pub fn run(&mut self, duration: f64, observers: &mut [&mut dyn Observer]) -> RunEnd {
        // Room for every synchronisation point of this stretch: the loop itself never allocates.
        if let Some(tl) = self.timeline.as_mut() {
            tl.reserve((duration / self.sync_dt).ceil() as usize + 2);
        }
        self.t_end = self.t_now + duration;
        self.refresh_sample_time(observers);
        self.update_global();
        self.resume(observers)
    }

    /// Continue the stretch of the last [`Engine::run`] after a pause (or from a restored
    /// checkpoint), to its end: nothing is recomputed, so the trajectory is the one an
    /// uninterrupted call would have followed.
    pub fn resume(&mut self, observers: &mut [&mut dyn Observer]) -> RunEnd {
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
                } else if self.driving.next_kick <= t {
                    self.kick(t);
                } else if self.next_sync <= t {
                    self.sync(t);
                    if self.pause_check.as_mut().is_some_and(|f| f()) {
                        self.update_global();
                        return RunEnd::Paused;
                    }
                } else {
                    // End of the run.
                    self.t_now = t;
                    break;
                }
                self.update_global();
                continue;
            }
            // In large boxes the next event's records are far out of cache: ask for them now,
            // while this event runs (no effect on results).
            if let Some(j) = self.queue.likely_next(i).filter(|&j| j < self.n) {
                super::cells::prefetch(&self.particles[j]);
                super::cells::prefetch(&self.scheduled[j]);
            }
            let e = self.scheduled[i];
            if e.t_cross <= e.t_pair {
                self.cross(i, e);
            } else {
                self.pair_event(i, e);
            }
        }
        self.books.flush(self.t_now, &mut self.stats);
        self.stats.duration = self.t_now - self.t_origin;
        self.stats.ekin_end = self.kinetic_energy();
        self.t_end = f64::INFINITY;
        self.update_global();
        RunEnd::Finished
    }

    /// File the earliest global event (sample, kick, synchronisation, end of run) in slot N.
    pub(super) fn update_global(&mut self) {
        let tg = self.next_global();
        self.queue_keys[self.n] = tg;
        self.queue.update(self.n, tg);
    }

    /// Time of the earliest global event: kick, synchronisation point, sample or end of run.
    pub(super) fn next_global(&self) -> f64 {
        self.driving
            .next_kick
            .min(self.next_sync)
            .min(self.next_sample)
            .min(self.t_end)
    }

    /// The next sample time any observer wants, on the clock and as phase time.
    pub(super) fn refresh_sample_time(&mut self, observers: &[&mut dyn Observer]) {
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
}
