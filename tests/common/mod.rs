//! Helpers shared by the integration tests (`mod common;` in each test file that uses them).
#![allow(dead_code)]

use granfluid::sim::{Phases, RunOutcome, SimParams, run_phases};

/// Run `p` once per seed in `seeds` and check what every run must satisfy whatever its
/// physics: total momentum conserved to 10⁻¹² N and the energy books closed to 10⁻¹⁰.
pub fn checked_runs(
    p: &SimParams,
    seeds: impl IntoIterator<Item = u64>,
    phases: &Phases,
) -> Vec<RunOutcome> {
    seeds
        .into_iter()
        .map(|seed| {
            let p = SimParams { seed, ..p.clone() };
            let out = run_phases(&p, phases, &mut []).expect("run");
            let s = &out.summary;
            assert!(
                s.momentum_max_abs < 1e-12 * s.n as f64,
                "seed {seed}: momentum {}",
                s.momentum_max_abs
            );
            assert!(
                s.energy_books_error < 1e-10,
                "seed {seed}: energy books {}",
                s.energy_books_error
            );
            out
        })
        .collect()
}

/// Assert that `text` contains every one of `rows` (e.g. rows of a printed table).
pub fn assert_contains_all(text: &str, rows: &[&str]) {
    for row in rows {
        assert!(text.contains(row), "missing {row}\n{text}");
    }
}
