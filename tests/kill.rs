//! SIGKILL, SIGINT and SIGUSR1 against `granfluid simulate` with checkpoints (issue 16).
//!
//! Kill moments are chosen by what is on disk, not by the clock: a round waits until the run's
//! checkpoint has been rewritten a seeded number of times (1–4 new files since the round
//! began) and then kills at once, so on any machine every kill lands inside the run, in
//! whichever phase (and observer window) it has reached. After the kills the run is continued
//! with `simulate --resume` to its end, and every table it writes must equal, byte for byte,
//! the uninterrupted run's.

#![cfg(unix)]

use rand::{RngExt, SeedableRng};
use std::os::unix::fs::MetadataExt;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn exe() -> Command {
    Command::new(env!("CARGO_BIN_EXE_granfluid"))
}

/// The Parquet tables of a run folder (name, bytes), sorted: everything but run.json, whose
/// timings differ between runs by design.
fn tables(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "parquet"))
        .map(|p| {
            (
                p.file_name().unwrap().to_string_lossy().into_owned(),
                std::fs::read(&p).unwrap(),
            )
        })
        .collect();
    v.sort();
    v
}

/// The run of one kill test: `args` less `--out`.
fn run_args(eps: &str, delta: &str) -> Vec<String> {
    [
        "simulate",
        "--n",
        "2000",
        "--eta",
        "0.3",
        "--eps",
        eps,
        "--delta",
        delta,
        "--seed",
        "3",
        "--t-eq",
        "10",
        "--t-relax",
        "30",
        "--t-run",
        "160",
        "--observe",
        "msd,fs,fqt,cl",
        "--q",
        "2,6",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect()
}

/// The inode of the newest checkpoint (each write renames a new file into place), if any.
fn checkpoint_inode(dir: &Path) -> Option<u64> {
    std::fs::metadata(dir.join("checkpoint.gfck"))
        .ok()
        .map(|m| m.ino())
}

/// Wait until the checkpoint of `dir` has been replaced `writes` times since the call (or the
/// child has ended); returns whether the child is still running.
fn wait_for_checkpoints(child: &mut Child, dir: &Path, writes: usize) -> bool {
    let t0 = Instant::now();
    let mut last = checkpoint_inode(dir);
    let mut seen = 0;
    while seen < writes {
        if child.try_wait().unwrap().is_some() {
            return false;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(120),
            "no checkpoint written in 120 s"
        );
        let now = checkpoint_inode(dir);
        if now.is_some() && now != last {
            seen += 1;
            last = now;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    true
}

/// Kill the run `kills` times at seeded checkpoint counts, then let it finish; the tables must
/// equal the uninterrupted run's. Returns the kills that landed inside a running process.
fn kill_and_resume(eps: &str, delta: &str, seed: u64, kills: usize) -> usize {
    let tmp = tempfile::tempdir().unwrap();
    let args = run_args(eps, delta);
    let reference = tmp.path().join("ref");
    let o = exe()
        .args(&args)
        .arg("--out")
        .arg(&reference)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = tmp.path().join("out");
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut landed = 0;
    for k in 0..kills {
        let mut cmd = exe();
        if k == 0 {
            cmd.args(&args).arg("--out").arg(&out);
        } else {
            cmd.arg("simulate").arg("--resume").arg(&out);
        }
        // A checkpoint at every synchronisation point (every time unit).
        cmd.args(["--checkpoint-every", "0.001", "-q"]);
        let mut child = cmd
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let writes = rng.random_range(1..=4);
        if wait_for_checkpoints(&mut child, &out, writes) {
            let _ = child.kill(); // SIGKILL
            landed += 1;
        }
        let _ = child.wait();
        if out.join("run.json").exists() {
            break;
        }
    }
    if !out.join("run.json").exists() {
        let o = exe()
            .arg("simulate")
            .arg("--resume")
            .arg(&out)
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "the final resume failed: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
    let (a, b) = (tables(&reference), tables(&out));
    assert_eq!(a.len(), 6, "summary, timeseries, msd, fs, fqt, cl");
    assert!(
        a == b,
        "eps {eps}, delta {delta}: tables after {landed} kills differ from the uninterrupted run's"
    );
    // Finished: no checkpoint or temporary file is left.
    for e in std::fs::read_dir(&out).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().into_owned();
        assert!(
            !name.contains("gfck") && !name.ends_with(".tmp"),
            "left over: {name}"
        );
    }
    landed
}

/// Six SIGKILLs at ε = 0 with a tiny hull δ = 10⁻⁸ and five at ε = 0.8, δ = 0.01 (seeded
/// checkpoint counts): the finished run's tables equal the uninterrupted run's.
#[test]
fn simulate_killed_and_resumed_is_bit_identical() {
    let a = kill_and_resume("0.0", "1e-8", 21, 6);
    let b = kill_and_resume("0.8", "0.01", 22, 5);
    eprintln!("kills inside the run: {a} at eps = 0, delta = 1e-8; {b} at eps = 0.8");
    assert!(a + b >= 8, "only {} kills landed inside the run", a + b);
}

/// SIGUSR1 (what Slurm sends before the time limit): the run checkpoints, says so and exits
/// with 0; SIGINT: the same with 130. Both continue with --resume to the uninterrupted tables.
#[test]
fn sigusr1_and_sigint_checkpoint_then_resume() {
    for (signal, code) in [("USR1", 0), ("INT", 130)] {
        let tmp = tempfile::tempdir().unwrap();
        let args = run_args("0.8", "0.01");
        let reference = tmp.path().join("ref");
        assert!(
            exe()
                .args(&args)
                .arg("--out")
                .arg(&reference)
                .output()
                .unwrap()
                .status
                .success()
        );
        let out = tmp.path().join("out");
        let mut child = exe()
            .args(&args)
            .arg("--out")
            .arg(&out)
            .args(["--checkpoint-every", "0.001", "-q"])
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // Once the first checkpoint exists the run is under way.
        assert!(wait_for_checkpoints(&mut child, &out, 1), "run ended early");
        let ok = Command::new("kill")
            .args([format!("-{signal}"), child.id().to_string()])
            .status()
            .unwrap();
        assert!(ok.success());
        let o = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(code), "SIG{signal}: {err}");
        assert!(
            err.contains("checkpointed") && err.contains("--resume"),
            "SIG{signal}: {err}"
        );
        assert!(out.join("checkpoint.gfck").exists() && !out.join("run.json").exists());
        // A plain rerun into the folder is refused and points at --resume.
        let o = exe().args(&args).arg("--out").arg(&out).output().unwrap();
        assert!(!o.status.success());
        assert!(String::from_utf8_lossy(&o.stderr).contains("--resume"));
        let o = exe()
            .arg("simulate")
            .arg("--resume")
            .arg(&out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(
            tables(&reference) == tables(&out),
            "SIG{signal}: resumed tables differ"
        );
    }
}
