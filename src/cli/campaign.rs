//! `granfluid campaign run|status|reduce|tables`.

use super::{info, note};
use anyhow::{Context, Result};
use clap::{Args, Subcommand};
use granfluid::campaign::reduce::reduce;
use granfluid::campaign::status::status;
use granfluid::campaign::tables::write_tables;
use granfluid::campaign::{Campaign, CampaignError, Progress, Shard, Task, run_campaign};
use granfluid::sim::{Phase, RunSummary};
use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// `granfluid campaign …`
#[derive(Debug, Args)]
pub struct CampaignArgs {
    #[command(subcommand)]
    command: CampaignCommand,
}

#[derive(Debug, Subcommand)]
enum CampaignCommand {
    /// Run every missing run of the campaign (resumes an interrupted campaign).
    Run(RunArgs),
    /// Runs done / total, CPU time used and estimated time left, per (η, ε) and per shard.
    Status(StatusArgs),
    /// Ensemble means and standard errors of every scalar and table into results/NAME/ensemble/.
    Reduce(CommonArgs),
    /// Scalar tables per (η, ε) into results/NAME/tables/ (Parquet and Markdown); reduces first.
    Tables(CommonArgs),
    /// Write (do not submit) a Slurm job-array script for the campaign: K shards plus a chained
    /// reduce job. Submit it with `bash SCRIPT` (add `--wait` to block until the reduce is done).
    Slurm(SlurmArgs),
}

#[derive(Debug, Args)]
struct SlurmArgs {
    #[command(flatten)]
    common: CommonArgs,
    /// Number of array tasks K (each runs shard I/K).
    #[arg(long = "array-size", default_value_t = 4)]
    array_size: u64,
    /// CPUs per array task (= worker threads per task).
    #[arg(long = "cpus-per-task", default_value_t = 1)]
    cpus_per_task: u32,
    /// Wall-time limit per task, [D-]HH:MM:SS.
    #[arg(long, default_value = "04:00:00")]
    time: String,
    /// Slurm partition.
    #[arg(long)]
    partition: Option<String>,
    /// Write the script to this file instead of standard output.
    #[arg(long)]
    output: Option<PathBuf>,
}

#[derive(Debug, Args)]
struct CommonArgs {
    /// Campaign file (TOML).
    file: PathBuf,
    /// Results folder (the campaign's outputs go to RESULTS/NAME/).
    #[arg(long, default_value = "results")]
    results: PathBuf,
}

#[derive(Debug, Args)]
struct RunArgs {
    #[command(flatten)]
    common: CommonArgs,
    /// Worker threads (each runs one simulation at a time); default: all cores.
    #[arg(long)]
    jobs: Option<usize>,
    /// Run only shard I of K (0 ≤ I < K): the tasks whose stable id mod K equals I.
    #[arg(long)]
    shard: Option<String>,
    /// Progress bars: auto (when stderr is a terminal) or never.
    #[arg(long, default_value = "auto")]
    progress: String,
    /// Wall seconds between two checkpoints of a run (0: only when stopped by SIGINT, SIGTERM
    /// or SIGUSR1). A run with a checkpoint continues from it at the next `campaign run`.
    #[arg(long = "checkpoint-every", default_value_t = granfluid::campaign::runner::DEFAULT_CHECKPOINT_EVERY_S)]
    checkpoint_every: f64,
}

/// The interval of `--checkpoint-every` (0: none), or an error naming the value.
pub(super) fn checkpoint_interval(s: f64) -> Result<Option<std::time::Duration>> {
    if !(s.is_finite() && s >= 0.0) {
        anyhow::bail!(
            "invalid --checkpoint-every = {s}: allowed range is 0 ≤ checkpoint-every < ∞ seconds (0: only when stopped)"
        );
    }
    Ok((s > 0.0).then(|| std::time::Duration::from_secs_f64(s)))
}

#[derive(Debug, Args)]
struct StatusArgs {
    #[command(flatten)]
    common: CommonArgs,
    /// Also show progress per shard for K shards.
    #[arg(long, default_value_t = 1)]
    shards: u64,
    /// Workers assumed for the wall-time estimate; default: all cores.
    #[arg(long)]
    jobs: Option<usize>,
    /// Print one JSON object (points and shards) instead of the tables.
    #[arg(long)]
    json: bool,
}

impl CampaignArgs {
    /// Whether the subcommand stops cleanly on SIGINT/SIGTERM (it installs its own handler).
    pub fn stops_cleanly(&self) -> bool {
        matches!(self.command, CampaignCommand::Run(_))
    }
}

/// Run a campaign subcommand.
pub fn run(a: &CampaignArgs) -> Result<()> {
    match &a.command {
        CampaignCommand::Run(r) => cmd_run(r),
        CampaignCommand::Status(s) => cmd_status(s),
        CampaignCommand::Reduce(c) => cmd_reduce(c),
        CampaignCommand::Slurm(s) => cmd_slurm(s),
        CampaignCommand::Tables(c) => {
            cmd_reduce(c)?;
            let camp = load(&c.file)?;
            for f in write_tables(&camp, &c.results)? {
                info!("wrote {}", f.display());
            }
            for f in granfluid::campaign::derived::write_derived(&camp, &c.results)? {
                info!("wrote {}", f.display());
            }
            Ok(())
        }
    }
}

fn load(file: &Path) -> Result<Campaign> {
    Ok(Campaign::load(file)?)
}

fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

struct Bars {
    overall: ProgressBar,
    workers: Vec<ProgressBar>,
}

impl Progress for Bars {
    fn start(&self, total: usize, done: usize) {
        self.overall.set_length(total as u64);
        self.overall.set_position(done as u64);
        self.overall.reset_eta();
    }
    fn task_begin(&self, worker: usize, task: &Task) {
        if let Some(b) = self.workers.get(worker) {
            b.set_message(format!("{} starting", task.rel_dir()));
            b.set_position(0);
        }
    }
    fn task_update(&self, worker: usize, task: &Task, phase: Phase, done: f64, total: f64) {
        if let Some(b) = self.workers.get(worker) {
            b.set_length(1000);
            b.set_position(if total > 0.0 {
                (1000.0 * done / total) as u64
            } else {
                1000
            });
            b.set_message(format!(
                "{} {} t = {done:.0}/{total:.0}",
                task.rel_dir(),
                phase.name()
            ));
        }
    }
    fn task_end(&self, worker: usize, task: &Task, summary: Option<&RunSummary>) {
        if let Some(s) = summary.filter(|_| super::verbose()) {
            self.overall.suspend(|| {
                eprintln!(
                    "{}: T = {:.4}, Z = {:.4}, {} collisions, {:.1} s",
                    task.rel_dir(),
                    s.temperature,
                    s.z_pressure,
                    s.collisions,
                    s.wall_total_s
                )
            });
        }
        if let Some(s) = summary {
            self.overall.inc(1);
            self.overall
                .set_message(format!("last: {} T = {:.4}", task.rel_dir(), s.temperature));
        }
        if let Some(b) = self.workers.get(worker) {
            b.set_message("idle");
            b.set_position(0);
        }
    }

    fn note(&self, _worker: usize, task: &Task, msg: &str) {
        if !super::quiet() {
            self.overall
                .suspend(|| eprintln!("run {}: {msg}", task.rel_dir()));
        }
    }

    fn warn(&self, _worker: usize, task: &Task, msg: &str) {
        self.overall
            .suspend(|| eprintln!("warning: run {}: {msg}", task.rel_dir()));
    }
}

fn cmd_run(r: &RunArgs) -> Result<()> {
    let camp = load(&r.common.file)?;
    for w in camp.warnings() {
        eprintln!("warning: {w}");
    }
    let jobs = r.jobs.unwrap_or_else(cores);
    let shard = match &r.shard {
        None => None,
        Some(s) => Some(Shard::parse(s).ok_or_else(|| CampaignError::Option {
            name: "--shard".into(),
            value: s.clone(),
            range: "I/K with integers 0 ≤ I < K".into(),
        })?),
    };
    if r.progress != "auto" && r.progress != "never" {
        anyhow::bail!(
            "invalid --progress = {}: allowed values are auto, never",
            r.progress
        );
    }
    let mp = MultiProgress::new();
    if r.progress == "never" || super::quiet() {
        mp.set_draw_target(ProgressDrawTarget::hidden());
    }
    let overall = mp.add(ProgressBar::new(0));
    overall.set_style(
        ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} runs, ETA {eta}  {msg}")
            .expect("template")
            .progress_chars("=> "),
    );
    overall.set_prefix(camp.name.clone());
    overall.enable_steady_tick(Duration::from_millis(500));
    let workers = (0..jobs)
        .map(|k| {
            let b = mp.add(ProgressBar::new(1000));
            b.set_style(
                ProgressStyle::with_template("  worker {prefix} [{bar:20}] {msg}")
                    .expect("template")
                    .progress_chars("=> "),
            );
            b.set_prefix(k.to_string());
            b.set_message("idle");
            b
        })
        .collect();
    let bars = Bars { overall, workers };
    // Ctrl-C, SIGTERM or SIGUSR1: start no new run; runs in progress checkpoint at their next
    // synchronisation point and stop (the next `campaign run` continues them).
    let stop = super::signals::flag();
    let control = granfluid::campaign::RunControl {
        stop: stop.clone(),
        checkpoint_every: checkpoint_interval(r.checkpoint_every)?,
    };
    let t0 = std::time::Instant::now();
    let rep = run_campaign(&camp, &r.common.results, jobs, shard, &bars, &control);
    bars.overall.finish_and_clear();
    for b in &bars.workers {
        b.finish_and_clear();
    }
    if super::signals::checkpoint_requested()
        && let Err(CampaignError::Interrupted { done }) = &rep
    {
        // SIGUSR1 (Slurm before its time limit): a clean stop, exit code 0.
        println!(
            "campaign {}: checkpointed: {done} runs finished in this session, the runs in progress \
             wrote checkpoints; the next `campaign run` continues them",
            camp.name
        );
        return Ok(());
    }
    let rep = rep.with_context(|| format!("campaign {}", camp.name))?;
    if super::signals::stopped(&stop) && !super::signals::checkpoint_requested() {
        // The signal came after the last run had started: every run is complete, but the user
        // asked to stop, so the exit code says so (SIGUSR1 alone asked for a clean stop: 0).
        return Err(CampaignError::Interrupted { done: rep.ran }.into());
    }
    println!(
        "campaign {}: {} runs in scope, {} already complete, {} run now, {} left to another process ({:.1} s, {} workers)",
        camp.name,
        rep.total,
        rep.skipped,
        rep.ran,
        rep.busy,
        t0.elapsed().as_secs_f64(),
        jobs
    );
    Ok(())
}

fn cmd_status(s: &StatusArgs) -> Result<()> {
    let camp = load(&s.common.file)?;
    let jobs = s.jobs.unwrap_or_else(cores) as f64;
    let (pts, shards) = status(&camp, &s.common.results, s.shards);
    if s.json {
        // Unknown estimates (no run of the point finished yet) are null.
        let finite = |x: f64| x.is_finite().then_some(x);
        let v = serde_json::json!({
            "campaign": camp.name,
            "results": s.common.results.join(&camp.name),
            "jobs": jobs as usize,
            "points": pts.iter().map(|p| serde_json::json!({
                "eta": p.eta,
                "eps": p.eps,
                "runs_done": p.done,
                "runs_total": p.total,
                "cpu_used_s": p.cpu_s,
                "cpu_left_s": finite(p.cpu_left_s),
                "wall_left_s": finite(p.cpu_left_s / jobs),
            })).collect::<Vec<_>>(),
            "shards": shards.iter().enumerate().map(|(k, (d, t))| serde_json::json!({
                "shard": k, "of": s.shards, "runs_done": d, "runs_total": t,
            })).collect::<Vec<_>>(),
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    println!(
        "campaign {} ({}):",
        camp.name,
        s.common.results.join(&camp.name).display()
    );
    println!(
        "| eta | eps | runs done | CPU used [s] | CPU left [s] | wall left at {jobs} workers [s] |"
    );
    println!("|---|---|---|---|---|---|");
    for p in &pts {
        // CPU left is unknown (–) until a run of the point has finished.
        use granfluid::render::num;
        println!(
            "| {} | {} | {}/{} | {:.1} | {} | {} |",
            p.eta,
            p.eps,
            p.done,
            p.total,
            p.cpu_s,
            num(p.cpu_left_s, 1),
            num(p.cpu_left_s / jobs, 1)
        );
    }
    if s.shards > 1 {
        println!("| shard | runs done |\n|---|---|");
        for (k, (d, t)) in shards.iter().enumerate() {
            println!("| {k}/{} | {d}/{t} |", s.shards);
        }
    }
    Ok(())
}

fn cmd_reduce(c: &CommonArgs) -> Result<()> {
    let camp = load(&c.file)?;
    let rep = reduce(&camp, &c.results)?;
    for (eta, eps, n) in &rep.points {
        info!("eta = {eta}, eps = {eps}: {n} runs reduced");
    }
    for f in &rep.files {
        info!("wrote {}", f.display());
    }
    Ok(())
}

fn cmd_slurm(a: &SlurmArgs) -> Result<()> {
    use granfluid::campaign::slurm::{SlurmOptions, script, valid_time};
    let camp = load(&a.common.file)?;
    let bad = |name: &str, value: String, range: &str| CampaignError::Option {
        name: name.into(),
        value,
        range: range.into(),
    };
    if !(1..=100_000).contains(&a.array_size) {
        return Err(bad("--array-size", a.array_size.to_string(), "1 ≤ K ≤ 100000").into());
    }
    if a.cpus_per_task == 0 {
        return Err(bad("--cpus-per-task", "0".into(), "≥ 1").into());
    }
    if !valid_time(&a.time) {
        return Err(bad("--time", a.time.clone(), "[D-]HH:MM:SS").into());
    }
    let abs = |p: &Path| std::path::absolute(p).with_context(|| format!("{}", p.display()));
    let exe = std::env::current_exe().context("locating the granfluid binary")?;
    let opts = SlurmOptions {
        array_size: a.array_size,
        cpus_per_task: a.cpus_per_task,
        time: a.time.clone(),
        partition: a.partition.clone(),
    };
    let text = script(
        &camp,
        &opts,
        &exe,
        &abs(&a.common.file)?,
        &abs(&a.common.results)?,
    );
    match &a.output {
        Some(p) => {
            granfluid_io::write_atomic(p, text.as_bytes())?;
            note!("wrote {}; submit with: bash {}", p.display(), p.display());
        }
        None => print!("{text}"),
    }
    Ok(())
}
