//! End-to-end check of `granfluid theory --table paper` and `--eta/--eps --json` through the
//! real binary, against the values the paper prints (Table qcvalues) and the anchors of
//! theory.md (§2 sound-speed examples, §3d transport table). Each value must appear with exactly
//! its printed digits.

mod common;

use common::assert_contains_all;
use std::process::Command;

fn granfluid(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_granfluid"))
        .args(args)
        .output()
        .expect("run granfluid");
    assert!(
        out.status.success(),
        "granfluid {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

fn paper_markdown() -> String {
    granfluid(&["theory", "--table", "paper"])
}

#[test]
fn table_qcvalues_rows() {
    let md = paper_markdown();
    // Paper Table qcvalues (two decimals).
    assert_contains_all(
        &md,
        &[
            "| 0.05 | 0.8 | 0.21 |",
            "| 0.05 | 0.9 | 0.14 |",
            "| 0.1 | 0.8 | 0.48 |",
            "| 0.1 | 0.9 | 0.33 |",
            "| 0.2 | 0.8 | 1.29 |",
            "| 0.2 | 0.9 | 0.89 |",
        ],
    );
}

#[test]
fn transport_rows_of_theory_md_3d() {
    let md = paper_markdown();
    // theory.md §3d: η, ε, then D_T and ν_l of Brilliantov, Dufty, Garzó (four decimals).
    assert_contains_all(
        &md,
        &[
            "| 0.05 | 0.8 | 3.1929 | 2.2636 | 4.7052 | 2.8156 | 5.6181 | 2.7831 |",
            "| 0.05 | 0.9 | 3.5420 | 2.2514 | 4.0709 | 2.7750 | 5.0575 | 2.6681 |",
            "| 0.1 | 0.8 | 1.3931 | 1.1305 | 2.6664 | 1.6897 | 2.8091 | 1.5296 |",
            "| 0.1 | 0.9 | 1.5455 | 1.1332 | 2.4167 | 1.7119 | 2.5288 | 1.4798 |",
            "| 0.2 | 0.8 | 0.5164 | 0.8297 | 2.0271 | 1.6290 | 1.4045 | 1.1529 |",
            "| 0.2 | 0.9 | 0.5729 | 0.8535 | 2.0099 | 1.7179 | 1.2644 | 1.1496 |",
        ],
    );
}

#[test]
fn sound_speed_examples_of_theory_md_2() {
    let md = paper_markdown();
    // theory.md §2: (ε, η) = (0.8, 0.05): c1 = 0.7260, c2 = 1.5505; (0.9, 0.2): 1.4047, 2.8571.
    assert_contains_all(
        &md,
        &[
            "| 0.8 | 0.05 | 0.7260 | 1.5505 |",
            "| 0.9 | 0.2 | 1.4047 | 2.8571 |",
        ],
    );
}

#[test]
fn state_point_json_matches_the_tables() {
    let json = granfluid(&["theory", "--eta", "0.1", "--eps", "0.8", "--json"]);
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    let get = |path: &[&str]| {
        let mut x = &v;
        for p in path {
            x = &x[*p];
        }
        x.as_f64().unwrap_or_else(|| panic!("{path:?} missing"))
    };
    // theory.md §0 anchors (six decimals) and §3d (four decimals).
    assert!((get(&["chi"]) - 1.303155).abs() < 5e-7);
    assert!((get(&["v_th2"]) - 2.069959).abs() < 5e-7);
    assert!((get(&["dissipation_rate"]) - 0.211745).abs() < 5e-7);
    assert!((get(&["q_c"]) - 0.48).abs() < 5e-3);
    assert!((v["transport"][2]["nu_l"].as_f64().unwrap() - 1.5296).abs() < 5e-5);
}

#[test]
fn bad_state_point_is_refused_with_the_range() {
    let out = Command::new(env!("CARGO_BIN_EXE_granfluid"))
        .args(["theory", "--eta", "0.9", "--eps", "0.8"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("eta") && err.contains("allowed range"),
        "{err}"
    );
}
