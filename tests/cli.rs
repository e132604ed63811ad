//! The command line as a user meets it: messages of bad input, used folders, verbosity, JSON
//! status and the exit code 130 of a signal (the ecosystem issue's command-line cases).

use std::path::Path;
use std::process::{Command, Output};
use std::time::{Duration, Instant};

fn granfluid(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_granfluid"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("granfluid runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

const SMALL_RUN: &[&str] = &[
    "simulate",
    "--n",
    "108",
    "--eta",
    "0.2",
    "--eps",
    "0.9",
    "--t-eq",
    "1",
    "--t-relax",
    "1",
    "--t-run",
    "2",
    "--observe",
    "msd",
];

fn campaign_text(name: &str, t_run: f64, runs: u32) -> String {
    format!(
        "name = \"{name}\"\nseed = 3\nn = 108\nruns = {runs}\neta = [0.2]\neps = [0.9]\n\
         [phases]\nt_eq = 1.0\nt_relax = 1.0\nt_run = {t_run}\n\
         [observe]\nobservables = [\"msd\"]\n"
    )
}

#[test]
fn a_used_output_folder_is_refused_unless_forced() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let mut args = SMALL_RUN.to_vec();
    args.extend(["--out", "out"]);
    let o = granfluid(&args, tmp.path());
    assert!(o.status.success(), "{}", stderr(&o));
    std::fs::write(out.join("old.parquet"), b"old").unwrap();
    let o = granfluid(&args, tmp.path());
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(
        e.contains("invalid --out = out") && e.contains("entries") && e.contains("--force"),
        "{e}"
    );
    assert!(
        out.join("old.parquet").exists(),
        "refusal must not touch the folder"
    );
    args.push("--force");
    let o = granfluid(&args, tmp.path());
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        !out.join("old.parquet").exists(),
        "--force replaces the old run"
    );
    assert!(out.join("run.json").exists() && out.join("msd.parquet").exists());
    let left: Vec<_> = std::fs::read_dir(tmp.path()).unwrap().collect();
    assert_eq!(left.len(), 1, "the replaced run is deleted: {left:?}");
    // A run moved aside by a --force run that was killed (SIGKILL: no chance to delete or
    // restore it) is deleted by the next run that completes in the folder; other hidden
    // folders are left alone.
    let stale = tmp.path().join(".out.replaced-4242424");
    let other = tmp.path().join(".out.replaced-by-hand");
    for d in [&stale, &other] {
        std::fs::create_dir(d).unwrap();
        std::fs::write(d.join("run.json"), b"{}").unwrap();
    }
    let o = granfluid(&args, tmp.path());
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!stale.exists(), "the stale replaced run is deleted");
    assert!(other.exists(), "a folder that only looks similar stays");
    std::fs::remove_dir_all(&other).unwrap();

    // --force replaces only run folders, and never the current folder.
    let other = tmp.path().join("notes");
    std::fs::create_dir(&other).unwrap();
    std::fs::write(other.join("thesis.tex"), b"keep me").unwrap();
    let mut forced = SMALL_RUN.to_vec();
    forced.extend(["--force", "--out", "notes"]);
    let o = granfluid(&forced, tmp.path());
    assert!(
        !o.status.success() && stderr(&o).contains("only a run folder"),
        "{}",
        stderr(&o)
    );
    let mut here = SMALL_RUN.to_vec();
    here.extend(["--force", "--out", "."]);
    let o = granfluid(&here, &out);
    assert!(
        !o.status.success() && stderr(&o).contains("current folder"),
        "{}",
        stderr(&o)
    );
    assert!(other.join("thesis.tex").exists() && out.join("run.json").exists());
}

#[test]
fn an_os_error_is_printed_once() {
    let tmp = tempfile::tempdir().unwrap();
    let o = granfluid(&["campaign", "run", "missing.toml"], tmp.path());
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(e.contains("missing.toml"), "{e}");
    let os = "No such file or directory";
    assert_eq!(e.matches(os).count(), 1, "OS message repeated: {e}");
}

#[test]
fn a_changed_campaign_names_the_keys_that_differ() {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(tmp.path().join("c.toml"), campaign_text("chg", 2.0, 1)).unwrap();
    let o = granfluid(&["-q", "campaign", "run", "c.toml"], tmp.path());
    assert!(o.status.success(), "{}", stderr(&o));
    std::fs::write(tmp.path().join("c.toml"), campaign_text("chg", 3.0, 1)).unwrap();
    let o = granfluid(&["campaign", "run", "c.toml"], tmp.path());
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(
        e.contains("phases.t_run: 2.0 in the results folder, 3.0 in the file"),
        "{e}"
    );
    assert!(
        !e.contains("Phases {"),
        "Rust debug text in the message: {e}"
    );
}

#[test]
fn reducing_nothing_is_refused_and_writes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(tmp.path().join("c.toml"), campaign_text("none", 2.0, 2)).unwrap();
    for cmd in ["reduce", "tables"] {
        let o = granfluid(&["campaign", cmd, "c.toml"], tmp.path());
        assert_eq!(o.status.code(), Some(1), "{cmd}: {}", stdout(&o));
        assert!(stderr(&o).contains("no complete run"), "{}", stderr(&o));
        assert!(!tmp.path().join("results/none/ensemble").exists());
        assert!(!tmp.path().join("results/none/tables").exists());
    }
}

#[test]
fn status_json_and_verbosity() {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(tmp.path().join("c.toml"), campaign_text("st", 2.0, 2)).unwrap();
    let o = granfluid(&["campaign", "status", "c.toml", "--json"], tmp.path());
    assert!(o.status.success());
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("status --json is JSON");
    assert_eq!(v["points"][0]["runs_done"], 0);
    assert_eq!(v["points"][0]["runs_total"], 2);
    assert!(
        v["points"][0]["cpu_left_s"].is_null(),
        "unknown estimate is null: {v}"
    );

    // -v prints one line per finished run; -q prints no list of written files.
    let o = granfluid(
        &["-v", "campaign", "run", "c.toml", "--jobs", "1"],
        tmp.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let e = stderr(&o);
    assert_eq!(e.matches("eta0.2/eps0.9/run").count(), 2, "{e}");
    let o = granfluid(&["campaign", "reduce", "c.toml"], tmp.path());
    assert!(stdout(&o).contains("wrote "));
    let o = granfluid(&["-q", "campaign", "reduce", "c.toml"], tmp.path());
    assert!(o.status.success());
    assert_eq!(stdout(&o), "", "-q prints nothing on success");

    let o = granfluid(&["campaign", "status", "c.toml", "--json"], tmp.path());
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["points"][0]["runs_done"], 2);
    assert!(v["points"][0]["cpu_used_s"].as_f64().unwrap() > 0.0);
}

/// A `simulate` into `dir/out` sized to take minutes (so a signal after 1 s always arrives
/// during it, on any machine), with `extra` options; it is sent SIG`signal` after 1 s and its
/// exit status returned with the time the stop took.
#[cfg(unix)]
fn signal_long_simulate(dir: &Path, extra: &[&str], signal: &str) -> (Option<i32>, Duration) {
    let mut args = vec![
        "simulate",
        "--n",
        "4000",
        "--eta",
        "0.3",
        "--eps",
        "0.9",
        "--t-eq",
        "100",
        "--t-relax",
        "100",
        "--t-run",
        "10000",
        "--observe",
        "msd",
        "--out",
        "out",
    ];
    args.extend(extra);
    let mut child = Command::new(env!("CARGO_BIN_EXE_granfluid"))
        .args(&args)
        .current_dir(dir)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_secs(1));
    let t0 = Instant::now();
    let ok = Command::new("kill")
        .args([format!("-{signal}"), child.id().to_string()])
        .status()
        .unwrap();
    assert!(ok.success());
    let status = child.wait().unwrap();
    (status.code(), t0.elapsed())
}

/// SIGINT or SIGTERM to `simulate`: it stops at its next synchronisation point, writes its
/// checkpoint and no tables, and exits with 130 (`tests/kill.rs` resumes such runs).
#[cfg(unix)]
#[test]
fn a_signal_stops_simulate_with_130_and_a_checkpoint() {
    for signal in ["INT", "TERM"] {
        let tmp = tempfile::tempdir().unwrap();
        let (code, took) = signal_long_simulate(tmp.path(), &[], signal);
        assert_eq!(code, Some(130), "SIG{signal}");
        assert!(took < Duration::from_secs(30), "stop took {took:?}");
        let out = tmp.path().join("out");
        let mut names: Vec<String> = std::fs::read_dir(&out)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        assert_eq!(
            names,
            ["checkpoint.gfck"],
            "SIG{signal}: only the checkpoint"
        );
    }
    // A run that was to replace a previous one with --force: once it has a checkpoint, the
    // folder is the new run's.
    let tmp = tempfile::tempdir().unwrap();
    let mut first = SMALL_RUN.to_vec();
    first.extend(["--out", "out"]);
    assert!(granfluid(&first, tmp.path()).status.success());
    let (code, _) = signal_long_simulate(tmp.path(), &["--force"], "INT");
    assert_eq!(code, Some(130));
    assert!(tmp.path().join("out/checkpoint.gfck").exists());
    assert!(!tmp.path().join("out/run.json").exists());
    assert_eq!(
        std::fs::read_dir(tmp.path()).unwrap().count(),
        1,
        "no copy of the replaced run left"
    );
    // A run that cannot checkpoint (it appends a trajectory) stopped: nothing of it stays, and
    // the run it was to replace comes back.
    let tmp = tempfile::tempdir().unwrap();
    assert!(granfluid(&first, tmp.path()).status.success());
    let before = std::fs::read(tmp.path().join("out/run.json")).unwrap();
    let (code, _) = signal_long_simulate(tmp.path(), &["--force", "--dump-every", "100"], "INT");
    assert_eq!(code, Some(130));
    let after = std::fs::read(tmp.path().join("out/run.json")).unwrap();
    assert_eq!(before, after, "the replaced run is restored");
    assert_eq!(
        std::fs::read_dir(tmp.path()).unwrap().count(),
        1,
        "no copy left"
    );
}

/// SIGINT (exit 130) or SIGUSR1 (exit 0, "checkpointed") to `campaign run` once the first run
/// is on disk; the next `campaign run` finishes the campaign without redoing the runs that were
/// complete.
#[cfg(unix)]
#[test]
fn a_signal_stops_a_campaign_with_130_and_it_resumes() {
    for (signal, code) in [("INT", 130), ("USR1", 0)] {
        signal_campaign(signal, code);
    }
}

#[cfg(unix)]
fn signal_campaign(signal: &str, code: i32) {
    let tmp = tempfile::tempdir().unwrap();
    // Runs of ≈ 0.5 s each (N = 2000, 10 time units), one worker: the signal comes while runs
    // remain.
    let text = "name = \"sig\"\nseed = 5\nn = 2000\nruns = 12\neta = [0.2]\neps = [0.9]\n\
                [phases]\nt_eq = 2.0\nt_relax = 2.0\nt_run = 10.0\n";
    std::fs::write(tmp.path().join("c.toml"), text).unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_granfluid"))
        .args([
            "campaign",
            "run",
            "c.toml",
            "--jobs",
            "1",
            "--progress",
            "never",
        ])
        .current_dir(tmp.path())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let runs = tmp.path().join("results/sig/runs/eta0.2/eps0.9");
    let done = || -> usize {
        (0..12)
            .filter(|k| runs.join(format!("run{k:04}/run.json")).exists())
            .count()
    };
    let t0 = Instant::now();
    while done() == 0 {
        assert!(
            t0.elapsed() < Duration::from_secs(120),
            "first run never finished"
        );
        assert!(child.try_wait().unwrap().is_none(), "campaign ended early");
        std::thread::sleep(Duration::from_millis(20));
    }
    Command::new("kill")
        .args([format!("-{signal}"), child.id().to_string()])
        .status()
        .unwrap();
    let out = child.wait_with_output().unwrap();
    let done = done();
    if done < 12 || signal == "USR1" {
        assert_eq!(out.status.code(), Some(code), "SIG{signal}");
    }
    if signal == "USR1" && done < 12 {
        assert!(
            String::from_utf8_lossy(&out.stdout).contains("checkpointed"),
            "SIG{signal}: {}",
            String::from_utf8_lossy(&out.stdout)
        );
    }
    let o = granfluid(
        &["campaign", "run", "c.toml", "--progress", "never"],
        tmp.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let s = stdout(&o);
    assert!(
        s.contains(&format!("{done} already complete")),
        "resume redid complete runs: {s}"
    );
}
