//! Property test of the engine (issue 16, proptest): random small systems — η up to 0.45, N
//! from the smallest box that holds four cells at that η and δ (`sim::cells::MIN_CELLS`) up to
//! 300, ε ∈ [0, 1], δ
//! log-uniform in [10⁻⁸, 10⁻²], driven or not — run for at least 10⁴ events each. Every case
//! must keep the invariants that hold exactly up to round-off:
//! - no pair overlaps by more than 10⁻⁹ a (the engine's own tolerance for a start state);
//! - every particle sits in its cell;
//! - the energy books close: |ΔE_kin − (E_kick − E_lost)| / E_kin < 10⁻⁹ over the phase and at
//!   every synchronisation point (each event adds round-off of ≈ 10⁻¹⁶ E);
//! - the total momentum stays at its start value within 10⁻⁹ (kicks and collisions conserve it
//!   exactly; round-off of ≈ 10⁻¹⁶ per event and particle);
//! - nothing panics, and each case ends (no cascade of events at one instant).
//!
//! The case count is [`CASES`] in `make test`, from a fixed seed; `PROPTEST_CASES` and
//! `PROPTEST_RNG_SEED` choose others (the closing note of issue 16 quotes a run of 20000).
//! Before cells of M ≥ 4 per axis were required, this test found overlaps in boxes of three
//! cells (`sim::cells::MIN_CELLS`).

use granfluid::sim::{Engine, SimParams};
use proptest::prelude::*;

/// Cases per run of `make test`.
const CASES: u32 = 400;

/// Events per case (at least).
const EVENTS: u64 = 10_000;

#[derive(Debug, Clone)]
struct System {
    n: usize,
    eta: f64,
    eps: f64,
    delta: f64,
    drive: bool,
    seed: u64,
}

fn system() -> impl Strategy<Value = System> {
    (
        0.01f64..0.45,
        0.0f64..=1.0,
        -8.0f64..=-2.0,
        any::<bool>(),
        any::<u64>(),
        0.0f64..1.0,
        prop_oneof![Just(None), Just(Some(0.0)), Just(Some(1.0))],
    )
        .prop_map(|(eta, eps, log_delta, drive, seed, nfrac, eps_edge)| {
            let delta = 10f64.powf(log_delta);
            // The smallest N whose box holds four cells of side (1+δ)a per axis.
            let m = granfluid::sim::cells::MIN_CELLS as f64;
            let n_min = (eta * 6.0 / std::f64::consts::PI * (m * (1.0 + delta)).powi(3)).ceil()
                as usize
                + 1;
            let n_max = 300.max(n_min + 2);
            // Log-uniform: small boxes, where periodic images are near, as often as large ones.
            let mut n = ((n_min as f64) * (n_max as f64 / n_min as f64).powf(nfrac)) as usize;
            if drive && n % 2 == 1 {
                n += 1;
            }
            System {
                n,
                eta,
                // A third of the cases sit on the edges ε = 0 and ε = 1.
                eps: eps_edge.unwrap_or(eps),
                delta,
                drive,
                seed,
            }
        })
}

fn check(s: &System) -> Result<(), TestCaseError> {
    let mut p = SimParams::new(s.n, s.eta, s.eps, s.seed);
    p.delta = s.delta;
    p.drive = s.drive;
    let mut e = match Engine::new(&p) {
        Ok(e) => e,
        // Rounding of N at the edge of feasibility: a typed error is a fine answer, a panic not.
        Err(err) => return Err(TestCaseError::reject(format!("infeasible: {err}"))),
    };
    // As every run does, an elastic start first (0.5 time units: the lattice melts), then the
    // case's dynamics. (Switching on ε = 0 directly on an FCC start whose spacing is exactly a
    // can hang in a cascade of hull events — found here, see the issue 16 note.)
    e.begin_phase();
    e.run(0.5, &mut []);
    // Driven at the Enskog strength (or a fixed one at ε = 1, where that is zero).
    let xi0_sq = p.xi0_sq_value().max(0.05);
    e.set_dynamics(s.eps, s.drive.then_some((xi0_sq, p.f_dr_value())))
        .map_err(|err| TestCaseError::fail(format!("set_dynamics: {err}")))?;
    e.begin_phase();
    let p0 = e.momentum();
    while e.stats().events() < EVENTS {
        e.run(0.1, &mut []);
        // Every 0.1 time units, not only at the end: an overlap may separate again.
        let overlap = 1.0 - e.min_pair_distance();
        prop_assert!(
            overlap < 1e-9,
            "overlap {overlap:e} a after {} events",
            e.stats().events()
        );
    }
    let st = e.stats().clone();
    prop_assert!(e.cells_consistent(), "a particle outside its cell");
    prop_assert!(
        st.energy_books_error() < 1e-9 && st.books_max_rel < 1e-9,
        "energy books open: {:e} over the phase, {:e} at a sync point",
        st.energy_books_error(),
        st.books_max_rel
    );
    let p1 = e.momentum();
    let dp = (0..3).map(|k| (p1[k] - p0[k]).abs()).fold(0.0, f64::max);
    prop_assert!(dp < 1e-9, "momentum moved by {dp:e}");
    prop_assert!(e.temperature_now().is_finite() && e.temperature_now() > 0.0);
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: std::env::var("PROPTEST_CASES").ok().and_then(|s| s.parse().ok()).unwrap_or(CASES),
        max_global_rejects: 10_000,
        failure_persistence: None,
        // The same cases on every run (set PROPTEST_RNG_SEED for others).
        rng_seed: proptest::test_runner::RngSeed::Fixed(
            std::env::var("PROPTEST_RNG_SEED").ok().and_then(|s| s.parse().ok()).unwrap_or(16),
        ),
        ..ProptestConfig::default()
    })]

    #[test]
    fn random_small_systems_keep_their_invariants(s in system()) {
        check(&s)?;
    }
}
