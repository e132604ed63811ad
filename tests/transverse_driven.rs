//! The driven transverse current against its closed form (issue 14): for the paper's global
//! pairs, C_T(q,0) = T + ξ0²/(2 ν q²) (`theory::transverse`), with ν measured from the decay of
//! the same C_T(q,t) (`analysis::shear`), so there is no free parameter; for local pairs the
//! excess is gone and the engine's books close; at ε = 1 the measured ν extrapolates to
//! Enskog's shear viscosity.

use granfluid::analysis::{Ensemble, Estimate, ShearOptions, shear_with_errors};
use granfluid::observe::{Correlators, Observable, ObserveConfig, RunMeta};
use granfluid::sim::cells::CellList;
use granfluid::sim::drive::Pairing;
use granfluid::sim::{Phases, RunSummary, SimParams, run_phases};

mod common;
use granfluid::theory::transverse::{Pairing as TheoryPairing, ct_static};
use rayon::prelude::*;

/// One shell of one run: (exact q, lags, C_T).
type Curve = (f64, Vec<f64>, Vec<f64>);

/// One run: the summary and its C_T curves.
type Run = (RunSummary, Vec<Curve>);

/// η = 0.2, ε = 0.8, N = 2000 (box L = 17.4, smallest shell q = 0.362): 8 runs of 20 elastic +
/// 50 driven + 100 production time units (the slowest transverse mode relaxes in
/// 1/(2νq²) ≈ 4.5 units), C_T(q,t) at the four pure shells q = 0.36 … 0.72.
const QS: [f64; 4] = [0.36, 0.51, 0.63, 0.72];
const STATE: (usize, f64, f64) = (2000, 0.2, 0.8);
/// Relaxation and production of the driven runs.
const DRIVEN: (f64, f64) = (50.0, 100.0);

fn runs(pairing: Pairing, eps: f64, seed0: u64, (t_relax, t_run): (f64, f64)) -> Vec<Run> {
    let (n, eta, _) = STATE;
    (0..8u64)
        .into_par_iter()
        .map(|r| {
            let seed = seed0 + r;
            let mut p = SimParams::new(n, eta, eps, seed);
            p.pairing = pairing;
            let phases = Phases::new(20.0, t_relax, t_run);
            let mut cfg = ObserveConfig::new(vec![Observable::Ct], QS.to_vec(), t_run);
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
            let curves = QS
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
            (out.summary, curves)
        })
        .collect()
}

/// Per shell: (q, C_T(q,0), its standard error over the runs, ν(q) with errors).
fn shells(runs: &[Run]) -> Vec<(f64, f64, f64, Estimate)> {
    let opts = ShearOptions::starting_at(3.0 / granfluid::theory::omega_e(STATE.1, 1.0));
    (0..QS.len())
        .map(|k| {
            let q = runs[0].1[k].0;
            let x = runs[0].1[k].1.clone();
            let ens = Ensemble::new(x, runs.iter().map(|r| r.1[k].2.clone()).collect()).unwrap();
            let (_, nu) = shear_with_errors(&ens, q, &opts).unwrap();
            (q, ens.mean()[0], ens.sem()[0], nu)
        })
        .collect()
}

fn mean_temperature(runs: &[Run]) -> f64 {
    runs.iter().map(|r| r.0.temperature).sum::<f64>() / runs.len() as f64
}

/// The paper's global pairs: at the four shells the measured C_T(q,0) (mean over runs, standard
/// error σ_C with 7 degrees of freedom) must equal T + ξ0²/(2 ν(q) q²), T the runs' mean
/// temperature and ν(q) the fitted decay of the same runs (jackknife error σ_ν, propagated into
/// the excess as excess·σ_ν/ν), within t_{7}·√(σ_C² + σ_excess²), t_{7} = 4.03 the Student-t
/// bound for 7 degrees of freedom (false-alarm rate 0.27 % per shell, 4 shells). The excess is 0.7–2.6 T here, so a theory that missed
/// the 1/q² law or the factor 2 would fail by many σ. Measured (seeds 900–907): C_T = 3.31 ± 0.12
/// against 3.24 at q = 0.362, 2.334 ± 0.034 against 2.293 at q = 0.512, 1.92 ± 0.05 / 1.87 and
/// 1.68 ± 0.04 / 1.71 above; ν(q) = 0.81–0.99 (elastic, same N: 0.92–1.09). 12 s on 2 cores.
#[test]
fn driven_transverse_current_has_the_closed_form_excess() {
    let runs = runs(Pairing::Global, STATE.2, 900, DRIVEN);
    let t_mean = mean_temperature(&runs);
    // The driving strength the runs used (the paper's ξ0² at the target T = 1).
    let xi = SimParams::new(STATE.0, STATE.1, STATE.2, 0).xi0_sq_value();
    for (q, c0, s0, nu) in shells(&runs) {
        let theory = ct_static(t_mean, xi, nu.value, TheoryPairing::Global, q);
        let excess = theory - t_mean;
        let sigma = s0.hypot(excess * nu.sigma_jackknife / nu.value);
        println!(
            "q = {q:.3}: C_T(q,0) = {c0:.4} ± {s0:.4}, nu = {:.4} ± {:.4}, closed form {theory:.4} (excess {excess:.3})",
            nu.value, nu.sigma_jackknife
        );
        assert!(
            (c0 - theory).abs() < common::t_bound(7.0) * sigma,
            "q = {q}: measured {c0} ± {s0}, closed form {theory} ± {sigma}"
        );
    }
}

/// Local pairs (`pairing = "local"`, the same state and seeds): every kick's partner is the
/// nearest particle within the 3×3×3 block of cells (largest separation < 2√3 s, s the cell side
/// 1.021 here; root-mean-square separation < 1.5, no redraws at this density); total
/// momentum stays at round-off (< 10⁻¹⁰) and the energy books close (< 10⁻⁹) as for global pairs;
/// T within 2 % of the target 1. The long-wavelength excess of global pairs is gone: at every
/// shell |C_T(q,0) − T| < 3.6 σ_C + 0.1, while the global excess there is 0.7–2.6 T (a partner
/// chosen at random over the box would fail at once). The closed form's flat local excess
/// ξ0²⟨d²⟩/(12ν) ≈ 0.07 T is not seen: measured C_T(q,0) − T = −0.05 ± 0.03, −0.015 ± 0.018,
/// −0.05 ± 0.02, +0.01 ± 0.02 (seed 77 probe, 10 runs), i.e. the inelastic collisions' own
/// noise is below the fluctuation–dissipation value 2νTq² by a few per cent (open, issue 14).
#[test]
fn local_pairs_conserve_momentum_locally_and_remove_the_excess() {
    let runs = runs(Pairing::Local, STATE.2, 900, DRIVEN);
    let side = CellList::for_params(&SimParams::new(STATE.0, STATE.1, STATE.2, 0))
        .unwrap()
        .side;
    for (s, _) in &runs {
        let d_max = s.kick_d_max.expect("local pairing reports its separations");
        let d_rms = s.kick_d2_mean.unwrap().sqrt();
        assert!(d_max < 2.0 * 3f64.sqrt() * side, "d_max = {d_max}");
        assert!(d_rms < 1.5, "d_rms = {d_rms}");
        assert_eq!(
            s.kick_redraws,
            Some(0),
            "every block holds another particle at η = 0.2"
        );
        assert!(s.momentum_max_abs < 1e-10, "{}", s.momentum_max_abs);
        assert!(s.energy_books_error < 1e-9, "{}", s.energy_books_error);
        assert!((s.temperature - 1.0).abs() < 0.02, "T = {}", s.temperature);
    }
    let t_mean = mean_temperature(&runs);
    for (q, c0, s0, nu) in shells(&runs) {
        println!(
            "q = {q:.3}: C_T(q,0) = {c0:.4} ± {s0:.4}, T = {t_mean:.4}, nu = {:.4} ± {:.4}",
            nu.value, nu.sigma_jackknife
        );
        assert!(
            (c0 - t_mean).abs() < 3.6 * s0 + 0.1,
            "q = {q}: C_T(q,0) = {c0} ± {s0}, T = {t_mean}"
        );
    }
}

/// The elastic fluid (ε = 1, the same state, seeds 910–917, 300 time units of production after
/// the equilibration): the kinematic shear viscosity from
/// the decay of C_T(q,t) at the four shells, extrapolated to q → 0 by a weighted fit
/// ν(q) = ν0 + b q², against Enskog's η_s/n (theory::enskog, 0.958 at η = 0.2). The reference
/// with its known correction: Alder, Gass & Wainwright, J. Chem. Phys. 53, 3813 (1970), found
/// the MD shear viscosity of hard spheres within ≈ 10 % of Enskog's for V/V0 ≥ 3 (η ≤ 0.25),
/// the ring-collision (correlated-collision) enhancement growing to ≈ 2 only near freezing
/// (η ≈ 0.49). Asserted: |ν0/ν_E − 1| < 0.10 + 3σ(ν0)/ν_E, σ the covariance error of the
/// extrapolation scaled by √(χ²/dof) when that exceeds 1. Measured (these seeds, 25 s on 2
/// cores): ν(q) = 0.981 ± 0.038, 0.931 ± 0.022, 0.896 ± 0.027, 0.911 ± 0.013 at q = 0.36 … 0.72,
/// ν0 = 0.967 ± 0.034 (χ²/dof 0.84) against Enskog's 0.958 (+0.9 %); the 16000-particle study
/// gives ν(q) = 0.95 ± 0.06 … 0.92 ± 0.01 at q = 0.18 … 0.68 (results/diffusion/tables.md).
#[test]
fn elastic_shear_viscosity_is_enskog_within_the_ring_correction() {
    let runs = runs(Pairing::Global, 1.0, 910, (0.0, 300.0));
    let sh = shells(&runs);
    let x: Vec<f64> = sh.iter().map(|s| s.0 * s.0).collect();
    let y: Vec<f64> = sh.iter().map(|s| s.3.value).collect();
    let e: Vec<f64> = sh.iter().map(|s| s.3.sigma_jackknife).collect();
    for (q, c0, s0, nu) in &sh {
        println!(
            "q = {q:.3}: C_T(q,0) = {c0:.4} ± {s0:.4}, nu = {:.4} ± {:.4}",
            nu.value, nu.sigma_jackknife
        );
    }
    let f = granfluid::analysis::fit_line("nu0", &x, &y, &e, false).unwrap();
    let sigma = f.intercept_err() * f.chi2_per_dof().sqrt().max(1.0);
    let n0 = granfluid::theory::number_density(STATE.1);
    let nu_e = granfluid::theory::enskog::enskog_elastic(STATE.1, 1.0).eta_s / n0;
    println!(
        "nu0 = {:.4} ± {sigma:.4} (chi2/dof {:.2}), Enskog {nu_e:.4}",
        f.intercept,
        f.chi2_per_dof()
    );
    assert!(
        (f.intercept / nu_e - 1.0).abs() < 0.10 + 3.0 * sigma / nu_e,
        "nu0 = {} ± {sigma}, Enskog {nu_e}",
        f.intercept
    );
}
