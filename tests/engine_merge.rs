//! Merged hull exits (`sim::merge`, issue 12 goal 3) against the reference in which every hull
//! exit is an event of its own (`merge_exits = false`).
//!
//! The merge executes a pending pair's exit at its core contact only when nothing can reach the
//! pair before the exit, and undoes it when a kick or another particle's prediction could. So
//! the two modes must follow the same trajectories up to round-off, amplified by the chaos of
//! the dynamics (≈ 10⁻¹⁰ a after 2 time units at ε = 0.8 and ≈ 10⁻¹¹ a after 1 at ε = 0 here,
//! measured). One event computed against a post-exit line inside its window would show as a
//! jump of order (1 − ε)δa·(time left in the window)/Δt, and at ε = 0 it did (10⁻⁸ a growing to
//! 0.35 a within one time unit, before predictions reopened the windows they see). Tolerance:
//! 10⁻⁶ a on every coordinate, far above the round-off. δ = 10⁻³ (ten times the default) makes
//! the windows long enough that kicks and predictions reach some hundreds of them, so the undo
//! path is exercised (asserted).

use granfluid::sim::drive::Pairing;
use granfluid::sim::{Dissipation, Engine, PhaseStats, SimParams};

/// Elastic start (1 time unit), then `t_run` at (ε, driving) with merging on or off: final
/// positions (unwrapped) and the statistics of the driven stretch.
fn run(p: &SimParams, t_run: f64) -> (Vec<[f64; 3]>, PhaseStats) {
    let mut e = Engine::new(p).expect("feasible");
    e.begin_phase();
    e.run(1.0, &mut []);
    let drive = p.drive.then(|| (p.xi0_sq_value(), p.f_dr_value()));
    e.set_dynamics(p.eps, drive).expect("dynamics");
    e.begin_phase();
    e.run(t_run, &mut []);
    (e.positions_now(), e.stats().clone())
}

/// Largest coordinate difference of two configurations.
fn max_diff(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    a.iter()
        .zip(b)
        .flat_map(|(x, y)| (0..3).map(move |k| (x[k] - y[k]).abs()))
        .fold(0.0, f64::max)
}

/// Merged against unmerged from the same seed: same trajectories within 10⁻⁶ a, the same
/// number of core collisions and hull exits.
fn compare(p: &SimParams, t_run: f64) -> PhaseStats {
    let mut reference = p.clone();
    reference.merge_exits = false;
    let (xa, sa) = run(p, t_run);
    let (xb, sb) = run(&reference, t_run);
    let d = max_diff(&xa, &xb);
    assert!(
        d < 1e-6,
        "merged and unmerged trajectories differ by {d:e} a (eps {}, delta {})",
        p.eps,
        p.delta
    );
    assert_eq!(sa.collisions, sb.collisions, "core collisions");
    assert_eq!(sa.hull_exits, sb.hull_exits, "hull exits");
    assert_eq!(sb.merged_exits, 0, "the reference merges nothing");
    let rel = (sa.e_lost - sb.e_lost).abs() / sb.e_lost.max(1e-300);
    assert!(rel < 1e-9, "energy lost differs by {rel:e} (relative)");
    sa
}

#[test]
fn merged_exits_follow_the_reference_trajectories() {
    let mut p = SimParams::new(2048, 0.3, 0.8, 3);
    p.delta = 1e-3;
    let s = compare(&p, 2.0);
    // Most exits merged, and kicks reached some windows (the undo path ran).
    assert!(
        s.merged_exits as f64 > 0.8 * s.hull_exits as f64,
        "{} of {} exits merged",
        s.merged_exits,
        s.hull_exits
    );
    assert!(
        s.windows_reopened > 50,
        "{} windows reopened",
        s.windows_reopened
    );
}

#[test]
fn merged_exits_follow_the_reference_at_the_extremes() {
    // ε = 0 (the exit removes the whole normal velocity), a dilute and a dense box, local pairing.
    for (eta, eps, pairing) in [
        (0.3, 0.0, Pairing::Global),
        (0.05, 0.8, Pairing::Global),
        (0.45, 0.5, Pairing::Global),
        (0.3, 0.8, Pairing::Local),
    ] {
        let mut p = SimParams::new(2048, eta, eps, 5);
        p.delta = 1e-3;
        p.pairing = pairing;
        let s = compare(&p, 1.0);
        assert!(s.merged_exits > 0, "nothing merged at eta {eta}, eps {eps}");
    }
}

#[test]
fn nothing_merges_without_hulls() {
    // Free cooling with the TC rule and an elastic run: no hull exits, so no merges.
    let mut p = SimParams::new(1024, 0.2, 0.8, 9);
    p.dissipation = Dissipation::Tc;
    p.drive = false;
    let (_, s) = run(&p, 1.0);
    assert_eq!((s.hull_exits, s.merged_exits), (0, 0));
    let p = SimParams::new(1024, 0.2, 1.0, 9);
    let (_, s) = run(&SimParams { drive: false, ..p }, 1.0);
    assert_eq!((s.hull_exits, s.merged_exits), (0, 0));
}
