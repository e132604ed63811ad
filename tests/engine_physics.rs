//! Physics tests of the EDMD engine against independent references: conservation laws,
//! Carnahan–Starling, the exact elastic identity ω = 6(Z − 1)/√π, Enskog's collision frequency,
//! Haff's law and the energy balance of the driven steady state.
//!
//! Statistical tolerances come from independent runs (different seeds): the standard error of
//! the mean over runs, SEM = s/√k. Checks against a reference use 3·SEM (plus the stated
//! systematic allowance of the reference itself); the tests are seeded, so they are deterministic.

use granfluid::sim::{Dissipation, Engine, Observer, Phases, SimParams, Snapshot, run_phases};
use granfluid::theory;

fn params(n: usize, eta: f64, eps: f64, seed: u64) -> SimParams {
    SimParams::new(n, eta, eps, seed)
}

fn mean_sem(x: &[f64]) -> (f64, f64) {
    let k = x.len() as f64;
    let m = x.iter().sum::<f64>() / k;
    let var = x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (k - 1.0);
    (m, (var / k).sqrt())
}

#[test]
fn elastic_energy_momentum_and_overlap_over_a_million_collisions() {
    let mut p = params(2000, 0.3, 1.0, 11);
    p.drive = false;
    let phases = Phases {
        t_eq: 2.0,
        t_relax: 0.0,
        t_run: 100.0,
        calibrate: false,
    };
    let out = run_phases(&p, &phases, &mut []).unwrap();
    let s = &out.summary;
    assert!(
        s.collisions >= 1_000_000,
        "only {} collisions",
        s.collisions
    );
    let rel =
        (out.production.ekin_end - out.production.ekin_start).abs() / out.production.ekin_start;
    assert!(rel < 1e-10, "kinetic energy drifted by {rel:e}");
    assert!(
        s.momentum_max_abs < 1e-12 * s.n as f64,
        "momentum {}",
        s.momentum_max_abs
    );
    assert!(s.max_overlap < 1e-10, "overlap {}", s.max_overlap);
    assert_eq!(s.hull_exits, 0, "no hull events at eps = 1");
}

/// Z against Carnahan–Starling (CS itself is good to ≈ 0.1–0.3 % here, so 0.5 % is the
/// issue's systematic allowance), ω against 6(Z − 1)/√π within 3 SEM of the per-run difference,
/// and ω against ω_E within 1 %.
#[test]
fn elastic_equation_of_state_and_collision_rate() {
    for eta in [0.1, 0.2, 0.3] {
        let (mut z, mut w, mut diff) = (Vec::new(), Vec::new(), Vec::new());
        for seed in 0..4 {
            let mut p = params(2000, eta, 1.0, 100 + seed);
            p.drive = false;
            let omega = theory::omega_e(eta, 1.0);
            // About 5·10⁵ collisions per run after 20 mean free times of equilibration.
            let t_run = 5e5 / (1000.0 * omega);
            let phases = Phases {
                t_eq: 20.0 / omega + 5.0,
                t_relax: 0.0,
                t_run,
                calibrate: false,
            };
            let s = run_phases(&p, &phases, &mut []).unwrap().summary;
            assert!((s.temperature - 1.0).abs() < 1e-9);
            z.push(s.z_pressure);
            w.push(s.collision_rate);
            diff.push(s.collision_rate - 6.0 * (s.z_pressure - 1.0) / std::f64::consts::PI.sqrt());
        }
        let (zm, zs) = mean_sem(&z);
        let (wm, ws) = mean_sem(&w);
        let (dm, ds) = mean_sem(&diff);
        let zcs = theory::z_carnahan_starling(eta);
        let we = theory::omega_e(eta, 1.0);
        eprintln!(
            "eta {eta}: Z = {zm:.5} ± {zs:.5} (CS {zcs:.5}); ω = {wm:.5} ± {ws:.5} (ω_E {we:.5}); ω − 6(Z−1)/√π = {dm:.2e} ± {ds:.2e}"
        );
        assert!(
            (zm - zcs).abs() < 0.005 * zcs + 3.0 * zs,
            "Z = {zm} vs CS {zcs}"
        );
        assert!(
            dm.abs() < 3.0 * ds.max(1e-6 * wm),
            "identity violated: {dm} ± {ds}"
        );
        assert!(
            (wm - we).abs() < 0.01 * we + 3.0 * ws,
            "ω = {wm} vs ω_E {we}"
        );
    }
}

/// Records the kinetic temperature at fixed times.
struct TemperatureTrace {
    times: Vec<f64>,
    temps: Vec<f64>,
}

impl Observer for TemperatureTrace {
    fn next_sample_time(&self) -> Option<f64> {
        self.times.get(self.temps.len()).copied()
    }
    fn observe(&mut self, snap: &Snapshot<'_>) {
        let v2: f64 = snap
            .vel
            .iter()
            .map(|v| v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
            .sum();
        self.temps.push(v2 / (3.0 * snap.vel.len() as f64));
    }
}

/// Free cooling at η = 0.1, ε = 0.9, N = 1000 (box L ≈ 17 well below the clustering length
/// L_c ≈ 2π√(2ν/ζ0) ≈ 30): T(t) = T0/(1 + t/t0)² with the Enskog t0 (including the HCS a2) to
/// 2 % for t ≤ 3 t0, averaged over 4 runs (3 SEM added to the allowance).
#[test]
fn free_cooling_follows_haffs_law() {
    let (eta, eps) = (0.1, 0.9);
    let t0 = theory::haff_t0(eta, eps, 1.0);
    let times: Vec<f64> = (1..=12).map(|k| k as f64 * 0.25 * t0).collect();
    let mut runs: Vec<Vec<f64>> = Vec::new();
    for seed in 0..4 {
        let mut p = params(1000, eta, eps, 200 + seed);
        p.drive = false;
        let mut e = Engine::new(&p).unwrap();
        e.begin_phase();
        e.run(20.0, &mut []);
        e.set_dynamics(eps, None).unwrap();
        e.begin_phase();
        // Haff's law holds for T0 = T at the start of cooling (exactly 1 after elastic runs).
        let t_start = e.temperature_now();
        let mut tr = TemperatureTrace {
            times: times.clone(),
            temps: Vec::new(),
        };
        e.run(3.0 * t0 + 1e-9, &mut [&mut tr]);
        assert_eq!(tr.temps.len(), times.len());
        runs.push(tr.temps.iter().map(|t| t / t_start).collect());
    }
    for (k, &t) in times.iter().enumerate() {
        let vals: Vec<f64> = runs.iter().map(|r| r[k]).collect();
        let (m, s) = mean_sem(&vals);
        let haff = theory::haff_temperature(eta, eps, 1.0, t);
        eprintln!(
            "t/t0 = {:.2}: T = {m:.5} ± {s:.5}, Haff {haff:.5}, ratio {:.4}",
            t / t0,
            m / haff
        );
        assert!(
            (m / haff - 1.0).abs() < 0.02 + 3.0 * s / haff,
            "t = {t}: T = {m}, Haff {haff}"
        );
    }
}

/// Driven steady state with the Enskog ξ0² at low density: T within 1 % of 1. The global T of
/// N = 2000 spheres relaxes slowly here (1/(3Γ0/2T0) ≈ 14 time units at ε = 0.9), so each of
/// the 4 runs is 600 time units long (SEM ≈ 0.2 %).
#[test]
fn driven_temperature_at_low_density_is_one() {
    for eps in [0.8, 0.9] {
        let mut t = Vec::new();
        for seed in 0..4 {
            let p = params(2000, 0.05, eps, 300 + seed);
            let phases = Phases {
                t_eq: 10.0,
                t_relax: 100.0,
                t_run: 600.0,
                calibrate: false,
            };
            let s = run_phases(&p, &phases, &mut []).unwrap().summary;
            assert!(s.momentum_max_abs < 1e-12 * s.n as f64);
            assert!(
                s.energy_books_error < 1e-10,
                "books {}",
                s.energy_books_error
            );
            t.push(s.temperature);
        }
        let (m, sem) = mean_sem(&t);
        eprintln!("eta 0.05 eps {eps}: T = {m:.5} ± {sem:.5}");
        assert!((m - 1.0).abs() < 0.01, "T = {m} ± {sem}");
    }
}

/// The energy balance of the stationary state, in terms the simulation measures itself:
/// input (3/2)ξ0² per particle equals the loss (ω/2)(1 − ε²)⟨g_n²⟩_coll/4. With the Enskog ξ0²
/// = (1−ε²)ω_E(1)/3 this gives T^{3/2} · [ω/ω_E(T)] · [⟨g_n²⟩_coll/(4T)] = 1, which must hold
/// to the statistical error. At η = 0.2 the steady T lies 1.5–4 % above 1 because precollisional
/// velocity correlations lower ⟨g_n²⟩_coll below 4T and ω below ω_E (the hull and TC rules agree
/// on this, see `hull_and_tc_agree`).
#[test]
fn driven_temperature_offset_is_explained_by_collision_statistics() {
    for eps in [0.8, 0.9] {
        let (mut closure, mut temps) = (Vec::new(), Vec::new());
        for seed in 0..3 {
            let p = params(2000, 0.2, eps, 400 + seed);
            let phases = Phases {
                t_eq: 10.0,
                t_relax: 100.0,
                t_run: 100.0,
                calibrate: false,
            };
            let s = run_phases(&p, &phases, &mut []).unwrap().summary;
            assert!(s.momentum_max_abs < 1e-12 * s.n as f64);
            assert!(s.energy_books_error < 1e-10);
            let gn2 = 4.0 * s.e_lost / ((1.0 - eps * eps) * s.collisions as f64);
            let t = s.temperature;
            closure.push(
                t.powf(1.5) * (s.collision_rate / theory::omega_e(0.2, t)) * (gn2 / (4.0 * t)),
            );
            temps.push(t);
        }
        let (c, cs) = mean_sem(&closure);
        let (t, ts) = mean_sem(&temps);
        eprintln!("eta 0.2 eps {eps}: T = {t:.5} ± {ts:.5}; balance closure = {c:.5} ± {cs:.5}");
        assert!((c - 1.0).abs() < 3.0 * cs + 2e-3, "closure {c} ± {cs}");
        assert!(t > 1.0 && t < 1.05, "T = {t}");
    }
}

/// Calibration at η = 0.4: the stationary T is 1 within 0.3 %. The stationary T is an
/// expectation: a single 50-time-unit production of N = 2000 scatters by up to ≈ 0.6 %, so the
/// mean over 4 independent calibrated runs is tested (its SEM is ≈ 0.1 %).
#[test]
fn calibrated_driving_holds_unit_temperature_at_high_density() {
    for eps in [0.8, 0.9] {
        let mut t = Vec::new();
        for seed in 0..4 {
            let p = params(2000, 0.4, eps, 500 + seed);
            let phases = Phases {
                t_eq: 10.0,
                t_relax: 100.0,
                t_run: 50.0,
                calibrate: true,
            };
            let s = run_phases(&p, &phases, &mut []).unwrap().summary;
            eprintln!(
                "eta 0.4 eps {eps} seed {seed}: calibrated xi0² = {:.5} (Enskog {:.5}), T = {:.5}",
                s.xi0_sq, s.xi0_sq_enskog, s.temperature
            );
            assert!(s.calibrated);
            assert!(s.momentum_max_abs < 1e-12 * s.n as f64);
            t.push(s.temperature);
        }
        let (m, sem) = mean_sem(&t);
        eprintln!("eta 0.4 eps {eps}: calibrated T = {m:.5} ± {sem:.5}");
        assert!((m - 1.0).abs() < 0.003, "T = {m} ± {sem}");
    }
}

/// Hull and TC dissipation give the same T and collision rate at η = 0.2, ε = 0.8 within
/// 3 combined standard errors (4 runs each).
#[test]
fn hull_and_tc_agree() {
    let mut res = Vec::new();
    for rule in [Dissipation::Hull, Dissipation::Tc] {
        let (mut t, mut w) = (Vec::new(), Vec::new());
        for seed in 0..4 {
            let mut p = params(2000, 0.2, 0.8, 600 + seed);
            p.dissipation = rule;
            let phases = Phases {
                t_eq: 10.0,
                t_relax: 50.0,
                t_run: 50.0,
                calibrate: false,
            };
            let s = run_phases(&p, &phases, &mut []).unwrap().summary;
            t.push(s.temperature);
            w.push(s.collision_rate);
        }
        res.push((mean_sem(&t), mean_sem(&w)));
    }
    let ((t1, st1), (w1, sw1)) = res[0];
    let ((t2, st2), (w2, sw2)) = res[1];
    eprintln!(
        "hull: T = {t1:.5} ± {st1:.5}, ω = {w1:.4} ± {sw1:.4}; tc: T = {t2:.5} ± {st2:.5}, ω = {w2:.4} ± {sw2:.4}"
    );
    assert!((t1 - t2).abs() < 3.0 * (st1 * st1 + st2 * st2).sqrt());
    assert!((w1 - w2).abs() < 3.0 * (sw1 * sw1 + sw2 * sw2).sqrt());
}

/// Long check (`make test-long`): without calibration the dense driven fluid settles a few %
/// above T = 1 (velocity correlations lower the real cooling rate below the Enskog one), with
/// hull and TC rules; 4 runs of N = 4000 each.
#[test]
#[ignore]
fn long_dense_driven_temperature_is_a_few_percent_high() {
    for eps in [0.8, 0.9] {
        let mut t = Vec::new();
        for seed in 0..4 {
            let p = params(4000, 0.4, eps, 700 + seed);
            let phases = Phases {
                t_eq: 20.0,
                t_relax: 100.0,
                t_run: 200.0,
                calibrate: false,
            };
            t.push(
                run_phases(&p, &phases, &mut [])
                    .unwrap()
                    .summary
                    .temperature,
            );
        }
        let (m, s) = mean_sem(&t);
        eprintln!("eta 0.4 eps {eps}: T = {m:.5} ± {s:.5}");
        assert!(m > 1.0 + 3.0 * s && m < 1.06, "T = {m} ± {s}");
    }
}

/// Long check (`make test-long`): Z of the elastic fluid at η = 0.4, N = 10976, within 0.5 % of
/// Carnahan–Starling (which underestimates Z by ≈ 0.3 % there) and the exact identity
/// ω = 6(Z − 1)/√π within 3 SEM.
#[test]
#[ignore]
fn long_elastic_dense_equation_of_state() {
    let (mut z, mut diff) = (Vec::new(), Vec::new());
    for seed in 0..3 {
        let mut p = params(10976, 0.4, 1.0, 800 + seed);
        p.drive = false;
        let phases = Phases {
            t_eq: 20.0,
            t_relax: 0.0,
            t_run: 40.0,
            calibrate: false,
        };
        let s = run_phases(&p, &phases, &mut []).unwrap().summary;
        z.push(s.z_pressure);
        diff.push(s.collision_rate - 6.0 * (s.z_pressure - 1.0) / std::f64::consts::PI.sqrt());
    }
    let (zm, zs) = mean_sem(&z);
    let (dm, ds) = mean_sem(&diff);
    let zcs = theory::z_carnahan_starling(0.4);
    eprintln!(
        "eta 0.4: Z = {zm:.5} ± {zs:.5} (CS {zcs:.5}); identity residual {dm:.2e} ± {ds:.2e}"
    );
    assert!((zm - zcs).abs() < 0.005 * zcs + 3.0 * zs);
    assert!(dm.abs() < 3.0 * ds.max(1e-6));
}
