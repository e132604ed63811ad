//! The speed of sound of the elastic hard-sphere fluid from MD against thermodynamics (issue 13;
//! `make test-long`; 6.4 min on the 2-core test machine, 11 CPU min, while other runs shared it).
//!
//! At ε = 1 the q → 0 sound speed is the adiabatic one, c² = (∂p/∂ρ)_s, Eq. (c2) at ε = 1 with
//! the Carnahan–Starling equation of state (`theory::sound::c2`: 1.932 at η = 0.1, 2.928 at
//! η = 0.2). Settings: N = 10000 (the paper's), 16 independent runs per η, each 50 time units of
//! elastic equilibration and 1000 of production; C_l(q,t) on the eight smallest pure shells
//! |n|² = 1 … 6, 8, 9 (q = 0.168 … 0.504 at η = 0.1, 0.212 … 0.635 at η = 0.2), lags up to 100;
//! c from the time-domain mode fit (`analysis::current_fit`) as the q → 0 limit c + b q² of the
//! sound pole ω_s/q over all eight shells, with the jackknife error over the 16 runs.
//!
//! Measured with these settings (seeds 1001…1016, lag window 60): c = 2.953 ± 0.007 at η = 0.2
//! (+0.8 %) and 1.948 ± 0.006 at η = 0.1 (+0.8 %). Asserted: |c/c_ad − 1| < 1 % at η = 0.1 and
//! 0.2, and the result at lag window 60 and 30 differ by less than 2.5 jackknife errors (the two
//! share their runs; at η = 0.1 the smallest shell still drifts by ≈ 1σ per doubling of the
//! window, README).

use granfluid::analysis::{CurrentFitOptions, Ensemble, dispersion_with_errors};
use granfluid::observe::{Correlators, Observable, ObserveConfig, RunMeta};
use granfluid::sim::{Phases, SimParams, run_phases};
use granfluid::theory::sound::c2;
use rayon::prelude::*;

const N: usize = 10000;
const RUNS: u64 = 16;

/// One shell's per-run C_l(q,t): (exact q, lags, per-run values).
type ShellRuns = (f64, Vec<f64>, Vec<Vec<f64>>);

/// Per-run C_l(q,t) at the eight smallest pure shells.
fn runs(eta: f64) -> Vec<ShellRuns> {
    let l = SimParams::new(N, eta, 1.0, 0).box_side();
    let k = 2.0 * std::f64::consts::PI / l;
    let q: Vec<f64> = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0, 9.0]
        .iter()
        .map(|m: &f64| k * m.sqrt())
        .collect();
    let tables: Vec<_> = (1..=RUNS)
        .into_par_iter()
        .map(|seed| {
            let mut p = SimParams::new(N, eta, 1.0, 1000 + seed);
            p.drive = false;
            let phases = Phases::new(50.0, 0.0, 1000.0);
            let mut cfg = ObserveConfig::new(vec![Observable::Cl], q.clone(), 1000.0);
            cfg.collective.max_lag = 100.0;
            cfg.collective.max_lag_cap = 100.0;
            let meta = RunMeta {
                eta,
                eps: 1.0,
                n: N,
                seed,
                run: seed,
            };
            let mut c = Correlators::new(cfg, meta, p.box_side()).unwrap();
            run_phases(&p, &phases, &mut [&mut c]).unwrap();
            let r = c.results().pop().unwrap();
            r.rows.into_table(None)
        })
        .collect();
    let mut out = Vec::new();
    for (j, _) in q.iter().enumerate() {
        let mut t = Vec::new();
        let mut per_run = Vec::new();
        let mut q_exact = 0.0;
        for tab in &tables {
            let (qt, qm, tt, v) = (
                tab.f64_column("q_target").unwrap(),
                tab.f64_column("q").unwrap(),
                tab.f64_column("t").unwrap(),
                tab.f64_column("value").unwrap(),
            );
            let rows: Vec<usize> = (0..qt.len()).filter(|&i| qt[i] == q[j]).collect();
            q_exact = qm[rows[0]];
            t = rows.iter().map(|&i| tt[i]).collect();
            per_run.push(rows.iter().map(|&i| v[i]).collect());
        }
        out.push((q_exact, t, per_run));
    }
    out
}

fn c_at_window(data: &[ShellRuns], lag: f64) -> (f64, f64) {
    let mut qs = Vec::new();
    let mut ens = Vec::new();
    for (q, t, runs) in data {
        let keep: Vec<usize> = (0..t.len()).filter(|&k| t[k] <= lag).collect();
        let x = keep.iter().map(|&k| t[k]).collect();
        let r = runs
            .iter()
            .map(|r| keep.iter().map(|&k| r[k]).collect())
            .collect();
        qs.push(*q);
        ens.push(Ensemble::new(x, r).unwrap());
    }
    let d = dispersion_with_errors(&qs, &ens, &CurrentFitOptions::default(), 1.0).unwrap();
    let c = d.c_pole.unwrap();
    (c.value, c.sigma_jackknife)
}

#[test]
#[ignore]
fn elastic_sound_speed_is_adiabatic_carnahan_starling() {
    for eta in [0.2, 0.1] {
        let data = runs(eta);
        let c_ad = c2(eta, 1.0, 1.0);
        let (c60, s60) = c_at_window(&data, 60.0);
        let (c30, s30) = c_at_window(&data, 30.0);
        println!(
            "eta = {eta}: c = {c60:.4} ± {s60:.4} (window 60), {c30:.4} ± {s30:.4} (window 30); adiabatic CS {c_ad:.4}"
        );
        assert!(
            (c60 / c_ad - 1.0).abs() < 0.01,
            "eta = {eta}: c = {c60} ± {s60} against {c_ad}"
        );
        assert!(
            (c60 - c30).abs() < 2.5 * s60,
            "eta = {eta}: c moves from {c30} to {c60} (σ = {s60}) when the window doubles"
        );
    }
}
