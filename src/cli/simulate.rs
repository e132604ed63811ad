//! `granfluid simulate` and `granfluid bench`.

use super::{detail, note};
use anyhow::{Context, Result, bail};
use clap::Args;
use granfluid::campaign::checkpoint::CheckpointFiles;
use granfluid::campaign::plan::Task;
use granfluid::campaign::runner::{Checkpoints, DumpSpec, RunSpec, execute_run, provenance};
use granfluid::campaign::store::{
    FileRecord, Machine, RunConfig, RunRecord, RunTimings, write_run_folder,
};
use granfluid::sim::drive::Pairing;
use granfluid::sim::params::{DEFAULT_DELTA, DEFAULT_SYNC_DT, DEFAULT_TC_TIME};
use granfluid::sim::{
    Dissipation, KernelKind, Phase, Phases, QueueKind, RunSummary, SimParams, StartState,
    run_phases, run_phases_from,
};
use granfluid::theory;
use std::path::{Path, PathBuf};

/// Options of `granfluid simulate`. Units: m = a = T = 1, times in a√(m/T).
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// Number of spheres N: even when driven, and enough for the cubic box of side
    /// L = (πN/6η)^(1/3) to hold at least 4 cells of side (1+δ)a, i.e. N ≥ 384(1+δ)³η/π ≈ 122η
    /// (N ≥ 13 at η = 0.1, 25 at η = 0.2, 49 at η = 0.4; with the default δ).
    #[arg(long, required_unless_present = "resume", default_value_t = 0)]
    pub n: usize,
    /// Volume fraction η, 0 < η < 0.545 (melting; above freezing, 0.494, a warning unless
    /// --above-freezing).
    #[arg(long, required_unless_present = "resume", default_value_t = f64::NAN)]
    pub eta: f64,
    /// Coefficient of normal restitution ε ∈ [0, 1] for relaxation and production.
    #[arg(long, required_unless_present = "resume", default_value_t = f64::NAN)]
    pub eps: f64,
    /// Seed of all random streams (placement, velocities, pairing, kicks).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Duration of the elastic equilibration (ε = 1, no driving) [time units].
    #[arg(long = "t-eq", default_value_t = 10.0)]
    pub t_eq: f64,
    /// Duration of the relaxation at ε with driving [time units].
    #[arg(long = "t-relax", default_value_t = 100.0)]
    pub t_relax: f64,
    /// Duration of production, the measured phase [time units].
    #[arg(long = "t-run", default_value_t = 100.0)]
    pub t_run: f64,
    /// Relative hull width δ: dissipation happens at (1+δ)a.
    #[arg(long, default_value_t = DEFAULT_DELTA)]
    pub delta: f64,
    /// Kick rate per particle f_Dr [1/time]; default: the Enskog collision frequency ω_E(η, T=1).
    #[arg(long = "f-dr")]
    pub f_dr: Option<f64>,
    /// Driving strength ξ0² [velocity²/time]; default: Enskog (1−ε²) ω_E/3.
    #[arg(long = "xi0-sq")]
    pub xi0_sq: Option<f64>,
    /// Calibrate ξ0² during relaxation so that the stationary T is 1 (then frozen for production).
    #[arg(long)]
    pub calibrate: bool,
    /// Switch driving off (free cooling after the equilibration).
    #[arg(long = "no-drive")]
    pub no_drive: bool,
    /// How kicks choose their pairs: `global` (pairs fixed at random over the box, the paper's)
    /// or `local` (a random particle and the particle nearest to it in its 3×3×3 block of cells).
    #[arg(long, value_enum, default_value_t = Pairing::Global)]
    pub pairing: Pairing,
    /// Dissipation rule: `hull` (virtual hulls) or `tc` (Luding–McNamara TC model).
    #[arg(long, value_enum, default_value_t = Dissipation::Hull)]
    pub dissipation: Dissipation,
    /// TC time t_c of the TC model [time units].
    #[arg(long = "tc-time", default_value_t = DEFAULT_TC_TIME)]
    pub tc_time: f64,
    /// Interval between synchronisation points (time rebasing, scalar samples) [time units].
    #[arg(long = "sync-dt", default_value_t = DEFAULT_SYNC_DT)]
    pub sync_dt: f64,
    #[command(flatten)]
    pub engine: EngineKinds,
    /// Print one JSON object instead of a readable summary.
    #[arg(long)]
    pub json: bool,
    /// Replace a previous run folder given as --out (one with run.json or a checkpoint; it is
    /// kept until the new run is written or has written its first checkpoint, and comes back if
    /// the run fails or is stopped before). Without --force a used folder is refused, so old
    /// files never sit next to a new run.json.
    #[arg(long)]
    pub force: bool,
    /// Wall seconds between two checkpoints of the run into OUT/checkpoint.gfck (0: only when
    /// stopped by SIGINT, SIGTERM or SIGUSR1); needs --out. A stopped or killed run continues
    /// with --resume OUT, bit-identically.
    #[arg(long = "checkpoint-every", default_value_t = granfluid::campaign::runner::DEFAULT_CHECKPOINT_EVERY_S)]
    pub checkpoint_every: f64,
    /// Continue the run whose folder DIR holds a checkpoint (OUT/checkpoint.gfck); the run's
    /// parameters, phases and observables are those of the checkpoint, so no other option of
    /// the run is given.
    #[arg(long, value_name = "DIR", conflicts_with_all = ["from", "from_frame", "dump_every", "force", "calibrate", "no_drive"])]
    pub resume: Option<std::path::PathBuf>,
    /// η above freezing (0.494) is intended: run without the warning about coexistence.
    #[arg(long = "above-freezing")]
    pub above_freezing: bool,
    /// Start from a configuration instead of the FCC lattice: an extended-XYZ file (pos, and
    /// vel and unwrapped when present; a file of `--dump-every`, or from OVITO or ASE). Its N and
    /// cubic box must be those of --n and --eta; overlapping spheres are refused. The phases run
    /// as always: --t-eq 0 skips the equilibration.
    #[arg(long)]
    pub from: Option<std::path::PathBuf>,
    /// The frame of --from to start from (0 = first; default: the last).
    #[arg(long = "from-frame")]
    pub from_frame: Option<usize>,
    /// Write a configuration every DT time units of production (from t = 0) into
    /// OUT/traj.extxyz (extended XYZ: wrapped and unwrapped positions, velocities, box, time);
    /// needs --out.
    #[arg(long = "dump-every")]
    pub dump_every: Option<f64>,
    #[command(flatten)]
    pub obs: super::observe::ObserveArgs,
}

/// The engine's implementation choices (they never change a trajectory), shared by `simulate`
/// and `bench`.
#[derive(Debug, Args)]
pub struct EngineKinds {
    /// Event queue: `calendar` (default) or `tree` (reference); trajectories are identical.
    #[arg(long, value_enum, default_value_t = QueueKind::Calendar)]
    pub queue: QueueKind,
    /// Pair-prediction kernel: `auto` (AVX-512 where available), `scalar` or `avx512`;
    /// trajectories are identical.
    #[arg(long, value_enum, default_value_t = KernelKind::Auto)]
    pub kernel: KernelKind,
    /// Smallest cell side of the cell list [a] (default (1+δ)a); any side ≥ (1+δ)a gives the
    /// same physics (trajectories differ only at round-off) except with local pairing, which
    /// searches partners in the 3×3×3 cells around a particle. 1.5 is ≈ 8 % faster at η = 0.05.
    #[arg(long = "cell-side")]
    pub cell_side: Option<f64>,
    /// Make every hull exit an event of its own (the reference) instead of executing it at the
    /// core contact where nothing can reach the pair before the exit (the default, fewer
    /// predictions per driven collision); trajectories differ at round-off.
    #[arg(long = "no-merge-exits")]
    pub no_merge_exits: bool,
}

impl SimulateArgs {
    /// The start configuration of `--from`, checked against N and the box of `params`.
    fn start_state(&self, params: &SimParams) -> Result<Option<StartState>> {
        let Some(path) = &self.from else {
            if self.from_frame.is_some() {
                bail!("--from-frame needs --from FILE");
            }
            return Ok(None);
        };
        let frames = granfluid::extxyz::read_frames(path)?;
        let k = self.from_frame.unwrap_or(frames.len() - 1);
        let Some(f) = frames.get(k) else {
            bail!(
                "invalid --from-frame = {k}: {} has frames 0 to {}",
                path.display(),
                frames.len() - 1
            );
        };
        let l = params.box_side();
        if f.pos.len() != params.n || (f.box_l - l).abs() > 1e-9 * l {
            let eta_file = f.pos.len() as f64 * std::f64::consts::PI / (6.0 * f.box_l.powi(3));
            bail!(
                "--from {} frame {k}: N = {} spheres in a box of side L = {} (eta = {eta_file}), \
                 but --n {} --eta {} give L = {l}: they must agree (N exactly, L to 1e-9)",
                path.display(),
                f.pos.len(),
                f.box_l,
                params.n,
                params.eta
            );
        }
        Ok(Some(f.start_state()))
    }

    fn params(&self) -> SimParams {
        let mut p = SimParams::new(self.n, self.eta, self.eps, self.seed);
        p.delta = self.delta;
        p.f_dr = self.f_dr;
        p.xi0_sq = self.xi0_sq;
        p.drive = !self.no_drive;
        p.pairing = self.pairing;
        p.dissipation = self.dissipation;
        p.tc_time = self.tc_time;
        p.sync_dt = self.sync_dt;
        p.queue = self.engine.queue;
        p.kernel = self.engine.kernel;
        p.cell_side = self.engine.cell_side;
        p.merge_exits = !self.engine.no_merge_exits;
        p
    }
}

/// Refuses a non-empty output folder. With `force`, a previous run folder (one holding
/// `run.json`) is moved aside to a hidden sibling and the path of that copy returned: the caller
/// deletes it once the new run is written, or moves it back if the run fails or is stopped.
/// `--force` never replaces the current folder or one above it, or a folder that is not a run
/// folder.
fn prepare_out_dir(dir: &std::path::Path, force: bool) -> Result<Option<std::path::PathBuf>> {
    let read = |e| format!("reading --out {}: {e}", dir.display());
    let entries = match std::fs::read_dir(dir) {
        Ok(e) => e
            .collect::<std::io::Result<Vec<_>>>()
            .map_err(|e| anyhow::anyhow!(read(e)))?,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => bail!(read(e)),
    };
    if entries.is_empty() {
        return Ok(None);
    }
    let unfinished = checkpoint_files(dir).exists() && !dir.join("run.json").exists();
    if !force && unfinished {
        bail!(
            "invalid --out = {}: the folder holds the checkpoint of an unfinished run; continue it \
             with `granfluid simulate --resume {}`, or add --force to start a new run there",
            dir.display(),
            dir.display()
        );
    }
    if !force {
        bail!(
            "invalid --out = {}: the folder holds {} entries (e.g. {}); allowed is a new or empty \
             folder, or add --force to replace a previous run folder",
            dir.display(),
            entries.len(),
            entries[0].file_name().to_string_lossy()
        );
    }
    if let Ok(f) = std::fs::File::open(dir)
        && let Err(std::fs::TryLockError::WouldBlock) = f.try_lock()
    {
        bail!(
            "invalid --out = {} with --force: another granfluid process is running the run in \
             this folder (it is locked)",
            dir.display()
        );
    }
    let abs = std::fs::canonicalize(dir).with_context(|| format!("--out {}", dir.display()))?;
    let cwd = std::env::current_dir().context("the current folder")?;
    let cwd = std::fs::canonicalize(&cwd).unwrap_or(cwd);
    if cwd.starts_with(&abs) {
        bail!(
            "invalid --out = {} with --force: it is the current folder or contains it; allowed is \
             a run folder below the current one",
            dir.display()
        );
    }
    if !dir.join("run.json").is_file() && !unfinished {
        bail!(
            "invalid --out = {} with --force: --force replaces only a run folder of granfluid (one \
             with run.json or a checkpoint), and this one has neither; choose another --out or \
             empty it yourself",
            dir.display()
        );
    }
    let backup = backup_prefix(&abs).map(|p| {
        p.with_file_name(format!(
            "{}{}",
            p.file_name().unwrap_or_default().to_string_lossy(),
            std::process::id()
        ))
    });
    let backup = backup.context("--force: the folder has no name")?;
    std::fs::rename(&abs, &backup)
        .with_context(|| format!("--force: moving {} aside", dir.display()))?;
    Ok(Some(backup))
}

/// `PARENT/.NAME.replaced-` for the run folder `PARENT/NAME`: `--force` moves the run it replaces
/// to this path with its process id appended, until the new run is written.
fn backup_prefix(abs: &Path) -> Option<PathBuf> {
    let name = abs.file_name()?.to_string_lossy().into_owned();
    Some(abs.with_file_name(format!(".{name}.replaced-")))
}

/// Delete the runs that earlier `--force` runs into `dir` moved aside and could not delete or
/// restore because they were killed (SIGKILL, power loss): once a run in `dir` is complete, they
/// are superseded. Only called while this process holds `dir`'s lock, so no other process is
/// using one of them. Returns their paths.
fn remove_stale_backups(dir: &Path, own: Option<&Path>) -> Result<Vec<PathBuf>> {
    let abs = std::fs::canonicalize(dir).with_context(|| format!("{}", dir.display()))?;
    let Some(prefix) = backup_prefix(&abs) else {
        return Ok(Vec::new());
    };
    let (Some(parent), Some(stem)) = (prefix.parent(), prefix.file_name()) else {
        return Ok(Vec::new());
    };
    let stem = stem.to_string_lossy().into_owned();
    let mut removed = Vec::new();
    for entry in std::fs::read_dir(parent).with_context(|| format!("{}", parent.display()))? {
        let path = entry?.path();
        let stale = path
            .file_name()
            .and_then(|n| n.to_str())
            .and_then(|n| n.strip_prefix(stem.as_str()))
            .is_some_and(|pid| !pid.is_empty() && pid.bytes().all(|b| b.is_ascii_digit()));
        if stale && own != Some(path.as_path()) && path.is_dir() {
            std::fs::remove_dir_all(&path)
                .with_context(|| format!("deleting the stale replaced run {}", path.display()))?;
            removed.push(path);
        }
    }
    Ok(removed)
}

/// A progress bar of the phases on a terminal (none with `-q`, `--json` or when stderr is not a
/// terminal).
struct Progress {
    bar: indicatif::ProgressBar,
    total: f64,
    before: [f64; 3],
}

impl Progress {
    fn new(phases: &Phases, json: bool) -> Progress {
        use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
        let bar = ProgressBar::with_draw_target(Some(1000), ProgressDrawTarget::stderr());
        if super::quiet() || json {
            bar.set_draw_target(ProgressDrawTarget::hidden());
        }
        bar.set_style(
            ProgressStyle::with_template("[{bar:30}] {msg}, ETA {eta}")
                .expect("template")
                .progress_chars("=> "),
        );
        Progress {
            bar,
            total: (phases.t_eq + phases.t_relax + phases.t_run).max(f64::MIN_POSITIVE),
            before: [0.0, phases.t_eq, phases.t_eq + phases.t_relax],
        }
    }

    fn update(&mut self, phase: Phase, done: f64, total: f64) {
        let k = match phase {
            Phase::Equilibration => 0,
            Phase::Relaxation => 1,
            Phase::Production => 2,
        };
        let t = self.before[k] + done.min(total);
        self.bar.set_position((1000.0 * t / self.total) as u64);
        self.bar
            .set_message(format!("{} t = {done:.0}/{total:.0}", phase.name()));
    }

    fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

/// Run one simulation, print its summary and, with --observe, write its run folder: the same
/// pipeline and format as a campaign's run (`summary.parquet`, one table per observable, and
/// `run.json` last, which here also records the configuration and the timings).
pub fn run(a: &SimulateArgs) -> Result<()> {
    if let Some(dir) = &a.resume {
        return resume(a, dir);
    }
    let params = a.params();
    let phases = Phases::new(a.t_eq, a.t_relax, a.t_run);
    let phases = if a.calibrate {
        phases.calibrated()
    } else {
        phases
    };
    params.validate().context("invalid simulation parameters")?;
    phases.validate().context("invalid phases")?;
    detail!(
        "resolved: {}",
        serde_json::json!({"params": &params, "phases": &phases})
    );
    if let Some(w) = granfluid::limits::eta_warning(a.eta).filter(|_| !a.above_freezing) {
        eprintln!("warning: {w}");
    }
    let start = a.start_state(&params)?;
    let stop = super::signals::flag();
    let mut progress = Progress::new(&phases, a.json);
    let mut hook = |phase: Phase, done: f64, total: f64| {
        progress.update(phase, done, total);
        !super::signals::stopped(&stop)
    };
    if let Some(dt) = a.dump_every {
        if !(dt > 0.0 && dt.is_finite()) {
            bail!("invalid --dump-every = {dt}: allowed range is dump-every > 0");
        }
        if a.obs.out.is_none() {
            bail!("--dump-every needs --out DIR, the folder traj.extxyz is written to");
        }
    }
    let cfg = if a.obs.observe.is_none() && a.dump_every.is_some() {
        None
    } else {
        a.obs.config(a.t_run)?
    };
    if cfg.is_none() && a.dump_every.is_none() {
        let out = run_phases_from(&params, &phases, start.as_ref(), &mut [], &mut hook);
        progress.finish();
        let out = out.context("simulation failed")?;
        if a.json {
            println!("{}", serde_json::to_string_pretty(&out.summary)?);
        } else {
            print_summary(&out.summary);
        }
        return stopped_after_run(&stop);
    };
    let dir = a
        .obs
        .out
        .clone()
        .expect("config() and --dump-every check --out");
    if let Some(cfg) = cfg.as_ref().filter(|c| !c.q.is_empty()) {
        let grid = granfluid::observe::QGrid::new(
            params.box_side(),
            &cfg.q,
            &cfg.shell_options(cfg.q_cap),
        )
        .context("q shells")?;
        for note in grid.merge_notes() {
            note!("note: {note}");
        }
    }
    let task = Task {
        eta: a.eta,
        eps: a.eps,
        run: u32::try_from(a.obs.run).context("--run must be < 2^32")?,
        seed: a.seed,
        id: 0,
    };
    let spec = RunSpec {
        task,
        params: params.clone(),
        phases,
        observe: cfg.clone(),
        start,
        dump: a.dump_every.map(|every| DumpSpec {
            every,
            path: dir.join("traj.extxyz"),
        }),
        provenance: {
            // What the run was made from: the resolved parameters and phases (the command line
            // less its output folder, and with every default filled in).
            let mut p = provenance(SIMULATE, &task);
            p.push((
                "granfluid.config".into(),
                serde_json::to_string(&serde_json::json!({"params": &params, "phases": &phases}))?,
            ));
            p
        },
    };
    let replaced = prepare_out_dir(&dir, a.force)?;
    let created = !dir.exists();
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let folder = RunFolder {
        dir,
        replaced,
        created,
        json: a.json,
        dump_every: a.dump_every,
        checkpoint_every: a.checkpoint_every,
    };
    folder.run(&spec, &mut progress, stop)
}

/// The checkpoint files of a `simulate` run folder.
fn checkpoint_files(dir: &std::path::Path) -> CheckpointFiles {
    CheckpointFiles::new(dir, "checkpoint")
}

/// `simulate --resume DIR`: the run of DIR's checkpoint, continued into DIR.
fn resume(a: &SimulateArgs, dir: &std::path::Path) -> Result<()> {
    if dir.join("run.json").exists() {
        bail!(
            "invalid --resume = {}: the run in this folder is complete (it has run.json)",
            dir.display()
        );
    }
    let (id, warnings) = checkpoint_files(dir)
        .read_identity()
        .with_context(|| format!("--resume {}", dir.display()))?;
    for w in warnings {
        eprintln!("warning: {w}");
    }
    let spec = RunSpec {
        task: id.task,
        params: id.params,
        phases: id.phases,
        observe: id.observe,
        provenance: id.provenance,
        start: None,
        dump: None,
    };
    note!(
        "resuming n = {}, eta = {}, eps = {}, seed = {} in {}",
        spec.params.n,
        spec.params.eta,
        spec.params.eps,
        spec.params.seed,
        dir.display()
    );
    let mut progress = Progress::new(&spec.phases, a.json);
    let folder = RunFolder {
        dir: dir.to_path_buf(),
        replaced: None,
        created: false,
        json: a.json,
        dump_every: None,
        checkpoint_every: a.checkpoint_every,
    };
    folder.run(&spec, &mut progress, super::signals::flag())
}

/// A run written into its folder: checkpoints while it runs, the tables and run.json at the end.
struct RunFolder {
    dir: std::path::PathBuf,
    /// The previous run moved aside by --force.
    replaced: Option<std::path::PathBuf>,
    /// The folder was made for this run.
    created: bool,
    json: bool,
    dump_every: Option<f64>,
    checkpoint_every: f64,
}

impl RunFolder {
    fn run(
        &self,
        spec: &RunSpec,
        progress: &mut Progress,
        stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
    ) -> Result<()> {
        let dir = &self.dir;
        // A stop is the engine's to make: it checkpoints at its next synchronisation point first.
        let mut hook = |phase: Phase, done: f64, total: f64| {
            progress.update(phase, done, total);
            true
        };
        // One process per run folder: a second `--resume` of the same folder is refused.
        let lock =
            std::fs::File::open(dir).with_context(|| format!("opening {}", dir.display()))?;
        match lock.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => bail!(
                "{}: another granfluid process is running this run (the folder is locked)",
                dir.display()
            ),
            Err(std::fs::TryLockError::Error(e)) => eprintln!(
                "warning: {}: the folder cannot be locked ({e}); do not run a second process on it",
                dir.display()
            ),
        }
        let warn = |w: &str| eprintln!("warning: {w}");
        let note = |w: &str| note!("{w}");
        let files = checkpoint_files(dir);
        let checkpoints = Checkpoints {
            files: files.clone(),
            every: super::campaign::checkpoint_interval(self.checkpoint_every)?,
            stop: stop.clone(),
            warn: &warn,
            note: &note,
        };
        let out = execute_run(spec, &mut hook, Some(&checkpoints));
        progress.finish();
        let checkpointed = matches!(
            &out,
            Err(granfluid::campaign::CampaignError::Sim {
                source: granfluid::sim::SimError::Checkpointed,
                ..
            })
        );
        if checkpointed {
            // The run continues from its checkpoint: its folder stays, and the run it replaced
            // with --force has been replaced.
            if let Some(old) = &self.replaced {
                let _ = std::fs::remove_dir_all(old);
            }
            eprintln!(
                "checkpointed: the run stopped at a synchronisation point and wrote {}; continue \
                 it with `granfluid simulate --resume {}`",
                files.path.display(),
                dir.display()
            );
            if super::signals::checkpoint_requested() {
                return Ok(());
            }
        } else if out.is_err() && !files.exists() {
            // A failed or stopped run leaves things as they were: the folder it made is
            // removed, and a run folder replaced with --force comes back.
            match &self.replaced {
                Some(old) => {
                    let _ = std::fs::remove_dir_all(dir);
                    std::fs::rename(old, dir).with_context(|| {
                        format!("restoring {} from {}", dir.display(), old.display())
                    })?;
                }
                None if self.created => {
                    let _ = std::fs::remove_dir(dir);
                }
                None => {}
            }
        }
        let out = out.context("simulation failed")?;
        let s = &out.summary;
        let observe_s = out.observe_s + out.finish_s;
        let sim_s = (s.wall_s - out.observe_s).max(0.0);
        let timings = RunTimings {
            wall_total_s: s.wall_total_s,
            production_wall_s: s.wall_s,
            simulation_s: sim_s,
            observe_s,
            observe_calls: out.observe_calls,
            observe_finish_s: out.finish_s,
            overhead_fraction: observe_s / sim_s,
            write_s: 0.0,
        };
        let record = RunRecord {
            task: spec.task,
            summary: s.clone(),
            // The trajectory is complete and renamed by now: run.json checks it like the tables.
            files: match self.dump_every {
                Some(_) => vec![FileRecord::of(dir, "traj.extxyz")?],
                None => Vec::new(),
            },
            config: Some(RunConfig {
                params: spec.params.clone(),
                phases: spec.phases,
                observe: spec.observe.clone(),
                collective_plan: out.collective_plan.clone(),
                observe_memory_bytes: out.observe_memory_bytes,
            }),
            timings: Some(timings),
            machine: Some(Machine::here(spec.params.kernel, spec.params.n)),
        };
        // write_run_folder fills in write_s.
        let rec = write_run_folder(dir, record, &out.files)?;
        // The run is complete on disk: its checkpoints have served.
        files.remove()?;
        if let Some(old) = &self.replaced {
            std::fs::remove_dir_all(old)
                .with_context(|| format!("--force: deleting the replaced run {}", old.display()))?;
        }
        for old in remove_stale_backups(dir, self.replaced.as_deref())? {
            note!(
                "deleted {}: a run that an earlier --force into {} replaced (that process was \
                 killed before it could delete it)",
                old.display(),
                dir.display()
            );
        }
        let ck = &out.checkpoints;
        if ck.written > 0 {
            detail!(
                "checkpoints: {} written, the last {:.1} MiB, {:.3} s each on average, the slowest in {:.3} s",
                ck.written,
                ck.bytes as f64 / 1048576.0,
                ck.write_s_total / ck.written as f64,
                ck.write_s_max
            );
        }
        if self.json {
            println!("{}", serde_json::to_string_pretty(&rec)?);
        } else {
            print_summary(s);
            println!(
                "observe: {} samples, {:.3} s ({:.1} % of the {:.3} s simulation), memory {:.1} MiB; wrote {} files and run.json to {}",
                out.observe_calls,
                observe_s,
                100.0 * rec.timings.map_or(0.0, |t| t.overhead_fraction),
                sim_s,
                out.observe_memory_bytes as f64 / 1048576.0,
                out.files.len(),
                dir.display()
            );
            if let Some(dt) = self.dump_every {
                println!(
                    "configurations: {} frames at t = 0, {dt}, … of production in {}",
                    (spec.phases.t_run / dt * (1.0 + 1e-12)).floor() as u64 + 1,
                    dir.join("traj.extxyz").display()
                );
            }
        }
        stopped_after_run(&stop)
    }
}

/// A signal that came after the last synchronisation point: the run and its output are
/// complete, and the exit code still says that the user asked to stop (130).
fn stopped_after_run(stop: &std::sync::atomic::AtomicBool) -> Result<()> {
    // SIGUSR1 alone asked for a clean stop, and the run is complete: exit code 0.
    if super::signals::stopped(stop) && !super::signals::checkpoint_requested() {
        return Err(anyhow::Error::new(granfluid::sim::SimError::Interrupted)
            .context("stop signal after the run had finished (its output is complete)"));
    }
    Ok(())
}

/// The `granfluid.campaign` metadata of a run made by `granfluid simulate`.
const SIMULATE: &str = "(granfluid simulate)";

fn print_summary(s: &RunSummary) {
    println!(
        "granfluid {} — N = {}, eta = {}, eps = {}, seed = {}, L = {:.4}",
        s.version, s.n, s.eta, s.eps, s.seed, s.box_l
    );
    println!(
        "phases: t_eq = {}, t_relax = {}, t_run = {}   dissipation = {:?} (delta = {:e})",
        s.t_eq, s.t_relax, s.t_run, s.dissipation, s.delta
    );
    if s.drive {
        println!(
            "driving: f_Dr = {:.5}, xi0^2 = {:.6} (Enskog {:.6}){}",
            s.f_dr,
            s.xi0_sq,
            s.xi0_sq_enskog,
            if s.calibrated { ", calibrated" } else { "" }
        );
    } else {
        println!("driving: off");
    }
    println!("temperature (production mean)   T  = {:.6}", s.temperature);
    println!(
        "temperature after equilibration    = {:.6}",
        s.temperature_eq
    );
    println!("compressibility factor          Z  = {:.6}", s.z_pressure);
    println!(
        "collision rate per particle     ω  = {:.6}   (Enskog ω_E(T) = {:.6})",
        s.collision_rate, s.omega_e
    );
    println!("Sonine coefficient              a2 = {:.5}", s.a2);
    println!(
        "events: {} collisions, {} hull exits, {} crossings, {} kicks, {} stale, {} syncs",
        s.collisions, s.hull_exits, s.crossings, s.kicks, s.invalid, s.syncs
    );
    println!(
        "speed: {:.4e} collisions/s, {:.4e} events/s (production wall {:.3} s, total {:.3} s)",
        s.collisions_per_s, s.events_per_s, s.wall_s, s.wall_total_s
    );
    println!(
        "checks: |P|max = {:.3e}, max overlap = {:.3e}, energy books error = {:.3e}, pending core hits = {}, overflow = {}",
        s.momentum_max_abs,
        s.max_overlap,
        s.energy_books_error,
        s.pending_core_hits,
        s.pending_overflow
    );
}

/// Options of `granfluid bench`.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Number of spheres.
    #[arg(long, default_value_t = 10976)]
    pub n: usize,
    /// Volume fractions.
    #[arg(long, value_delimiter = ',', default_value = "0.05,0.1,0.2,0.3,0.4")]
    pub eta: Vec<f64>,
    /// Restitution of the driven runs (besides the elastic ones); 1 = elastic only.
    #[arg(long = "driven-eps", default_value_t = 0.8)]
    pub driven_eps: f64,
    /// Repeats per point (different seeds); the median is reported.
    #[arg(long, default_value_t = 3)]
    pub repeats: usize,
    /// Collisions per measured window.
    #[arg(long, default_value_t = 1_000_000)]
    pub collisions: u64,
    /// Also measure N = 10⁵, 2·10⁵ and 10⁶ at η = 0.2 (elastic and driven).
    #[arg(long)]
    pub large: bool,
    #[command(flatten)]
    pub engine: EngineKinds,
    /// Print JSON lines instead of a table.
    #[arg(long)]
    pub json: bool,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

/// Benchmark: one thread, median of `repeats` production windows of about `collisions`
/// collisions each, set-up and equilibration excluded.
pub fn bench(a: &BenchArgs) -> Result<()> {
    let mut points: Vec<(usize, f64, f64)> = Vec::new();
    for &eta in &a.eta {
        points.push((a.n, eta, 1.0));
        if a.driven_eps < 1.0 {
            points.push((a.n, eta, a.driven_eps));
        }
    }
    if a.large {
        // Issue 12 (large N): N = 10⁵, 2·10⁵ (the paper's self part) and 10⁶ at η = 0.2,
        // elastic and driven.
        for n in [100_000, 200_000, 1_000_000] {
            points.push((n, 0.2, 1.0));
            if a.driven_eps < 1.0 {
                points.push((n, 0.2, a.driven_eps));
            }
        }
    }
    if !a.json {
        println!(
            "| N | eta | eps | collisions/s (median of {}) | min | max | events/s | crossings/coll | hull/coll | kicks/coll | stale/coll |",
            a.repeats
        );
        println!("|---|---|---|---|---|---|---|---|---|---|---|");
    }
    let mut medians: Vec<((usize, f64, f64), f64)> = Vec::new();
    for (n, eta, eps) in points {
        let mut rates = Vec::new();
        let mut last = None;
        for r in 0..a.repeats {
            let mut p = SimParams::new(n, eta, eps, 1000 + r as u64);
            p.queue = a.engine.queue;
            p.kernel = a.engine.kernel;
            p.cell_side = a.engine.cell_side;
            p.merge_exits = !a.engine.no_merge_exits;
            p.drive = eps < 1.0;
            let omega = theory::omega_e(eta, 1.0);
            let t_run = a.collisions as f64 / (0.5 * n as f64 * omega);
            let phases = Phases {
                t_eq: 5.0,
                t_relax: if eps < 1.0 { 5.0 } else { 0.0 },
                t_run,
                calibrate: false,
            };
            let out = run_phases(&p, &phases, &mut [])?;
            rates.push(out.summary.collisions_per_s);
            last = Some(out.summary);
        }
        let s = last.expect("at least one repeat");
        let c = s.collisions as f64;
        let med = median(rates.clone());
        medians.push(((n, eta, eps), med));
        let mn = rates.iter().copied().fold(f64::INFINITY, f64::min);
        let mx = rates.iter().copied().fold(0.0, f64::max);
        if a.json {
            println!(
                "{}",
                serde_json::json!({"n": n, "eta": eta, "eps": eps, "collisions_per_s_median": med, "min": mn, "max": mx,
                "events_per_s": s.events_per_s, "crossings_per_collision": s.crossings as f64 / c,
                "hull_per_collision": s.hull_exits as f64 / c, "kicks_per_collision": s.kicks as f64 / c,
                "stale_per_collision": s.invalid as f64 / c})
            );
        } else {
            println!(
                "| {n} | {eta} | {eps} | {med:.3e} | {mn:.3e} | {mx:.3e} | {:.3e} | {:.2} | {:.2} | {:.2} | {:.2} |",
                s.events_per_s,
                s.crossings as f64 / c,
                s.hull_exits as f64 / c,
                s.kicks as f64 / c,
                s.invalid as f64 / c
            );
        }
    }
    if !a.json {
        print_bench_goals(a.n, &medians);
    }
    Ok(())
}

/// Issue 12's reference for goal 3, "driven runs ≥ 0.65 of today's elastic rate at η ≤ 0.2 and
/// ≥ 0.5 at η ≥ 0.3": the elastic rate of the code the issue was filed against (commit 3d4a7f3,
/// `granfluid bench --repeats 3`, N = 10976), per machine: (machine, [(η, collisions/s)]). The
/// Xeon figures are the issue's own; the AMD EPYC ones are medians of five paired rounds
/// of 3d4a7f3 against commit 64dd064 (2026-12-22, both binaries at once, one per vCPU). The
/// same-binary ratio cannot reach these goals: a driven collision brings a kick that re-predicts
/// two particles, ≈ 4 predictions against 2 (the issue's own bound).
const REFERENCE_ELASTIC: [(&str, [(f64, f64); 5]); 2] = [
    (
        super::MACHINE_XEON,
        [
            (0.05, 4.0e5),
            (0.1, 6.4e5),
            (0.2, 1.03e6),
            (0.3, 1.30e6),
            (0.4, 1.42e6),
        ],
    ),
    (
        super::MACHINE_EPYC_ZEN2,
        [
            (0.05, 4.06e5),
            (0.1, 7.32e5),
            (0.2, 8.61e5),
            (0.3, 7.79e5),
            (0.4, 7.18e5),
        ],
    ),
];

/// The N of [`REFERENCE_ELASTIC`] (the default of `granfluid bench`).
const REFERENCE_N: usize = 10976;

/// Goal 3's fraction of the reference elastic rate at η.
fn goal3_fraction(eta: f64) -> f64 {
    if eta <= 0.2 { 0.65 } else { 0.5 }
}

/// The goals of the engine-speed issue beside the measured figures: the driven rate against
/// the reference elastic rate of each machine ([`REFERENCE_ELASTIC`]; a verdict per machine, of
/// which the one of the machine the benchmark runs on applies), the same binary's driven /
/// elastic ratio for information, and the rate at large N against the rate at the base N
/// (η = 0.2, ≥ 0.7 at N = 2·10⁵).
fn print_bench_goals(n_base: usize, medians: &[((usize, f64, f64), f64)]) {
    let rate = |n: usize, eta: f64, elastic: bool| {
        medians
            .iter()
            .find(|((m, e, eps), _)| *m == n && *e == eta && (*eps == 1.0) == elastic)
            .map(|p| p.1)
    };
    let verdict = |x: f64, goal: f64| if x >= goal { "met" } else { "not met" };
    let mut rows = Vec::new();
    let mut etas: Vec<f64> = medians
        .iter()
        .filter(|((m, _, _), _)| *m == n_base)
        .map(|((_, e, _), _)| *e)
        .collect();
    etas.dedup();
    for &eta in &etas {
        let Some(dr) = rate(n_base, eta, false) else {
            continue;
        };
        let f = goal3_fraction(eta);
        let needed: Vec<String> = REFERENCE_ELASTIC
            .iter()
            .filter_map(|(m, refs)| {
                let r = refs.iter().find(|(e, _)| *e == eta)?.1;
                Some(format!("{:.3e} on the {m} ({})", f * r, verdict(dr, f * r)))
            })
            .collect();
        if !needed.is_empty() && n_base == REFERENCE_N {
            rows.push(format!(
                "| driven rate, N = {n_base}, eta = {eta} (≥ {f} × the elastic rate of 3d4a7f3) | {dr:.3e} | ≥ {} |",
                needed.join("; ")
            ));
        }
        if let Some(el) = rate(n_base, eta, true) {
            rows.push(format!(
                "| driven / elastic of this binary, N = {n_base}, eta = {eta} | {:.2} | — (for information) |",
                dr / el
            ));
        }
    }
    for elastic in [true, false] {
        let Some(base) = rate(n_base, 0.2, elastic) else {
            continue;
        };
        for ((n, eta, eps), r) in medians {
            if *n == n_base || *eta != 0.2 || (*eps == 1.0) != elastic {
                continue;
            }
            let kind = if elastic { "elastic" } else { "driven" };
            let x = r / base;
            let goal = if *n == 200_000 {
                format!("≥ 0.7: {}", verdict(x, 0.7))
            } else {
                "—".into()
            };
            rows.push(format!(
                "| rate(N = {n}) / rate(N = {n_base}), eta = 0.2, {kind} | {x:.2} | {goal} |"
            ));
        }
    }
    if !rows.is_empty() {
        println!();
        println!("| goal (issue 12) | measured | goal |");
        println!("|---|---|---|");
        for r in rows {
            println!("{r}");
        }
    }
}
