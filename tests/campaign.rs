//! Campaign pipeline: determinism across worker counts, interruption (SIGKILL at disk-chosen
//! moments, checkpoints) and resume, concurrent processes,
//! extension, bad input and recovery, and the calibration of the reported standard errors.

use granfluid::campaign::reduce::reduce;
use granfluid::campaign::tables::write_tables;
use granfluid::campaign::{Campaign, NoProgress, RunControl, run_campaign};
use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;

mod common;

fn toml(name: &str, n: usize, eta: &str, eps: &str, runs: u32, t_run: f64) -> String {
    format!(
        r#"
name = "{name}"
seed = 42
n = {n}
eta = {eta}
eps = {eps}
runs = {runs}
[phases]
t_eq = 5.0
t_relax = 5.0
t_run = {t_run}
"#
    )
}

fn write_campaign(dir: &Path, text: &str) -> PathBuf {
    // One file per distinct text, so that several versions can coexist.
    let p = dir.join(format!(
        "c{:016x}.toml",
        granfluid::campaign::store::fnv64(text.as_bytes())
    ));
    fs::write(&p, text).unwrap();
    p
}

/// Run every missing task of `c` into `results` with `jobs` workers, without progress output.
fn run_all(
    c: &Campaign,
    results: &Path,
    jobs: usize,
) -> Result<granfluid::campaign::runner::RunReport, granfluid::campaign::CampaignError> {
    run_campaign(c, results, jobs, None, &NoProgress, &RunControl::default())
}

fn run_lib(file: &Path, results: &Path, jobs: usize) {
    let c = Campaign::load(file).unwrap();
    run_campaign(&c, results, jobs, None, &NoProgress, &RunControl::default()).unwrap();
    reduce(&c, results).unwrap();
    write_tables(&c, results).unwrap();
    granfluid::campaign::derived::write_derived(&c, results).unwrap();
}

/// All files under `dir/NAME/{ensemble,tables}` with their bytes.
fn reduced_files(root: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v = Vec::new();
    for sub in ["ensemble", "tables"] {
        let d = root.join(sub);
        let mut names: Vec<_> = fs::read_dir(&d)
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        names.sort();
        for p in names {
            v.push((
                p.file_name().unwrap().to_string_lossy().to_string(),
                fs::read(&p).unwrap(),
            ));
        }
    }
    v
}

#[test]
fn ensemble_is_identical_for_one_and_two_workers() {
    let tmp = tempfile::tempdir().unwrap();
    let observe = "[observe]\nobservables = [\"msd\", \"fs\", \"fqt\", \"cl\", \"sq\", \"sqw\"]\nq = [1.0, 2.0]\n";
    let text = toml("det", 256, "[0.1, 0.2]", "[0.8, 1.0]", 3, 10.0) + observe;
    let f = write_campaign(tmp.path(), &text);
    run_lib(&f, &tmp.path().join("r1"), 1);
    run_lib(&f, &tmp.path().join("r2"), 2);
    let a = reduced_files(&tmp.path().join("r1/det"));
    let b = reduced_files(&tmp.path().join("r2/det"));
    // scalars, timeseries, msd, fs, fqt, cl, sq, sqw + the two tables.
    assert_eq!(
        a.len(),
        12,
        "{:?}",
        a.iter().map(|x| &x.0).collect::<Vec<_>>()
    );
    assert_eq!(a, b);
}

/// A moment to kill a running `campaign run` at, judged by what is on disk.
#[derive(Debug, Clone, Copy)]
enum KillAt {
    /// When `k` more runs have their run.json than at the start of the round.
    RunsDone(usize),
    /// When checkpoint files have been written `m` times since the start of the round.
    Checkpoints(usize),
    /// As soon as a temporary file (a table or checkpoint being written) is seen.
    Writing,
}

/// Every file below `dir` (relative path, inode), for spotting writes and renames.
#[cfg(unix)]
fn inodes(dir: &Path) -> Vec<(PathBuf, u64)> {
    use std::os::unix::fs::MetadataExt;
    let mut v = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(rd) = fs::read_dir(&d) else { continue };
        for e in rd.flatten() {
            let p = e.path();
            match e.metadata() {
                Ok(m) if m.is_dir() => stack.push(p),
                Ok(m) => v.push((p, m.ino())),
                Err(_) => {}
            }
        }
    }
    v
}

/// Wait for `at` while `child` runs; true if the moment came (then the caller kills), false
/// if the campaign ended first.
#[cfg(unix)]
fn wait_for(child: &mut std::process::Child, root: &Path, at: KillAt) -> bool {
    let t0 = std::time::Instant::now();
    let done = |v: &[(PathBuf, u64)]| {
        v.iter()
            .filter(|(p, _)| p.file_name().is_some_and(|n| n == "run.json"))
            .count()
    };
    let ckpts = |v: &[(PathBuf, u64)]| -> Vec<u64> {
        v.iter()
            .filter(|(p, _)| p.extension().is_some_and(|x| x == "gfck"))
            .map(|x| x.1)
            .collect()
    };
    let start = inodes(root);
    let done0 = done(&start);
    let mut seen: Vec<u64> = ckpts(&start);
    let mut writes = 0;
    loop {
        if child.try_wait().unwrap().is_some() {
            return false;
        }
        assert!(
            t0.elapsed() < std::time::Duration::from_secs(120),
            "{at:?} never came"
        );
        let now = inodes(root);
        let hit = match at {
            KillAt::RunsDone(k) => done(&now) >= done0 + k,
            KillAt::Checkpoints(m) => {
                for ino in ckpts(&now) {
                    if !seen.contains(&ino) {
                        seen.push(ino);
                        writes += 1;
                    }
                }
                writes >= m
            }
            KillAt::Writing => now
                .iter()
                .any(|(p, _)| p.to_string_lossy().ends_with(".tmp")),
        };
        if hit {
            return true;
        }
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
}

/// SIGKILL at moments chosen by what is on disk (after k more runs are written, after m
/// checkpoint writes, while a file is being written), from a seeded list, with checkpoints at
/// every synchronisation point, at ε = 0 and ε = 0.9 with a tiny hull δ = 10⁻⁸ and observers:
/// the campaign then finishes with the uninterrupted campaign's bytes, no run is left
/// incomplete, nothing temporary is left, and runs did continue from checkpoints.
#[cfg(unix)]
#[test]
fn sigkill_at_disk_chosen_moments_and_resume_give_the_uninterrupted_result() {
    use rand::{RngExt, SeedableRng};
    let tmp = tempfile::tempdir().unwrap();
    let text = toml("kill", 2000, "[0.2]", "[0.0, 0.9]", 4, 100.0)
        + "[engine]\ndelta = 1e-8\n[observe]\nobservables = [\"msd\", \"fqt\"]\nq = [2.0]\n";
    let f = write_campaign(tmp.path(), &text);
    let reference = tmp.path().join("ref");
    run_lib(&f, &reference, 2);
    let res = tmp.path().join("res");
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(16);
    let (mut landed, mut with_checkpoint) = (0, 0);
    let mut moments = Vec::new();
    let logs = tmp.path().join("logs");
    fs::create_dir(&logs).unwrap();
    for round in 0..8 {
        let at = match rng.random_range(0..3) {
            0 => KillAt::RunsDone(1),
            1 => KillAt::Checkpoints(rng.random_range(1..=20)),
            _ => KillAt::Writing,
        };
        let mut child = common::campaign_command("run", &f, &res)
            .args([
                "--jobs",
                "2",
                "--progress",
                "never",
                "--checkpoint-every",
                "0.001",
            ])
            .stdout(std::process::Stdio::null())
            .stderr(fs::File::create(logs.join(format!("round{round}.err"))).unwrap())
            .spawn()
            .unwrap();
        let hit = wait_for(&mut child, &res, at);
        if hit {
            let _ = child.kill(); // SIGKILL
            landed += 1;
            moments.push(at);
        }
        let _ = child.wait();
        if !hit {
            break;
        }
        let ck = res.join("kill/checkpoints");
        if fs::read_dir(&ck).is_ok_and(|mut d| d.next().is_some()) {
            with_checkpoint += 1;
        }
    }
    // The rounds after a kill say which runs they continued from a checkpoint.
    let resumed: usize = fs::read_dir(&logs)
        .unwrap()
        .map(|e| fs::read_to_string(e.unwrap().path()).unwrap())
        .map(|t| t.matches("continuing from the checkpoint").count())
        .sum();
    eprintln!(
        "kills: {landed} landed ({moments:?}), {with_checkpoint} left checkpoints, {resumed} runs continued from one"
    );
    assert!(
        resumed >= 3,
        "only {resumed} runs continued from a checkpoint"
    );
    assert!(
        landed >= 6,
        "only {landed} kills landed inside the campaign"
    );
    assert!(
        with_checkpoint >= 3,
        "only {with_checkpoint} kills left a checkpoint to resume from"
    );
    let st = common::campaign_command("run", &f, &res)
        .args(["--progress", "never"])
        .status()
        .unwrap();
    assert!(st.success());
    let st = common::campaign_command("tables", &f, &res)
        .status()
        .unwrap();
    assert!(st.success());
    assert_eq!(
        reduced_files(&res.join("kill")),
        reduced_files(&reference.join("kill"))
    );
    // Every per-run table equals the uninterrupted run's too.
    let c = Campaign::load(&f).unwrap();
    for t in granfluid::campaign::plan::tasks(&c) {
        let rel = t.rel_dir();
        for name in [
            "summary.parquet",
            "timeseries.parquet",
            "msd.parquet",
            "fqt.parquet",
        ] {
            assert_eq!(
                fs::read(res.join("kill/runs").join(&rel).join(name)).unwrap(),
                fs::read(reference.join("kill/runs").join(&rel).join(name)).unwrap(),
                "{rel}/{name}"
            );
        }
    }
    // Nothing temporary and no checkpoint is left.
    let left: Vec<_> = inodes(&res)
        .into_iter()
        .map(|x| x.0)
        .filter(|p| {
            let s = p.to_string_lossy();
            s.ends_with(".tmp") || s.contains(".gfck")
        })
        .collect();
    assert!(left.is_empty(), "left over: {left:?}");
}

/// Two `campaign run` on the same results folder at once (the per-run locks): both succeed,
/// every run is made exactly once, and the results equal a single process's.
#[test]
fn two_concurrent_campaign_runs_neither_corrupt_nor_duplicate() {
    let tmp = tempfile::tempdir().unwrap();
    let f = write_campaign(tmp.path(), &toml("lock", 1000, "[0.2]", "[0.9]", 8, 30.0));
    let reference = tmp.path().join("ref");
    run_lib(&f, &reference, 1);
    let res = tmp.path().join("res");
    let spawn = || {
        common::campaign_command("run", &f, &res)
            .args(["--jobs", "1", "--progress", "never"])
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap()
    };
    let (a, b) = (spawn(), spawn());
    let (a, b) = (a.wait_with_output().unwrap(), b.wait_with_output().unwrap());
    let mut ran = 0;
    for o in [&a, &b] {
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let s = String::from_utf8_lossy(&o.stdout);
        // "… K already complete, R run now, B left to another process …"
        let r: usize = s
            .split(" run now")
            .next()
            .and_then(|x| x.rsplit(' ').next())
            .and_then(|x| x.parse().ok())
            .unwrap_or_else(|| panic!("no run count in {s}"));
        ran += r;
    }
    assert_eq!(ran, 8, "runs made by the two processes together");
    let st = common::campaign_command("tables", &f, &res)
        .status()
        .unwrap();
    assert!(st.success());
    let reduce_ref = common::campaign_command("tables", &f, &reference)
        .status()
        .unwrap();
    assert!(reduce_ref.success());
    assert_eq!(
        reduced_files(&res.join("lock")),
        reduced_files(&reference.join("lock"))
    );
}

#[test]
fn extending_a_campaign_keeps_existing_runs() {
    let tmp = tempfile::tempdir().unwrap();
    let res = tmp.path().join("res");
    let f4 = write_campaign(tmp.path(), &toml("ext", 256, "[0.1]", "[0.9]", 4, 5.0));
    run_lib(&f4, &res, 2);
    let dir = res.join("ext/runs/eta0.1/eps0.9");
    let before: Vec<Vec<u8>> = (0..4)
        .map(|r| fs::read(dir.join(format!("run{r:04}/summary.parquet"))).unwrap())
        .collect();
    let mtimes: Vec<_> = (0..4)
        .map(|r| {
            fs::metadata(dir.join(format!("run{r:04}/run.json")))
                .unwrap()
                .modified()
                .unwrap()
        })
        .collect();
    let f8 = write_campaign(tmp.path(), &toml("ext", 256, "[0.1, 0.2]", "[0.9]", 8, 5.0));
    run_lib(&f8, &res, 2);
    for r in 0..4 {
        assert_eq!(
            fs::read(dir.join(format!("run{r:04}/summary.parquet"))).unwrap(),
            before[r]
        );
        assert_eq!(
            fs::metadata(dir.join(format!("run{r:04}/run.json")))
                .unwrap()
                .modified()
                .unwrap(),
            mtimes[r],
            "run {r} was redone"
        );
    }
    assert!(dir.join("run0007/run.json").exists());
    assert!(res.join("ext/runs/eta0.2/eps0.9/run0007/run.json").exists());
    // Shrinking is refused.
    let c4 = Campaign::load(&f4).unwrap();
    let e = run_all(&c4, &res, 1).unwrap_err().to_string();
    assert!(
        e.contains("different campaign") && e.contains("eta = 0.2"),
        "{e}"
    );
}

#[test]
fn unwritable_and_foreign_results_folders_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let f = write_campaign(tmp.path(), &toml("fold", 256, "[0.1]", "[0.9]", 1, 5.0));
    let c = Campaign::load(&f).unwrap();
    // A results "folder" below a regular file cannot be created (root ignores permissions).
    let file = tmp.path().join("plain");
    fs::write(&file, b"x").unwrap();
    let e = run_all(&c, &file.join("sub"), 1).unwrap_err().to_string();
    assert!(e.contains("plain"), "{e}");
    // The same name with different physics is refused, and nothing is written.
    let res = tmp.path().join("res");
    run_all(&c, &res, 1).unwrap();
    let f2 = write_campaign(tmp.path(), &toml("fold", 512, "[0.1]", "[0.9]", 1, 5.0));
    let c2 = Campaign::load(&f2).unwrap();
    let e = run_all(&c2, &res, 1).unwrap_err().to_string();
    assert!(
        e.contains("different campaign") && e.contains("n: 256"),
        "{e}"
    );
}

#[test]
fn damaged_run_files_are_redone_not_trusted() {
    let tmp = tempfile::tempdir().unwrap();
    let f = write_campaign(tmp.path(), &toml("dmg", 256, "[0.1]", "[0.9]", 3, 5.0));
    let res = tmp.path().join("res");
    run_lib(&f, &res, 2);
    let good = reduced_files(&res.join("dmg"));
    let run1 = res.join("dmg/runs/eta0.1/eps0.9/run0001");
    let pq = run1.join("summary.parquet");
    let bytes = fs::read(&pq).unwrap();
    fs::write(&pq, &bytes[..bytes.len() / 2]).unwrap(); // truncated table
    fs::write(
        res.join("dmg/runs/eta0.1/eps0.9/run0002/run.json"),
        b"{ not json",
    )
    .unwrap();
    fs::write(run1.join("summary.parquet.tmp"), b"debris").unwrap();
    let c = Campaign::load(&f).unwrap();
    let rep = run_all(&c, &res, 2).unwrap();
    assert_eq!((rep.skipped, rep.ran), (1, 2));
    reduce(&c, &res).unwrap();
    write_tables(&c, &res).unwrap();
    assert_eq!(reduced_files(&res.join("dmg")), good);
    assert!(!run1.join("summary.parquet.tmp").exists());
}

/// A full disk (a 96 KiB tmpfs) makes the run fail with a clear error and leaves no
/// complete-looking run that is not complete; after space is freed (the tmpfs grown in place)
/// the same call finishes the campaign with the bytes of a campaign that never met a full disk.
#[test]
fn full_disk_fails_cleanly_and_resumes() {
    let tmp = tempfile::tempdir().unwrap();
    let mnt = tmp.path().join("small");
    fs::create_dir(&mnt).unwrap();
    let ok = Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=96k", "tmpfs"])
        .arg(&mnt)
        .status()
        .map(|s| s.success())
        .unwrap_or(false);
    if !ok {
        eprintln!("cannot mount a tmpfs here (not root?): full-disk test skipped");
        return;
    }
    struct Unmount<'a>(&'a Path);
    impl Drop for Unmount<'_> {
        fn drop(&mut self) {
            let _ = Command::new("umount").arg(self.0).status();
        }
    }
    let _guard = Unmount(&mnt);
    let f = write_campaign(tmp.path(), &toml("full", 256, "[0.1]", "[0.9]", 40, 2.0));
    let c = Campaign::load(&f).unwrap();
    let err = run_all(&c, &mnt, 1).map(|_| ()).unwrap_err().to_string();
    assert!(
        err.contains("No space left") || err.contains("space"),
        "{err}"
    );
    // Every run folder that has a run.json is complete (its files check against it), and the
    // disk did stop the campaign before its end.
    let store = granfluid::campaign::store::Store::new(&mnt, &c);
    let tasks = granfluid::campaign::plan::tasks(&c);
    let mut complete = 0;
    for t in &tasks {
        let dir = mnt.join("full/runs").join(t.rel_dir());
        let rec = store.complete_record(t);
        if dir.join("run.json").exists() {
            assert!(
                rec.is_some(),
                "{}: run.json without its complete files",
                t.rel_dir()
            );
        }
        complete += rec.is_some() as usize;
    }
    assert!(complete < tasks.len(), "the disk never filled");
    // Free space: grow the tmpfs in place, then the same call finishes the campaign.
    let grown = Command::new("mount")
        .args(["-o", "remount,size=64m"])
        .arg(&mnt)
        .status()
        .unwrap();
    assert!(grown.success(), "remount of the tmpfs failed");
    run_all(&c, &mnt, 1).unwrap();
    let reference = tmp.path().join("ref");
    run_all(&c, &reference, 1).unwrap();
    for r in [&mnt, &reference] {
        reduce(&c, r).unwrap();
        write_tables(&c, r).unwrap();
    }
    assert_eq!(
        reduced_files(&mnt.join("full")),
        reduced_files(&reference.join("full"))
    );
}

/// The reported SEM matches the scatter of independent sub-ensembles: 32 runs split into 8
/// sub-ensembles of 4; the SEM of the full ensemble must equal std(sub-means)/√8. With 7 degrees
/// of freedom the ratio lies within [0.5, 2.2] with probability > 99 % (χ² bounds, the reported
/// SEM's own ±13 % included); a wrong √n would be off by a factor 5.7.
#[test]
fn reported_errors_agree_with_sub_ensemble_scatter() {
    let tmp = tempfile::tempdir().unwrap();
    let f = write_campaign(tmp.path(), &toml("sem", 256, "[0.2]", "[0.8]", 32, 20.0));
    let res = tmp.path().join("res");
    run_lib(&f, &res, 2);
    let c = Campaign::load(&f).unwrap();
    let store = granfluid::campaign::store::Store::new(&res, &c);
    let runs = granfluid::campaign::reduce::complete_runs(&store, &c, 0.2, 0.8).unwrap();
    let (ens, _) = granfluid_io::read_parquet(&res.join("sem/ensemble/scalars.parquet")).unwrap();
    let granfluid_io::ColumnData::Str(names) = ens.column("quantity").unwrap() else {
        panic!()
    };
    let sem_col = ens.f64_column("sem").unwrap();
    let mut ratios = Vec::new();
    for q in ["temperature", "z_pressure", "collision_rate"] {
        let x: Vec<f64> = runs
            .iter()
            .map(|(_, r)| granfluid::campaign::runner::scalar(&r.summary, q))
            .collect();
        let subs: Vec<f64> = x.chunks(4).map(|c| c.iter().sum::<f64>() / 4.0).collect();
        let (_, sub_sem) = granfluid::analysis::mean_sem(&subs);
        let reported = sem_col[names.iter().position(|n| n == q).unwrap()];
        ratios.push(reported / sub_sem);
        eprintln!("{q}: reported SEM {reported:.3e}, sub-ensemble SEM {sub_sem:.3e}");
    }
    for r in ratios {
        assert!(r > 0.5 && r < 2.2, "ratio {r}");
    }
}

/// The per-run and ensemble tables read as one dataset with three external readers (pyarrow,
/// polars, DuckDB): the README's snippets give typed columns, all three agree on every per-run
/// table, no float is NaN. `.ci/run` installs the readers from PyPI and sets
/// GRANFLUID_REQUIRE_PYARROW=1, so there the test cannot be skipped.
#[test]
fn dataset_reads_with_pyarrow_polars_and_duckdb() {
    let have = Command::new("python3")
        .args(["-c", "import pyarrow.dataset, polars, duckdb"])
        .status()
        .map(|s| s.success())
        .unwrap_or(false);
    if !have {
        assert!(
            std::env::var("GRANFLUID_REQUIRE_PYARROW").is_err(),
            "pyarrow is required here but missing"
        );
        eprintln!("pyarrow, polars or duckdb not installed: dataset test skipped");
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let observe = "[observe]\nobservables = [\"msd\", \"fs\", \"fqt\", \"sq\", \"sqw\"]\nq = [1.0, 2.0]\nsample_dt = 0.1\nmax_lag = 1.0\n";
    // Two η and two ε: the reader checks per state point (η, ε).
    let text = toml("pa", 256, "[0.1, 0.2]", "[0.8, 0.9]", 3, 5.0) + observe;
    let f = write_campaign(tmp.path(), &text);
    let res = tmp.path().join("res");
    run_lib(&f, &res, 2);
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/read_dataset.py");
    let out = Command::new("python3")
        .arg(script)
        .arg(res.join("pa"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        String::from_utf8_lossy(&out.stdout).contains("rows 12 tables 7 ensemble correlators 5")
    );
}

/// Runs whose summary has non-finite values (calibration leaves no relaxation temperature; a
/// production shorter than sync_dt has no a2) are recorded complete and not redone.
#[test]
fn runs_with_nan_scalars_are_complete() {
    let tmp = tempfile::tempdir().unwrap();
    let text = toml("nan", 256, "[0.2]", "[0.8]", 2, 0.5)
        .replace("t_run = 0.5", "t_run = 0.5\ncalibrate = true");
    let f = write_campaign(tmp.path(), &text);
    let c = Campaign::load(&f).unwrap();
    let res = tmp.path().join("res");
    let r1 = run_all(&c, &res, 2).unwrap();
    assert_eq!(r1.ran, 2);
    let r2 = run_all(&c, &res, 2).unwrap();
    assert_eq!((r2.skipped, r2.ran), (2, 0));
    let rep = reduce(&c, &res).unwrap();
    assert_eq!(rep.points, vec![(0.2, 0.8, 2)]);
}

/// Runs made under other physics settings are not taken for complete, even if the folder's
/// campaign.json was removed by hand to force the new settings in.
#[test]
fn runs_of_other_settings_are_redone() {
    let tmp = tempfile::tempdir().unwrap();
    let res = tmp.path().join("res");
    let f1 = write_campaign(tmp.path(), &toml("other", 256, "[0.1]", "[0.9]", 2, 5.0));
    let c1 = Campaign::load(&f1).unwrap();
    run_all(&c1, &res, 2).unwrap();
    fs::remove_file(res.join("other/campaign.json")).unwrap();
    let f2 = write_campaign(tmp.path(), &toml("other", 256, "[0.1]", "[0.9]", 2, 6.0));
    let c2 = Campaign::load(&f2).unwrap();
    let r = run_all(&c2, &res, 2).unwrap();
    assert_eq!((r.skipped, r.ran), (0, 2));
}

#[test]
fn point_tables_set_phases_and_runs_per_state_point() {
    let base = toml("pts", 256, "[0.1, 0.2]", "[0.8, 1.0]", 2, 5.0);
    let text = format!(
        "{base}\n[[point]]\neta = 0.2\nt_run = 3.0\n[[point]]\neps = 1.0\nt_relax = 0.0\n\
         [[point]]\neta = 0.1\neps = 0.8\nruns = 3\n"
    );
    let c = Campaign::from_toml(&text, "c.toml").unwrap();
    assert_eq!(c.phases_at(0.1, 0.8).t_run, 5.0);
    assert_eq!(c.phases_at(0.2, 0.8).t_run, 3.0);
    assert_eq!(c.phases_at(0.2, 1.0).t_relax, 0.0);
    assert_eq!(c.phases_at(0.2, 1.0).t_run, 3.0);
    assert_eq!(c.phases_at(0.1, 0.8).t_relax, 5.0);
    assert_eq!((c.runs_at(0.1, 0.8), c.runs_at(0.1, 1.0)), (3, 2));
    assert_eq!(c.total_runs(), 9);
    // The runs carry their own phases; resuming accepts them, another t_run does not.
    let tmp = tempfile::tempdir().unwrap();
    let res = tmp.path().join("res");
    let r = run_all(&c, &res, 2).unwrap();
    assert_eq!(r.ran, 9);
    let r = run_all(&c, &res, 2).unwrap();
    assert_eq!((r.skipped, r.ran), (9, 0));
    // Bad [[point]] tables: tests/bad-input/point.toml.
}

/// A results folder in the hive-style layout of granfluid ≤ 0.1 (`eta=0.1/eps=0.9/run=0000`) is
/// renamed to today's layout by the next `campaign run` and resumes: no complete run is redone
/// and the files are unchanged.
#[test]
fn old_hive_layout_is_migrated_and_resumes() {
    let tmp = tempfile::tempdir().unwrap();
    let f = write_campaign(tmp.path(), &toml("mig", 256, "[0.1, 0.2]", "[0.9]", 2, 2.0));
    let c = Campaign::load(&f).unwrap();
    let res = tmp.path().join("res");
    run_all(&c, &res, 2).unwrap();
    let runs = res.join("mig/runs");
    let before = fs::read(runs.join("eta0.2/eps0.9/run0001/summary.parquet")).unwrap();
    // Back to the old names, level by level (leaves first).
    for (eta, eps) in [("0.1", "0.9"), ("0.2", "0.9")] {
        let point = runs.join(format!("eta{eta}/eps{eps}"));
        for r in 0..2 {
            fs::rename(
                point.join(format!("run{r:04}")),
                point.join(format!("run={r:04}")),
            )
            .unwrap();
        }
        fs::rename(&point, runs.join(format!("eta{eta}/eps={eps}"))).unwrap();
        fs::rename(
            runs.join(format!("eta{eta}")),
            runs.join(format!("eta={eta}")),
        )
        .unwrap();
    }
    assert!(runs.join("eta=0.2/eps=0.9/run=0001/run.json").exists());
    let report = run_all(&c, &res, 2).unwrap();
    assert_eq!((report.total, report.skipped), (4, 4), "{report:?}");
    assert!(!runs.join("eta=0.2").exists());
    assert_eq!(
        fs::read(runs.join("eta0.2/eps0.9/run0001/summary.parquet")).unwrap(),
        before
    );
}
