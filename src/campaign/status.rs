//! `campaign status`: per (η, ε) the runs done, the CPU time they used and the time left; at a
//! point with accuracy targets ([`super::target`]) also each error against its target and the
//! CPU time the measured error scaling predicts to reach it.

use super::plan::{Shard, tasks};
use super::spec::Campaign;
use super::store::Store;
use std::path::Path;

/// Status of one state point.
#[derive(Debug, Clone, PartialEq)]
pub struct PointStatus {
    /// Volume fraction.
    pub eta: f64,
    /// Restitution.
    pub eps: f64,
    /// Complete runs.
    pub done: usize,
    /// Runs in the campaign.
    pub total: usize,
    /// CPU seconds of the complete runs (each run is single-threaded).
    pub cpu_s: f64,
    /// Estimated CPU seconds for the missing runs (mean of the complete ones; of all points if
    /// this one has none yet). At a point with targets: for the runs the targets are predicted
    /// to need (NaN when one stalls or cannot be predicted yet), capped at `max_runs`.
    pub cpu_left_s: f64,
    /// The point's targets and batches, if it has targets.
    pub targets: Option<super::target::PointProgress>,
    /// Runs the targets are predicted to need in all (at a point with targets).
    pub runs_predicted: Option<f64>,
}

/// Every state point's status, and (done, total) of each shard.
pub type Status = (Vec<PointStatus>, Vec<(usize, usize)>);

/// Status of every state point, and of each of `shards` shards (done, total).
pub fn status(c: &Campaign, results: &Path, shards: u64) -> Result<Status, super::CampaignError> {
    let store = Store::new(results, c);
    let mut pts = Vec::new();
    let mut shard_counts = vec![(0usize, 0usize); shards.max(1) as usize];
    for &eta in &c.eta {
        for &eps in &c.eps {
            let prog = super::target::progress(c, &store, eta, eps)?;
            // At a point with targets the runs in scope are its batches so far.
            let upto = prog.as_ref().map(|p| p.runs_in_scope());
            let ts: Vec<_> = tasks(c)
                .into_iter()
                .filter(|t| t.eta == eta && t.eps == eps && upto.is_none_or(|n| t.run < n))
                .collect();
            let mut done = 0;
            let mut cpu = 0.0;
            for t in &ts {
                let rec = store.complete_record(t);
                let k = (0..shards.max(1))
                    .find(|&i| {
                        Shard {
                            index: i,
                            count: shards.max(1),
                        }
                        .contains(t)
                    })
                    .unwrap_or(0) as usize;
                shard_counts[k].1 += 1;
                if let Some(r) = rec {
                    done += 1;
                    cpu += r.summary.wall_total_s;
                    shard_counts[k].0 += 1;
                }
            }
            let runs_predicted = prog.as_ref().map(|p| {
                if p.finished() {
                    return p.counted() as f64;
                }
                // Every target's prediction; one that cannot be predicted makes it unknown.
                let mut need = p.targets.batch as f64;
                for k in 0..p.targets.errors.len() {
                    match p.runs_needed(k) {
                        Some((n, _)) => need = need.max(n),
                        None if p.evals.is_empty() => {}
                        None => return f64::NAN,
                    }
                }
                let b = p.targets.batch as f64;
                ((need / b).ceil() * b).min(p.targets.max_runs as f64)
            });
            pts.push(PointStatus {
                eta,
                eps,
                done,
                total: ts.len(),
                cpu_s: cpu,
                cpu_left_s: f64::NAN,
                targets: prog,
                runs_predicted,
            });
        }
    }
    let (all_cpu, all_done) = pts
        .iter()
        .fold((0.0, 0), |(c, d), p| (c + p.cpu_s, d + p.done));
    for p in &mut pts {
        let per = if p.done > 0 {
            p.cpu_s / p.done as f64
        } else if all_done > 0 {
            all_cpu / all_done as f64
        } else {
            f64::NAN
        };
        let left = match p.runs_predicted {
            Some(n) => (n - p.done as f64).max(0.0),
            None => (p.total - p.done) as f64,
        };
        p.cpu_left_s = per * left;
    }
    Ok((pts, shard_counts))
}
