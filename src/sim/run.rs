//! One complete run in the paper's three phases (Sec. II): elastic equilibration from the
//! lattice, relaxation to the stationary state at ε with driving (optionally calibrating ξ0²),
//! and production, which alone is measured and observed.

use super::engine::{Engine, RunEnd};
use super::error::SimError;
use super::observer::Observer;
use super::params::{Dissipation, Phases, SimParams};
use super::stats::PhaseStats;
use crate::theory;
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// Number of windows the relaxation is cut into when calibrating ξ0².
pub const CALIBRATION_WINDOWS: usize = 10;

/// Serde for f64 fields that may be NaN (e.g. no relaxation, no sync point): JSON has no NaN,
/// so non-finite values are written as `null` and read back as NaN.
mod nan_as_null {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        if v.is_finite() {
            s.serialize_f64(*v)
        } else {
            s.serialize_none()
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
    }
}

fn is_zero_u64(x: &u64) -> bool {
    *x == 0
}

/// Everything a run reports (the `granfluid simulate --json` object; non-finite values are
/// `null`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunSummary {
    /// Crate version that produced the run.
    pub version: String,
    /// Number of spheres.
    pub n: usize,
    /// Volume fraction.
    #[serde(with = "nan_as_null")]
    pub eta: f64,
    /// Restitution of relaxation and production.
    #[serde(with = "nan_as_null")]
    pub eps: f64,
    /// Seed of all random streams.
    pub seed: u64,
    /// Box side L.
    #[serde(with = "nan_as_null")]
    pub box_l: f64,
    /// Relative hull width δ.
    #[serde(with = "nan_as_null")]
    pub delta: f64,
    /// Dissipation rule.
    pub dissipation: Dissipation,
    /// TC time (used only with the TC rule).
    #[serde(with = "nan_as_null")]
    pub tc_time: f64,
    /// Driving on during relaxation and production.
    pub drive: bool,
    /// Kick rate per particle f_Dr (0 without driving).
    #[serde(with = "nan_as_null")]
    pub f_dr: f64,
    /// ξ0² used in production (calibrated if `calibrated`; 0 without driving).
    #[serde(with = "nan_as_null")]
    pub xi0_sq: f64,
    /// The Enskog ξ0² = (1 − ε²) ω_E/3 for comparison.
    #[serde(with = "nan_as_null")]
    pub xi0_sq_enskog: f64,
    /// Whether ξ0² was calibrated during relaxation.
    pub calibrated: bool,
    /// Phase durations.
    #[serde(with = "nan_as_null")]
    pub t_eq: f64,
    /// Relaxation duration.
    #[serde(with = "nan_as_null")]
    pub t_relax: f64,
    /// Production duration.
    #[serde(with = "nan_as_null")]
    pub t_run: f64,
    /// Core collisions in production.
    pub collisions: u64,
    /// All events in production.
    pub events: u64,
    /// Events by kind in production.
    pub hull_exits: u64,
    /// Hull exits of production executed at their core contact (merged, not popped as events;
    /// included in `hull_exits`; written only when non-zero).
    #[serde(default, skip_serializing_if = "is_zero_u64")]
    pub merged_exits: u64,
    /// Merged exits of production undone because a kick or another particle's prediction could
    /// reach the pair inside the window (written only when non-zero).
    #[serde(default, skip_serializing_if = "is_zero_u64")]
    pub windows_reopened: u64,
    /// Cell crossings in production.
    pub crossings: u64,
    /// Pair kicks in production.
    pub kicks: u64,
    /// How kicks chose their pairs (written only when not global).
    #[serde(default, skip_serializing_if = "super::drive::Pairing::is_global")]
    pub pairing: super::drive::Pairing,
    /// Local pairing: mean squared separation ⟨d²⟩ of the kicked pairs in production (for the
    /// pair factor 1 − ⟨sin qd/qd⟩ of `theory::transverse`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kick_d2_mean: Option<f64>,
    /// Local pairing: the largest separation of a kicked pair in production.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kick_d_max: Option<f64>,
    /// Local pairing: kicked particles redrawn in production because their block of cells held
    /// no other particle.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kick_redraws: Option<u64>,
    /// Stale predictions popped in production.
    pub invalid: u64,
    /// Wall-clock seconds of production.
    #[serde(with = "nan_as_null")]
    pub wall_s: f64,
    /// Wall-clock seconds of the whole run (set-up and all phases).
    #[serde(with = "nan_as_null")]
    pub wall_total_s: f64,
    /// Core collisions per wall second in production.
    #[serde(with = "nan_as_null")]
    pub collisions_per_s: f64,
    /// Events per wall second in production.
    #[serde(with = "nan_as_null")]
    pub events_per_s: f64,
    /// Time-averaged kinetic temperature over production.
    #[serde(with = "nan_as_null")]
    pub temperature: f64,
    /// Temperature at the end of the elastic equilibration (exactly 1 up to round-off).
    #[serde(with = "nan_as_null")]
    pub temperature_eq: f64,
    /// Time-averaged temperature over the relaxation.
    #[serde(with = "nan_as_null")]
    pub temperature_relax: f64,
    /// Compressibility factor Z = p/(nT) from the collisional virial.
    #[serde(with = "nan_as_null")]
    pub z_pressure: f64,
    /// Collisions per particle per unit time.
    #[serde(with = "nan_as_null")]
    pub collision_rate: f64,
    /// Enskog collision frequency ω_E(η, T = measured temperature).
    #[serde(with = "nan_as_null")]
    pub omega_e: f64,
    /// Largest |total momentum component| at any synchronisation or sample time.
    #[serde(with = "nan_as_null")]
    pub momentum_max_abs: f64,
    /// Largest overlap 1 − min r_ij found at the end of production (0 if none).
    #[serde(with = "nan_as_null")]
    pub max_overlap: f64,
    /// |ΔE_kin − (E_kick − E_lost)| / E_kin over production.
    #[serde(with = "nan_as_null")]
    pub energy_books_error: f64,
    /// Energy put in by kicks in production.
    #[serde(with = "nan_as_null")]
    pub e_kick: f64,
    /// Energy lost in dissipative events in production.
    #[serde(with = "nan_as_null")]
    pub e_lost: f64,
    /// Core hits of already pending pairs in production.
    pub pending_core_hits: u64,
    /// Contacts dissipated at the core because a pending list was full (should be 0).
    pub pending_overflow: u64,
    /// Collisions made elastic by the TC rule in production.
    pub tc_elastic: u64,
    /// Mean Sonine coefficient a2 over production.
    #[serde(with = "nan_as_null")]
    pub a2: f64,
    /// Synchronisation points in production.
    pub syncs: u64,
}

/// Result of [`run_phases`]: the summary and the engine in its final state.
pub struct RunOutcome {
    /// What the run reports.
    pub summary: RunSummary,
    /// Production statistics.
    pub production: PhaseStats,
    /// The engine after production.
    pub engine: Engine,
    /// The scalars at every synchronisation point of the three phases, in order, with phase
    /// times counted from each phase's start (`timeseries.parquet`).
    pub timeline: Vec<(Phase, super::engine::SyncSample)>,
}

/// The phases of a run, in their order (for progress reports and checkpoints).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Phase {
    /// Elastic equilibration.
    Equilibration,
    /// Relaxation at ε with driving.
    Relaxation,
    /// Production.
    Production,
}

impl Phase {
    /// Short name.
    pub fn name(self) -> &'static str {
        match self {
            Phase::Equilibration => "equilibration",
            Phase::Relaxation => "relaxation",
            Phase::Production => "production",
        }
    }
}

/// Called between chunks of a phase with (phase, time done, phase duration); returning false
/// stops the run with [`SimError::Interrupted`].
pub type ProgressHook<'a> = dyn FnMut(Phase, f64, f64) -> bool + 'a;

/// Number of chunks a phase is run in. Chunking does not change the trajectory: the end of a
/// chunk is a global event that touches no particle.
const CHUNKS: usize = 50;

/// Where a run stands when a checkpoint is taken: the stretch being run and what the finished
/// phases measured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunCursor {
    /// The phase being run.
    pub phase: Phase,
    /// The stretch of the phase: chunk 1…50, or calibration window 0…9.
    pub step: usize,
    /// Temperature at the end of the equilibration (NaN before).
    pub temperature_eq: f64,
    /// Mean temperature of an uncalibrated relaxation (NaN before or when calibrated).
    pub temperature_relax: f64,
    /// The calibration's estimates of ξ0² from its late windows so far.
    pub late: Vec<f64>,
    /// The synchronisation points of the stretches before.
    pub timeline: Vec<(Phase, super::engine::SyncSample)>,
    /// Wall seconds of production spent before this process (0 outside production).
    pub wall_production_s: f64,
    /// Wall seconds of the run spent before this process.
    pub wall_total_s: f64,
}

/// A run's complete state at a synchronisation point: the engine, where the run stands and
/// every observer's accumulators (each observer's own bytes, [`Observer::save_state`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunCheckpoint {
    /// The engine.
    pub engine: super::checkpoint::EngineState,
    /// Where the run stands.
    pub cursor: RunCursor,
    /// The observers' states, in the order the observers were given.
    pub observers: Vec<serde_bytes::ByteBuf>,
}

/// Writes a checkpoint (the file format and its place are the caller's).
pub type SaveHook<'a> = dyn FnMut(&RunCheckpoint) -> Result<(), SimError> + 'a;

/// Checkpoints and early stops of a run ([`run_phases_controlled`]).
pub struct Control<'a> {
    /// Asked at every synchronisation point whether to pause there, to save or to stop.
    pub pause: super::engine::PauseCheck,
    /// Asked at each pause: stop the run there (after saving, with `save`)?
    pub stop: &'a dyn Fn() -> bool,
    /// Writes a checkpoint at each pause; `None`: a pause only stops the run (if `stop`).
    pub save: Option<&'a mut SaveHook<'a>>,
    /// Continue from this checkpoint instead of starting from the beginning.
    pub resume: Option<RunCheckpoint>,
}

/// Run the three phases; only production feeds the observers and the summary.
pub fn run_phases(
    params: &SimParams,
    phases: &Phases,
    observers: &mut [&mut dyn Observer],
) -> Result<RunOutcome, SimError> {
    run_phases_with(params, phases, observers, &mut |_, _, _| true)
}

/// [`run_phases`] with a progress hook that can also stop the run.
pub fn run_phases_with(
    params: &SimParams,
    phases: &Phases,
    observers: &mut [&mut dyn Observer],
    hook: &mut ProgressHook<'_>,
) -> Result<RunOutcome, SimError> {
    run_phases_from(params, phases, None, observers, hook)
}

/// [`run_phases_with`] from a given configuration (`None`: the FCC lattice of
/// [`Engine::new`]); the three phases run as always (`t_eq = 0` skips the equilibration).
pub fn run_phases_from(
    params: &SimParams,
    phases: &Phases,
    from: Option<&super::StartState>,
    observers: &mut [&mut dyn Observer],
    hook: &mut ProgressHook<'_>,
) -> Result<RunOutcome, SimError> {
    run_phases_controlled(params, phases, from, observers, hook, None)
}

/// [`run_phases_from`] with checkpoints and early stops ([`Control`]): at every
/// synchronisation point where `pause` says so, the run saves a [`RunCheckpoint`] and either
/// continues or, if `stop` says so, ends with [`SimError::Checkpointed`] (or
/// [`SimError::Interrupted`] without `save`). From `resume` it continues where that checkpoint
/// was taken (`from` is then not used); the outcome is bit-identical to the uninterrupted
/// run's, apart from wall-clock figures.
pub fn run_phases_controlled(
    params: &SimParams,
    phases: &Phases,
    from: Option<&super::StartState>,
    observers: &mut [&mut dyn Observer],
    hook: &mut ProgressHook<'_>,
    control: Option<Control<'_>>,
) -> Result<RunOutcome, SimError> {
    phases.validate()?;
    let start = Instant::now();
    let (mut control, resume) = match control {
        Some(mut c) => {
            let r = c.resume.take();
            (Some(c), r)
        }
        None => (None, None),
    };
    let (mut e, cursor, resume_at) = match resume {
        None => {
            let mut e = match from {
                None => Engine::new(params)?,
                Some(s) => Engine::from_configuration(params, s)?,
            };
            e.record_timeline();
            let cursor = RunCursor {
                phase: Phase::Equilibration,
                step: 0,
                temperature_eq: f64::NAN,
                temperature_relax: f64::NAN,
                late: Vec::new(),
                timeline: Vec::new(),
                wall_production_s: 0.0,
                wall_total_s: 0.0,
            };
            (e, cursor, None)
        }
        Some(ck) => {
            let e = Engine::restore(params, &ck.engine)?;
            if ck.observers.len() != observers.len() {
                return Err(SimError::Checkpoint(format!(
                    "it holds {} observers, the run has {}",
                    ck.observers.len(),
                    observers.len()
                )));
            }
            for (o, b) in observers.iter_mut().zip(&ck.observers) {
                o.restore_state(b).map_err(SimError::Checkpoint)?;
            }
            let at = (ck.cursor.phase, ck.cursor.step);
            (e, ck.cursor, Some(at))
        }
    };
    if let Some(c) = control.as_mut() {
        e.set_pause_check(Some(std::mem::replace(&mut c.pause, Box::new(|| false))));
    }
    let mut p = Pipeline {
        e,
        cursor,
        resume_at,
        control,
        hook,
        started: start,
        production_started: None,
    };
    let result = p.phases(params, phases, observers);
    p.e.set_pause_check(None);
    let (calibrated, xi0_sq_enskog) = result?;
    let Pipeline { e, cursor, .. } = p;
    let mut e = e;
    let wall_s = cursor.wall_production_s;
    let temperature_eq = cursor.temperature_eq;
    let temperature_relax = cursor.temperature_relax;
    let timeline = cursor.timeline;
    let wall_total = cursor.wall_total_s + start.elapsed().as_secs_f64();
    let s = e.stats().clone();
    let n = params.n;
    let max_overlap = (1.0 - e.min_pair_distance()).max(0.0);
    let temperature = s.temperature(n);
    let summary = RunSummary {
        version: env!("CARGO_PKG_VERSION").to_string(),
        n,
        eta: params.eta,
        eps: params.eps,
        seed: params.seed,
        box_l: e.box_side(),
        delta: params.delta,
        dissipation: params.dissipation,
        tc_time: params.tc_time,
        drive: params.drive,
        f_dr: e.f_dr(),
        xi0_sq: e.xi0_sq(),
        xi0_sq_enskog,
        calibrated,
        t_eq: phases.t_eq,
        t_relax: phases.t_relax,
        t_run: phases.t_run,
        collisions: s.collisions,
        events: s.events(),
        hull_exits: s.hull_exits,
        merged_exits: s.merged_exits,
        windows_reopened: s.windows_reopened,
        crossings: s.crossings,
        kicks: s.kicks,
        pairing: params.pairing,
        kick_d2_mean: (params.pairing == super::drive::Pairing::Local && s.kicks > 0)
            .then(|| s.kick_d2_sum / s.kicks as f64),
        kick_d_max: (params.pairing == super::drive::Pairing::Local && s.kicks > 0)
            .then_some(s.kick_d_max),
        kick_redraws: (params.pairing == super::drive::Pairing::Local).then_some(s.kick_redraws),
        invalid: s.invalid,
        wall_s,
        wall_total_s: wall_total,
        collisions_per_s: s.collisions as f64 / wall_s,
        events_per_s: s.events() as f64 / wall_s,
        temperature,
        temperature_eq,
        temperature_relax,
        z_pressure: s.z_pressure(n),
        collision_rate: s.collision_rate(n),
        omega_e: theory::omega_e(params.eta, temperature),
        momentum_max_abs: s.momentum_max_abs,
        max_overlap,
        energy_books_error: s.energy_books_error().max(s.books_max_rel),
        e_kick: s.e_kick,
        e_lost: s.e_lost,
        pending_core_hits: s.pending_core_hits,
        pending_overflow: s.pending_overflow,
        tc_elastic: s.tc_elastic,
        a2: s.a2(),
        syncs: s.syncs,
    };
    Ok(RunOutcome {
        summary,
        production: s,
        engine: e,
        timeline,
    })
}

/// A run in progress: the engine, where it stands, and what pauses do.
struct Pipeline<'c, 'h> {
    e: Engine,
    cursor: RunCursor,
    /// The stretch a restored checkpoint continues (consumed by its [`Pipeline::stretch`]).
    resume_at: Option<(Phase, usize)>,
    control: Option<Control<'c>>,
    hook: &'h mut ProgressHook<'h>,
    started: Instant,
    production_started: Option<Instant>,
}

impl Pipeline<'_, '_> {
    /// The three phases from wherever the run stands; returns (calibrated, Enskog ξ0²).
    fn phases(
        &mut self,
        params: &SimParams,
        phases: &Phases,
        observers: &mut [&mut dyn Observer],
    ) -> Result<(bool, f64), SimError> {
        // A restored run skips the phases before its checkpoint and does not start its own again.
        let resumed = self.resume_at.map(|r| r.0);
        let todo = |p: Phase| resumed.is_none_or(|r| r <= p);
        let entering = |p: Phase| resumed != Some(p);
        // 1. Elastic equilibration (ε = 1, no driving).
        if todo(Phase::Equilibration) {
            if entering(Phase::Equilibration) {
                self.e.begin_phase();
            }
            self.chunked(Phase::Equilibration, phases.t_eq, observers)?;
            self.take_timeline(Phase::Equilibration, 0.0);
            self.cursor.temperature_eq = self.e.temperature_now();
        }
        // 2. Relaxation at ε with driving.
        let xi0_sq_enskog = theory::xi0_sq(params.eta, params.eps, 1.0);
        let calibrated =
            phases.calibrate && params.drive && params.eps < 1.0 && phases.t_relax > 0.0;
        if todo(Phase::Relaxation) {
            if entering(Phase::Relaxation) {
                let xi0_sq = params.xi0_sq_value();
                let f_dr = params.f_dr_value();
                self.e
                    .set_dynamics(params.eps, params.drive.then_some((xi0_sq, f_dr)))?;
                self.e.begin_phase();
            }
            if calibrated {
                self.calibrate(phases.t_relax, observers)?;
                self.cursor.temperature_relax = f64::NAN;
            } else {
                self.chunked(Phase::Relaxation, phases.t_relax, observers)?;
                self.take_timeline(Phase::Relaxation, 0.0);
                self.cursor.temperature_relax = self.e.stats().temperature(params.n);
            }
        }
        // 3. Production.
        if entering(Phase::Production) {
            self.e.begin_phase();
        }
        self.production_started = Some(Instant::now());
        self.chunked(Phase::Production, phases.t_run, observers)?;
        self.take_timeline(Phase::Production, 0.0);
        self.cursor.wall_production_s += self
            .production_started
            .take()
            .map_or(0.0, |t| t.elapsed().as_secs_f64());
        Ok((calibrated, xi0_sq_enskog))
    }

    /// Move the engine's recorded synchronisation points into the run's timeline, their times
    /// shifted by `shift`.
    fn take_timeline(&mut self, phase: Phase, shift: f64) {
        self.cursor
            .timeline
            .extend(self.e.take_timeline().into_iter().map(|mut s| {
                s.t += shift;
                (phase, s)
            }));
    }

    /// The progress hook; false stops the run.
    fn report(&mut self, phase: Phase, done: f64, total: f64) -> Result<(), SimError> {
        if (self.hook)(phase, done, total) {
            Ok(())
        } else {
            Err(SimError::Interrupted)
        }
    }

    /// A phase in [`CHUNKS`] stretches (from the restored one, if the checkpoint is in it);
    /// `observers` are the run's (only production feeds them).
    fn chunked(
        &mut self,
        phase: Phase,
        duration: f64,
        observers: &mut [&mut dyn Observer],
    ) -> Result<(), SimError> {
        let step = duration / CHUNKS as f64;
        let first = match self.resume_at {
            Some((p, k)) if p == phase => k,
            _ => 1,
        };
        self.report(phase, (first - 1) as f64 * step, duration)?;
        for k in first..=CHUNKS {
            // Chunks end at exact multiples of the step, the last one exactly at `duration`.
            let target = if k == CHUNKS {
                duration
            } else {
                k as f64 * step
            };
            let done = self.e.stats().duration;
            self.stretch(phase, k, target - done, observers)?;
            self.report(phase, target, duration)?;
        }
        Ok(())
    }

    /// One call of [`Engine::run`] (or the continuation of the restored one), saving and
    /// stopping at its pauses. `observers` are the run's: they are fed in production only, and
    /// saved at every pause.
    fn stretch(
        &mut self,
        phase: Phase,
        step: usize,
        duration: f64,
        observers: &mut [&mut dyn Observer],
    ) -> Result<(), SimError> {
        let feed = phase == Phase::Production;
        let mut end = if self.resume_at == Some((phase, step)) {
            self.resume_at = None;
            self.e.resume(if feed { observers } else { &mut [] })
        } else {
            self.e.run(duration, if feed { observers } else { &mut [] })
        };
        while end == RunEnd::Paused {
            self.pause(phase, step, observers)?;
            end = self.e.resume(if feed { observers } else { &mut [] });
        }
        Ok(())
    }

    /// At a pause: save a checkpoint if asked to, then stop if asked to.
    fn pause(
        &mut self,
        phase: Phase,
        step: usize,
        observers: &mut [&mut dyn Observer],
    ) -> Result<(), SimError> {
        let Some(c) = self.control.as_mut() else {
            return Ok(());
        };
        let saved = match c.save.as_mut() {
            None => false,
            Some(save) => {
                let engine = self.e.save_state().ok_or_else(|| {
                    SimError::Checkpoint("paused away from a synchronisation point".into())
                })?;
                let mut obs = Vec::with_capacity(observers.len());
                for o in observers.iter() {
                    obs.push(serde_bytes::ByteBuf::from(o.save_state().ok_or_else(
                        || {
                            SimError::Checkpoint(
                                "an observer of this run keeps no checkpoint (a trajectory dump)"
                                    .into(),
                            )
                        },
                    )?));
                }
                let cursor = RunCursor {
                    phase,
                    step,
                    wall_production_s: self.cursor.wall_production_s
                        + self
                            .production_started
                            .map_or(0.0, |t| t.elapsed().as_secs_f64()),
                    wall_total_s: self.cursor.wall_total_s + self.started.elapsed().as_secs_f64(),
                    ..self.cursor.clone()
                };
                save(&RunCheckpoint {
                    engine,
                    cursor,
                    observers: obs,
                })?;
                true
            }
        };
        if (c.stop)() {
            return Err(if saved {
                SimError::Checkpointed
            } else {
                SimError::Interrupted
            });
        }
        Ok(())
    }

    /// Calibrate ξ0² during the relaxation (see [`calibrate`]).
    fn calibrate(
        &mut self,
        t_relax: f64,
        observers: &mut [&mut dyn Observer],
    ) -> Result<(), SimError> {
        calibrate(self, t_relax, observers)
    }
}

/// Calibrate ξ0² during the relaxation so that the stationary temperature is 1.
///
/// The relaxation is cut into [`CALIBRATION_WINDOWS`] windows. In each, the measured dissipation
/// power per particle P and temperature T give the ξ0² that balances the loss at T = 1: hard
/// spheres lose energy at a rate ∝ T^{3/2} (collision rate ∝ √T, loss per collision ∝ T), and
/// kicks put in (3/2) m ξ0² per particle, so ξ0² = (2/3) P / T^{3/2}. Each window's estimate is
/// applied to the next window; the final value is the mean of the estimates of the second half
/// of the windows, and it stays frozen during production.
fn calibrate(
    p: &mut Pipeline<'_, '_>,
    t_relax: f64,
    observers: &mut [&mut dyn Observer],
) -> Result<(), SimError> {
    let n = p.e.n() as f64;
    let w = t_relax / CALIBRATION_WINDOWS as f64;
    let first = match p.resume_at {
        Some((Phase::Relaxation, k)) => k,
        _ => 0,
    };
    for k in first..CALIBRATION_WINDOWS {
        p.report(Phase::Relaxation, k as f64 * w, t_relax)?;
        if p.resume_at.is_none() {
            p.e.begin_phase();
        }
        p.stretch(Phase::Relaxation, k, w, observers)?;
        // Each window is a phase of its own for the engine: its times count from the window's
        // start, so the relaxation's times are shifted by the windows before.
        p.take_timeline(Phase::Relaxation, k as f64 * w);
        let s = p.e.stats();
        let t = s.temperature(p.e.n());
        let pw = s.e_lost / (n * s.duration);
        let est = (2.0 / 3.0) * pw / t.powf(1.5);
        if est.is_finite() && est > 0.0 {
            p.e.set_xi0_sq(est);
            if k >= CALIBRATION_WINDOWS / 2 {
                p.cursor.late.push(est);
            }
        }
    }
    let late = &p.cursor.late;
    if !late.is_empty() {
        let mean = late.iter().sum::<f64>() / late.len() as f64;
        p.e.set_xi0_sq(mean);
    }
    Ok(())
}
