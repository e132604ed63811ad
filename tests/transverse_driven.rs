//! The driven transverse current against its closed form (issue 14): for the paper's global
//! pairs, C_T(q,0) = T + ξ0²/(2 ν q²) (`theory::transverse`), with ν measured from the decay of
//! the same C_T(q,t) (`analysis::shear`), so there is no free parameter.

use granfluid::analysis::{Ensemble, ShearOptions, shear_with_errors};
use granfluid::observe::{Correlators, Observable, ObserveConfig, RunMeta};
use granfluid::sim::{Phases, SimParams, run_phases};
use granfluid::theory::transverse::{Pairing, ct_static};
use rayon::prelude::*;

/// One shell of one run: (exact q, lags, C_T).
type Curve = (f64, Vec<f64>, Vec<f64>);

/// η = 0.2, ε = 0.8, N = 2000 (box L = 17.4, smallest shell q = 0.362), 8 runs of 20 elastic +
/// 50 driven + 100 production time units (the slowest transverse mode relaxes in
/// 1/(2νq²) ≈ 4.5 units). At the four pure shells q = 0.36 … 0.72 the measured C_T(q,0) (mean
/// over runs, standard error σ_C with 7 degrees of freedom) must equal
/// T + ξ0²/(2 ν(q) q²), T the runs' mean temperature and ν(q) the fitted decay of the same runs
/// (jackknife error σ_ν, propagated into the excess as excess·σ_ν/ν), within
/// 3·√(σ_C² + σ_excess²) × 1.2 (the Student-t factor for 7 degrees of freedom at the 3σ level).
/// The excess is 0.7–2.6 T here, so a theory that missed the 1/q² law or the factor 2 would
/// fail by many σ. Measured (seeds 900–907): C_T = 3.31 ± 0.12 against 3.24 at q = 0.362,
/// 2.334 ± 0.034 against 2.293 at q = 0.512, 1.92 ± 0.05 / 1.87 and 1.68 ± 0.04 / 1.71 above;
/// ν(q) = 0.81–0.99 (elastic, same N: 0.92–1.09). 12 s on 2 cores.
#[test]
fn driven_transverse_current_has_the_closed_form_excess() {
    let (n, eta, eps) = (2000, 0.2, 0.8);
    let qs = [0.36, 0.51, 0.63, 0.72];
    let runs: Vec<(f64, Vec<Curve>)> = (0..8u64)
        .into_par_iter()
        .map(|r| {
            let seed = 900 + r;
            let p = SimParams::new(n, eta, eps, seed);
            let phases = Phases::new(20.0, 50.0, 100.0);
            let mut cfg = ObserveConfig::new(vec![Observable::Ct], qs.to_vec(), 100.0);
            cfg.collective.sample_dt = 0.1;
            cfg.collective.max_lag = 10.0;
            cfg.collective.max_lag_cap = 20.0;
            let meta = RunMeta {
                eta,
                eps,
                n,
                seed,
                run: r,
            };
            let mut c = Correlators::new(cfg, meta, p.box_side()).unwrap();
            let out = run_phases(&p, &phases, &mut [&mut c]).unwrap();
            let res = c.results();
            let t = res[0].rows.clone().into_table(None);
            let (qt, qm, tt, v) = (
                t.f64_column("q_target").unwrap(),
                t.f64_column("q").unwrap(),
                t.f64_column("t").unwrap(),
                t.f64_column("value").unwrap(),
            );
            let curves = qs
                .iter()
                .map(|&q| {
                    let idx: Vec<usize> = (0..qt.len()).filter(|&i| qt[i] == q).collect();
                    (
                        qm[idx[0]],
                        idx.iter().map(|&i| tt[i]).collect(),
                        idx.iter().map(|&i| v[i]).collect(),
                    )
                })
                .collect();
            (out.summary.temperature, curves)
        })
        .collect();
    let t_mean = runs.iter().map(|r| r.0).sum::<f64>() / runs.len() as f64;
    let opts = ShearOptions::starting_at(3.0 / granfluid::theory::omega_e(eta, 1.0));
    // The driving strength the runs used (the paper's ξ0² at the target T = 1).
    let xi = SimParams::new(n, eta, eps, 0).xi0_sq_value();
    for (k, q_req) in qs.iter().enumerate() {
        let q = runs[0].1[k].0;
        let x = runs[0].1[k].1.clone();
        let ens = Ensemble::new(x, runs.iter().map(|r| r.1[k].2.clone()).collect()).unwrap();
        let (c0, s0) = (ens.mean()[0], ens.sem()[0]);
        let (_, nu) = shear_with_errors(&ens, q, &opts).unwrap();
        let theory = ct_static(t_mean, xi, nu.value, Pairing::Global, q);
        let excess = theory - t_mean;
        let sigma = s0.hypot(excess * nu.sigma_jackknife / nu.value);
        println!(
            "q = {q:.3} (requested {q_req}): C_T(q,0) = {c0:.4} ± {s0:.4}, nu = {:.4} ± {:.4}, closed form {theory:.4} (excess {excess:.3})",
            nu.value, nu.sigma_jackknife
        );
        assert!(
            (c0 - theory).abs() < 3.0 * 1.2 * sigma,
            "q = {q}: measured {c0} ± {s0}, closed form {theory} ± {sigma}"
        );
    }
}
