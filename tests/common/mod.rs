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

/// The false-alarm rate of every statistical assertion of the tests, two-sided: 0.27 %, the
/// rate a "3σ" bound has for a Gaussian estimate with a known error.
pub const FALSE_ALARM: f64 = 0.0027;

/// The two-sided Student-t quantile t_{1−α/2, dof} for α = [`FALSE_ALARM`]: the multiple of a
/// standard error estimated with `dof` degrees of freedom that a correct result exceeds with
/// probability α (9.22 for 3 degrees of freedom, i.e. 4 runs; 4.03 for 7; 3.26 for 30; 3.0 in
/// the Gaussian limit).
pub fn t_bound(dof: f64) -> f64 {
    use statrs::distribution::{ContinuousCDF, StudentsT};
    StudentsT::new(0.0, 1.0, dof)
        .expect("dof > 0")
        .inverse_cdf(1.0 - FALSE_ALARM / 2.0)
}

/// Welch–Satterthwaite degrees of freedom of the difference of two means with standard errors
/// `s1`, `s2` from `n1`, `n2` samples.
pub fn welch_dof(s1: f64, n1: usize, s2: f64, n2: usize) -> f64 {
    let (a, b) = (s1 * s1, s2 * s2);
    (a + b).powi(2) / (a * a / (n1 as f64 - 1.0) + b * b / (n2 as f64 - 1.0))
}

/// `granfluid campaign VERB FILE --results RESULTS` (the binary under test).
pub fn campaign_command(
    verb: &str,
    file: &std::path::Path,
    results: &std::path::Path,
) -> std::process::Command {
    let mut c = std::process::Command::new(env!("CARGO_BIN_EXE_granfluid"));
    c.args(["campaign", verb])
        .arg(file)
        .arg("--results")
        .arg(results);
    c
}
