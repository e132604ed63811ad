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
    /// Runs done / total, CPU time used and estimated time left, per (η, ε) and per shard; with
    /// accuracy targets, each error against its target and the CPU time predicted to reach it.
    Status(StatusArgs),
    /// Predict the runs, production length and CPU hours each accuracy target (`[target]`)
    /// needs, from a short pilot: P runs at t_run (the campaign's own first runs, reused by
    /// `campaign run`) and P at t_run/2 per point. Writes RESULTS/NAME/plan.md and plan.json.
    Plan(PlanArgs),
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
    /// Number of array tasks K (each runs shard I/K). Default: 4; with accuracy targets, one
    /// task per CPUS-PER-TASK runs of one batch of every point.
    #[arg(long = "array-size")]
    array_size: Option<u64>,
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
struct PlanArgs {
    #[command(flatten)]
    common: CommonArgs,
    /// Pilot runs per point at each of the two lengths (default: the batch, at most 8; at
    /// least 4).
    #[arg(long = "pilot-runs")]
    pilot_runs: Option<u32>,
    /// Worker threads for the pilot; default: all cores.
    #[arg(long)]
    jobs: Option<usize>,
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
    /// Print only the number of runs still to make: every missing run of a point without
    /// targets, the missing runs of the current batch of a point with targets (0 once its
    /// targets are met or max_runs is reached), 0 once the campaign's max_cpu_hours is spent.
    /// The Slurm script's test for another round.
    #[arg(long = "runs-left")]
    runs_left: bool,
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
        CampaignCommand::Plan(p) => cmd_plan(p),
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

    fn targets(&self, p: &granfluid::campaign::target::PointProgress) {
        if !super::quiet() {
            let lines = granfluid::campaign::target::describe(p);
            self.overall.suspend(|| {
                for l in &lines {
                    eprintln!("batch of {} runs: {l}", p.counted());
                }
            });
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
        ..Default::default()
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
    for p in &rep.targets {
        use granfluid::campaign::target::{PointOutcome, describe};
        let state = match p.outcome {
            PointOutcome::Met { n_runs } => format!("targets met with {n_runs} runs"),
            PointOutcome::MaxRuns { n_runs } => {
                format!("stopped at max_runs = {n_runs} with targets unmet")
            }
            PointOutcome::Running { batch_end } => format!(
                "batch of runs 0..{batch_end} not complete (other shards, processes, or a limit)"
            ),
        };
        println!("eta = {}, eps = {}: {state}", p.eta, p.eps);
        for l in describe(p) {
            println!("  {l}");
        }
    }
    for l in &rep.limited {
        println!("{l}");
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
    let (pts, shards) = status(&camp, &s.common.results, s.shards)?;
    if s.runs_left {
        let store = granfluid::campaign::store::Store::new(&s.common.results, &camp);
        let spent = granfluid::campaign::runner::cpu_limit_reached(&camp, &store, false)?.is_some();
        let left: usize = if spent {
            0
        } else {
            // A point at its own max_cpu_hours (complete runs) needs no further round.
            pts.iter()
                .filter(|p| {
                    camp.targets_at(p.eta, p.eps)
                        .and_then(|t| t.max_cpu_hours)
                        .is_none_or(|h| p.cpu_s < h * 3600.0)
                })
                .map(|p| p.total - p.done)
                .sum()
        };
        println!("{left}");
        return Ok(());
    }
    if s.json {
        // Unknown estimates (no run of the point finished yet) are null.
        let finite = |x: f64| x.is_finite().then_some(x);
        let v = serde_json::json!({
            "campaign": camp.name,
            "results": s.common.results.join(&camp.name),
            "jobs": jobs as usize,
            "points": pts.iter().map(|p| {
                let mut v = serde_json::json!({
                    "eta": p.eta,
                    "eps": p.eps,
                    "runs_done": p.done,
                    "runs_total": p.total,
                    "cpu_used_s": p.cpu_s,
                    "cpu_left_s": finite(p.cpu_left_s),
                    "wall_left_s": finite(p.cpu_left_s / jobs),
                });
                // Only points with accuracy targets carry these keys.
                if let Some(t) = &p.targets {
                    v["runs_predicted"] = serde_json::json!(p.runs_predicted.and_then(finite));
                    v["targets"] = target_json(t);
                }
                v
            }).collect::<Vec<_>>(),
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
    let targeted: Vec<_> = pts
        .iter()
        .filter_map(|p| p.targets.as_ref().map(|t| (p, t)))
        .collect();
    if !targeted.is_empty() {
        use granfluid::campaign::target::{Exponent, PointOutcome};
        use granfluid::render::{num, pm_sig, sig};
        println!();
        println!(
            "Accuracy targets (jackknife errors of the runs that count; exponent a of err ∝ runs^a from the batches):"
        );
        println!(
            "| eta | eps | target | runs | value ± error | error | target | a | state | runs predicted | CPU left [s] |"
        );
        println!("|---|---|---|---|---|---|---|---|---|---|---|");
        for (p, t) in targeted {
            let state = match t.outcome {
                PointOutcome::Met { .. } => "met".to_string(),
                PointOutcome::MaxRuns { .. } => "stopped at max_runs".to_string(),
                PointOutcome::Running { batch_end } => format!("running batch to {batch_end}"),
            };
            for (k, e) in t.targets.errors.iter().enumerate() {
                let (vals, err, met) = match t.evals.last() {
                    Some(b) => {
                        let ch = &b.checks[k];
                        (
                            pm_sig(ch.value, ch.error),
                            format!("{}%", sig(100.0 * ch.error / ch.value.abs(), 2)),
                            if ch.met { " (met)" } else { "" },
                        )
                    }
                    None => ("–".into(), "–".into(), ""),
                };
                let a = t.scaling(k).unwrap_or(Exponent::ASSUMED);
                let unmet = met.is_empty();
                let a = if a.stalled() && unmet {
                    format!("{} (stalls)", a.show())
                } else {
                    a.show()
                };
                println!(
                    "| {} | {} | {} | {} | {vals} | {err}{met} | {} | {a} | {state} | {} | {} |",
                    p.eta,
                    p.eps,
                    e.label(),
                    t.counted(),
                    e.tolerance,
                    num(p.runs_predicted.unwrap_or(f64::NAN), 0),
                    num(p.cpu_left_s, 1)
                );
            }
        }
    }
    if s.shards > 1 {
        println!("| shard | runs done |\n|---|---|");
        for (k, (d, t)) in shards.iter().enumerate() {
            println!("| {k}/{} | {d}/{t} |", s.shards);
        }
    }
    Ok(())
}

/// A targeted point's progress as JSON (`campaign status --json`).
fn target_json(t: &granfluid::campaign::target::PointProgress) -> serde_json::Value {
    let finite = |x: f64| x.is_finite().then_some(x);
    serde_json::json!({
        "outcome": t.outcome,
        "runs_counted": t.counted(),
        "batch": t.targets.batch,
        "max_runs": t.targets.max_runs,
        "errors": t.targets.errors.iter().enumerate().map(|(k, e)| {
            let last = t.evals.last().map(|b| &b.checks[k]);
            let a = t.scaling(k);
            serde_json::json!({
                "quantity": e.quantity,
                "q": e.q,
                "tolerance": e.tolerance,
                "value": last.and_then(|c| finite(c.value)),
                "error": last.and_then(|c| finite(c.error)),
                "allowed": last.and_then(|c| finite(c.allowed)),
                "met": last.is_some_and(|c| c.met),
                "exponent": a.map(|a| a.a),
                "exponent_sigma": a.and_then(|a| finite(a.sigma)),
                "stalled": a.is_some_and(|a| a.stalled()),
            })
        }).collect::<Vec<_>>(),
    })
}

fn cmd_plan(p: &PlanArgs) -> Result<()> {
    use granfluid::campaign::pilot::{plan, plan_md, write_plan};
    let camp = load(&p.common.file)?;
    let jobs = p.jobs.unwrap_or_else(cores);
    let plans = plan(
        &camp,
        &p.common.results,
        p.pilot_runs,
        jobs,
        &granfluid::campaign::NoProgress,
    )
    .with_context(|| format!("campaign {}: pilot", camp.name))?;
    print!("{}", plan_md(&camp, &plans));
    for f in write_plan(&camp, &p.common.results, &plans)? {
        info!("wrote {}", f.display());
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
    if a.cpus_per_task == 0 {
        return Err(bad("--cpus-per-task", "0".into(), "≥ 1").into());
    }
    let array_size = a.array_size.unwrap_or_else(|| {
        if camp.has_targets() {
            SlurmOptions::array_size_for(&camp, a.cpus_per_task)
        } else {
            4
        }
    });
    if !(1..=100_000).contains(&array_size) {
        return Err(bad("--array-size", array_size.to_string(), "1 ≤ K ≤ 100000").into());
    }
    if !valid_time(&a.time) {
        return Err(bad("--time", a.time.clone(), "[D-]HH:MM:SS").into());
    }
    let abs = |p: &Path| std::path::absolute(p).with_context(|| format!("{}", p.display()));
    let exe = std::env::current_exe().context("locating the granfluid binary")?;
    let predicted_rounds = granfluid::campaign::pilot::predicted_rounds(&camp, &a.common.results);
    let opts = SlurmOptions {
        rounds: SlurmOptions::rounds_for(&camp),
        predicted_rounds,
        array_size,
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
