//! Robustness of the engine at the extremes, determinism, the sampling hook, and bad input.

use granfluid::sim::kernel::Kernel;
use granfluid::sim::observer::Recorder;
use granfluid::sim::{
    Engine, KernelKind, Phases, QueueKind, RunSummary, SimError, SimParams, run_phases,
};
use granfluid::theory;

fn summary(p: &SimParams, phases: Phases) -> RunSummary {
    run_phases(p, &phases, &mut []).unwrap().summary
}

/// The summary without its wall-clock fields.
fn physics_json(s: &RunSummary) -> serde_json::Value {
    let mut v = serde_json::to_value(s).unwrap();
    for k in ["wall_s", "wall_total_s", "collisions_per_s", "events_per_s"] {
        v.as_object_mut().unwrap().remove(k);
    }
    v
}

#[test]
fn nearly_elastic_collapse_is_avoided_at_eps_0_05() {
    let p = SimParams::new(2000, 0.3, 0.05, 1);
    let s = summary(&p, Phases::new(5.0, 10.0, 45.0));
    assert!(s.collisions >= 1_000_000, "{} collisions", s.collisions);
    // No Zeno cascade: the collision rate stays a small multiple of the Enskog rate at the
    // measured temperature (measured ≈ 2.2×; a collapse would diverge).
    let ratio = s.collision_rate / theory::omega_e(0.3, s.temperature);
    assert!(ratio < 5.0, "collision rate {ratio} × Enskog");
    assert!(s.events as f64 / s.t_run < 10.0 * s.n as f64 * theory::omega_e(0.3, s.temperature));
    assert_eq!(s.pending_overflow, 0);
    assert!(s.max_overlap < 1e-10);
    assert!(s.momentum_max_abs < 1e-12 * s.n as f64);
    assert!(s.energy_books_error < 1e-10);
}

#[test]
fn dense_elastic_fluid_near_freezing() {
    let mut p = SimParams::new(2000, 0.49, 1.0, 2);
    p.drive = false;
    let s = summary(&p, Phases::new(5.0, 0.0, 10.0));
    assert!(s.max_overlap < 1e-10, "overlap {}", s.max_overlap);
    assert!(s.energy_books_error < 1e-10);
    assert!(s.z_pressure > 5.0 && s.z_pressure.is_finite());
}

#[test]
fn tiny_hull_still_dissipates_once_per_episode() {
    let mut p = SimParams::new(2000, 0.2, 0.8, 3);
    p.delta = 1e-8;
    let s = summary(&p, Phases::new(5.0, 30.0, 30.0));
    assert!(s.energy_books_error < 1e-10);
    assert_eq!(s.pending_overflow, 0);
    // Every contact episode ends with exactly one hull exit (± the episodes open at the ends).
    assert!((s.collisions - s.pending_core_hits).abs_diff(s.hull_exits) < 100);
    assert!((s.temperature - 1.0).abs() < 0.06, "T = {}", s.temperature);
    assert!(s.max_overlap < 1e-10);
}

/// 10⁵ time units with a rebase every time unit: energy conserved to 10⁻¹⁰.
#[test]
fn long_run_keeps_energy() {
    let mut p = SimParams::new(32, 0.1, 1.0, 4);
    p.drive = false;
    let out = run_phases(&p, &Phases::new(0.0, 0.0, 1e5), &mut []).unwrap();
    let s = &out.production;
    assert!(s.syncs >= 99_999);
    let rel = (s.ekin_end - s.ekin_start).abs() / s.ekin_start;
    assert!(
        rel < 1e-10,
        "energy drift {rel:e} over {} collisions",
        s.collisions
    );
    assert!(out.summary.max_overlap < 1e-10);
}

#[test]
fn same_seed_same_run_and_queues_agree() {
    let phases = Phases::new(2.0, 5.0, 5.0).calibrated();
    let p = SimParams::new(1000, 0.2, 0.8, 5);
    let a = summary(&p, phases);
    let b = summary(&p, phases);
    assert_eq!(physics_json(&a), physics_json(&b));
    let mut pt = p.clone();
    pt.queue = QueueKind::Tree;
    let t = summary(&pt, phases);
    let (mut ja, mut jt) = (physics_json(&a), physics_json(&t));
    ja.as_object_mut().unwrap().remove("queue");
    jt.as_object_mut().unwrap().remove("queue");
    assert_eq!(
        ja, jt,
        "tree and calendar queues must give identical trajectories"
    );
    let mut p2 = p.clone();
    p2.seed = 6;
    let c = summary(&p2, phases);
    assert_ne!(a.temperature, c.temperature);
    assert_ne!(a.collisions, c.collisions);
}

/// The queues also agree when the first run starts before the earliest event of the lattice
/// (t_eq = 0, short first chunk), where the calendar's current day lies after the present.
#[test]
fn queues_agree_from_the_first_event() {
    for (n, eta, t_eq) in [(1000, 0.2, 0.0), (64, 0.3, 3.0)] {
        let phases = Phases::new(t_eq, 2.0, 3.0);
        let mut p = SimParams::new(n, eta, 0.5, 9);
        p.queue = QueueKind::Tree;
        let a = summary(&p, phases);
        p.queue = QueueKind::Calendar;
        let b = summary(&p, phases);
        assert_eq!(physics_json(&a), physics_json(&b), "n = {n}, t_eq = {t_eq}");
    }
}

/// The AVX2, AVX-512 and scalar kernels give bit-identical trajectories (driven, inelastic,
/// dense), each vector kernel where the processor has it.
#[test]
fn kernels_give_identical_trajectories() {
    let phases = Phases::new(2.0, 3.0, 5.0);
    let mut p = SimParams::new(2000, 0.4, 0.8, 8);
    p.kernel = KernelKind::Scalar;
    let a = summary(&p, phases);
    assert!(a.collisions > 100_000);
    for kind in Kernel::vector_kinds_testable("kernels_give_identical_trajectories") {
        p.kernel = kind;
        let b = summary(&p, phases);
        assert_eq!(physics_json(&a), physics_json(&b), "{kind:?}");
    }
}

/// Observers see exact sample times and do not perturb the dynamics.
#[test]
fn sampling_is_exact_and_does_not_perturb() {
    let p = SimParams::new(1000, 0.1, 0.9, 7);
    let phases = Phases::new(2.0, 5.0, 10.0);
    let plain = summary(&p, phases);
    let mut rec = Recorder::new(0.05, 201);
    let obs = run_phases(&p, &phases, &mut [&mut rec]).unwrap().summary;
    assert_eq!(plain.collisions, obs.collisions);
    assert_eq!(plain.temperature, obs.temperature);
    assert_eq!(plain.z_pressure, obs.z_pressure);
    assert_eq!(rec.samples.len(), 201);
    let vmax = 6.0; // |v| of a T = 1 Maxwellian practically never exceeds 6
    for (k, w) in rec.samples.windows(2).enumerate() {
        assert_eq!(w[0].0, k as f64 * 0.05);
        let d: f64 = (0..3)
            .map(|c| (w[1].1[c] - w[0].1[c]).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!(d <= vmax * 0.05 + 1e-12, "unwrapped position jumped by {d}");
    }
    for m in &rec.momentum {
        assert!(m.iter().all(|x| x.abs() < 1e-12 * 1000.0));
    }
}

fn err_of(p: SimParams) -> String {
    match Engine::new(&p) {
        Err(e) => e.to_string(),
        Ok(_) => panic!("accepted invalid input {p:?}"),
    }
}

#[test]
fn impossible_input_names_the_parameter_and_range() {
    let base = SimParams::new(1000, 0.2, 0.8, 1);
    let cases: Vec<(SimParams, &str)> = vec![
        (
            SimParams {
                eta: 0.74,
                ..base.clone()
            },
            "eta",
        ),
        (
            SimParams {
                eta: 0.0,
                ..base.clone()
            },
            "eta",
        ),
        (
            SimParams {
                n: 1,
                ..base.clone()
            },
            "n",
        ),
        (
            SimParams {
                n: 1001,
                ..base.clone()
            },
            "even n",
        ),
        (
            SimParams {
                eps: 1.2,
                ..base.clone()
            },
            "eps",
        ),
        (
            SimParams {
                eps: -0.1,
                ..base.clone()
            },
            "eps",
        ),
        (
            SimParams {
                delta: 0.0,
                ..base.clone()
            },
            "delta",
        ),
        (
            SimParams {
                f_dr: Some(-1.0),
                ..base.clone()
            },
            "f_dr",
        ),
    ];
    for (p, name) in cases {
        let msg = err_of(p);
        assert!(
            msg.contains(name) && msg.contains("allowed range"),
            "message: {msg}"
        );
    }
    // Odd N is fine without driving.
    assert!(
        Engine::new(&SimParams {
            n: 1001,
            drive: false,
            ..base.clone()
        })
        .is_ok()
    );
    // Too small a box for the cell list is refused with advice.
    let e = Engine::new(&SimParams {
        n: 4,
        ..base.clone()
    })
    .err()
    .unwrap();
    assert!(
        matches!(e, SimError::Infeasible(_)) && e.to_string().contains("use n ≥"),
        "{e}"
    );
    let ph = Phases::new(1.0, 1.0, 0.0);
    assert!(
        run_phases(&base, &ph, &mut [])
            .err()
            .unwrap()
            .to_string()
            .contains("t_run")
    );
}

/// The cell side is a numerical knob only: larger cells (fewer crossings, more candidates)
/// give the same trajectory up to round-off. Over 2 time units of a dilute elastic fluid
/// (≈ 1.5 collisions per sphere, before chaos amplifies 10⁻¹⁶ differences to visible ones)
/// the two runs make the same collisions and end at the same positions to 10⁻⁹ a.
#[test]
fn cell_side_changes_trajectories_only_at_round_off() {
    let mut p = SimParams::new(2000, 0.05, 1.0, 3);
    p.drive = false;
    let run = |p: &SimParams| {
        let mut e = Engine::new(p).unwrap();
        e.begin_phase();
        e.run(2.0, &mut []);
        (e.stats().collisions, e.stats().crossings, e.positions_now())
    };
    let (c1, x1, r1) = run(&p);
    p.cell_side = Some(2.0);
    let (c2, x2, r2) = run(&p);
    assert!(c1 > 1000, "{c1} collisions");
    assert_eq!(c1, c2, "collisions");
    assert!(x2 < x1, "larger cells cross less: {x2} against {x1}");
    let dmax = r1
        .iter()
        .zip(&r2)
        .flat_map(|(a, b)| (0..3).map(move |k| (a[k] - b[k]).abs()))
        .fold(0.0f64, f64::max);
    assert!(dmax < 1e-9, "positions differ by {dmax}");
    // A side that leaves fewer than four cells per axis falls back to the largest that fits.
    p.n = 500;
    p.eta = 0.4;
    p.cell_side = Some(8.0);
    assert!(Engine::new(&p).is_ok());
}

/// Long check (`make test-long`, issue 16): 10⁹ core collisions at η = 0.4, ε = 0.8, driven
/// with the Enskog ξ0² (N = 20000, after 10 time units elastic and 50 of relaxation). Every
/// 20 time units (≈ 5·10⁶ collisions): no pair overlaps by more than 10⁻⁹ a, every particle
/// sits in its cell, the energy books close to within the round-off of their running sums, and
/// the total momentum stays below 10⁻⁹ per component. Prints the wall time and the figures.
///
/// The books: E_kick and E_lost are sums of ≈ 10⁹ terms that turn the kinetic energy over
/// ≈ 10⁴ times, so their round-off is ≈ ε_mach √(events) of the turnover E_kick + E_lost; the
/// bound is 10 ε_mach √(events) of the turnover (7·10⁻¹¹ at 10⁹ events). A first version that
/// asked for 10⁻⁹ of E_kin failed at 1.2·10⁻⁹ for exactly this reason (measured: 1.4·10⁻¹³ of
/// the turnover after 1.1·10⁸ collisions, 3.3·10⁻¹³ after 2.1·10⁸).
#[test]
#[ignore]
fn a_billion_collisions_keep_the_invariants() {
    let (n, eta, eps) = (20000, 0.4, 0.8);
    let p = SimParams::new(n, eta, eps, 1009);
    let mut e = Engine::new(&p).unwrap();
    let t0 = std::time::Instant::now();
    e.begin_phase();
    e.run(10.0, &mut []);
    e.set_dynamics(eps, Some((p.xi0_sq_value(), p.f_dr_value())))
        .unwrap();
    e.begin_phase();
    e.run(50.0, &mut []);
    e.begin_phase();
    let (mut worst_overlap, mut worst_books) = (0.0f64, 0.0f64);
    let mut chunks = 0;
    while e.stats().collisions < 1_000_000_000 {
        e.run(20.0, &mut []);
        chunks += 1;
        let overlap = 1.0 - e.min_pair_distance();
        worst_overlap = worst_overlap.max(overlap);
        let s = e.stats();
        // books_max_rel is relative to E_kin at the phase start; rescale to the turnover.
        let turnover = (s.e_kick + s.e_lost) / s.ekin_start;
        let books = s.books_max_rel / turnover;
        worst_books = worst_books.max(books);
        if chunks % 25 == 0 {
            eprintln!(
                "{} collisions, {:.0} s: books {:e} of E_kin ({books:e} of the turnover {turnover:.0} E_kin), overlap {overlap:e}",
                s.collisions,
                t0.elapsed().as_secs_f64(),
                s.books_max_rel
            );
        }
        assert!(
            overlap < 1e-9,
            "overlap {overlap:e} a after {} collisions",
            s.collisions
        );
        let bound = 10.0 * f64::EPSILON * (s.events() as f64).sqrt();
        assert!(
            books < bound,
            "energy books {books:e} of the turnover after {} collisions (bound {bound:e})",
            s.collisions
        );
        assert!(
            s.momentum_max_abs < 1e-9,
            "momentum {:e}",
            s.momentum_max_abs
        );
        assert!(e.cells_consistent(), "a particle outside its cell");
    }
    let s = e.stats();
    eprintln!(
        "{} collisions in {:.0} time units ({} checks), {} events, wall {:.0} s: \
         worst overlap {worst_overlap:e} a, worst books {worst_books:e} of the turnover, \
         |P|max {:e}, T = {:.5}, books at the end {:e} of E_kin",
        s.collisions,
        s.duration,
        chunks,
        s.events(),
        t0.elapsed().as_secs_f64(),
        s.momentum_max_abs,
        s.temperature(n),
        s.energy_books_error()
    );
}
