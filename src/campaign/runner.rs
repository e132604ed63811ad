//! Running a campaign: expand, skip what is complete, run the rest on a rayon pool.
//!
//! Every task runs from its own elastic equilibration. A task holds an advisory lock on
//! `locks/ID.lock` while it runs, so two processes given the same shard by mistake never work on
//! the same run (the second skips it). Runs are written with [`Store::write_run`]: tables first,
//! `run.json` last and atomically, so an interruption at any moment (Ctrl-C, SIGKILL, a full
//! disk) leaves at worst an incomplete folder that the next `campaign run` clears and redoes.
//! A run also writes checkpoints (`checkpoints/ID.gfck`, [`super::checkpoint`]) every few
//! minutes of wall time and when it is stopped; the next `campaign run` continues it from there,
//! bit-identically.

use super::checkpoint::CheckpointFiles;
use super::error::{CampaignError, io_err};
use super::plan::{Shard, Task, tasks};
use super::spec::Campaign;
use super::store::{RunFile, Store};
use crate::observe::{Correlators, ObserveConfig, RunMeta, Timed};
use crate::sim::{
    Control, Phase, Phases, RunCheckpoint, RunSummary, SimError, SimParams, run_phases_controlled,
};
use granfluid_io::Table;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::fs::{File, TryLockError};
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Duration;
use std::time::Instant;

/// Progress reports of a running campaign (the CLI draws them with indicatif).
pub trait Progress: Sync {
    /// The campaign starts: `total` tasks in scope, `done` of them already complete.
    fn start(&self, total: usize, done: usize);
    /// Worker `worker` starts `task`.
    fn task_begin(&self, worker: usize, task: &Task);
    /// Worker `worker` has simulated `done` of `total` time units of `phase`.
    fn task_update(&self, worker: usize, task: &Task, phase: Phase, done: f64, total: f64);
    /// Worker `worker` finished `task` (`None` if it was skipped or stopped).
    fn task_end(&self, worker: usize, task: &Task, summary: Option<&RunSummary>);
    /// Something the user should know about `task` (a damaged checkpoint skipped); printed to
    /// standard error by default.
    fn warn(&self, _worker: usize, task: &Task, msg: &str) {
        eprintln!("warning: run {}: {msg}", task.rel_dir());
    }
    /// A note about `task` (it continues from a checkpoint); silent by default.
    fn note(&self, _worker: usize, _task: &Task, _msg: &str) {}
}

/// No progress output.
pub struct NoProgress;

impl Progress for NoProgress {
    fn start(&self, _: usize, _: usize) {}
    fn task_begin(&self, _: usize, _: &Task) {}
    fn task_update(&self, _: usize, _: &Task, _: Phase, _: f64, _: f64) {}
    fn task_end(&self, _: usize, _: &Task, _: Option<&RunSummary>) {}
}

/// What a `campaign run` did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RunReport {
    /// Tasks in scope (after sharding).
    pub total: usize,
    /// Tasks found complete and skipped.
    pub skipped: usize,
    /// Tasks run now.
    pub ran: usize,
    /// Tasks left to another process holding their lock.
    pub busy: usize,
}

/// One run to execute, inside a campaign or not: its identity, physics and observation.
#[derive(Debug, Clone)]
pub struct RunSpec {
    /// Identity (η, ε, run, seed); it names the run in errors and in every per-run table.
    pub task: Task,
    /// Physics and engine parameters (their seed is the task's).
    pub params: SimParams,
    /// Phase durations.
    pub phases: Phases,
    /// The correlation functions to compute in production, if any.
    pub observe: Option<ObserveConfig>,
    /// Key–value metadata of every per-run file (see [`provenance`]).
    pub provenance: Vec<(String, String)>,
    /// Start from this configuration instead of the FCC lattice (`simulate --from`).
    pub start: Option<crate::sim::StartState>,
    /// Write configurations during production (`simulate --dump-every`).
    pub dump: Option<DumpSpec>,
}

/// Configurations to write during production: a frame every `every` time units into `path`
/// (extended XYZ, [`crate::extxyz`]).
#[derive(Debug, Clone, PartialEq)]
pub struct DumpSpec {
    /// Interval between frames [τ].
    pub every: f64,
    /// The trajectory file.
    pub path: std::path::PathBuf,
}

/// What makes a run the run it is: everything its outputs are made from, stored in its
/// checkpoints (a checkpoint of another identity is refused) and enough to rebuild the run from
/// one (`simulate --resume`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunIdentity {
    /// (η, ε, run, seed) and the id.
    pub task: Task,
    /// Physics and engine parameters.
    pub params: SimParams,
    /// Phase durations.
    pub phases: Phases,
    /// The observation, if any.
    pub observe: Option<ObserveConfig>,
    /// The per-run files' metadata (it names the campaign).
    pub provenance: Vec<(String, String)>,
}

impl RunSpec {
    /// The run's identity (its checkpoints carry it).
    pub fn identity(&self) -> RunIdentity {
        RunIdentity {
            task: self.task,
            params: self.params.clone(),
            phases: self.phases,
            observe: self.observe.clone(),
            provenance: self.provenance.clone(),
        }
    }
}

/// Default wall time between two checkpoints of a run [s].
pub const DEFAULT_CHECKPOINT_EVERY_S: f64 = 300.0;

/// Checkpoints and stops of one run ([`execute_run`]).
pub struct Checkpoints<'a> {
    /// Where its checkpoints go (and are resumed from, when present).
    pub files: CheckpointFiles,
    /// Wall time between checkpoints (`None`: only when stopped).
    pub every: Option<Duration>,
    /// Set by a stop signal: the run checkpoints at its next synchronisation point and stops.
    pub stop: Arc<AtomicBool>,
    /// Told of damaged checkpoint files that were skipped.
    pub warn: &'a (dyn Fn(&str) + Sync),
    /// Told where the run continues from, when it does.
    pub note: &'a (dyn Fn(&str) + Sync),
}

/// Checkpoint figures of one run.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CheckpointStats {
    /// The checkpoint the run continued from, if any.
    pub resumed_from: Option<std::path::PathBuf>,
    /// Checkpoints written.
    pub written: u64,
    /// Size of the last one [bytes].
    pub bytes: u64,
    /// Wall seconds of the longest checkpoint, from the pause to the renamed file (the state and
    /// the observers' accumulators collected, encoded, written, flushed to disk).
    pub write_s_max: f64,
    /// Wall seconds of all writes.
    pub write_s_total: f64,
}

/// What one run produced.
#[derive(Debug)]
pub struct RunOutput {
    /// The run's summary.
    pub summary: RunSummary,
    /// Its tables: `summary` and one per requested observable.
    pub files: Vec<RunFile>,
    /// Seconds spent in the observers' samples.
    pub observe_s: f64,
    /// Samples taken.
    pub observe_calls: u64,
    /// Seconds of the observers' final step (transforms and tables).
    pub finish_s: f64,
    /// Collective sampling plan (stride, maximum lag in samples) per shell, if observed.
    pub collective_plan: Option<Vec<(u64, usize)>>,
    /// Memory of the correlators [bytes].
    pub observe_memory_bytes: usize,
    /// Checkpoints resumed from and written.
    pub checkpoints: CheckpointStats,
}

/// Simulate one run and build its tables: the one run pipeline, used by campaigns
/// ([`execute`]) and by `granfluid simulate`.
pub fn execute_run(
    spec: &RunSpec,
    hook: &mut dyn FnMut(Phase, f64, f64) -> bool,
    checkpoints: Option<&Checkpoints<'_>>,
) -> Result<RunOutput, CampaignError> {
    let t = &spec.task;
    let ctx = || format!("run {}", t.rel_dir());
    let identity = RunMeta {
        eta: t.eta,
        eps: t.eps,
        n: spec.params.n,
        seed: t.seed,
        run: t.run as u64,
    };
    let corr = match &spec.observe {
        None => None,
        Some(cfg) => {
            let c =
                Correlators::new(cfg.clone(), identity, spec.params.box_side()).map_err(|e| {
                    CampaignError::Observe {
                        context: ctx(),
                        source: e,
                    }
                })?;
            Some(Timed::new(c))
        }
    };
    let collective_plan = corr
        .as_ref()
        .and_then(|k| k.inner.collective.as_ref().map(|c| c.plan()));
    let observe_memory_bytes = corr.as_ref().map_or(0, |k| k.inner.memory_bytes());
    let mut corr = corr;
    let mut dump = match &spec.dump {
        None => None,
        Some(d) => {
            let info = vec![
                ("eta".to_string(), t.eta.to_string()),
                ("eps".to_string(), t.eps.to_string()),
                ("seed".to_string(), t.seed.to_string()),
                ("phase".to_string(), "production".to_string()),
                (
                    "granfluid_version".to_string(),
                    env!("CARGO_PKG_VERSION").to_string(),
                ),
            ];
            let dump = crate::extxyz::Dump::create(&d.path, d.every, spec.phases.t_run, info)
                .map_err(io_err(&d.path))?;
            Some(dump)
        }
    };
    let mut observers: Vec<&mut dyn crate::sim::Observer> = Vec::new();
    if let Some(k) = corr.as_mut() {
        observers.push(k);
    }
    if let Some(d) = dump.as_mut() {
        observers.push(d);
    }
    let id = spec.identity();
    let mut ck_stats = CheckpointStats::default();
    let resume = match checkpoints {
        None => None,
        Some(c) => {
            let (loaded, warnings) = c.files.load(&id)?;
            for w in warnings {
                (c.warn)(&w);
            }
            loaded.map(|l| {
                (c.note)(&format!(
                    "continuing from the checkpoint {} ({}, stretch {} of the phase)",
                    l.path.display(),
                    l.run.cursor.phase.name(),
                    l.run.cursor.step
                ));
                ck_stats.resumed_from = Some(l.path);
                l.run
            })
        }
    };
    let stop_flag = checkpoints.map(|c| c.stop.clone());
    let stop = move || {
        stop_flag
            .as_ref()
            .is_some_and(|f| f.load(Ordering::Relaxed))
    };
    // When the last pause began (ns since `clock`), for the cost of a checkpoint.
    let clock = Instant::now();
    let paused_at = Arc::new(std::sync::atomic::AtomicU64::new(0));
    let mut save = |ck: &RunCheckpoint| -> Result<(), SimError> {
        let c = checkpoints.expect("save only with checkpoints");
        let bytes = c
            .files
            .write(&id, ck)
            .map_err(|e| SimError::Checkpoint(super::error::chain(&e)))?;
        ck_stats.written += 1;
        ck_stats.bytes = bytes;
        let since = paused_at.load(Ordering::Relaxed) as f64 * 1e-9;
        let dt = clock.elapsed().as_secs_f64() - since;
        ck_stats.write_s_max = ck_stats.write_s_max.max(dt);
        ck_stats.write_s_total += dt;
        Ok(())
    };
    let control = checkpoints.map(|c| {
        let flag = c.stop.clone();
        let every = c.every;
        let mut last = Instant::now();
        let paused_at = paused_at.clone();
        Control {
            pause: Box::new(move || {
                let due = flag.load(Ordering::Relaxed)
                    || match every {
                        Some(d) if last.elapsed() >= d => {
                            last = Instant::now();
                            true
                        }
                        _ => false,
                    };
                if due {
                    paused_at.store(clock.elapsed().as_nanos() as u64, Ordering::Relaxed);
                }
                due
            }),
            stop: &stop,
            // A trajectory dump is a file being appended to: such a run only stops.
            save: None,
            resume,
        }
    });
    let control = control.map(|mut c| {
        if spec.dump.is_none() {
            c.save = Some(&mut save);
        }
        c
    });
    let out = run_phases_controlled(
        &spec.params,
        &spec.phases,
        spec.start.as_ref(),
        &mut observers,
        hook,
        control,
    )
    .map_err(|e| CampaignError::Sim {
        context: ctx(),
        source: e,
    })?;
    drop(observers);
    if let Some(d) = dump {
        let path = d.path().to_path_buf();
        d.finish().map_err(io_err(&path))?;
    }
    let s = out.summary;
    let rows = out.timeline.len();
    let mut files = vec![
        RunFile {
            stem: "summary".into(),
            table: summary_table(t, &s),
            meta: spec.provenance.clone(),
        },
        RunFile {
            stem: crate::schema::TIMESERIES.into(),
            table: crate::schema::timeseries_table(identity.table(rows), &out.timeline),
            meta: spec.provenance.clone(),
        },
    ];
    let t_fin = Instant::now();
    let (mut observe_s, mut observe_calls) = (0.0, 0);
    if let Some(k) = corr.as_mut() {
        // The per-run files keep their identity columns (eta, eps, n, seed, run), so that a glob
        // over the runs folder reads as one dataset; the reducer treats seed and run as identity.
        for r in k.inner.results() {
            let mut md = spec.provenance.clone();
            md.extend(r.metadata);
            files.push(RunFile {
                stem: r.observable.name().into(),
                table: r.rows.into_table(Some(&r.meta)),
                meta: md,
            });
        }
        observe_s = k.seconds;
        observe_calls = k.calls;
    }
    Ok(RunOutput {
        summary: s,
        files,
        observe_s,
        observe_calls,
        finish_s: t_fin.elapsed().as_secs_f64(),
        collective_plan,
        observe_memory_bytes,
        checkpoints: ck_stats,
    })
}

/// Simulate one task of a campaign and build its tables: `summary` and one per requested
/// observable.
pub fn execute(
    c: &Campaign,
    t: &Task,
    hook: &mut dyn FnMut(Phase, f64, f64) -> bool,
    checkpoints: Option<&Checkpoints<'_>>,
) -> Result<(RunSummary, Vec<RunFile>), CampaignError> {
    let phases = c.phases_at(t.eta, t.eps);
    let observe = match &c.observe {
        None => None,
        Some(o) => Some(
            o.to_config(phases.t_run)
                .map_err(|e| CampaignError::Observe {
                    context: format!("run {}", t.rel_dir()),
                    source: e,
                })?,
        ),
    };
    let spec = RunSpec {
        task: *t,
        params: c.sim_params(t.eta, t.eps, t.seed),
        phases,
        observe,
        provenance: provenance(&c.name, t),
        start: None,
        dump: None,
    };
    let out = execute_run(&spec, hook, checkpoints)?;
    Ok((out.summary, out.files))
}

/// Key–value metadata every per-run file carries.
/// `campaign` is the campaign's name, or `(granfluid simulate)` for a single run.
pub fn provenance(campaign: &str, t: &Task) -> Vec<(String, String)> {
    // The version, commit and units are added to every file by `provenance::write_table`.
    vec![
        ("granfluid.campaign".into(), campaign.into()),
        (
            "granfluid.task".into(),
            serde_json::to_string(t).expect("task serialises"),
        ),
    ]
}

/// Names of the physics scalars of a run, in table order (no wall-clock quantities: the
/// tables must be bit-identical between reruns).
pub const SCALARS: [&str; 12] = [
    "temperature",
    "z_pressure",
    "collision_rate",
    "a2",
    "xi0_sq",
    "f_dr",
    "temperature_relax",
    "momentum_max_abs",
    "max_overlap",
    "energy_books_error",
    "hull_exits_per_collision",
    "pending_core_hits_per_collision",
];

/// The value of scalar `name` of a run summary.
pub fn scalar(s: &RunSummary, name: &str) -> f64 {
    let c = s.collisions.max(1) as f64;
    match name {
        "temperature" => s.temperature,
        "z_pressure" => s.z_pressure,
        "collision_rate" => s.collision_rate,
        "a2" => s.a2,
        "xi0_sq" => s.xi0_sq,
        "f_dr" => s.f_dr,
        "temperature_relax" => s.temperature_relax,
        "momentum_max_abs" => s.momentum_max_abs,
        "max_overlap" => s.max_overlap,
        "energy_books_error" => s.energy_books_error,
        "hull_exits_per_collision" => s.hull_exits as f64 / c,
        "pending_core_hits_per_collision" => s.pending_core_hits as f64 / c,
        _ => panic!("unknown scalar {name}"),
    }
}

/// One-row table of a run's scalars. Every per-run table carries its state point and run index
/// as columns (eta, eps, run), so a glob over the runs folder reads as one dataset without any
/// partition inference; the hive-style folder names repeat them for humans and path filters.
pub fn summary_table(t: &Task, s: &RunSummary) -> Table {
    let mut tab = Table::new()
        .f64("eta", vec![t.eta])
        .f64("eps", vec![t.eps])
        .u64("run", vec![t.run as u64])
        .u64("seed", vec![t.seed])
        .u64("n", vec![s.n as u64])
        .f64("t_run", vec![s.t_run])
        .u64("collisions", vec![s.collisions]);
    for name in SCALARS {
        tab = tab.f64(name, vec![scalar(s, name)]);
    }
    tab
}

/// How a `campaign run` stops and checkpoints its runs.
#[derive(Debug, Clone, Default)]
pub struct RunControl {
    /// Set by a stop signal: start no new run, checkpoint the running ones at their next
    /// synchronisation point and stop.
    pub stop: Arc<AtomicBool>,
    /// Wall time between two checkpoints of a run (`None`: only when stopped).
    pub checkpoint_every: Option<Duration>,
}

/// Run the campaign's missing tasks (those of `shard`, if given) with `jobs` workers; a task
/// with a checkpoint continues from it.
pub fn run_campaign(
    c: &Campaign,
    results: &Path,
    jobs: usize,
    shard: Option<Shard>,
    progress: &dyn Progress,
    control: &RunControl,
) -> Result<RunReport, CampaignError> {
    let stop: &AtomicBool = &control.stop;
    if jobs == 0 {
        return Err(CampaignError::Option {
            name: "--jobs".into(),
            value: "0".into(),
            range: "jobs ≥ 1".into(),
        });
    }
    let store = Store::new(results, c);
    store.prepare(c)?;
    let all: Vec<Task> = tasks(c)
        .into_iter()
        .filter(|t| shard.is_none_or(|s| s.contains(t)))
        .collect();
    let mut pending = Vec::new();
    for t in &all {
        if store.complete_record(t).is_none() {
            pending.push(*t);
        } else {
            // A kill between writing a run and deleting its checkpoints leaves them behind.
            store.checkpoint_files(t).remove()?;
        }
    }
    let mut report = RunReport {
        total: all.len(),
        skipped: all.len() - pending.len(),
        ..Default::default()
    };
    progress.start(all.len(), report.skipped);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .map_err(|e| CampaignError::Option {
            name: "--jobs".into(),
            value: jobs.to_string(),
            range: e.to_string(),
        })?;
    let ran = AtomicUsize::new(0);
    let busy = AtomicUsize::new(0);
    let failed = AtomicBool::new(false);
    let results: Vec<Result<(), CampaignError>> = pool.install(|| {
        pending
            .par_iter()
            .map(|t| {
                if stop.load(Ordering::Relaxed) || failed.load(Ordering::Relaxed) {
                    return Ok(());
                }
                let worker = rayon::current_thread_index().unwrap_or(0);
                let r = run_one(c, &store, t, worker, progress, control);
                match &r {
                    Ok(Outcome::Ran) => {
                        ran.fetch_add(1, Ordering::Relaxed);
                    }
                    Ok(Outcome::Busy) => {
                        busy.fetch_add(1, Ordering::Relaxed);
                    }
                    Ok(Outcome::Stopped) => {}
                    Err(_) => failed.store(true, Ordering::Relaxed),
                }
                r.map(|_| ())
            })
            .collect()
    });
    report.ran = ran.load(Ordering::Relaxed);
    report.busy = busy.load(Ordering::Relaxed);
    if let Some(e) = results.into_iter().find_map(Result::err) {
        return Err(e);
    }
    if stop.load(Ordering::Relaxed) && report.ran + report.skipped + report.busy < report.total {
        return Err(CampaignError::Interrupted { done: report.ran });
    }
    Ok(report)
}

enum Outcome {
    Ran,
    Busy,
    Stopped,
}

fn run_one(
    c: &Campaign,
    store: &Store,
    t: &Task,
    worker: usize,
    progress: &dyn Progress,
    control: &RunControl,
) -> Result<Outcome, CampaignError> {
    let lock_path = store.lock_path(t);
    let lock = File::create(&lock_path).map_err(io_err(&lock_path))?;
    match lock.try_lock() {
        Ok(()) => {}
        Err(TryLockError::WouldBlock) => return Ok(Outcome::Busy),
        Err(TryLockError::Error(e)) => {
            return Err(CampaignError::Io {
                path: lock_path,
                source: e,
            });
        }
    }
    // Another process may have finished it between our scan and the lock.
    if store.complete_record(t).is_some() {
        return Ok(Outcome::Busy);
    }
    progress.task_begin(worker, t);
    // A stop is the engine's to make: it checkpoints at its next synchronisation point first.
    let mut hook = |phase: Phase, done: f64, total: f64| {
        progress.task_update(worker, t, phase, done, total);
        true
    };
    let warn = |w: &str| progress.warn(worker, t, w);
    let note = |w: &str| progress.note(worker, t, w);
    let checkpoints = Checkpoints {
        files: store.checkpoint_files(t),
        every: control.checkpoint_every,
        stop: control.stop.clone(),
        warn: &warn,
        note: &note,
    };
    let res = execute(c, t, &mut hook, Some(&checkpoints));
    match res {
        Ok((summary, tables)) => {
            store.write_run(t, &summary, &tables)?;
            // The run is complete on disk: its checkpoints have served.
            checkpoints.files.remove()?;
            progress.task_end(worker, t, Some(&summary));
            Ok(Outcome::Ran)
        }
        Err(CampaignError::Sim {
            source: SimError::Interrupted | SimError::Checkpointed,
            ..
        }) => {
            progress.task_end(worker, t, None);
            Ok(Outcome::Stopped)
        }
        Err(e) => Err(e),
    }
}
