//! Golden outputs: the complete summary and a fingerprint of the final phase-space state of one
//! short fixed-seed run of each dissipation rule and driving, pinned bit for bit.
//!
//! Any change to a trajectory, however small (a reordered sum, another random draw, a changed
//! event order), changes these numbers and fails this test. A change that moves trajectories
//! on purpose re-blesses the file and says in its commit which change and why:
//!
//! ```text
//! make bless-golden        # = GRANFLUID_BLESS=1 cargo test --profile test-opt --test golden
//! ```
//!
//! Timing fields (wall_s, wall_total_s, collisions_per_s, events_per_s) and the crate version
//! are left out: they describe the machine and the build, not the physics.

use granfluid::sim::{Dissipation, Phases, SimParams, run_phases};
use serde_json::{Map, Value};

use std::path::Path;

const GOLDEN: &str = "tests/golden/summaries.json";
const NOT_PHYSICS: [&str; 5] = [
    "wall_s",
    "wall_total_s",
    "collisions_per_s",
    "events_per_s",
    "version",
];

/// One pinned case: a name, the parameters and the phases.
fn cases() -> Vec<(&'static str, SimParams, Phases)> {
    let phases = |t_eq, t_relax, t_run, calibrate| Phases {
        calibrate,
        ..Phases::new(t_eq, t_relax, t_run)
    };
    let mut hull = SimParams::new(500, 0.2, 0.8, 101);
    hull.dissipation = Dissipation::Hull;
    let mut tc = SimParams::new(500, 0.2, 0.8, 102);
    tc.dissipation = Dissipation::Tc;
    let mut cooling = SimParams::new(500, 0.2, 0.9, 103);
    cooling.drive = false;
    let mut elastic = SimParams::new(500, 0.3, 1.0, 104);
    elastic.drive = false;
    let calibrated = SimParams::new(500, 0.3, 0.9, 105);
    let mut dilute = SimParams::new(500, 0.05, 0.8, 106);
    dilute.f_dr = Some(3.0);
    vec![
        ("hull_driven", hull, phases(2.0, 3.0, 5.0, false)),
        ("tc_driven", tc, phases(2.0, 3.0, 5.0, false)),
        ("hull_free_cooling", cooling, phases(2.0, 0.0, 5.0, false)),
        ("elastic", elastic, phases(2.0, 0.0, 5.0, false)),
        (
            "hull_driven_calibrated",
            calibrated,
            phases(1.0, 4.0, 3.0, true),
        ),
        (
            "hull_driven_dilute_fdr",
            dilute,
            phases(2.0, 3.0, 8.0, false),
        ),
    ]
}

/// FNV-1a over the bit patterns of every position and velocity component: a fingerprint of
/// the final state that changes with any bit of any particle.
fn fingerprint(pos: &[[f64; 3]], vel: &[[f64; 3]]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for x in pos.iter().chain(vel).flatten() {
        for b in x.to_bits().to_le_bytes() {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    format!("{h:016x}")
}

/// The lines that differ between the golden text and the text now, with the case they are in.
fn diff_lines(golden: &str, now: &str) -> Vec<String> {
    let (g, n): (Vec<&str>, Vec<&str>) = (golden.lines().collect(), now.lines().collect());
    if g.len() != n.len() {
        return vec![format!(
            "{} lines in the golden file, {} now (a case or field was added or removed)",
            g.len(),
            n.len()
        )];
    }
    let mut case = "";
    let mut out = Vec::new();
    for (a, b) in g.iter().zip(&n) {
        if b.starts_with("  \"") && b.ends_with('{') {
            case = b.trim().trim_end_matches(": {").trim_matches('"');
        }
        if a != b {
            out.push(format!("{case}: golden {}, now {}", a.trim(), b.trim()));
        }
    }
    out
}

fn run_case(p: &SimParams, ph: &Phases) -> Value {
    let out = run_phases(p, ph, &mut []).expect("golden case runs");
    let mut v = serde_json::to_value(&out.summary).expect("summary serialises");
    let obj = v.as_object_mut().expect("summary is an object");
    for k in NOT_PHYSICS {
        obj.remove(k);
    }
    let pos = out.engine.positions_now();
    let vel = out.engine.velocities();
    obj.insert("state_fingerprint".into(), fingerprint(&pos, &vel).into());
    v
}

#[test]
fn golden_run_summaries_are_unchanged() {
    let mut now = Map::new();
    for (name, p, ph) in cases() {
        now.insert(name.into(), run_case(&p, &ph));
    }
    let now = Value::Object(now);
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(GOLDEN);
    if std::env::var_os("GRANFLUID_BLESS").is_some() {
        let text = serde_json::to_string_pretty(&now).unwrap() + "\n";
        std::fs::write(&path, text).expect("writing the golden file");
        eprintln!("blessed {}", path.display());
        return;
    }
    // Compared as text: serde_json prints every f64 in its shortest round-trip form, while its
    // default parser is not exact, so parsing the golden file back could differ in the last bit.
    let golden = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("{}: {e}; run `make bless-golden` once", path.display()));
    let now_text = serde_json::to_string_pretty(&now).unwrap() + "\n";
    let changed: Vec<String> = diff_lines(&golden, &now_text);
    assert!(
        changed.is_empty(),
        "trajectories changed against {GOLDEN}:\n  {}\nIf this change is intended, run \
         `make bless-golden` and say in the commit which change moved them and why.",
        changed.join("\n  ")
    );
}
