//! Checkpoints inside a run (issue 16): a run stopped at a synchronisation point, written to
//! disk and continued in a new engine gives outputs bit-identical to the uninterrupted run's —
//! in each phase, inside the calibration windows and the observers' windows, at ε = 0 and
//! δ = 10⁻⁸, with the TC rule and local pairing — and damaged or foreign checkpoints are
//! handled as documented in `granfluid::campaign::checkpoint`.
//!
//! The stops are deterministic: the progress hook raises the stop flag at a chosen chunk of a
//! chosen phase (drawn from a seeded list), and the engine stops at the first synchronisation
//! point after it.

use granfluid::campaign::CampaignError;
use granfluid::campaign::checkpoint::CheckpointFiles;
use granfluid::campaign::plan::Task;
use granfluid::campaign::runner::{Checkpoints, RunOutput, RunSpec, execute_run};
use granfluid::observe::{Observable, ObserveConfig};
use granfluid::sim::drive::Pairing;
use granfluid::sim::{Dissipation, Phase, Phases, SimError, SimParams};
use rand::{RngExt, SeedableRng};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// One test case: the physics, and whether the run is observed and calibrated.
struct Case {
    n: usize,
    eta: f64,
    eps: f64,
    delta: f64,
    dissipation: Dissipation,
    pairing: Pairing,
    calibrate: bool,
    observe: bool,
    seed: u64,
}

impl Case {
    fn spec(&self) -> RunSpec {
        let mut p = SimParams::new(self.n, self.eta, self.eps, self.seed);
        p.delta = self.delta;
        p.dissipation = self.dissipation;
        p.pairing = self.pairing;
        // Frequent synchronisation points: many places to stop at.
        p.sync_dt = 0.25;
        let phases = Phases::new(2.0, 4.0, 6.0);
        let phases = if self.calibrate {
            phases.calibrated()
        } else {
            phases
        };
        let observe = self.observe.then(|| {
            let mut c = ObserveConfig::new(
                vec![
                    Observable::Msd,
                    Observable::Fs,
                    Observable::Fqt,
                    Observable::Cl,
                    Observable::Ct,
                    Observable::Sqw,
                    Observable::Vacf,
                ],
                vec![2.0, 5.0],
                phases.t_run,
            );
            c.self_part.lag_max = 2.0;
            c.self_part.origin_dt = 0.5;
            c
        });
        RunSpec {
            task: Task {
                eta: self.eta,
                eps: self.eps,
                run: 0,
                seed: self.seed,
                id: 7,
            },
            params: p,
            phases,
            observe,
            provenance: vec![("granfluid.campaign".into(), "checkpoint-test".into())],
            start: None,
            dump: None,
        }
    }
}

/// Everything a run writes except wall-clock figures, as text that differs whenever a bit does
/// (Debug prints every f64 exactly).
fn fingerprint(out: &RunOutput) -> String {
    let mut s = out.summary.clone();
    for w in [
        &mut s.wall_s,
        &mut s.wall_total_s,
        &mut s.collisions_per_s,
        &mut s.events_per_s,
    ] {
        *w = 0.0;
    }
    let mut text = format!("{s:?}\n");
    for f in &out.files {
        text.push_str(&format!("{}: {:?}\n", f.stem, f.table));
    }
    text
}

/// The run without checkpoints.
fn reference(spec: &RunSpec) -> String {
    fingerprint(&execute_run(spec, &mut |_, _, _| true, None).expect("reference run"))
}

/// The run stopped at the first synchronisation point after each (phase, chunk) of `stops`
/// and continued from its checkpoint file each time; returns the fingerprint and the number of
/// stops that happened.
fn interrupted(spec: &RunSpec, dir: &std::path::Path, stops: &[(Phase, usize)]) -> (String, usize) {
    let files = CheckpointFiles::new(dir, "run");
    let _ = files.remove();
    let warn = |w: &str| panic!("unexpected warning: {w}");
    let mut todo: Vec<(Phase, usize)> = stops.to_vec();
    let mut stopped = 0;
    loop {
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let next = todo.first().copied();
        let mut chunk = 0;
        let mut last_phase = None;
        let mut hook = |phase: Phase, _done: f64, _total: f64| {
            if last_phase != Some(phase) {
                last_phase = Some(phase);
                chunk = 0;
            }
            chunk += 1;
            if next.is_some_and(|(p, k)| p == phase && k <= chunk) {
                flag.store(true, Ordering::Relaxed);
            }
            true
        };
        let ck = Checkpoints {
            files: files.clone(),
            every: None,
            stop: stop.clone(),
            warn: &warn,
            note: &|_| {},
        };
        match execute_run(spec, &mut hook, Some(&ck)) {
            Ok(out) => {
                assert!(
                    todo.iter().all(|(p, _)| *p == Phase::Production) || todo.is_empty(),
                    "the run ended with stops {todo:?} left"
                );
                files.remove().unwrap();
                return (fingerprint(&out), stopped);
            }
            Err(CampaignError::Sim {
                source: SimError::Checkpointed,
                ..
            }) => {
                assert!(files.path.exists(), "a stopped run leaves its checkpoint");
                stopped += 1;
                todo.remove(0);
            }
            Err(e) => panic!("run failed: {}", granfluid::campaign::error::chain(&e)),
        }
    }
}

/// Seeded stops: `k` (phase, hook call) pairs in order, at most one per phase. The hook is
/// called 51 times per phase, but only 10 times in a calibrated relaxation (once per window),
/// so relaxation stops are drawn among the first 9 calls.
fn seeded_stops(seed: u64, k: usize) -> Vec<(Phase, usize)> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut v: Vec<(Phase, usize)> = (0..k)
        .map(|_| {
            let p = match rng.random_range(0..3) {
                0 => Phase::Equilibration,
                1 => Phase::Relaxation,
                _ => Phase::Production,
            };
            let last = if p == Phase::Relaxation { 9 } else { 48 };
            (p, rng.random_range(1..=last))
        })
        .collect();
    v.sort();
    v.dedup_by_key(|s| s.0);
    v
}

fn case(eps: f64, delta: f64) -> Case {
    Case {
        n: 256,
        eta: 0.3,
        eps,
        delta,
        dissipation: Dissipation::Hull,
        pairing: Pairing::Global,
        calibrate: false,
        observe: true,
        seed: 11,
    }
}

/// Stops in every phase, the observers' windows open, for several physics settings: the
/// outputs equal the uninterrupted run's bit for bit.
#[test]
fn resumed_runs_are_bit_identical() {
    let tmp = tempfile::tempdir().unwrap();
    let cases = [
        ("eps 0.8", case(0.8, 0.01)),
        ("eps 0 (sticky limit)", case(0.0, 0.01)),
        ("delta 1e-8 (tiny hull)", case(0.8, 1e-8)),
        (
            "TC rule, calibrated",
            Case {
                dissipation: Dissipation::Tc,
                calibrate: true,
                ..case(0.7, 0.01)
            },
        ),
        (
            "local pairing, unobserved",
            Case {
                pairing: Pairing::Local,
                observe: false,
                ..case(0.9, 0.01)
            },
        ),
    ];
    let mut total = 0;
    for (k, (name, c)) in cases.iter().enumerate() {
        let spec = c.spec();
        let want = reference(&spec);
        // One stop per phase, at seeded chunks.
        let stops: Vec<(Phase, usize)> = seeded_stops(100 + k as u64, 6)
            .into_iter()
            .chain([(Phase::Production, 25)])
            .collect();
        let mut stops = stops;
        stops.sort();
        stops.dedup_by_key(|s| s.0);
        let (got, n_stops) = interrupted(&spec, tmp.path(), &stops);
        assert!(n_stops >= 1, "{name}: no stop happened");
        total += n_stops;
        assert!(
            got == want,
            "{name}: the resumed run differs from the uninterrupted one (stops {stops:?})"
        );
    }
    assert!(total >= 8, "only {total} stops were exercised");
}

/// A stop in each calibration window of the relaxation (the estimates of ξ0² carry over).
#[test]
fn stops_in_calibration_windows_resume_exactly() {
    let tmp = tempfile::tempdir().unwrap();
    let c = Case {
        calibrate: true,
        observe: false,
        ..case(0.6, 0.01)
    };
    let spec = c.spec();
    let want = reference(&spec);
    // The hook is called once per calibration window: windows 2 and 7.
    for w in [2, 7] {
        let (got, n) = interrupted(&spec, tmp.path(), &[(Phase::Relaxation, w)]);
        assert_eq!(n, 1);
        assert!(
            got == want,
            "stop in calibration window {w}: outputs differ"
        );
    }
}

/// A damaged newest checkpoint is skipped with a warning and the previous one is used; the
/// run's outputs are still the uninterrupted ones.
#[test]
fn damaged_checkpoint_falls_back_to_the_previous_one() {
    let tmp = tempfile::tempdir().unwrap();
    let c = Case {
        observe: false,
        ..case(0.8, 0.01)
    };
    let spec = c.spec();
    let want = reference(&spec);
    let files = CheckpointFiles::new(tmp.path(), "run");
    // Two stops, so that a previous checkpoint exists next to the newest.
    let stop = Arc::new(AtomicBool::new(false));
    let warn = |w: &str| panic!("unexpected warning: {w}");
    for target in [(Phase::Equilibration, 10), (Phase::Relaxation, 20)] {
        stop.store(false, Ordering::Relaxed);
        let flag = stop.clone();
        let mut count = 0;
        let mut hook = |p: Phase, _: f64, _: f64| {
            if p == target.0 {
                count += 1;
                if count >= target.1 {
                    flag.store(true, Ordering::Relaxed);
                }
            }
            true
        };
        let ck = Checkpoints {
            files: files.clone(),
            every: None,
            stop: stop.clone(),
            warn: &warn,
            note: &|_| {},
        };
        let r = execute_run(&spec, &mut hook, Some(&ck));
        assert!(matches!(
            r,
            Err(CampaignError::Sim {
                source: SimError::Checkpointed,
                ..
            })
        ));
    }
    assert!(files.path.exists() && files.prev().exists());
    // Flip one byte in the middle of the newest checkpoint.
    let mut bytes = std::fs::read(&files.path).unwrap();
    let mid = bytes.len() / 2;
    bytes[mid] ^= 0x40;
    std::fs::write(&files.path, &bytes).unwrap();
    let warnings = std::sync::Mutex::new(Vec::<String>::new());
    let warn = |w: &str| warnings.lock().unwrap().push(w.to_string());
    let ck = Checkpoints {
        files: files.clone(),
        every: None,
        stop: Arc::new(AtomicBool::new(false)),
        warn: &warn,
        note: &|_| {},
    };
    let out = execute_run(&spec, &mut |_, _, _| true, Some(&ck)).unwrap();
    let w = warnings.lock().unwrap().clone();
    assert_eq!(w.len(), 1, "one warning for the damaged file: {w:?}");
    assert!(w[0].contains("checksum"), "{}", w[0]);
    assert_eq!(
        out.checkpoints.resumed_from.as_deref(),
        Some(files.prev().as_path())
    );
    assert!(
        fingerprint(&out) == want,
        "outputs differ after the fallback"
    );

    // A truncated file, alone: skipped with a warning, the run starts from zero.
    files.remove().unwrap();
    std::fs::write(&files.path, &bytes[..100]).unwrap();
    warnings.lock().unwrap().clear();
    let ck = Checkpoints {
        files: files.clone(),
        every: None,
        stop: Arc::new(AtomicBool::new(false)),
        warn: &warn,
        note: &|_| {},
    };
    let out = execute_run(&spec, &mut |_, _, _| true, Some(&ck)).unwrap();
    let w = warnings.lock().unwrap().clone();
    assert!(w.len() == 1 && w[0].contains("truncated"), "{w:?}");
    assert_eq!(out.checkpoints.resumed_from, None);
    assert!(fingerprint(&out) == want);
}

/// A checkpoint of another run (here: another ε) is refused with the difference named, and
/// kept on disk.
#[test]
fn checkpoint_of_another_run_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let files = CheckpointFiles::new(tmp.path(), "run");
    let spec = Case {
        observe: false,
        ..case(0.8, 0.01)
    }
    .spec();
    let stop = Arc::new(AtomicBool::new(true));
    let warn = |w: &str| panic!("unexpected warning: {w}");
    let ck = Checkpoints {
        files: files.clone(),
        every: None,
        stop: stop.clone(),
        warn: &warn,
        note: &|_| {},
    };
    let r = execute_run(&spec, &mut |_, _, _| true, Some(&ck));
    assert!(matches!(
        r,
        Err(CampaignError::Sim {
            source: SimError::Checkpointed,
            ..
        })
    ));
    let other = Case {
        observe: false,
        ..case(0.5, 0.01)
    }
    .spec();
    stop.store(false, Ordering::Relaxed);
    let e = execute_run(&other, &mut |_, _, _| true, Some(&ck)).unwrap_err();
    let msg = e.to_string();
    assert!(
        matches!(e, CampaignError::CheckpointRefused { .. })
            && msg.contains("params.eps: 0.8 in the checkpoint, 0.5 in this run"),
        "{msg}"
    );
    assert!(files.path.exists(), "a refused checkpoint is kept");
}

/// Periodic checkpoints (every synchronisation point here) do not change the run.
#[test]
fn periodic_checkpoints_do_not_change_the_run() {
    let tmp = tempfile::tempdir().unwrap();
    let spec = case(0.8, 0.01).spec();
    let want = reference(&spec);
    let files = CheckpointFiles::new(tmp.path(), "run");
    let warn = |w: &str| panic!("unexpected warning: {w}");
    let ck = Checkpoints {
        files: files.clone(),
        every: Some(std::time::Duration::from_nanos(1)),
        stop: Arc::new(AtomicBool::new(false)),
        warn: &warn,
        note: &|_| {},
    };
    let out = execute_run(&spec, &mut |_, _, _| true, Some(&ck)).unwrap();
    // 12 time units at sync_dt = 0.25.
    assert!(
        out.checkpoints.written >= 40,
        "{} checkpoints",
        out.checkpoints.written
    );
    assert!(
        fingerprint(&out) == want,
        "periodic checkpoints changed the outputs"
    );
}
