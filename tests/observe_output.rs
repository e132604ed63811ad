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

/// The file names its version, commit, table and units, and documents every column (in order)
/// with a definition, and a unit for every numeric column.
fn documented(path: &Path, t: &granfluid_io::Table, meta: &[(String, String)]) {
    let get = |k: &str| {
        meta.iter()
            .find(|(key, _)| key == k)
            .map(|(_, v)| v.clone())
    };
    for k in [
        "granfluid.version",
        "granfluid.commit",
        "granfluid.table",
        "granfluid.units",
    ] {
        assert!(
            get(k).is_some_and(|v| !v.is_empty()),
            "{}: no {k}",
            path.display()
        );
    }
    let cols: Vec<serde_json::Value> =
        serde_json::from_str(&get("granfluid.columns").expect("granfluid.columns")).unwrap();
    assert_eq!(cols.len(), t.columns.len(), "{}", path.display());
    for (c, d) in t.columns.iter().zip(&cols) {
        assert_eq!(d["name"], c.name.as_str());
        assert!(
            !d["definition"].as_str().unwrap().is_empty(),
            "{}: column {} has no definition",
            path.display(),
            c.name
        );
        let numeric = !matches!(c.data, granfluid_io::ColumnData::Str(_));
        assert!(
            !numeric || !d["unit"].as_str().unwrap().is_empty(),
            "{}: column {} has no unit",
            path.display(),
            c.name
        );
    }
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
        documented(&a.join(&name), &t, &meta);
    }
    documented(
        &a.join("summary.parquet"),
        &read_parquet(&a.join("summary.parquet")).unwrap().0,
        &read_parquet(&a.join("summary.parquet")).unwrap().1,
    );
    // run.json keeps what differs between reruns (host, processor, kernel, time).
    let rec: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(a.join("run.json")).unwrap()).unwrap();
    for k in ["host", "cpu", "kernel", "commit", "finished_unix_s"] {
        assert!(!rec["machine"][k].is_null(), "run.json lacks machine.{k}");
    }
    // `granfluid describe` prints the dictionary.
    let out = Command::new(env!("CARGO_BIN_EXE_granfluid"))
        .arg("describe")
        .arg(a.join("fqt.parquet"))
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(text.contains("| t | double | tau | time lag |"), "{text}");
    assert!(
        text.contains("table fqt") && text.contains("granfluid.task"),
        "{text}"
    );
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
    let win = match sqw.column("window_fn").unwrap() {
        granfluid_io::ColumnData::Str(v) => v.clone(),
        _ => panic!("window_fn is a string column"),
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
        FILES.len() + 2,
        "summary, timeseries and one file per observable"
    );
    documented(
        &a.join("timeseries.parquet"),
        &read_parquet(&a.join("timeseries.parquet")).unwrap().0,
        &read_parquet(&a.join("timeseries.parquet")).unwrap().1,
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

/// `--dump-every` writes extended-XYZ frames at t = 0, DT, …, t_run of production that our
/// reader and ASE (an independent reader; required where CI sets GRANFLUID_REQUIRE_PYARROW)
/// read to the same positions, digit for digit; `--from` the last frame starts a run whose first
/// frame has exactly those positions and velocities; an overlapping configuration is refused
/// with the pair named.
#[test]
fn configurations_dump_read_back_and_restart() {
    let (a, b) = (tmp("dump-a"), tmp("dump-b"));
    let o = simulate(
        &a,
        3,
        &[
            ("--observe", "msd"),
            ("--t-run", "2"),
            ("--dump-every", "0.5"),
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let traj = a.join("traj.extxyz");
    // run.json checks the trajectory like the tables.
    let rec: granfluid::campaign::store::RunRecord =
        serde_json::from_str(&std::fs::read_to_string(a.join("run.json")).unwrap()).unwrap();
    let listed = rec
        .files
        .iter()
        .find(|f| f.name == "traj.extxyz")
        .expect("listed");
    assert_eq!(listed.bytes, std::fs::metadata(&traj).unwrap().len());
    let frames = granfluid::extxyz::read_frames(&traj).unwrap();
    assert_eq!(frames.len(), 5, "frames at t = 0, 0.5, …, 2");
    let l = frames[0].box_l;
    for (k, f) in frames.iter().enumerate() {
        assert_eq!(f.time, 0.5 * k as f64);
        assert_eq!(f.pos.len(), 500);
        let u = f.unwrapped.as_ref().unwrap();
        for (r, u) in f.pos.iter().zip(u) {
            for d in 0..3 {
                assert!((0.0..l).contains(&r[d]));
                let m = (u[d] - r[d]) / l;
                assert!((m - m.round()).abs() < 1e-9, "unwrapped − pos = {m} L");
            }
        }
    }
    // ASE reads the same numbers.
    let have_ase = Command::new("python3")
        .args(["-c", "import ase.io"])
        .status()
        .is_ok_and(|s| s.success());
    if have_ase {
        let script = format!(
            "import ase.io\nfr = ase.io.read({:?}, index=':')\nprint(len(fr))\nfor x in fr[-1].get_positions()[:5]: print(*[repr(float(v)) for v in x])\nprint(repr(float(fr[-1].cell[0][0])), fr[-1].info['Time'])\nprint(*[repr(float(v)) for v in fr[-1].arrays['vel'][4]])",
            traj.to_str().unwrap()
        );
        let out = Command::new("python3")
            .args(["-c", &script])
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let text = String::from_utf8_lossy(&out.stdout);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], "5");
        let last = &frames[4];
        for (i, line) in lines[1..6].iter().enumerate() {
            let x: Vec<f64> = line
                .split_whitespace()
                .map(|v| v.parse().unwrap())
                .collect();
            assert_eq!(x, last.pos[i].to_vec(), "ASE position {i}");
        }
        let w: Vec<&str> = lines[6].split_whitespace().collect();
        assert_eq!(
            (w[0].parse::<f64>().unwrap(), w[1].parse::<f64>().unwrap()),
            (l, 2.0)
        );
        let v: Vec<f64> = lines[7]
            .split_whitespace()
            .map(|v| v.parse().unwrap())
            .collect();
        assert_eq!(v, last.vel.as_ref().unwrap()[4].to_vec());
    } else {
        assert!(
            std::env::var("GRANFLUID_REQUIRE_PYARROW").is_err(),
            "ASE is required here but missing"
        );
        eprintln!("ASE not installed: its half of the dump test skipped");
    }
    // Restart from the last frame: production starts from exactly that state.
    let from = traj.to_str().unwrap().to_string();
    let o = simulate(
        &b,
        9,
        &[
            ("--observe", "msd"),
            ("--t-eq", "0"),
            ("--t-relax", "0"),
            ("--t-run", "0.5"),
            ("--dump-every", "0.5"),
            ("--from", &from),
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let again = granfluid::extxyz::read_frames(&b.join("traj.extxyz")).unwrap();
    let (first, last) = (&again[0], &frames[4]);
    assert_eq!(first.pos, last.pos);
    assert_eq!(first.vel, last.vel);
    for (u, w) in first
        .unwrapped
        .as_ref()
        .unwrap()
        .iter()
        .zip(last.unwrapped.as_ref().unwrap())
    {
        for d in 0..3 {
            assert!((u[d] - w[d]).abs() < 1e-9 * l, "unwrapped {u:?} vs {w:?}");
        }
    }
    // An overlap is refused, naming the pair; N or box other than the run's are refused.
    let text = std::fs::read_to_string(&traj).unwrap();
    let mut lines: Vec<String> = text.lines().take(502).map(str::to_string).collect();
    let w: Vec<String> = lines[2 + 3]
        .split_whitespace()
        .map(str::to_string)
        .collect();
    let x: f64 = w[1].parse().unwrap();
    let mut w7: Vec<String> = lines[2 + 7]
        .split_whitespace()
        .map(str::to_string)
        .collect();
    w7[1] = ((x + 0.5) % l).to_string();
    w7[2].clone_from(&w[2]);
    w7[3].clone_from(&w[3]);
    lines[2 + 7] = w7.join(" ");
    let bad = a.join("overlap.extxyz");
    std::fs::write(&bad, lines.join("\n") + "\n").unwrap();
    let o = simulate(&a.join("refused"), 9, &[("--from", bad.to_str().unwrap())]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        err.contains("spheres 3 and 7 of the configuration overlap"),
        "{err}"
    );
    let o = simulate(&b, 9, &[("--from", &from), ("--eta", "0.2")]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("they must agree"),
        "{err}"
    );
    for d in [a, b] {
        std::fs::remove_dir_all(d).unwrap();
    }
}
