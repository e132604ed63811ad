//! One complete run in the paper's three phases (Sec. II): elastic equilibration from the
//! lattice, relaxation to the stationary state at ε with driving (optionally calibrating ξ0²),
//! and production, which alone is measured and observed.

use super::engine::Engine;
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

/// The phases of a run, for progress reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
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

fn run_chunked(
    e: &mut Engine,
    phase: Phase,
    duration: f64,
    observers: &mut [&mut dyn Observer],
    hook: &mut ProgressHook<'_>,
) -> Result<(), SimError> {
    if !hook(phase, 0.0, duration) {
        return Err(SimError::Interrupted);
    }
    let step = duration / CHUNKS as f64;
    for k in 1..=CHUNKS {
        // Chunks end at exact multiples of the step, the last one exactly at `duration`.
        let target = if k == CHUNKS {
            duration
        } else {
            k as f64 * step
        };
        let done = e.stats().duration;
        e.run(target - done, observers);
        if !hook(phase, target, duration) {
            return Err(SimError::Interrupted);
        }
    }
    Ok(())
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
    phases.validate()?;
    let start = Instant::now();
    let mut e = match from {
        None => Engine::new(params)?,
        Some(s) => Engine::from_configuration(params, s)?,
    };
    e.record_timeline();
    let mut timeline = Vec::new();
    // 1. Elastic equilibration (ε = 1, no driving).
    e.begin_phase();
    run_chunked(&mut e, Phase::Equilibration, phases.t_eq, &mut [], hook)?;
    timeline.extend(
        e.take_timeline()
            .into_iter()
            .map(|s| (Phase::Equilibration, s)),
    );
    let temperature_eq = e.temperature_now();
    // 2. Relaxation at ε with driving.
    let xi0_sq_enskog = theory::xi0_sq(params.eta, params.eps, 1.0);
    let xi0_sq = params.xi0_sq_value();
    let f_dr = params.f_dr_value();
    e.set_dynamics(params.eps, params.drive.then_some((xi0_sq, f_dr)))?;
    let calibrated = phases.calibrate && params.drive && params.eps < 1.0 && phases.t_relax > 0.0;
    e.begin_phase();
    let temperature_relax = if calibrated {
        calibrate(&mut e, phases.t_relax, hook, &mut timeline)?;
        f64::NAN
    } else {
        run_chunked(&mut e, Phase::Relaxation, phases.t_relax, &mut [], hook)?;
        timeline.extend(
            e.take_timeline()
                .into_iter()
                .map(|s| (Phase::Relaxation, s)),
        );
        e.stats().temperature(params.n)
    };
    // 3. Production.
    e.begin_phase();
    let t0 = Instant::now();
    run_chunked(&mut e, Phase::Production, phases.t_run, observers, hook)?;
    timeline.extend(
        e.take_timeline()
            .into_iter()
            .map(|s| (Phase::Production, s)),
    );
    let wall_s = t0.elapsed().as_secs_f64();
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
        wall_total_s: start.elapsed().as_secs_f64(),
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

/// Calibrate ξ0² during the relaxation so that the stationary temperature is 1.
///
/// The relaxation is cut into [`CALIBRATION_WINDOWS`] windows. In each, the measured dissipation
/// power per particle P and temperature T give the ξ0² that balances the loss at T = 1: hard
/// spheres lose energy at a rate ∝ T^{3/2} (collision rate ∝ √T, loss per collision ∝ T), and
/// kicks put in (3/2) m ξ0² per particle, so ξ0² = (2/3) P / T^{3/2}. Each window's estimate is
/// applied to the next window; the final value is the mean of the estimates of the second half
/// of the windows, and it stays frozen during production.
fn calibrate(
    e: &mut Engine,
    t_relax: f64,
    hook: &mut ProgressHook<'_>,
    timeline: &mut Vec<(Phase, super::engine::SyncSample)>,
) -> Result<(), SimError> {
    let n = e.n() as f64;
    let w = t_relax / CALIBRATION_WINDOWS as f64;
    let mut late = Vec::new();
    for k in 0..CALIBRATION_WINDOWS {
        if !hook(Phase::Relaxation, k as f64 * w, t_relax) {
            return Err(SimError::Interrupted);
        }
        e.begin_phase();
        e.run(w, &mut []);
        // Each window is a phase of its own for the engine: its times count from the window's
        // start, so the relaxation's times are shifted by the windows before.
        timeline.extend(e.take_timeline().into_iter().map(|mut s| {
            s.t += k as f64 * w;
            (Phase::Relaxation, s)
        }));
        let s = e.stats();
        let t = s.temperature(e.n());
        let p = s.e_lost / (n * s.duration);
        let est = (2.0 / 3.0) * p / t.powf(1.5);
        if est.is_finite() && est > 0.0 {
            e.set_xi0_sq(est);
            if k >= CALIBRATION_WINDOWS / 2 {
                late.push(est);
            }
        }
    }
    if !late.is_empty() {
        let mean = late.iter().sum::<f64>() / late.len() as f64;
        e.set_xi0_sq(mean);
    }
    Ok(())
}
