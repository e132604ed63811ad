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
use super::plan::{Shard, Task};
use super::spec::Campaign;
use super::store::{RunFile, Store};
use crate::observe::{Correlators, ObserveConfig, RunMeta, Timed};
use crate::sim::{
    Control, Phase, Phases, RunCheckpoint, RunSummary, SimError, SimParams, run_phases_controlled,
};
use granfluid_io::Table;
use serde::{Deserialize, Serialize};
use std::fs::{File, TryLockError};
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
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
    /// A batch of a point with accuracy targets was evaluated ([`super::target`]); silent by
    /// default.
    fn targets(&self, _point: &super::target::PointProgress) {}
}

/// No progress output.
pub struct NoProgress;

impl Progress for NoProgress {
    fn start(&self, _: usize, _: usize) {}
    fn task_begin(&self, _: usize, _: &Task) {}
    fn task_update(&self, _: usize, _: &Task, _: Phase, _: f64, _: f64) {}
    fn task_end(&self, _: usize, _: &Task, _: Option<&RunSummary>) {}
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
    /// Make only the runs (η, ε, run < P) of these points, none of the others, and decide
    /// nothing about targets (the pilot of `campaign plan`, [`super::pilot`]).
    pub pilot: Option<Vec<(f64, f64, u32)>>,
}

/// What a `campaign run` did.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RunReport {
    /// Tasks in scope (after sharding): every run of a point without targets, the runs of the
    /// batches so far of a point with targets.
    pub total: usize,
    /// Tasks found complete and skipped.
    pub skipped: usize,
    /// Tasks run now.
    pub ran: usize,
    /// Tasks left to another process holding their lock.
    pub busy: usize,
    /// The points with accuracy targets, as they stand at the end.
    pub targets: Vec<super::target::PointProgress>,
    /// Why `max_cpu_hours` stopped the campaign or points of it, if it did.
    pub limited: Vec<String>,
}

/// How often the CPU budget and the stop flag are looked at while runs are in progress.
const MONITOR_INTERVAL: Duration = Duration::from_millis(200);

/// A run in progress: its point, its start, its own stop flag.
struct Running {
    point: usize,
    started: Instant,
    stop: Arc<AtomicBool>,
}

/// The state a `campaign run` shares between its workers.
struct Shared<'a> {
    c: &'a Campaign,
    store: &'a Store,
    shard: Option<Shard>,
    progress: &'a dyn Progress,
    control: &'a RunControl,
    /// (η, ε) of every point, in campaign order.
    points: Vec<(f64, f64)>,
    /// Per targeted point: its progress (None: no targets).
    targets: Vec<Option<Mutex<super::target::PointProgress>>>,
    /// CPU seconds of the complete runs per point (all on disk, counted or not).
    cpu_done: Mutex<Vec<f64>>,
    running: Mutex<Vec<Running>>,
    /// Points stopped by their `max_cpu_hours`, and the campaign's.
    limited_points: Mutex<Vec<bool>>,
    limited_all: AtomicBool,
    limited: Mutex<Vec<String>>,
    /// Ids of every task handed to the pool, over all rounds.
    scheduled: &'a Mutex<std::collections::HashSet<u64>>,
    ran: AtomicUsize,
    busy: AtomicUsize,
    failed: AtomicBool,
    errors: Mutex<Vec<CampaignError>>,
}

impl Shared<'_> {
    fn point_of(&self, t: &Task) -> usize {
        self.points
            .iter()
            .position(|&(e, p)| e == t.eta && p == t.eps)
            .expect("task of the campaign")
    }

    fn in_scope(&self, t: &Task) -> bool {
        self.shard.is_none_or(|s| s.contains(t))
            && self.control.pilot.as_ref().is_none_or(|v| {
                v.iter()
                    .any(|x| x.0 == t.eta && x.1 == t.eps && t.run < x.2)
            })
    }

    /// The CPU hours limits, checked against the runs done and in progress; sets the stop
    /// flags of the runs they stop and says why, once.
    fn check_budget(&self) {
        let done = self.cpu_done.lock().expect("lock").clone();
        let running = self.running.lock().expect("lock");
        let mut used = done;
        for r in running.iter() {
            used[r.point] += r.started.elapsed().as_secs_f64();
        }
        if self.control.stop.load(Ordering::Relaxed) {
            running
                .iter()
                .for_each(|r| r.stop.store(true, Ordering::Relaxed));
        }
        if self.limited_all.load(Ordering::Relaxed) {
            // While a limit holds, every tick stops whatever run has started meanwhile.
            running
                .iter()
                .for_each(|r| r.stop.store(true, Ordering::Relaxed));
        }
        if let Some(h) = self.c.max_cpu_hours()
            && used.iter().sum::<f64>() >= h * 3600.0
            && !self.limited_all.swap(true, Ordering::Relaxed)
        {
            running
                .iter()
                .for_each(|r| r.stop.store(true, Ordering::Relaxed));
            let used_h = used.iter().sum::<f64>() / 3600.0;
            if let Err(e) = write_cpu_limit(self.store, h, used_h) {
                self.fail(e);
            }
            self.limited.lock().expect("lock").push(format!(
                "campaign {}: stopped by max_cpu_hours = {h}: {used_h:.4} CPU hours ({:.1} s) used; runs in progress wrote checkpoints, and a `campaign run` with a larger limit continues to the same result",
                self.c.name,
                used_h * 3600.0
            ));
        }
        let mut lp = self.limited_points.lock().expect("lock");
        for (k, &(eta, eps)) in self.points.iter().enumerate() {
            let Some(h) = self.c.targets_at(eta, eps).and_then(|t| t.max_cpu_hours) else {
                continue;
            };
            if lp[k] {
                running
                    .iter()
                    .filter(|r| r.point == k)
                    .for_each(|r| r.stop.store(true, Ordering::Relaxed));
                continue;
            }
            // A point that needs no more runs is not stopped by its limit (a point being
            // evaluated right now is looked at on the next tick).
            let finished = self.targets[k]
                .as_ref()
                .and_then(|m| m.try_lock().ok().map(|p| p.finished()))
                .unwrap_or(true);
            if used[k] >= h * 3600.0 && !finished {
                lp[k] = true;
                running
                    .iter()
                    .filter(|r| r.point == k)
                    .for_each(|r| r.stop.store(true, Ordering::Relaxed));
                self.limited.lock().expect("lock").push(format!(
                    "eta = {eta}, eps = {eps}: stopped by its max_cpu_hours = {h}: {:.4} CPU hours ({:.1} s) used",
                    used[k] / 3600.0,
                    used[k]
                ));
            }
        }
    }

    fn may_start(&self, point: usize) -> bool {
        !(self.control.stop.load(Ordering::Relaxed)
            || self.failed.load(Ordering::Relaxed)
            || self.limited_all.load(Ordering::Relaxed)
            || self.limited_points.lock().expect("lock")[point])
    }

    /// Run `t` on the pool; when it completes a batch of a targeted point, evaluate the batch
    /// and spawn the next one.
    fn spawn<'s>(&'s self, scope: &rayon::Scope<'s>, t: Task) {
        self.scheduled.lock().expect("lock").insert(t.id);
        scope.spawn(move |scope| {
            let point = self.point_of(&t);
            self.check_budget();
            if !self.may_start(point) {
                return;
            }
            let stop = Arc::new(AtomicBool::new(false));
            self.running.lock().expect("lock").push(Running {
                point,
                started: Instant::now(),
                stop: stop.clone(),
            });
            let worker = rayon::current_thread_index().unwrap_or(0);
            let out = run_one(
                self.c,
                self.store,
                &t,
                worker,
                self.progress,
                self.control,
                stop.clone(),
            );
            {
                // Remove this run's entry (found by its flag: others may have left meanwhile).
                let mut r = self.running.lock().expect("lock");
                if let Some(k) = r.iter().position(|x| Arc::ptr_eq(&x.stop, &stop)) {
                    r.remove(k);
                }
            }
            match out {
                Ok((Outcome::Ran, cpu)) => {
                    self.ran.fetch_add(1, Ordering::Relaxed);
                    self.cpu_done.lock().expect("lock")[point] += cpu;
                    if self.control.pilot.is_none()
                        && let Err(e) = self.advance(scope, point)
                    {
                        self.fail(e);
                    }
                }
                Ok((Outcome::Busy, _)) => {
                    self.busy.fetch_add(1, Ordering::Relaxed);
                }
                Ok((Outcome::Stopped, _)) => {}
                Err(e) => self.fail(e),
            }
        });
    }

    fn fail(&self, e: CampaignError) {
        self.failed.store(true, Ordering::Relaxed);
        self.errors.lock().expect("lock").push(e);
    }

    /// After a run of targeted point `point` completed: if its batch is now complete on disk,
    /// evaluate it, and start the next batch unless the targets are met or max_runs reached.
    fn advance<'s>(&'s self, scope: &rayon::Scope<'s>, point: usize) -> Result<(), CampaignError> {
        let Some(m) = &self.targets[point] else {
            return Ok(());
        };
        let mut p = m.lock().expect("lock");
        let super::target::PointOutcome::Running { batch_end } = p.outcome else {
            return Ok(());
        };
        let (eta, eps) = self.points[point];
        let mut runs = Vec::with_capacity(batch_end as usize);
        for r in 0..batch_end {
            let t = Task::new(self.c.seed, eta, eps, r);
            match self.store.complete_record(&t) {
                Some(rec) => runs.push((t, rec)),
                None => return Ok(()),
            }
        }
        let ev = super::target::evaluate(self.store, eta, eps, &p.targets, &runs)?;
        p.record(ev);
        self.progress.targets(&p);
        if let super::target::PointOutcome::Running { batch_end: next } = p.outcome {
            for r in batch_end..next {
                let t = Task::new(self.c.seed, eta, eps, r);
                if self.in_scope(&t) {
                    self.spawn(scope, t);
                }
            }
        }
        Ok(())
    }
}

/// The record a campaign stopped by its `max_cpu_hours` leaves: `RESULTS/NAME/cpu-limit.json`.
#[derive(Debug, Serialize, Deserialize)]
struct CpuLimit {
    max_cpu_hours: f64,
    used_cpu_hours: f64,
}

fn cpu_limit_path(store: &Store) -> std::path::PathBuf {
    store.root.join("cpu-limit.json")
}

fn write_cpu_limit(
    store: &Store,
    max_cpu_hours: f64,
    used_cpu_hours: f64,
) -> Result<(), CampaignError> {
    let v = CpuLimit {
        max_cpu_hours,
        used_cpu_hours,
    };
    let text = serde_json::to_string_pretty(&v).expect("serialises");
    Ok(granfluid_io::write_atomic(
        &cpu_limit_path(store),
        text.as_bytes(),
    )?)
}

/// Whether the campaign's `max_cpu_hours` was reached by an earlier `campaign run` at a limit
/// no smaller than today's (then it says so); with `clear`, a raised or removed limit deletes
/// the record.
pub fn cpu_limit_reached(
    c: &Campaign,
    store: &Store,
    clear: bool,
) -> Result<Option<String>, CampaignError> {
    let path = cpu_limit_path(store);
    let Ok(text) = std::fs::read_to_string(&path) else {
        return Ok(None);
    };
    let rec: Option<CpuLimit> = serde_json::from_str(&text).ok();
    match (rec, c.max_cpu_hours()) {
        (Some(r), Some(h)) if h <= r.max_cpu_hours => Ok(Some(format!(
            "campaign {}: stopped by max_cpu_hours = {h}: the limit was reached before ({:.4} CPU hours used at max_cpu_hours = {}); raise it to continue",
            c.name, r.used_cpu_hours, r.max_cpu_hours
        ))),
        _ if clear => {
            // Several shards may clear it at once: one that finds it gone is fine.
            match std::fs::remove_file(&path) {
                Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(io_err(&path)(e)),
                _ => Ok(None),
            }
        }
        _ => Ok(None),
    }
}

/// Run the campaign's missing tasks (those of `shard`, if given) with `jobs` workers; a task
/// with a checkpoint continues from it. A point with accuracy targets runs batch by batch
/// ([`super::target`]): each batch's runs, its evaluation once all are complete (by whichever
/// process completes it), then the next batch, until the targets are met or `max_runs`.
pub fn run_campaign(
    c: &Campaign,
    results: &Path,
    jobs: usize,
    shard: Option<Shard>,
    progress: &dyn Progress,
    control: &RunControl,
) -> Result<RunReport, CampaignError> {
    if jobs == 0 {
        return Err(CampaignError::Option {
            name: "--jobs".into(),
            value: "0".into(),
            range: "jobs ≥ 1".into(),
        });
    }
    let store = Store::new(results, c);
    store.prepare(c)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .map_err(|e| CampaignError::Option {
            name: "--jobs".into(),
            value: jobs.to_string(),
            range: e.to_string(),
        })?;
    let points: Vec<(f64, f64)> = c
        .eta
        .iter()
        .flat_map(|&e| c.eps.iter().map(move |&p| (e, p)))
        .collect();
    let mut report = RunReport::default();
    // A campaign stopped by its max_cpu_hours stays stopped until the limit is raised.
    if let Some(msg) = cpu_limit_reached(c, &store, true)? {
        report.limited.push(msg);
        return Ok(report);
    }
    let has_limits = c.max_cpu_hours().is_some()
        || points.iter().any(|&(e, p)| {
            c.targets_at(e, p)
                .is_some_and(|t| t.max_cpu_hours.is_some())
        });
    let mut first = true;
    let mut complete_ids = std::collections::HashSet::new();
    let scheduled = Mutex::new(std::collections::HashSet::new());
    loop {
        // What is to be done, from disk: every run of a point without targets; the current
        // batch of a point with targets (all of it, before the first batch is complete).
        let mut pending = Vec::new();
        let mut targets = Vec::new();
        let mut cpu_done = vec![0.0; points.len()];
        for (k, &(eta, eps)) in points.iter().enumerate() {
            let prog = if control.pilot.is_some() {
                None
            } else {
                super::target::progress(c, &store, eta, eps)?
            };
            let upto = prog
                .as_ref()
                .map_or_else(|| c.runs_at(eta, eps), |p| p.runs_in_scope());
            let upto = match &control.pilot {
                None => upto,
                Some(v) => v
                    .iter()
                    .find(|x| x.0 == eta && x.1 == eps)
                    .map_or(0, |x| upto.min(x.2)),
            };
            let in_scope = |t: &Task| t.run < upto && shard.is_none_or(|s| s.contains(t));
            for r in 0..c.runs_at(eta, eps) {
                let t = Task::new(c.seed, eta, eps, r);
                // CPU limits count every complete run of the campaign, in any shard.
                if !(in_scope(&t) || has_limits) {
                    continue;
                }
                let rec = store.complete_record(&t);
                if let Some(rec) = &rec {
                    cpu_done[k] += rec.summary.wall_total_s;
                }
                if !in_scope(&t) {
                    continue;
                }
                if rec.is_none() {
                    pending.push(t);
                } else {
                    // A kill between writing a run and deleting its checkpoints leaves them.
                    store.checkpoint_files(&t).remove()?;
                    if first {
                        complete_ids.insert(t.id);
                    }
                }
            }
            targets.push(prog.map(Mutex::new));
        }
        if first {
            report.skipped = complete_ids.len();
            progress.start(report.skipped + pending.len(), report.skipped);
            first = false;
        }
        let sh = Shared {
            c,
            store: &store,
            shard,
            progress,
            control,
            points: points.clone(),
            targets,
            cpu_done: Mutex::new(cpu_done),
            running: Mutex::new(Vec::new()),
            limited_points: Mutex::new(vec![false; points.len()]),
            limited_all: AtomicBool::new(false),
            limited: Mutex::new(Vec::new()),
            scheduled: &scheduled,
            ran: AtomicUsize::new(0),
            busy: AtomicUsize::new(0),
            failed: AtomicBool::new(false),
            errors: Mutex::new(Vec::new()),
        };
        let nothing_to_do = pending.is_empty();
        if !nothing_to_do {
            sh.check_budget();
            let done = AtomicBool::new(false);
            // Ends the monitor even when a run panics (the panic then propagates).
            struct Done<'a>(&'a AtomicBool);
            impl Drop for Done<'_> {
                fn drop(&mut self) {
                    self.0.store(true, Ordering::Relaxed);
                }
            }
            std::thread::scope(|ts| {
                ts.spawn(|| {
                    while !done.load(Ordering::Relaxed) {
                        std::thread::sleep(MONITOR_INTERVAL);
                        sh.check_budget();
                    }
                });
                let _done = Done(&done);
                pool.scope(|scope| {
                    for t in &pending {
                        sh.spawn(scope, *t);
                    }
                });
            });
        }
        let ran = sh.ran.load(Ordering::Relaxed);
        report.ran += ran;
        report.busy = sh.busy.load(Ordering::Relaxed);
        report.total = report.skipped + sh.scheduled.lock().expect("lock").len();
        report.limited = sh.limited.into_inner().expect("lock");
        report.targets = sh
            .targets
            .into_iter()
            .flatten()
            .map(|m| m.into_inner().expect("lock"))
            .collect();
        if let Some(e) = sh.errors.into_inner().expect("lock").into_iter().next() {
            return Err(e);
        }
        let stopped = control.stop.load(Ordering::Relaxed) || !report.limited.is_empty();
        // Another round only when this one ran something (a batch another process completed
        // meanwhile is then evaluated from disk).
        if nothing_to_do || ran == 0 || stopped || control.pilot.is_some() || !c.has_targets() {
            break;
        }
    }
    if control.stop.load(Ordering::Relaxed)
        && report.ran + report.skipped + report.busy < report.total
    {
        return Err(CampaignError::Interrupted { done: report.ran });
    }
    Ok(report)
}

enum Outcome {
    Ran,
    Busy,
    Stopped,
}

/// Run one task under its lock; returns what happened and the run's CPU seconds.
fn run_one(
    c: &Campaign,
    store: &Store,
    t: &Task,
    worker: usize,
    progress: &dyn Progress,
    control: &RunControl,
    stop: Arc<AtomicBool>,
) -> Result<(Outcome, f64), CampaignError> {
    let lock_path = store.lock_path(t);
    let lock = File::create(&lock_path).map_err(io_err(&lock_path))?;
    match lock.try_lock() {
        Ok(()) => {}
        Err(TryLockError::WouldBlock) => return Ok((Outcome::Busy, 0.0)),
        Err(TryLockError::Error(e)) => {
            return Err(CampaignError::Io {
                path: lock_path,
                source: e,
            });
        }
    }
    // Another process may have finished it between our scan and the lock.
    if store.complete_record(t).is_some() {
        return Ok((Outcome::Busy, 0.0));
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
        stop,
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
            Ok((Outcome::Ran, summary.wall_total_s))
        }
        Err(CampaignError::Sim {
            source: SimError::Interrupted | SimError::Checkpointed,
            ..
        }) => {
            progress.task_end(worker, t, None);
            Ok((Outcome::Stopped, 0.0))
        }
        Err(e) => Err(e),
    }
}
