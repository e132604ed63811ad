//! `campaign status`: per (η, ε) the runs done, the CPU time they used and the time left.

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
    /// this one has none yet).
    pub cpu_left_s: f64,
}

/// Status of every state point, and of each of `shards` shards (done, total).
pub fn status(
    c: &Campaign,
    results: &Path,
    shards: u64,
) -> (Vec<PointStatus>, Vec<(usize, usize)>) {
    let store = Store::new(results, c);
    let mut pts = Vec::new();
    let mut shard_counts = vec![(0usize, 0usize); shards.max(1) as usize];
    for &eta in &c.eta {
        for &eps in &c.eps {
            let ts: Vec<_> = tasks(c)
                .into_iter()
                .filter(|t| t.eta == eta && t.eps == eps)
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
            pts.push(PointStatus {
                eta,
                eps,
                done,
                total: ts.len(),
                cpu_s: cpu,
                cpu_left_s: f64::NAN,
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
        p.cpu_left_s = per * (p.total - p.done) as f64;
    }
    (pts, shard_counts)
}
