//! End-to-end output of `granfluid simulate --observe`: a run folder in the campaign runner's
//! format (summary and one Parquet file per observable, run.json last), identical bytes for the same seed, and clear errors for bad options.

use granfluid_io::read_parquet;
use std::path::{Path, PathBuf};
use std::process::Command;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("granfluid-obs-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn simulate(out: &Path, seed: u64, overrides: &[(&str, &str)]) -> std::process::Output {
    let seed = seed.to_string();
    let mut opts: Vec<(&str, &str)> = vec![
        ("--n", "500"),
        ("--eta", "0.1"),
        ("--eps", "0.9"),
        ("--seed", &seed),
        ("--t-eq", "2"),
        ("--t-relax", "2"),
        ("--t-run", "6"),
        ("--observe", "all"),
        ("--q", "0.8,2,4"),
        ("--sample-dt", "0.05"),
        ("--max-lag", "1"),
        ("--window", "hann"),
        ("--out", out.to_str().unwrap()),
    ];
    for (k, v) in overrides {
        match opts.iter_mut().find(|o| o.0 == *k) {
            Some(o) => o.1 = v,
            None => opts.push((k, v)),
        }
    }
    let mut args = vec!["simulate"];
    for (k, v) in &opts {
        args.push(k);
        args.push(v);
    }
    Command::new(env!("CARGO_BIN_EXE_granfluid"))
        .args(&args)
        .output()
        .expect("run the binary")
}

const FILES: [&str; 10] = [
    "msd", "fs", "fqt", "cl", "sq", "sqw", "clw", "ct", "ctw", "vacf",
];

/// Same seed → identical Parquet bytes; another seed → different values; every file reads back
/// with the documented columns; the written S(q,ω) obeys ∫dω/(2π) S = S(q) to 1e-10; and
/// run.json records the configuration and timings.
#[test]
fn same_seed_gives_identical_parquet_bytes() {
    let (a, b, c) = (tmp("a"), tmp("b"), tmp("c"));
    for (d, seed) in [(&a, 4), (&b, 4), (&c, 5)] {
        let o = simulate(d, seed, &[]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    for f in FILES {
        let name = format!("{f}.parquet");
        let (x, y, z) = (
            std::fs::read(a.join(&name)).unwrap(),
            std::fs::read(b.join(&name)).unwrap(),
            std::fs::read(c.join(&name)).unwrap(),
        );
        assert_eq!(x, y, "{name} differs between two runs with the same seed");
        assert_ne!(x, z, "{name} identical for different seeds");
        let (t, meta) = read_parquet(&a.join(&name)).unwrap();
        assert!(t.rows() > 0, "{name} is empty");
        let value = if f == "msd" { "msd" } else { "value" };
        for c in ["eta", "eps", "n", "seed", "run", value] {
            assert!(t.column(c).is_some(), "{name} lacks column {c}");
        }
        assert!(
            meta.iter().any(|(k, _)| k == "definition"),
            "{name} lacks its definition"
        );
    }
    let (fqt, _) = read_parquet(&a.join("fqt.parquet")).unwrap();
    for c in [
        "q_target",
        "q",
        "n_vectors",
        "t",
        "n_origins",
        "im",
        "stderr",
    ] {
        assert!(fqt.column(c).is_some(), "fqt lacks {c}");
    }
    // Sum rule of the written spectrum (window none): δω/(2π) [S_0 + 2 Σ S_j + S_M] = F(q,0),
    // exactly for the mirrored transform (theory.md §5 convention, no 1/2π in S).
    let (sqw, _) = read_parquet(&a.join("sqw.parquet")).unwrap();
    let (sq, _) = read_parquet(&a.join("sq.parquet")).unwrap();
    let win = match sqw.column("window").unwrap() {
        granfluid_io::ColumnData::Str(v) => v.clone(),
        _ => panic!("window is a string column"),
    };
    let (qt, om, val) = (
        sqw.f64_column("q_target").unwrap(),
        sqw.f64_column("omega").unwrap(),
        sqw.f64_column("value").unwrap(),
    );
    for (q, s0) in sq
        .f64_column("q_target")
        .unwrap()
        .iter()
        .zip(sq.f64_column("value").unwrap())
    {
        let idx: Vec<usize> = (0..qt.len())
            .filter(|&i| qt[i] == *q && win[i] == "none")
            .collect();
        let m = idx.len() - 1;
        let dw = om[idx[1]] - om[idx[0]];
        let inner: f64 = idx[1..m].iter().map(|&i| val[i]).sum();
        let integral =
            dw / (2.0 * std::f64::consts::PI) * (val[idx[0]] + 2.0 * inner + val[idx[m]]);
        assert!(
            (integral - s0).abs() < 1e-10 * s0.abs(),
            "q = {q}: ∫S dω/2π = {integral}, S(q) = {s0}"
        );
    }
    // run.json has the runner's format (a campaign run folder), plus configuration and timings.
    let text = std::fs::read_to_string(a.join("run.json")).unwrap();
    let rec: granfluid::campaign::store::RunRecord = serde_json::from_str(&text).unwrap();
    assert_eq!((rec.task.seed, rec.summary.seed), (4, 4));
    assert!(rec.timings.unwrap().observe_s > 0.0);
    assert_eq!(
        rec.files.len(),
        FILES.len() + 1,
        "summary + one file per observable"
    );
    assert!(rec.files.iter().any(|f| f.name == "summary.parquet"));
    let cfg = rec.config.unwrap();
    assert_eq!(cfg.observe.unwrap().collective.sample_dt, 0.05);
    assert_eq!(cfg.phases.t_run, 6.0);
    for d in [a, b, c] {
        std::fs::remove_dir_all(d).unwrap();
    }
}

/// Bad options fail before any simulation, naming the option, the value and the allowed range,
/// and leave no run.json behind.
#[test]
fn bad_options_are_refused_with_clear_messages() {
    for (extra, needle) in [
        (("--sample-dt", "0"), "--sample-dt = 0"),
        (("--q", "-1"), "--q = -1"),
        (("--window", "boxcar"), "--window = boxcar"),
        (("--observe", "msd,nope"), "--observe = nope"),
        (("--max-lag", "0.01"), "--max-lag = 0.01"),
    ] {
        let d = tmp("bad");
        let o = simulate(&d, 1, &[extra]);
        assert!(!o.status.success(), "{extra:?} accepted");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(needle), "{extra:?}: {err}");
        assert!(!d.join("run.json").exists());
        let _ = std::fs::remove_dir_all(&d);
    }
}
