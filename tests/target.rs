//! Accuracy-target campaigns (issue 17): a point runs in batches and stops at the first batch
//! whose jackknife errors meet the targets; the runs that exist and the bytes they hold depend
//! only on the campaign and the data (worker count, kills, CPU limits); limits stop the
//! campaign and say so; bad target tables are refused with the key, value and allowed range.

use granfluid::campaign::reduce::reduce;
use granfluid::campaign::target::{PointOutcome, describe, evaluate};
use granfluid::campaign::{Campaign, NoProgress, RunControl, Task, run_campaign};
use std::fs;
use std::path::{Path, PathBuf};

mod common;

/// A small campaign: N = 256 at η = 0.2, ε = 0.9, 40 time units of production, the MSD, and
/// a `[target]` table with `target` as its body.
fn campaign(target: &str) -> String {
    format!(
        r#"
name = "tg"
seed = 5
n = 256
eta = [0.2]
eps = [0.9]
runs = 4
[phases]
t_eq = 10.0
t_relax = 10.0
t_run = 40.0
[observe]
observables = ["msd"]
[target]
{target}
"#
    )
}

fn write(dir: &Path, text: &str) -> PathBuf {
    let p = dir.join(format!(
        "c{:016x}.toml",
        granfluid::campaign::store::fnv64(text.as_bytes())
    ));
    fs::write(&p, text).unwrap();
    p
}

/// Every file under `root/runs` and `root/ensemble` (relative path, bytes), sorted.
fn files(root: &Path) -> Vec<(String, Vec<u8>)> {
    fn walk(base: &Path, d: &Path, out: &mut Vec<(String, Vec<u8>)>) {
        for e in fs::read_dir(d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(base, &p, out);
            } else if p.extension().is_some_and(|x| x == "parquet") {
                let rel = p.strip_prefix(base).unwrap().to_string_lossy().to_string();
                out.push((rel, fs::read(&p).unwrap()));
            }
        }
    }
    let mut v = Vec::new();
    for sub in ["runs", "ensemble"] {
        if root.join(sub).exists() {
            walk(root, &root.join(sub), &mut v);
        }
    }
    v.sort_by(|a, b| a.0.cmp(&b.0));
    v
}

fn run(c: &Campaign, results: &Path, jobs: usize) -> granfluid::campaign::RunReport {
    let rep = run_campaign(c, results, jobs, None, &NoProgress, &RunControl::default()).unwrap();
    reduce(c, results).unwrap();
    rep
}

/// Run indices on disk (complete or not) at the point.
fn runs_on_disk(root: &Path) -> Vec<u32> {
    let d = root.join("runs/eta0.2/eps0.9");
    let mut v: Vec<u32> = fs::read_dir(&d)
        .map(|r| {
            r.map(|e| {
                e.unwrap().file_name().to_string_lossy()[3..]
                    .parse()
                    .unwrap()
            })
            .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

const D_TARGET: &str = "D = \"0.8%\"\nmax_runs = 24\n";

/// The campaign stops at the first batch whose jackknife error of D meets 0.8 %: the batch
/// before it did not, no run beyond it exists, and the ensemble is made of exactly its runs.
/// With one worker instead of two it makes the same runs with the same bytes.
#[test]
fn stops_at_the_first_batch_that_meets_the_target_for_any_worker_count() {
    let tmp = tempfile::tempdir().unwrap();
    let f = write(tmp.path(), &campaign(D_TARGET));
    let c = Campaign::load(&f).unwrap();
    let a = tmp.path().join("a");
    let rep = run(&c, &a, 2);
    let p = &rep.targets[0];
    let PointOutcome::Met { n_runs } = p.outcome else {
        panic!("not met: {:?}", describe(p));
    };
    let batch = p.targets.batch;
    assert_eq!(batch, 4);
    // A target met by the first batch would not test the batching: the settings are chosen
    // so that it takes several (seed 5: 24 runs).
    assert!(n_runs > batch, "met by the first batch: {:?}", describe(p));
    // Every batch before the last was evaluated and missed the target; the last met it.
    assert_eq!(p.evals.len() as u32, n_runs / batch);
    for (k, ev) in p.evals.iter().enumerate() {
        assert_eq!(ev.n_runs, (k as u32 + 1) * batch);
        assert_eq!(ev.met(), k + 1 == p.evals.len(), "batch {k}: {ev:?}");
    }
    // Recomputed independently of the runner: the jackknife error of the runs that count
    // meets 0.8 % of D, that of one batch less does not.
    let store = granfluid::campaign::store::Store::new(&a, &c);
    let recs = |n: u32| -> Vec<_> {
        (0..n)
            .map(|r| {
                let t = Task::new(c.seed, 0.2, 0.9, r);
                (t, store.complete_record(&t).unwrap())
            })
            .collect()
    };
    let last = evaluate(&store, 0.2, 0.9, &p.targets, &recs(n_runs)).unwrap();
    let before = evaluate(&store, 0.2, 0.9, &p.targets, &recs(n_runs - batch)).unwrap();
    let (e1, e0) = (&last.checks[0], &before.checks[0]);
    assert!(e1.error <= 0.008 * e1.value.abs(), "{e1:?}");
    assert!(e0.error > 0.008 * e0.value.abs(), "{e0:?}");
    assert_eq!(runs_on_disk(&a.join("tg")), (0..n_runs).collect::<Vec<_>>());
    // The ensemble is made of exactly the runs that count.
    let (ens, _) = granfluid_io::read_parquet(&a.join("tg/ensemble/msd.parquet")).unwrap();
    assert!(
        ens.u64_column("n_runs")
            .unwrap()
            .iter()
            .all(|&n| n == n_runs as u64)
    );
    // One worker: the same runs, the same bytes.
    let b = tmp.path().join("b");
    let rep_b = run(&c, &b, 1);
    assert_eq!(rep_b.targets[0].outcome, p.outcome);
    assert!(files(&a.join("tg")) == files(&b.join("tg")), "bytes differ");
    // A second `campaign run` finds the point finished and makes nothing.
    let again = run(&c, &a, 2);
    assert_eq!((again.ran, again.skipped), (0, n_runs as usize));
}

/// SIGKILL in the middle of batches (after 2, 5, 9 and 13 more runs are on disk), then
/// `campaign run` to the end: the same runs and bytes as the uninterrupted campaign.
#[cfg(unix)]
#[test]
fn killed_target_campaign_resumes_to_the_same_runs_and_bytes() {
    let tmp = tempfile::tempdir().unwrap();
    let f = write(tmp.path(), &campaign(D_TARGET));
    let c = Campaign::load(&f).unwrap();
    let reference = tmp.path().join("ref");
    let PointOutcome::Met { n_runs } = run(&c, &reference, 2).targets[0].outcome else {
        panic!("the reference campaign missed its target");
    };
    assert!(
        n_runs > 13,
        "the kills below need more than 13 runs, not {n_runs}"
    );
    let res = tmp.path().join("res");
    let count = |root: &Path| {
        fs::read_dir(root.join("tg/runs/eta0.2/eps0.9"))
            .map(|d| {
                d.filter(|e| e.as_ref().unwrap().path().join("run.json").exists())
                    .count()
            })
            .unwrap_or(0)
    };
    let mut landed = 0;
    for at in [2, 5, 9, 13] {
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
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        loop {
            if count(&res) >= at {
                let _ = child.kill();
                landed += 1;
                break;
            }
            if child.try_wait().unwrap().is_some() {
                break;
            }
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
        let _ = child.wait();
    }
    assert!(
        landed >= 3,
        "only {landed} kills landed inside the campaign"
    );
    let st = common::campaign_command("run", &f, &res)
        .args(["--jobs", "2", "--progress", "never"])
        .output()
        .unwrap();
    assert!(st.status.success(), "{st:?}");
    let out = String::from_utf8_lossy(&st.stdout);
    assert!(
        out.contains(&format!("targets met with {n_runs} runs")),
        "{out}"
    );
    reduce(&c, &res).unwrap();
    assert_eq!(
        runs_on_disk(&res.join("tg")),
        runs_on_disk(&reference.join("tg"))
    );
    assert!(
        files(&res.join("tg")) == files(&reference.join("tg")),
        "bytes differ"
    );
}

/// A target that `max_runs` runs cannot reach stops the point at `max_runs`, and the report
/// says so with the runs the measured exponent predicts.
#[test]
fn an_unreachable_target_stops_at_max_runs_and_says_so() {
    let tmp = tempfile::tempdir().unwrap();
    let f = write(
        tmp.path(),
        &campaign("D = \"0.01%\"\nbatch = 3\nmax_runs = 8\n"),
    );
    let c = Campaign::load(&f).unwrap();
    let rep = run(&c, tmp.path(), 2);
    let p = &rep.targets[0];
    assert_eq!(p.outcome, PointOutcome::MaxRuns { n_runs: 8 });
    // Batches end at 3, 6 and max_runs = 8.
    let ends: Vec<u32> = p.evals.iter().map(|e| e.n_runs).collect();
    assert_eq!(ends, vec![3, 6, 8]);
    let text = describe(p).join("\n");
    assert!(
        text.contains("not met") && text.contains("more than max_runs = 8"),
        "{text}"
    );
    assert_eq!(
        runs_on_disk(&tmp.path().join("tg")),
        (0..8).collect::<Vec<_>>()
    );
}

/// `max_cpu_hours` stops the campaign (runs in progress checkpoint) and says so; a later
/// `campaign run` with a larger limit continues to the result of a campaign never limited.
#[test]
fn a_cpu_limit_stops_and_a_larger_limit_continues_to_the_same_result() {
    let tmp = tempfile::tempdir().unwrap();
    let free = Campaign::load(&write(tmp.path(), &campaign(D_TARGET))).unwrap();
    let reference = tmp.path().join("ref");
    let met = run(&free, &reference, 2).targets[0].outcome;
    let PointOutcome::Met { n_runs } = met else {
        panic!("the reference campaign missed its target");
    };
    // 0.2 CPU s: a few of the reference's runs (≈ 0.1 s each).
    let tight = Campaign::load(&write(
        tmp.path(),
        &campaign(&format!("{D_TARGET}max_cpu_hours = {}\n", 0.2 / 3600.0)),
    ))
    .unwrap();
    let res = tmp.path().join("res");
    let rep = run_campaign(&tight, &res, 2, None, &NoProgress, &RunControl::default()).unwrap();
    assert!(
        rep.limited
            .iter()
            .any(|l| l.contains("stopped by max_cpu_hours")),
        "{rep:?}"
    );
    assert!(!rep.targets[0].finished(), "{rep:?}");
    assert!(runs_on_disk(&res.join("tg")).len() < n_runs as usize);
    // The same limit again: it is spent, nothing more runs.
    let again = run_campaign(&tight, &res, 2, None, &NoProgress, &RunControl::default()).unwrap();
    assert_eq!(again.ran, 0, "{again:?}");
    assert!(!again.limited.is_empty());
    let larger = Campaign::load(&write(
        tmp.path(),
        &campaign(&format!("{D_TARGET}max_cpu_hours = 10\n")),
    ))
    .unwrap();
    let rep = run(&larger, &res, 1);
    assert!(rep.limited.is_empty());
    assert_eq!(rep.targets[0].outcome, met);
    assert!(
        files(&res.join("tg")) == files(&reference.join("tg")),
        "bytes differ"
    );
}

/// Bad target tables: each error names the key, the value and what is allowed.
#[test]
fn bad_targets_are_refused_with_key_value_and_range() {
    let cases = [
        ("D = -0.1", "target.D", "an absolute error A > 0"),
        ("D = \"x%\"", "target.D", "a relative one"),
        ("tau = 0.1", "target.tau", "needs the observable \"fs\""),
        (
            "D = { q = 1.0, rel = 0.1 }",
            "target.D",
            "an absolute error",
        ),
        ("foo = 1", "target.foo", "a key of [target]"),
        ("D = 0.1\nbatch = 1", "target.batch", "2 ≤ batch"),
        (
            "D = 0.1\nbatch = 10\nmax_runs = 5",
            "target.max_runs",
            "max_runs ≥ batch = 10",
        ),
        (
            "D = 0.1\nmax_cpu_hours = 0",
            "target.max_cpu_hours",
            "hours > 0",
        ),
    ];
    for (body, key, range) in cases {
        let e = Campaign::from_toml(&campaign(body), "t.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains(key) && e.contains(range), "{body}: {e}");
    }
    // Limits as the tables that apply to a point combine them: never silently raised or
    // ignored (the campaign has runs = 4 at its one point, eta = 0.2, eps = 0.9).
    let point = |top: &str, pt: &str| campaign(top) + &format!("[[point]]\neta = 0.2\n{pt}\n");
    let combined = [
        (
            campaign("D = 0.1\nmax_runs = 3"),
            "target.max_runs = 3",
            "max_runs ≥ batch = 4 (the point's runs) at eta = 0.2, eps = 0.9",
        ),
        (
            point("D = 0.1\nmax_runs = 5", "target = { batch = 6 }"),
            "target.max_runs = 5",
            "max_runs ≥ batch = 6 (point[0].target.batch)",
        ),
        (
            campaign("batch = 4"),
            "target.batch = 4",
            "none applies at eta = 0.2, eps = 0.9: name a derived quantity in [target]",
        ),
        (
            point("max_cpu_hours = 1", "target = { max_cpu_hours = 0.5 }"),
            "point[0].target.max_cpu_hours = 0.5",
            "none applies",
        ),
    ];
    for (text, key, range) in &combined {
        let e = Campaign::from_toml(text, "t.toml").unwrap_err().to_string();
        assert!(e.contains(key) && e.contains(range), "{text}: {e}");
    }
    // The same limits where they do apply are accepted.
    assert!(Campaign::from_toml(&campaign("D = 0.1\nmax_runs = 4"), "t.toml").is_ok());
    assert!(Campaign::from_toml(&campaign("max_cpu_hours = 1"), "t.toml").is_ok());
    let ok = point(
        "max_cpu_hours = 1",
        "target = { D = 0.1, max_cpu_hours = 0.5 }",
    );
    assert!(Campaign::from_toml(&ok, "t.toml").is_ok());
    // A per-q quantity needs q, one of [observe] q.
    let with_fs = campaign("tau = { q = 2.0, rel = 0.1 }").replace(
        "observables = [\"msd\"]",
        "observables = [\"msd\", \"fs\"]\nq = [1.0]",
    );
    let e = Campaign::from_toml(&with_fs, "t.toml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("target.tau") && e.contains("q = [1.0]"), "{e}");
    assert!(Campaign::from_toml(&with_fs.replace("q = 2.0", "q = 1.0"), "t.toml").is_ok());
    // Targets in a [[point]] table, and changing a target never refuses a results folder.
    let pt = campaign("D = 0.1") + "[[point]]\neta = 0.2\ntarget = { D = \"1%\", batch = 6 }\n";
    let c = Campaign::from_toml(&pt, "t.toml").unwrap();
    let t = c.targets_at(0.2, 0.9).unwrap();
    assert_eq!((t.batch, t.max_runs), (6, 60));
    assert_eq!(
        t.errors[0].tolerance,
        granfluid::campaign::target::Tolerance::Rel(0.01)
    );
    let looser = pt
        .replace("D = 0.1", "D = 0.5\nmax_runs = 100")
        .replace("\"1%\"", "\"2%\"");
    let other = Campaign::from_toml(&looser, "t.toml").unwrap();
    assert_ne!(c.targets_at(0.2, 0.9), other.targets_at(0.2, 0.9));
    assert!(c.extends(&other).is_ok() && other.extends(&c).is_ok());
}

/// `campaign plan` makes P runs at t_run (the campaign's own, reused by `campaign run`) and P
/// at t_run/2 under `pilot/`, and predicts the target's runs from them; CPU limits are not
/// part of the reduced files' provenance.
#[test]
fn plan_runs_its_pilot_and_the_campaign_reuses_it() {
    let tmp = tempfile::tempdir().unwrap();
    let c = Campaign::load(&write(tmp.path(), &campaign(D_TARGET))).unwrap();
    let plans = granfluid::campaign::pilot::plan(&c, tmp.path(), Some(4), 2, &NoProgress).unwrap();
    assert_eq!((plans.len(), plans[0].pilot_runs), (1, 4));
    assert_eq!(runs_on_disk(&tmp.path().join("tg")), vec![0, 1, 2, 3]);
    assert_eq!(
        runs_on_disk(&tmp.path().join("tg/pilot/tg")),
        vec![0, 1, 2, 3]
    );
    let t = &plans[0].targets[0];
    assert_eq!(t.target, "D");
    // 4 runs give an error above 0.8 %: the plan predicts more runs, in whole batches.
    assert!(
        t.error > t.allowed && t.runs >= 8.0 && t.runs % 4.0 == 0.0,
        "{t:?}"
    );
    let md = granfluid::campaign::pilot::plan_md(&c, &plans);
    assert!(md.contains("| 0.2 | 0.9 | D to 0.8% |"), "{md}");
    let rep = run(&c, tmp.path(), 2);
    assert_eq!(rep.skipped, 4, "{rep:?}");
    let limited = Campaign::from_toml(&campaign("max_cpu_hours = 1"), "t.toml").unwrap();
    let free = Campaign::from_toml(&campaign(""), "t.toml").unwrap();
    assert_eq!(limited.provenance(), free.provenance());
}
