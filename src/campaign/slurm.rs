//! Slurm job arrays: the script `granfluid campaign slurm` writes.
//!
//! One file serves both ends. Run with `bash` outside Slurm, it submits itself as a job array of
//! K tasks plus a reduce job chained with `--dependency=afterok` (and `--kill-on-invalid-dep`, so
//! a failed task cancels the reduce instead of leaving it pending). Run by Slurm as an array task,
//! it executes `granfluid campaign run FILE --shard $SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT`
//! with `$SLURM_CPUS_PER_TASK` worker threads. Shards are fixed slices of the stable task ids,
//! so a re-submitted array skips every run already complete and redoes only what is missing.
//!
//! Time limits and preemption: the tasks ask Slurm for SIGUSR1 two minutes before their limit
//! (`--signal=B:USR1@120`) and may be requeued (`--requeue`). The task's shell passes the signal
//! on to `campaign run`, whose runs in progress write checkpoints at their next
//! synchronisation point and stop (exit code 0, "checkpointed"); the task then requeues itself
//! (`scontrol requeue`), and its next start continues every stopped run from its checkpoint,
//! bit-identically.

use super::spec::Campaign;
use std::fmt::Write as _;
use std::path::Path;

/// Settings of the generated job array.
#[derive(Debug, Clone)]
pub struct SlurmOptions {
    /// Number of array tasks K (shards).
    pub array_size: u64,
    /// CPUs per array task (worker threads of each task).
    pub cpus_per_task: u32,
    /// Wall-time limit per task, HH:MM:SS.
    pub time: String,
    /// Partition, if any.
    pub partition: Option<String>,
    /// With accuracy targets: the most rounds (array + reduce) the script submits, each
    /// running the current batches (0: a campaign without targets, one round).
    pub rounds: u32,
    /// The rounds `campaign plan` predicts (`RESULTS/NAME/plan.json`), if it has run.
    pub predicted_rounds: Option<u32>,
}

impl SlurmOptions {
    /// Rounds for campaign `c`: one per batch up to the largest `max_runs`, plus one (a
    /// round whose array found its batch already done by a killed and resubmitted one);
    /// 0 without targets.
    pub fn rounds_for(c: &Campaign) -> u32 {
        let mut r = 0;
        for &eta in &c.eta {
            for &eps in &c.eps {
                if let Some(t) = c.targets_at(eta, eps) {
                    r = r.max(t.max_runs.div_ceil(t.batch) + 1);
                }
            }
        }
        r
    }

    /// Array size for campaign `c` with targets: one task per `cpus_per_task` runs of one
    /// batch of every point with targets (each array task runs its shard of the batches).
    pub fn array_size_for(c: &Campaign, cpus_per_task: u32) -> u64 {
        let mut runs = 0u64;
        for &eta in &c.eta {
            for &eps in &c.eps {
                runs += match c.targets_at(eta, eps) {
                    Some(t) => t.batch as u64,
                    None => c.runs_at(eta, eps) as u64,
                };
            }
        }
        runs.div_ceil(cpus_per_task.max(1) as u64).clamp(1, 100_000)
    }
}

/// Whether `s` is a Slurm time limit of the form [D-]HH:MM:SS.
pub fn valid_time(s: &str) -> bool {
    let rest = match s.split_once('-') {
        Some((d, r)) if !d.is_empty() && d.chars().all(|c| c.is_ascii_digit()) => r,
        Some(_) => return false,
        None => s,
    };
    let parts: Vec<&str> = rest.split(':').collect();
    parts.len() == 3
        && parts
            .iter()
            .all(|p| !p.is_empty() && p.len() <= 2 && p.chars().all(|c| c.is_ascii_digit()))
}

fn quote(p: &Path) -> String {
    format!("'{}'", p.display().to_string().replace('\'', r"'\''"))
}

/// The script for campaign `c` with absolute paths of the binary, the campaign file and the
/// results folder.
pub fn script(
    c: &Campaign,
    opts: &SlurmOptions,
    exe: &Path,
    file: &Path,
    results: &Path,
) -> String {
    let k = opts.array_size;
    let name = &c.name;
    let logs = results.join(name).join("slurm");
    let mut s = String::new();
    let _ = writeln!(s, "#!/bin/bash");
    let _ = writeln!(
        s,
        "# granfluid campaign '{name}' as a Slurm job array (written by `granfluid campaign slurm`)."
    );
    let _ = writeln!(s, "#");
    let _ = writeln!(
        s,
        "# Submit:  bash THIS_FILE          submits the array and, after it, the reduce job"
    );
    let _ = writeln!(
        s,
        "#          bash THIS_FILE --wait   ... and waits until the reduce job has finished"
    );
    let _ = writeln!(s, "#");
    let _ = writeln!(
        s,
        "# Array task I of {k} runs shard I/{k}: the runs whose stable id mod {k} is I ({} runs in all).",
        c.total_runs()
    );
    let _ = writeln!(
        s,
        "# A task that is re-run after a failure skips the runs already complete; runs in progress are"
    );
    let _ = writeln!(
        s,
        "# protected by per-run locks, so two tasks given the same shard by mistake never write the same"
    );
    let _ = writeln!(
        s,
        "# files. All tasks share one results folder: {}",
        results.join(name).display()
    );
    let _ = writeln!(
        s,
        "# After the array: `granfluid campaign reduce` and `campaign tables` (job chained with afterok)."
    );
    if opts.rounds > 0 {
        let _ = writeln!(
            s,
            "# Accuracy targets: each round's array runs the current batch of every point (runs 0 … k·batch − 1);"
        );
        let _ = writeln!(
            s,
            "# the chained job then reduces and, while `campaign status --runs-left` is above 0 (targets not yet"
        );
        let _ = writeln!(
            s,
            "# met, no limit reached), submits the next round (at most {} rounds).",
            opts.rounds
        );
        let _ = writeln!(
            s,
            "# `--wait` waits for the first round's reduce job; later rounds run on after it."
        );
        if let Some(r) = opts.predicted_rounds {
            let _ = writeln!(
                s,
                "# `campaign plan` predicts {r} round(s): its predicted runs per point over the batch, the largest point's."
            );
        }
    }
    let _ = writeln!(
        s,
        "# Progress: granfluid campaign status FILE --results RESULTS --shards {k}"
    );
    let _ = writeln!(s, "#SBATCH --job-name=granfluid-{name}");
    let _ = writeln!(s, "#SBATCH --array=0-{}", k - 1);
    let _ = writeln!(s, "#SBATCH --ntasks=1");
    let _ = writeln!(s, "#SBATCH --cpus-per-task={}", opts.cpus_per_task);
    let _ = writeln!(s, "#SBATCH --time={}", opts.time);
    let _ = writeln!(s, "#SBATCH --signal=B:USR1@120");
    let _ = writeln!(s, "#SBATCH --requeue");
    // A requeued task appends to its log instead of replacing it.
    let _ = writeln!(s, "#SBATCH --open-mode=append");
    if let Some(p) = &opts.partition {
        let _ = writeln!(s, "#SBATCH --partition={p}");
    }
    let _ = writeln!(s, "#SBATCH --output={}/%x-%A_%a.out", logs.display());
    let _ = writeln!(s, "set -euo pipefail");
    let _ = writeln!(s, "GRANFLUID={}", quote(exe));
    let _ = writeln!(s, "CAMPAIGN={}", quote(file));
    let _ = writeln!(s, "RESULTS={}", quote(results));
    let targets = opts.rounds > 0;
    if targets {
        let _ = writeln!(
            s,
            "# Accuracy targets: round ${{GRANFLUID_ROUND:-1}} of at most {}.",
            opts.rounds
        );
        let _ = writeln!(s, "ROUND=${{GRANFLUID_ROUND:-1}}");
        let _ = writeln!(
            s,
            "if [ -z \"${{SLURM_JOB_ID:-}}\" ] || [ -n \"${{GRANFLUID_SUBMIT:-}}\" ]; then"
        );
        let _ = writeln!(
            s,
            "    # Submit (by hand, or by the previous round's reduce job): the array, then the job that\n    # reduces and, if the targets are not yet met, submits the next round."
        );
        let _ = writeln!(s, "    unset GRANFLUID_SUBMIT");
        let _ = writeln!(s, "    self=$(readlink -f \"$0\")");
    } else {
        let _ = writeln!(s, "if [ -z \"${{SLURM_JOB_ID:-}}\" ]; then");
        let _ = writeln!(
            s,
            "    # Outside Slurm: submit the array, then the reduce job that depends on all its tasks."
        );
    }
    let _ = writeln!(s, "    mkdir -p {}", quote(&logs));
    let _ = writeln!(s, "    array=$(sbatch --parsable \"$0\")");
    let _ = writeln!(s, "    array=${{array%%;*}}");
    let _ = writeln!(s, "    wait_opt=()");
    let _ = writeln!(
        s,
        "    if [ \"${{1:-}}\" = \"--wait\" ]; then wait_opt=(--wait); fi"
    );
    let part = opts
        .partition
        .as_ref()
        .map(|p| format!(" --partition={p}"))
        .unwrap_or_default();
    // With targets the chained job also submits the next round while runs are left in the
    // current batches (`campaign status --runs-left`: 0 once every point is met, at max_runs,
    // or the campaign's max_cpu_hours is spent), at most `rounds` rounds.
    let next = if targets {
        format!(
            " && left=\\$('$GRANFLUID' campaign status '$CAMPAIGN' --results '$RESULTS' --runs-left) && echo \\\"round $ROUND: \\$left runs left in the current batches\\\" && if [ \\\"\\$left\\\" -gt 0 ] && [ $ROUND -lt {} ]; then GRANFLUID_SUBMIT=1 GRANFLUID_ROUND=$((ROUND + 1)) bash '$self'; fi",
            opts.rounds
        )
    } else {
        String::new()
    };
    let _ = writeln!(
        s,
        "    reduce=$(sbatch --parsable \"${{wait_opt[@]}}\" --dependency=afterok:\"$array\" --kill-on-invalid-dep=yes \\\n        --job-name=granfluid-{name}-reduce --ntasks=1 --cpus-per-task=1 --time={}{part} \\\n        --output={}/%x-%j.out \\\n        --wrap=\"'$GRANFLUID' campaign reduce '$CAMPAIGN' --results '$RESULTS' && '$GRANFLUID' campaign tables '$CAMPAIGN' --results '$RESULTS'{next}\")",
        opts.time,
        logs.display()
    );
    let _ = writeln!(
        s,
        "    echo \"submitted array job $array ({k} tasks) and reduce job ${{reduce%%;*}}\""
    );
    let _ = writeln!(s, "    exit 0");
    let _ = writeln!(s, "fi");
    s.push_str(
        r#"# Inside Slurm: one array task = one shard, SLURM_CPUS_PER_TASK worker threads.
# SIGUSR1 (from Slurm 120 s before the time limit, or `scancel --signal=USR1 --batch`) is
# passed on to granfluid: its runs in progress checkpoint and stop, it exits with 0, and the
# task requeues itself; the next start continues from the checkpoints.
usr1=0
pid=
# Trapped before granfluid starts, so that an early signal cannot end this shell.
trap 'usr1=1; if [ -n "$pid" ]; then kill -USR1 "$pid" 2>/dev/null || true; fi' USR1
"$GRANFLUID" campaign run "$CAMPAIGN" --results "$RESULTS" \
    --shard "$SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT" --jobs "${SLURM_CPUS_PER_TASK:-1}" --progress never &
pid=$!
# A signal that came before granfluid had started: pass it on now.
if [ "$usr1" = 1 ]; then kill -USR1 "$pid" 2>/dev/null || true; fi
status=0
while true; do
    # A trapped signal ends `wait` early: wait again until granfluid itself has exited.
    wait "$pid" && status=0 || status=$?
    kill -0 "$pid" 2>/dev/null || break
done
if [ "$usr1" = 1 ] && [ "$status" = 0 ]; then
    task="${SLURM_ARRAY_JOB_ID:-$SLURM_JOB_ID}${SLURM_ARRAY_TASK_ID:+_$SLURM_ARRAY_TASK_ID}"
    echo "granfluid checkpointed before the time limit: requeueing $task"
    scontrol requeue "$task"
fi
exit "$status"
"#,
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_limits() {
        assert!(valid_time("01:30:00"));
        assert!(valid_time("2-00:00:00"));
        assert!(!valid_time("90"));
        assert!(!valid_time("1:2"));
        assert!(!valid_time("aa:bb:cc"));
    }
}
