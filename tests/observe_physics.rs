//! Physics checks of the correlators against independent references: sum rules, short-time
//! expansions, the ideal gas, the consistency C_l = −(1/q²) ∂²F/∂t², the Gaussian approximation
//! and Percus–Yevick. Each test states its tolerance; all runs are seeded (deterministic).

use granfluid::observe::{
    Correlators, IntervalScaling, LagScaling, Observable, ObserveConfig, RunMeta,
};
use granfluid::sim::{Phases, RunSummary, SimParams, run_phases};
use granfluid::theory;

mod common;
use common::t_bound;
use granfluid_io::Table;

struct Run {
    summary: RunSummary,
    tables: Vec<(Observable, Table)>,
}

impl Run {
    fn table(&self, o: Observable) -> &Table {
        &self.tables.iter().find(|t| t.0 == o).expect("requested").1
    }
}

/// One elastic run without driving (T = 1 exactly conserved after the equilibration).
fn elastic_run(
    (n, eta, seed): (usize, f64, u64),
    t_eq: f64,
    t_run: f64,
    obs: &[Observable],
    q: &[f64],
    adjust: impl FnOnce(&mut ObserveConfig),
) -> Run {
    let mut p = SimParams::new(n, eta, 1.0, seed);
    p.drive = false;
    let phases = Phases::new(t_eq, 0.0, t_run);
    let mut cfg = ObserveConfig::new(obs.to_vec(), q.to_vec(), t_run);
    adjust(&mut cfg);
    let meta = RunMeta {
        eta,
        eps: 1.0,
        n,
        seed,
        run: 0,
    };
    let mut c = Correlators::new(cfg, meta, p.box_side()).unwrap();
    let out = run_phases(&p, &phases, &mut [&mut c]).unwrap();
    let tables = c
        .results()
        .into_iter()
        .map(|r| (r.observable, r.rows.into_table(Some(&r.meta))))
        .collect();
    Run {
        summary: out.summary,
        tables,
    }
}

fn col<'a>(t: &'a Table, name: &str) -> &'a [f64] {
    t.f64_column(name)
        .unwrap_or_else(|| panic!("column {name}"))
}

/// Degrees of freedom of the stderr of a shell's rows: its vectors less one (the stderr is the
/// spread of the per-vector values).
fn dof(t: &Table, q_target: f64) -> f64 {
    let qt = col(t, "q_target");
    let nv = t.u64_column("n_vectors").expect("n_vectors");
    let i = qt.iter().position(|&q| q == q_target).expect("row of q");
    nv[i] as f64 - 1.0
}

/// Rows of a q table for one requested q: (t, value, stderr or NaN).
fn rows(t: &Table, q_target: f64) -> Vec<(f64, f64, f64)> {
    let qt = col(t, "q_target");
    let tt = col(t, "t");
    let v = col(t, "value");
    let se = t.f64_column("stderr");
    (0..qt.len())
        .filter(|&i| qt[i] == q_target)
        .map(|i| (tt[i], v[i], se.map_or(f64::NAN, |s| s[i])))
        .collect()
}

fn q_mean(t: &Table, q_target: f64) -> f64 {
    let qt = col(t, "q_target");
    let i = qt.iter().position(|&x| x == q_target).unwrap();
    col(t, "q")[i]
}

/// Sum rules and short-time limits from one elastic run (N = 2000, η = 0.1, T = 1):
/// - C_l(q,0) = T/m within the Student-t bound of its stderr (the spread over the shell's
///   vectors: n_vectors − 1 degrees of freedom; false-alarm rate 0.27 % per assertion);
/// - F(q,0) = S(q) → 1 at q = 20, 30 within the same bound + 0.01 (the PY deviation there is
///   < 0.01);
/// - MSD = 3T t² for t ≤ 0.01 (mean free time ≈ 0.6) within 1 % (collisions during t change
///   it by O(ω t) ≈ 0.6 %);
/// - F_incoh(q,t) = exp(−q² T t²/2) for t ≤ 0.05 within 2·10⁻³ absolute;
/// - the Gaussian approximation exp(−q²⟨Δr²⟩/6) close to F_incoh at q = 0.5 at all t: within
///   0.27·max|α₂| + 0.005 (the size of its first non-Gaussian correction plus noise; ≈ 0.018).
#[test]
fn sum_rules_short_times_and_gaussian_approximation() {
    let obs = [
        Observable::Msd,
        Observable::Fs,
        Observable::Cl,
        Observable::Sq,
    ];
    let r = elastic_run(
        (2000, 0.1, 3),
        10.0,
        20.0,
        &obs,
        &[0.5, 1.0, 3.0, 20.0, 30.0],
        |c| {
            c.collective.sample_dt = 0.1;
            c.collective.max_lag = 0.2;
            c.collective.max_lag_cap = 0.2;
            c.q_cap = 64;
            // Bins at every q: the stderr over a pure shell's 3 vectors (q = 0.5) has 2 degrees
            // of freedom, too few for a 3-stderr bound.
            c.pure_q_max = 0.0;
            c.self_part.lag_max = 5.0;
            c.self_part.origin_dt = 1.0;
        },
    );
    let t_kin = r.summary.temperature;
    assert!(
        (t_kin - 1.0).abs() < 1e-9,
        "elastic run keeps T = 1: {t_kin}"
    );
    let cl = r.table(Observable::Cl);
    for q in [0.5, 1.0, 3.0, 20.0] {
        let (_, v, se) = rows(cl, q)[0];
        assert!(
            (v - t_kin).abs() < t_bound(dof(cl, q)) * se,
            "C_l({q}, 0) = {v} ± {se}, T = {t_kin}"
        );
    }
    let sq = r.table(Observable::Sq);
    let (qt, v, se) = (col(sq, "q_target"), col(sq, "value"), col(sq, "stderr"));
    for i in 0..qt.len() {
        if qt[i] >= 20.0 {
            assert!(
                (v[i] - 1.0).abs() < t_bound(dof(sq, qt[i])) * se[i] + 0.01,
                "S({}) = {} ± {}",
                qt[i],
                v[i],
                se[i]
            );
        }
    }
    let msd = r.table(Observable::Msd);
    for (t, m) in col(msd, "t").iter().zip(col(msd, "msd")) {
        if *t <= 0.01 {
            let ballistic = 3.0 * t_kin * t * t;
            assert!(
                (m / ballistic - 1.0).abs() < 0.01,
                "MSD({t}) = {m}, 3Tt² = {ballistic}"
            );
        }
    }
    let fs = r.table(Observable::Fs);
    for q in [0.5, 1.0, 3.0] {
        let qm = q_mean(fs, q);
        for (t, v, _) in rows(fs, q) {
            if t <= 0.05 {
                let e = (-qm * qm * t_kin * t * t / 2.0).exp();
                assert!(
                    (v - e).abs() < 2e-3,
                    "F_incoh({qm}, {t}) = {v}, ballistic {e}"
                );
            }
        }
    }
    // Gaussian approximation at small q over the whole ladder (the lags of msd and fs coincide).
    // Its leading correction is (α₂/2) x² e^{−x}, x = q²⟨Δr²⟩/6, at most 0.27·max|α₂|.
    let qm = q_mean(fs, 0.5);
    let msd_v = col(msd, "msd");
    let a2max = col(msd, "alpha2")
        .iter()
        .fold(0.0f64, |a, b| a.max(b.abs()));
    assert!(a2max < 0.1, "max |α₂| = {a2max}");
    for (k, (t, v, _)) in rows(fs, 0.5).into_iter().enumerate() {
        let g = (-qm * qm * msd_v[k] / 6.0).exp();
        let tol = 0.27 * a2max + 0.005;
        assert!(
            (v - g).abs() < tol,
            "t = {t}: F_incoh = {v}, Gaussian = {g}, tol = {tol}"
        );
    }
}

/// Ideal gas (η = 10⁻⁴: a particle collides about once per 800 time units, so ≈ 2 % of them
/// collide during the run): F_incoh(q,t) = exp(−q²Tt²/2) at all lags within 0.02, and the
/// coherent F(q,t) = exp(−q²Tt²/2) within 4 stderr + 0.02 (positions randomised by t_eq = 200),
/// and the transverse current C_T(q,t) = T exp(−q²Tt²/2) within 4 stderr + 0.02 (the transverse
/// velocity of a free particle is independent of its motion along q).
#[test]
fn ideal_gas_scattering_functions_are_gaussian_in_time() {
    let obs = [Observable::Fs, Observable::Fqt, Observable::Ct];
    let r = elastic_run((1000, 1e-4, 5), 200.0, 20.0, &obs, &[0.5, 1.0, 2.0], |c| {
        c.collective.sample_dt = 0.05;
        c.collective.max_lag = 4.0;
        c.collective.lag_scaling = LagScaling::Fixed;
        c.collective.interval_scaling = IntervalScaling::Fixed;
        c.q_cap = 200;
        c.self_q_cap = 100;
        c.self_part.lag_max = 10.0;
        c.self_part.origin_dt = 1.0;
    });
    assert!(
        r.summary.collisions < 50,
        "{} collisions",
        r.summary.collisions
    );
    let t_kin = r.summary.temperature;
    let fs = r.table(Observable::Fs);
    let fqt = r.table(Observable::Fqt);
    for q in [0.5, 1.0, 2.0] {
        let qm = q_mean(fs, q);
        for (t, v, _) in rows(fs, q) {
            let e = (-qm * qm * t_kin * t * t / 2.0).exp();
            assert!((v - e).abs() < 0.02, "F_incoh({qm}, {t}) = {v}, ideal {e}");
        }
        let qm = q_mean(fqt, q);
        for (t, v, se) in rows(fqt, q) {
            let e = (-qm * qm * t_kin * t * t / 2.0).exp();
            assert!(
                (v - e).abs() < 4.0 * se + 0.02,
                "F({qm}, {t}) = {v} ± {se}, ideal {e}"
            );
        }
        let ct = r.table(Observable::Ct);
        let qm = q_mean(ct, q);
        for (t, v, se) in rows(ct, q) {
            let e = t_kin * (-qm * qm * t_kin * t * t / 2.0).exp();
            assert!(
                (v - e).abs() < 4.0 * se + 0.02,
                "C_T({qm}, {t}) = {v} ± {se}, ideal {e}"
            );
        }
    }
}

/// Transverse currents and the velocity autocorrelation of one elastic run (N = 2000, η = 0.1,
/// T = 1, t_run = 100; bins at every q so that each stderr has ≥ 20 vectors behind it):
/// - C_T(q,0) = T/m (equipartition, no correlation between velocities and positions) within
///   the Student-t bound of its stderr at q = 0.5, 1, 3, 20 (n_vectors − 1 degrees of freedom,
///   false-alarm rate 0.27 % per assertion);
/// - C_l(q,0) + 2 C_T(q,0) = 3T within the same bound of the sum (stderrs added in quadrature: the
///   two come from the same vectors and are nearly uncorrelated, ⟨j_l j_T*⟩ = 0 by symmetry);
/// - ψ(0) = ⟨v²⟩/3 = T to 10⁻⁹ (the kinetic temperature is conserved exactly);
/// - Green–Kubo: ∫₀^t ψ dt′ = (1/6) d⟨Δr²⟩/dt at every lag t of the ladder from 0.5 to 20 (an
///   identity of the ensemble averages, MSD(t) = 6∫₀^t (t − s) ψ(s) ds), the integral by
///   `analysis::green_kubo` on the ladder (10 lags per decade, error ≲ 0.4 %), the derivative by
///   the centred difference of the MSD on the ladder (its truncation error, ≈ (h²/6)·ψ′ with
///   steps h of 26 % of t, is ≲ 1 % of D). Tolerance 3 % of D + 3σ of the noise of ψ integrated
///   over t (σ of one origin's ψ(t) ≈ T/√(3N), origins every 2.5 time units).
#[test]
fn transverse_currents_and_green_kubo() {
    let obs = [
        Observable::Msd,
        Observable::Vacf,
        Observable::Cl,
        Observable::Ct,
    ];
    let qs = [0.5, 1.0, 3.0, 20.0];
    let r = elastic_run((2000, 0.1, 13), 10.0, 100.0, &obs, &qs, |c| {
        c.collective.sample_dt = 0.1;
        c.collective.max_lag = 0.2;
        c.collective.max_lag_cap = 0.2;
        c.q_cap = 64;
        c.pure_q_max = 0.0;
        c.self_part.lag_max = 25.0;
        c.self_part.origin_dt = 2.5;
    });
    let t_kin = r.summary.temperature;
    let (cl, ct) = (r.table(Observable::Cl), r.table(Observable::Ct));
    for q in qs {
        let (_, vt, st) = rows(ct, q)[0];
        let (_, vl, sl) = rows(cl, q)[0];
        println!("q = {q}: C_T(0) = {vt:.4} ± {st:.4}, C_l(0) = {vl:.4} ± {sl:.4}");
        let k = t_bound(dof(ct, q));
        assert!((vt - t_kin).abs() < k * st, "C_T({q}, 0) = {vt} ± {st}");
        let (sum, se) = (vl + 2.0 * vt, sl.hypot(2.0 * st));
        assert!(
            (sum - 3.0 * t_kin).abs() < k * se,
            "C_l + 2 C_T at q = {q}: {sum} ± {se}"
        );
    }
    let vacf = r.table(Observable::Vacf);
    let (tv, psi) = (col(vacf, "t"), col(vacf, "value"));
    assert_eq!(tv[0], 0.0);
    assert!((psi[0] - t_kin).abs() < 1e-9, "ψ(0) = {}", psi[0]);
    let msd = r.table(Observable::Msd);
    let (tm, m) = (col(msd, "t"), col(msd, "msd"));
    // The ladders agree (vacf = 0 and the MSD's lags).
    assert_eq!(&tv[1..], tm);
    let integral = granfluid::analysis::green_kubo(tv, psi).unwrap();
    let d_end = integral[tv.len() - 1];
    let origins: f64 = 100.0 / 2.5;
    for k in 1..tm.len() - 1 {
        let t = tm[k];
        if !(0.5..=20.0).contains(&t) {
            continue;
        }
        let slope = (m[k + 1] - m[k - 1]) / (tm[k + 1] - tm[k - 1]) / 6.0;
        let gk = integral[k + 1];
        let noise = t_kin / (3.0 * 2000.0f64).sqrt() * t / origins.sqrt();
        let tol = 0.03 * d_end + 3.0 * noise;
        println!("t = {t:.3}: GK {gk:.4}, MSD slope/6 {slope:.4}, tol {tol:.4}");
        assert!(
            (gk - slope).abs() < tol,
            "t = {t}: {gk} vs {slope} (tol {tol})"
        );
    }
}

/// Consistency of the collective functions of one run: C_l(q,t) = −(1/q²) ∂²F(q,t)/∂t², with the
/// second derivative by central differences of the measured F on its sample grid (δt = 0.05).
/// Both estimates use the same vectors and origins, so their noise largely cancels; what is left
/// is the difference between the instantaneous current and its average over δt (≈ (δt/τ)²/12),
/// and boundary terms ~ S(q)/(n δt²) relative to q² C_l. Tolerance: 0.02·C_l(q,0) at every lag
/// t ∈ (0, 2] for q = 2, 3 (N = 2000, η = 0.1, t_run = 100); measured 0.002–0.005.
#[test]
fn current_correlation_is_minus_second_derivative_of_f() {
    let obs = [Observable::Fqt, Observable::Cl];
    let r = elastic_run((2000, 0.1, 7), 10.0, 100.0, &obs, &[2.0, 3.0], |c| {
        c.collective.sample_dt = 0.05;
        c.collective.max_lag = 2.0;
        c.collective.interval_scaling = IntervalScaling::Fixed;
        c.collective.lag_scaling = LagScaling::Fixed;
        c.q_cap = 48;
    });
    let (fqt, cl) = (r.table(Observable::Fqt), r.table(Observable::Cl));
    for q in [2.0, 3.0] {
        let qm = q_mean(fqt, q);
        let f = rows(fqt, q);
        let c = rows(cl, q);
        let h = f[1].0 - f[0].0;
        let c0 = c[0].1;
        let mut worst: f64 = 0.0;
        for k in 1..f.len() - 1 {
            let d2 = (f[k + 1].1 - 2.0 * f[k].1 + f[k - 1].1) / (h * h);
            let est = -d2 / (qm * qm);
            worst = worst.max((est - c[k].1).abs() / c0);
        }
        println!("q = {qm:.3}: max |C_l + F''/q²| / C_l(0) = {worst:.4}");
        assert!(worst < 0.02, "q = {qm}: {worst}");
    }
}

/// S(q) of the elastic fluid at η = 0.2 against Percus–Yevick within 2 % for q between 2 and 10.
/// PY is averaged over the same lattice vectors (|q| of each), so the comparison is at the same
/// q; PY itself is good to ≈ 1 % at this density, the statistical error here is ≈ 0.3–0.6 %.
#[test]
fn static_structure_factor_matches_percus_yevick() {
    let qs = [2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 10.0];
    let eta = 0.2;
    let n = 2000;
    let r = elastic_run((n, eta, 11), 20.0, 150.0, &[Observable::Sq], &qs, |c| {
        c.collective.sample_dt = 0.5;
        c.collective.max_lag = 0.5;
        c.collective.max_lag_cap = 0.5;
        c.collective.interval_scaling = IntervalScaling::Fixed;
        c.q_cap = 400;
    });
    let sq = r.table(Observable::Sq);
    let (qt, v, se) = (col(sq, "q_target"), col(sq, "value"), col(sq, "stderr"));
    let l = SimParams::new(n, eta, 1.0, 0).box_side();
    for i in 0..qt.len() {
        let grid = granfluid::observe::QGrid::new(
            l,
            &[qt[i]],
            &granfluid::observe::ShellOptions::with_cap(400),
        )
        .unwrap();
        let norms = grid.shells[0].q_norms(l);
        let py = norms
            .iter()
            .map(|&q| theory::structure::s_percus_yevick(q, eta))
            .sum::<f64>()
            / norms.len() as f64;
        println!(
            "q = {}: S = {:.4} ± {:.4}, PY = {py:.4}",
            qt[i], v[i], se[i]
        );
        assert!(
            (v[i] / py - 1.0).abs() < 0.02,
            "q = {}: S = {} ± {}, PY = {py}",
            qt[i],
            v[i],
            se[i]
        );
    }
}
