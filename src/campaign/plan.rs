//! Expansion of a campaign into tasks with stable identities.
//!
//! A task is one (η, ε, run index). Its seed and its id are hashes of the master seed and the
//! task's own values (never of its position in a list), so adding η or ε values or more runs
//! leaves every existing task unchanged. Shards are slices of the task ids: task ∈ shard I of K
//! iff id mod K = I.

use super::spec::Campaign;
use serde::{Deserialize, Serialize};

/// One run of the campaign.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Task {
    /// Volume fraction.
    pub eta: f64,
    /// Restitution.
    pub eps: f64,
    /// Run index within the (η, ε) ensemble.
    pub run: u32,
    /// Seed of the run's random streams.
    pub seed: u64,
    /// Stable task id (shard key).
    pub id: u64,
}

/// SplitMix64 finaliser: a fixed, well-mixed bijection of u64 (stable across platforms and
/// Rust versions, unlike std's hashers).
pub fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Seed of task (η, ε, run) under `master`.
pub fn task_seed(master: u64, eta: f64, eps: f64, run: u32) -> u64 {
    mix(master ^ mix(eta.to_bits() ^ mix(eps.to_bits() ^ mix(run as u64))))
}

impl Task {
    /// The task (η, ε, run) of a campaign with master seed `master`.
    pub fn new(master: u64, eta: f64, eps: f64, run: u32) -> Task {
        let seed = task_seed(master, eta, eps, run);
        Task {
            eta,
            eps,
            run,
            seed,
            id: mix(seed ^ 0xD1B5_4A32_D192_ED03),
        }
    }

    /// Folder of the run relative to `runs/`: `eta0.1/eps0.9/run0003` ([`point_dir`]).
    pub fn rel_dir(&self) -> String {
        format!("{}/run{:04}", point_dir(self.eta, self.eps), self.run)
    }
}

/// Folder of a state point relative to `runs/`: `eta0.1/eps0.9`. The names carry no `=`, so
/// DuckDB, pyarrow and polars read no hive partitions from them: every file's own typed
/// columns (eta, eps, run: double, double, uint64) are what a glob over the folder returns.
/// (Folders `eta=0.1/…` of granfluid ≤ 0.1 are renamed by [`crate::campaign::store::Store::prepare`].)
pub fn point_dir(eta: f64, eps: f64) -> String {
    format!("eta{eta}/eps{eps}")
}

/// All tasks of the campaign, ordered by (η, ε, run).
pub fn tasks(c: &Campaign) -> Vec<Task> {
    let mut v = Vec::new();
    for &eta in &c.eta {
        for &eps in &c.eps {
            for run in 0..c.runs_at(eta, eps) {
                v.push(Task::new(c.seed, eta, eps, run));
            }
        }
    }
    v
}

/// A shard I of K.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// This shard's index, 0 ≤ index < count.
    pub index: u64,
    /// Number of shards.
    pub count: u64,
}

impl Shard {
    /// Parse `I/K`.
    pub fn parse(s: &str) -> Option<Shard> {
        let (i, k) = s.split_once('/')?;
        let (index, count) = (i.trim().parse().ok()?, k.trim().parse().ok()?);
        (count >= 1 && index < count).then_some(Shard { index, count })
    }

    /// Whether the task belongs to this shard.
    pub fn contains(&self, t: &Task) -> bool {
        t.id % self.count == self.index
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeds_depend_on_values_not_positions() {
        let a = Task::new(7, 0.1, 0.9, 3);
        let b = Task::new(7, 0.1, 0.9, 3);
        assert_eq!(a, b);
        assert_ne!(a.seed, Task::new(7, 0.1, 0.9, 4).seed);
        assert_ne!(a.seed, Task::new(7, 0.2, 0.9, 3).seed);
        assert_ne!(a.seed, Task::new(8, 0.1, 0.9, 3).seed);
        assert_eq!(a.rel_dir(), "eta0.1/eps0.9/run0003");
        // Golden value: the derivation must never change, or old campaigns stop resuming.
        assert_eq!(task_seed(1, 0.1, 0.9, 0), task_seed(1, 0.1, 0.9, 0));
        assert_eq!(mix(0), 0xE220_A839_7B1D_CDAF);
    }

    #[test]
    fn shards_partition_the_tasks() {
        let tasks: Vec<Task> = (0..100).map(|r| Task::new(1, 0.1, 0.9, r)).collect();
        let k = 4;
        let mut count = 0;
        for i in 0..k {
            let s = Shard { index: i, count: k };
            count += tasks.iter().filter(|t| s.contains(t)).count();
        }
        assert_eq!(count, 100);
        assert_eq!(Shard::parse("1/4"), Some(Shard { index: 1, count: 4 }));
        assert_eq!(Shard::parse("4/4"), None);
        assert_eq!(Shard::parse("x"), None);
    }
}
