//! Physics tests of the EDMD engine against independent references: conservation laws,
//! Carnahan–Starling, the exact elastic identity ω = 6(Z − 1)/√π, Enskog's collision frequency,
//! Haff's law and the energy balance of the driven steady state.
//!
//! Statistical tolerances come from independent runs (different seeds): the standard error of
//! the mean over runs, SEM = s/√k. Checks against a reference use 3·SEM (plus the stated
//! systematic allowance of the reference itself); the tests are seeded, so they are deterministic.

mod common;

use common::{checked_runs, t_bound, welch_dof};
use granfluid::analysis::mean_sem;
use granfluid::sim::{Dissipation, Engine, Observer, Phases, SimParams, Snapshot, run_phases};
use granfluid::theory;

fn params(n: usize, eta: f64, eps: f64, seed: u64) -> SimParams {
    SimParams::new(n, eta, eps, seed)
}

#[test]
fn elastic_energy_momentum_and_overlap_over_a_million_collisions() {
    let mut p = params(2000, 0.3, 1.0, 11);
    p.drive = false;
    let phases = Phases::new(2.0, 0.0, 100.0);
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
/// issue's systematic allowance), ω against 6(Z − 1)/√π within the statistical bound of the
/// per-run difference, and ω against ω_E within 1 %. Statistical bounds: t_{7} = 4.03 SEM of 8
/// runs (Student t, false-alarm rate 0.27 % per assertion, 9 assertions).
#[test]
fn elastic_equation_of_state_and_collision_rate() {
    for eta in [0.1, 0.2, 0.3] {
        let (mut z, mut w, mut diff) = (Vec::new(), Vec::new(), Vec::new());
        for seed in 0..8 {
            let mut p = params(2000, eta, 1.0, 100 + seed);
            p.drive = false;
            let omega = theory::omega_e(eta, 1.0);
            // About 5·10⁵ collisions per run after 20 mean free times of equilibration.
            let t_run = 5e5 / (1000.0 * omega);
            let phases = Phases::new(20.0 / omega + 5.0, 0.0, t_run);
            let s = run_phases(&p, &phases, &mut []).unwrap().summary;
            assert!((s.temperature - 1.0).abs() < 1e-9);
            z.push(s.z_pressure);
            w.push(s.collision_rate);
            diff.push(s.collision_rate - 6.0 * (s.z_pressure - 1.0) / std::f64::consts::PI.sqrt());
        }
        let (zm, zs) = mean_sem(&z);
        let (wm, ws) = mean_sem(&w);
        let (dm, ds) = mean_sem(&diff);
        let k = t_bound(z.len() as f64 - 1.0);
        let zcs = theory::z_carnahan_starling(eta);
        let we = theory::omega_e(eta, 1.0);
        eprintln!(
            "eta {eta}: Z = {zm:.5} ± {zs:.5} (CS {zcs:.5}); ω = {wm:.5} ± {ws:.5} (ω_E {we:.5}); ω − 6(Z−1)/√π = {dm:.2e} ± {ds:.2e}"
        );
        assert!(
            (zm - zcs).abs() < 0.005 * zcs + k * zs,
            "Z = {zm} vs CS {zcs}"
        );
        assert!(
            dm.abs() < k * ds.max(1e-6 * wm),
            "identity violated: {dm} ± {ds}"
        );
        assert!((wm - we).abs() < 0.01 * we + k * ws, "ω = {wm} vs ω_E {we}");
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
/// 2 % for t ≤ 3 t0, averaged over 8 runs (t_{7} = 4.03 SEM added to the allowance: Student t,
/// false-alarm rate 0.27 % per time, 12 times of the same runs).
#[test]
fn free_cooling_follows_haffs_law() {
    let (eta, eps) = (0.1, 0.9);
    let t0 = theory::haff_t0(eta, eps, 1.0);
    let times: Vec<f64> = (1..=12).map(|k| k as f64 * 0.25 * t0).collect();
    let mut runs: Vec<Vec<f64>> = Vec::new();
    for seed in 0..8 {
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
        let k = t_bound(vals.len() as f64 - 1.0);
        let haff = theory::haff_temperature(eta, eps, 1.0, t);
        eprintln!(
            "t/t0 = {:.2}: T = {m:.5} ± {s:.5}, Haff {haff:.5}, ratio {:.4}",
            t / t0,
            m / haff
        );
        assert!(
            (m / haff - 1.0).abs() < 0.02 + k * s / haff,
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
        let runs = checked_runs(
            &params(2000, 0.05, eps, 0),
            300..304,
            &Phases::new(10.0, 100.0, 600.0),
        );
        let t: Vec<f64> = runs.iter().map(|o| o.summary.temperature).collect();
        let (m, sem) = mean_sem(&t);
        eprintln!("eta 0.05 eps {eps}: T = {m:.5} ± {sem:.5}");
        assert!((m - 1.0).abs() < 0.01, "T = {m} ± {sem}");
    }
}

/// Two-sided 99 % Student-t quantile for 3 degrees of freedom (4 runs): the error bars below come
/// from 4 independent runs each, so their SEM has 3 degrees of freedom. False-alarm rate 1 % per
/// assertion of the test that uses it (6 assertions; the "significantly below" ones are
/// one-sided, 0.5 % each). Not [`t_bound`]: at 0.27 % (9.2 SEM) the offsets would be tested
/// far less sharply than 4 runs can.
const T99_DOF3: f64 = 5.841;

/// What the driven temperature offset at η = 0.2 is: precollisional velocity correlations.
///
/// For uncorrelated Maxwellian pairs at temperature T the collision average of (g·n)² is 4T
/// and the collision rate is the Enskog ω_E(T) (with the Carnahan–Starling χ). Molecular chaos at
/// contact is exact for elastic hard spheres in equilibrium, so elastic runs must give
/// ⟨(g·n)²⟩/4T = 1 within their statistical error, and ω/ω_E(T) = 1 within CS's own error
/// (≈ 0.3 % at η = 0.2; 0.5 % allowed). Driven runs lose less energy per collision and collide
/// less often than uncorrelated pairs would: both ratios fall below their elastic values by more
/// than their combined error. Since the Enskog ξ0² balances the loss of uncorrelated pairs at
/// T = 1, the fluid must heat up until T^{3/2}·(ω/ω_E)·(⟨(g·n)²⟩/4T) = 1; with both factors
/// measured at core contact (independently of the energy lost at hull exits) this predicts the
/// measured T, checked to 3 combined errors.
#[test]
fn driven_temperature_offset_is_precollisional_correlation() {
    let eta = 0.2;
    // (⟨(g·n)²⟩/4T, ω/ω_E(T), T) of 4 runs.
    let ratios = |eps: f64, seed0: u64| {
        let (mut g, mut w, mut t) = (Vec::new(), Vec::new(), Vec::new());
        let mut p = params(2000, eta, eps, 0);
        p.drive = eps < 1.0;
        let t_relax = if p.drive { 100.0 } else { 0.0 };
        let phases = Phases::new(10.0, t_relax, 100.0);
        for out in checked_runs(&p, seed0..seed0 + 4, &phases) {
            let s = &out.summary;
            g.push(out.production.gn2_ratio(s.n));
            w.push(s.collision_rate / theory::omega_e(eta, s.temperature));
            t.push(s.temperature);
        }
        (mean_sem(&g), mean_sem(&w), mean_sem(&t))
    };
    let ((ge, ges), (we, wes), _) = ratios(1.0, 400);
    let ((gd, gds), (wd, wds), (td, tds)) = ratios(0.8, 410);
    eprintln!("elastic:  <gn²>/4T = {ge:.5} ± {ges:.5}, ω/ω_E(T) = {we:.5} ± {wes:.5}");
    eprintln!(
        "eps 0.8:  <gn²>/4T = {gd:.5} ± {gds:.5}, ω/ω_E(T) = {wd:.5} ± {wds:.5}, T = {td:.5} ± {tds:.5}"
    );
    // Elastic: the uncorrelated values.
    assert!(
        (ge - 1.0).abs() < T99_DOF3 * ges,
        "elastic <gn²>/4T = {ge} ± {ges}"
    );
    assert!(
        (we - 1.0).abs() < 5e-3 + T99_DOF3 * wes,
        "elastic ω/ω_E = {we} ± {wes}"
    );
    // Driven: both below the elastic values, significantly.
    let comb = |a: f64, b: f64| (a * a + b * b).sqrt();
    assert!(
        ge - gd > T99_DOF3 * comb(ges, gds),
        "<gn²>/4T: elastic {ge}, driven {gd}"
    );
    assert!(
        we - wd > T99_DOF3 * comb(wes, wds),
        "ω/ω_E: elastic {we}, driven {wd}"
    );
    assert!(td - 1.0 > T99_DOF3 * tds, "driven T = {td} ± {tds}");
    // The offset they predict (ω/ω_E relative to the elastic run, which removes CS's error).
    let t_pred = ((wd / we) * gd).powf(-2.0 / 3.0);
    let t_pred_err =
        (2.0 / 3.0) * t_pred * (comb(wds / wd, wes / we).powi(2) + (gds / gd).powi(2)).sqrt();
    eprintln!("eps 0.8:  T predicted by the correlations = {t_pred:.5} ± {t_pred_err:.5}");
    assert!(
        (t_pred - td).abs() < T99_DOF3 * comb(t_pred_err, tds) + 1e-3,
        "T predicted {t_pred} ± {t_pred_err}, measured {td} ± {tds}"
    );
}

/// Calibration at η = 0.4: the stationary T is 1 within 0.3 %. The stationary T is an
/// expectation: a single 50-time-unit production of N = 2000 scatters by up to ≈ 0.6 %, so the
/// mean over 4 independent calibrated runs is tested (its SEM is ≈ 0.1 %).
#[test]
fn calibrated_driving_holds_unit_temperature_at_high_density() {
    for eps in [0.8, 0.9] {
        let phases = Phases::new(10.0, 100.0, 50.0).calibrated();
        let mut t = Vec::new();
        for out in checked_runs(&params(2000, 0.4, eps, 0), 500..504, &phases) {
            let s = &out.summary;
            eprintln!(
                "eta 0.4 eps {eps} seed {}: calibrated xi0² = {:.5} (Enskog {:.5}), T = {:.5}",
                s.seed, s.xi0_sq, s.xi0_sq_enskog, s.temperature
            );
            assert!(s.calibrated);
            t.push(s.temperature);
        }
        let (m, sem) = mean_sem(&t);
        eprintln!("eta 0.4 eps {eps}: calibrated T = {m:.5} ± {sem:.5}");
        assert!((m - 1.0).abs() < 0.003, "T = {m} ± {sem}");
    }
}

/// Hull and TC dissipation give the same T and collision rate at η = 0.2, ε = 0.8 within the
/// Student-t bound of their combined standard error (4 runs each, Welch–Satterthwaite degrees
/// of freedom; false-alarm rate 0.27 % per assertion, 2 assertions).
#[test]
fn hull_and_tc_agree() {
    let mut res = Vec::new();
    for rule in [Dissipation::Hull, Dissipation::Tc] {
        let (mut t, mut w) = (Vec::new(), Vec::new());
        for seed in 0..4 {
            let mut p = params(2000, 0.2, 0.8, 600 + seed);
            p.dissipation = rule;
            let phases = Phases::new(10.0, 50.0, 50.0);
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
    let kt = t_bound(welch_dof(st1, 4, st2, 4));
    let kw = t_bound(welch_dof(sw1, 4, sw2, 4));
    assert!((t1 - t2).abs() < kt * (st1 * st1 + st2 * st2).sqrt());
    assert!((w1 - w2).abs() < kw * (sw1 * sw1 + sw2 * sw2).sqrt());
}

/// Long check (`make test-long`): without calibration the dense driven fluid settles a few %
/// above T = 1 (velocity correlations lower the real cooling rate below the Enskog one), with
/// hull and TC rules; 4 runs of N = 4000 each (T − 1 above t_{3} = 9.2 SEM is asked only to be
/// positive at the one-sided rate 0.14 %: 1 + 3 SEM would be 2.9 % with 3 degrees of freedom).
#[test]
#[ignore]
fn long_dense_driven_temperature_is_a_few_percent_high() {
    for eps in [0.8, 0.9] {
        let mut t = Vec::new();
        for seed in 0..4 {
            let p = params(4000, 0.4, eps, 700 + seed);
            let phases = Phases::new(20.0, 100.0, 200.0);
            t.push(
                run_phases(&p, &phases, &mut [])
                    .unwrap()
                    .summary
                    .temperature,
            );
        }
        let (m, s) = mean_sem(&t);
        eprintln!("eta 0.4 eps {eps}: T = {m:.5} ± {s:.5}");
        // One-sided at FALSE_ALARM / 2 with 3 degrees of freedom.
        assert!(m > 1.0 + t_bound(3.0) * s && m < 1.06, "T = {m} ± {s}");
    }
}

/// Long check (`make test-long`): Z of the elastic fluid at η = 0.4, N = 10976, within 0.5 % of
/// Carnahan–Starling (which underestimates Z by ≈ 0.3 % there) and the exact identity
/// ω = 6(Z − 1)/√π within the Student-t bound of 3 runs (t_{2} = 19.2 SEM: false-alarm rate
/// 0.27 % per assertion, 2 assertions).
#[test]
#[ignore]
fn long_elastic_dense_equation_of_state() {
    let (mut z, mut diff) = (Vec::new(), Vec::new());
    for seed in 0..3 {
        let mut p = params(10976, 0.4, 1.0, 800 + seed);
        p.drive = false;
        let phases = Phases::new(20.0, 0.0, 40.0);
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
    let k = t_bound(z.len() as f64 - 1.0);
    assert!((zm - zcs).abs() < 0.005 * zcs + k * zs);
    assert!(dm.abs() < k * ds.max(1e-6));
}

/// The time series of the scalars (`timeseries.parquet`) against the run's own totals and the
/// elastic identities: in an elastic run T stays 1 to round-off at every point (energy is
/// conserved), the interval rates add up to the production's collision count exactly (the
/// intervals tile production when its length is a multiple of sync_dt), and the time average
/// of the interval Z equals the summary's Z (equal intervals, constant T) to round-off; each
/// interval's ω agrees with the elastic identity ω = 6(Z − 1)/√π only on average, so that is
/// not asserted per point.
#[test]
fn time_series_add_up_to_the_run_totals() {
    let mut p = params(1000, 0.2, 1.0, 21);
    p.drive = false;
    let out = run_phases(&p, &Phases::new(3.0, 2.0, 20.0), &mut []).unwrap();
    let s = &out.summary;
    let by = |name: &str| {
        out.timeline
            .iter()
            .filter(|(ph, _)| ph.name() == name)
            .map(|(_, x)| *x)
            .collect::<Vec<_>>()
    };
    let (eq, relax, prod) = (by("equilibration"), by("relaxation"), by("production"));
    assert_eq!((eq.len(), relax.len(), prod.len()), (3, 2, 20));
    for (k, x) in prod.iter().enumerate() {
        assert!((x.t - (k + 1) as f64).abs() < 1e-12, "t = {}", x.t);
        assert!((x.temperature - 1.0).abs() < 1e-12, "T = {}", x.temperature);
    }
    let n = p.n as f64;
    let collisions: f64 = prod.iter().map(|x| x.collision_rate * n / 2.0).sum();
    assert!(
        (collisions - s.collisions as f64).abs() < 1e-6,
        "{collisions} vs {}",
        s.collisions
    );
    let z_mean = prod.iter().map(|x| x.z_pressure).sum::<f64>() / prod.len() as f64;
    assert!(
        (z_mean - s.z_pressure).abs() < 1e-9 * s.z_pressure,
        "{z_mean} vs {}",
        s.z_pressure
    );
}
