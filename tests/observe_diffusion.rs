//! Long-time self-diffusion from the MSD against Enskog, after the Yeh–Hummer finite-size
//! correction (theory.md §6).

use granfluid::observe::{Correlators, Observable, ObserveConfig, RunMeta};
use granfluid::sim::{Phases, SimParams, run_phases};
use granfluid::theory;

/// Least-squares slope of y(x).
fn slope(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
    sxy / sxx
}

/// D_N of one run: slope of ⟨Δr²⟩/6 over the lags 20 … 100 (mean free time ≈ 1.4, so the MSD
/// is linear there). Returns (D_N, T, L).
fn d_of_run(seed: u64) -> (f64, f64, f64) {
    let (n, eta) = (4000, 0.05);
    let mut p = SimParams::new(n, eta, 1.0, seed);
    p.drive = false;
    let phases = Phases::new(20.0, 0.0, 400.0);
    let mut cfg = ObserveConfig::new(vec![Observable::Msd], vec![], phases.t_run);
    cfg.self_part.lag_max = 100.0;
    cfg.self_part.origin_dt = 2.0;
    let meta = RunMeta {
        eta,
        eps: 1.0,
        n,
        seed,
        run: 0,
    };
    let l = p.box_side();
    let mut c = Correlators::new(cfg, meta, l).unwrap();
    let out = run_phases(&p, &phases, &mut [&mut c]).unwrap();
    let results = c.results();
    let msd = &results[0].rows.clone().into_table(Some(&results[0].meta));
    let t = msd.f64_column("t").unwrap();
    let m = msd.f64_column("msd").unwrap();
    let (x, y): (Vec<f64>, Vec<f64>) = t
        .iter()
        .zip(m)
        .filter(|(t, _)| **t >= 20.0)
        .map(|(a, b)| (*a, *b))
        .unzip();
    assert!(x.len() >= 6, "{} lags in the fit window", x.len());
    (slope(&x, &y) / 6.0, out.summary.temperature, l)
}

/// η = 0.05, ε = 1, N = 4000 (L ≈ 34.7), four independent runs (≈ 1 s each): the mean D_N,
/// corrected to D_∞ = D_N + 2.837 T/(6π η_s L) with the Enskog η_s, lies within
/// 1.00 ≤ D_∞/D_E ≤ 1.08 (molecular dynamics finds D a few % above Enskog at this density).
/// Measured: single runs 1.044 … 1.076 (spread ≈ 1.3 %), mean ≈ 1.06 ± 0.007.
#[test]
fn self_diffusion_after_yeh_hummer_is_close_to_enskog() {
    let eta = 0.05;
    let runs: Vec<(f64, f64, f64)> = (21..25).map(d_of_run).collect();
    let k = runs.len() as f64;
    let d_n = runs.iter().map(|r| r.0).sum::<f64>() / k;
    let temp = runs.iter().map(|r| r.1).sum::<f64>() / k;
    let l = runs[0].2;
    let eta_s = theory::enskog::enskog_elastic(eta, temp).eta_s;
    let d_inf = theory::enskog::d_infinite(d_n, temp, eta_s, l);
    let d_e = theory::basics::d_enskog(eta, temp);
    let ratio = d_inf / d_e;
    let ratios: Vec<f64> = runs
        .iter()
        .map(|r| theory::enskog::d_infinite(r.0, temp, eta_s, l) / d_e)
        .collect();
    println!(
        "D_N = {d_n:.4}, D_inf = {d_inf:.4}, D_E = {d_e:.4}, ratio = {ratio:.4} (runs {ratios:.4?})"
    );
    assert!((1.0..=1.08).contains(&ratio), "D_inf/D_E = {ratio}");
}
