//! `campaign plan`: the cost of each accuracy target predicted from a short pilot, before the
//! campaign runs ([`super::target`]).
//!
//! The pilot, per state point with targets:
//! - **P runs at the campaign's production length**: the campaign's own runs 0 … P − 1 (they
//!   are the start of its first batch, so `campaign run` reuses them: the pilot costs nothing
//!   extra there);
//! - **P runs at half the production length**, in `RESULTS/NAME/pilot/` (the same seeds; only
//!   the production is shorter).
//!
//! From them, for every target:
//! - the exponent a of err ∝ runs^a, from the jackknife errors of subsets of the P runs
//!   (m = ⌈P/2⌉ … P runs, the first m of [`ORDERINGS`] fixed permutations): the slope of the
//!   rms error over the orderings against m, ± the standard error of the mean of the
//!   per-ordering slopes (a lower bound: the orderings share runs);
//! - the exponent b of err ∝ t_run^b, from the errors at t_run and t_run/2:
//!   b = log₂(err(t_run)/err(t_run/2)), ± 1/(√(P − 1) ln 2) (the relative error of an error
//!   estimated from P runs is ≈ 1/√(2(P − 1)), and the two are combined in quadrature);
//! - the CPU seconds per run at both lengths (linear in t_run between and beyond them).
//!
//! The plan then gives the runs the target needs at the campaign's t_run,
//! n = P (allowed/err)^(1/a), rounded up to whole batches, their CPU hours, and the cheapest
//! production length of [`T_RUN_FACTORS`] × t_run under err ∝ runs^a t_run^b. A target whose
//! error stalls (a > [`super::target::STALL_EXPONENT`]) is reported as unreachable by more
//! runs; one that needs more than `max_runs` or `max_cpu_hours` says so. An exponent the pilot
//! does not resolve (sd > [`RESOLVED_SIGMA`]) is replaced by −½ in the prediction, and the
//! verdict says so: a few runs rarely resolve it, and the batches of `campaign run` measure it
//! again as they go ([`super::target`]). Lengths other than
//! t_run/2 and t_run are extrapolations of the two measured ones and are marked as such.

use super::error::CampaignError;
use super::plan::{Task, mix};
use super::runner::{Progress, RunControl, run_campaign};
use super::spec::Campaign;
use super::store::{RunRecord, Store};
use super::target::{Exponent, PointTargets, STALL_EXPONENT, evaluate, fit_exponent, runs_needed};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// Fixed orderings of the pilot runs for the subset errors (the first is the run order).
pub const ORDERINGS: usize = 12;

/// The production lengths the plan compares, as multiples of the campaign's t_run.
pub const T_RUN_FACTORS: [f64; 5] = [0.5, 1.0, 2.0, 4.0, 8.0];

/// The largest standard deviation of a pilot exponent that counts as measured; a less
/// certain one is replaced by the central-limit −½ in the prediction (and the plan says so).
pub const RESOLVED_SIGMA: f64 = 0.25;

/// Fewest pilot runs (subsets of ⌈P/2⌉ … P runs need at least three sizes).
pub const MIN_PILOT_RUNS: u32 = 4;

/// Default pilot runs: the first batch, at most this many.
pub const DEFAULT_PILOT_RUNS: u32 = 8;

/// The plan for one target.
#[derive(Debug, Clone, Serialize)]
pub struct TargetPlan {
    /// `D`, `D_T(q=0.3)`.
    pub target: String,
    /// The tolerance as written.
    pub tolerance: String,
    /// Pilot value and its jackknife error at t_run with P runs.
    pub value: f64,
    /// Jackknife error of the pilot at t_run.
    pub error: f64,
    /// Allowed absolute error (at the pilot's value for a relative tolerance).
    pub allowed: f64,
    /// Jackknife error of the pilot at t_run/2.
    pub error_half: f64,
    /// err ∝ runs^a.
    pub a_runs: Exponent,
    /// err ∝ t_run^b.
    pub b_t_run: Exponent,
    /// Runs needed at the campaign's t_run (whole batches; NaN if unreachable).
    pub runs: f64,
    /// CPU hours of those runs.
    pub cpu_hours: f64,
    /// The cheapest production length of [`T_RUN_FACTORS`] × t_run.
    pub best_t_run: f64,
    /// Runs needed there.
    pub best_runs: f64,
    /// CPU hours there.
    pub best_cpu_hours: f64,
    /// reachable, unreachable (stalls), beyond max_runs, beyond max_cpu_hours.
    pub verdict: String,
}

/// The plan of one state point.
#[derive(Debug, Clone, Serialize)]
pub struct PointPlan {
    /// Volume fraction.
    pub eta: f64,
    /// Restitution.
    pub eps: f64,
    /// Pilot runs at each of the two lengths.
    pub pilot_runs: u32,
    /// The campaign's production length.
    pub t_run: f64,
    /// Mean CPU seconds per run at t_run and at t_run/2.
    pub cpu_per_run_s: (f64, f64),
    /// CPU seconds the pilot used (both lengths).
    pub pilot_cpu_s: f64,
    /// Runs per batch and the limit.
    pub batch: u32,
    /// max_runs.
    pub max_runs: u32,
    /// One plan per target.
    pub targets: Vec<TargetPlan>,
    /// Runs the point is predicted to take (the largest of its targets'; NaN if one is
    /// unreachable) and their CPU hours.
    pub runs: f64,
    /// CPU hours of `runs`.
    pub cpu_hours: f64,
}

/// The pilot campaign at half the production length: the targeted points only, P runs each,
/// no targets.
fn half_length(c: &Campaign, pilot_runs: u32) -> Campaign {
    let mut h = c.clone();
    h.target = None;
    h.phases.t_run = c.phases.t_run / 2.0;
    h.runs = pilot_runs;
    for p in &mut h.points {
        p.target = None;
        p.t_run = p.t_run.map(|t| t / 2.0);
        p.runs = None;
    }
    for &eta in &c.eta {
        for &eps in &c.eps {
            if c.targets_at(eta, eps).is_none() {
                h.points.push(super::spec::PointOverride {
                    eta: Some(eta),
                    eps: Some(eps),
                    runs: Some(0),
                    t_eq: None,
                    t_relax: None,
                    t_run: None,
                    target: None,
                });
            }
        }
    }
    h
}

/// The folder of the half-length pilot: `RESULTS/NAME/pilot`.
pub fn pilot_results(c: &Campaign, results: &Path) -> PathBuf {
    results.join(&c.name).join("pilot")
}

fn records(store: &Store, c: &Campaign, eta: f64, eps: f64, n: u32) -> Vec<(Task, RunRecord)> {
    (0..n)
        .filter_map(|r| {
            let t = Task::new(c.seed, eta, eps, r);
            store.complete_record(&t).map(|rec| (t, rec))
        })
        .collect()
}

/// A fixed permutation of 0..n (Fisher–Yates with SplitMix64 from `seed`).
fn permutation(n: usize, seed: u64) -> Vec<usize> {
    let mut v: Vec<usize> = (0..n).collect();
    let mut z = seed;
    for i in (1..n).rev() {
        z = mix(z);
        let j = (z % (i as u64 + 1)) as usize;
        v.swap(i, j);
    }
    v
}

/// Run the pilot (what is missing of it) and predict the cost of every target.
pub fn plan(
    c: &Campaign,
    results: &Path,
    pilot_runs: Option<u32>,
    jobs: usize,
    progress: &dyn Progress,
) -> Result<Vec<PointPlan>, CampaignError> {
    let targeted: Vec<(f64, f64, PointTargets)> = c
        .eta
        .iter()
        .flat_map(|&e| c.eps.iter().map(move |&p| (e, p)))
        .filter_map(|(e, p)| c.targets_at(e, p).map(|t| (e, p, t)))
        .collect();
    if targeted.is_empty() {
        return Err(CampaignError::Option {
            name: "campaign file".into(),
            value: c.name.clone(),
            range: "a campaign with a [target] table (campaign plan predicts the cost of targets)"
                .into(),
        });
    }
    let p_runs = |t: &PointTargets| {
        pilot_runs
            .unwrap_or(t.batch.min(DEFAULT_PILOT_RUNS))
            .max(MIN_PILOT_RUNS)
            .min(t.max_runs)
    };
    let p_max = targeted
        .iter()
        .map(|(_, _, t)| p_runs(t))
        .max()
        .unwrap_or(0);
    if let Some(p) = pilot_runs
        && p < MIN_PILOT_RUNS
    {
        return Err(CampaignError::Option {
            name: "--pilot-runs".into(),
            value: p.to_string(),
            range: format!("pilot runs ≥ {MIN_PILOT_RUNS}"),
        });
    }
    // The full-length pilot is the campaign's own first runs, at the targeted points only.
    let control = RunControl {
        pilot: Some(
            targeted
                .iter()
                .map(|(e, p, t)| (*e, *p, p_runs(t)))
                .collect(),
        ),
        ..Default::default()
    };
    run_campaign(c, results, jobs, None, progress, &control)?;
    let half = half_length(c, p_max);
    let half_root = pilot_results(c, results);
    run_campaign(
        &half,
        &half_root,
        jobs,
        None,
        progress,
        &RunControl::default(),
    )?;
    let store = Store::new(results, c);
    let half_store = Store::new(&half_root, &half);
    let mut out = Vec::new();
    for (eta, eps, t) in targeted {
        let p = p_runs(&t);
        let full = records(&store, c, eta, eps, p);
        let short = records(&half_store, &half, eta, eps, p);
        let cpu = |r: &[(Task, RunRecord)]| {
            r.iter().map(|(_, x)| x.summary.wall_total_s).sum::<f64>() / r.len().max(1) as f64
        };
        if full.len() < p as usize || short.len() < p as usize {
            return Err(CampaignError::Option {
                name: "pilot".into(),
                value: format!(
                    "eta = {eta}, eps = {eps}: {} of {p} runs at t_run and {} of {p} at t_run/2 complete",
                    full.len(),
                    short.len()
                ),
                range: "every pilot run complete (runs left to another process, or stopped by a signal or a CPU limit: run campaign plan again)".into(),
            });
        }
        let (cpu_full, cpu_half) = (cpu(&full), cpu(&short));
        let t_run = c.phases_at(eta, eps).t_run;
        // CPU per run at production length t: linear through the two pilots.
        let cost = |tr: f64| cpu_half + (cpu_full - cpu_half) * (tr - t_run / 2.0) / (t_run / 2.0);
        let ev_full = evaluate(&store, eta, eps, &t, &full)?;
        let ev_half = evaluate(&half_store, eta, eps, &t, &short)?;
        // Subset errors for the exponent in runs: per size, the rms over the orderings.
        let sizes: Vec<usize> = ((p as usize).div_ceil(2)..=p as usize).collect();
        let nk = t.errors.len();
        let mut sq: Vec<Vec<f64>> = vec![vec![0.0; sizes.len()]; nk];
        let mut per_order: Vec<Vec<f64>> = vec![Vec::new(); nk];
        let n: Vec<f64> = sizes.iter().map(|&m| m as f64).collect();
        for o in 0..ORDERINGS {
            let perm = if o == 0 {
                (0..p as usize).collect()
            } else {
                permutation(p as usize, mix(c.seed ^ mix(o as u64)))
            };
            let mut errs: Vec<Vec<f64>> = vec![Vec::new(); nk];
            for (j, &m) in sizes.iter().enumerate() {
                let ev = if m == p as usize {
                    ev_full.clone()
                } else {
                    let mut idx: Vec<usize> = perm[..m].to_vec();
                    idx.sort_unstable();
                    let sub: Vec<(Task, RunRecord)> =
                        idx.iter().map(|&i| full[i].clone()).collect();
                    evaluate(&store, eta, eps, &t, &sub)?
                };
                for (k, ch) in ev.checks.iter().enumerate() {
                    errs[k].push(ch.error);
                    sq[k][j] += ch.error * ch.error / ORDERINGS as f64;
                }
            }
            for (k, e) in errs.iter().enumerate() {
                if let Some(x) = fit_exponent(&n, e) {
                    per_order[k].push(x.a);
                }
            }
        }
        let budget = t.max_cpu_hours.or(c.max_cpu_hours());
        let mut targets = Vec::new();
        for (k, ch) in ev_full.checks.iter().enumerate() {
            // The slope of the rms errors, ± the standard error of the mean of the
            // per-ordering slopes (the orderings share runs: a lower bound).
            let slopes = &per_order[k];
            let rms: Vec<f64> = sq[k].iter().map(|v| v.sqrt()).collect();
            let a_runs = match fit_exponent(&n, &rms) {
                Some(x) if slopes.len() >= 2 => {
                    let m = slopes.iter().sum::<f64>() / slopes.len() as f64;
                    let var = slopes.iter().map(|x| (x - m).powi(2)).sum::<f64>()
                        / (slopes.len() as f64 - 1.0);
                    Exponent {
                        a: x.a,
                        sigma: (var / slopes.len() as f64).sqrt(),
                        points: sizes.len(),
                    }
                }
                _ => Exponent {
                    a: f64::NAN,
                    sigma: f64::NAN,
                    points: 0,
                },
            };
            let e_half = ev_half.checks[k].error;
            let b_t_run = Exponent {
                a: (ch.error / e_half).log2(),
                sigma: 1.0 / (((p as f64) - 1.0).sqrt() * std::f64::consts::LN_2),
                points: 2,
            };
            // An exponent the pilot does not resolve is replaced by the central-limit −½,
            // and the plan says so.
            let resolved = |x: &Exponent| x.a.is_finite() && x.sigma <= RESOLVED_SIGMA;
            let a_used = if resolved(&a_runs) { a_runs.a } else { -0.5 };
            let b_used = if resolved(&b_t_run) { b_t_run.a } else { -0.5 };
            let batch = t.batch as f64;
            let whole = |n: f64| ((n / batch).ceil() * batch).max(batch);
            let need = |tr: f64| {
                let err = ch.error * (tr / t_run).powf(b_used);
                runs_needed(p as f64, err, ch.allowed, a_used).map(whole)
            };
            let runs = need(t_run).unwrap_or(f64::NAN);
            let cpu_hours = runs * cpu_full / 3600.0;
            let mut best = (t_run, runs, cpu_hours);
            for f in T_RUN_FACTORS {
                let tr = f * t_run;
                if let Some(n) = need(tr) {
                    let h = n * cost(tr) / 3600.0;
                    if best.2.is_nan() || h < best.2 {
                        best = (tr, n, h);
                    }
                }
            }
            let mut assumed = Vec::new();
            if !resolved(&a_runs) {
                assumed.push("a");
            }
            if !resolved(&b_t_run) {
                assumed.push("b");
            }
            let assumed = if assumed.is_empty() {
                String::new()
            } else {
                format!(
                    " ({} not resolved by the pilot, sd > {RESOLVED_SIGMA}: −½ assumed)",
                    assumed.join(" and ")
                )
            };
            let verdict = if !ch.error.is_finite() {
                format!("no error from the pilot ({})", ch.note)
            } else if ch.met {
                "met by the pilot".into()
            } else if resolved(&a_runs) && a_runs.a > STALL_EXPONENT {
                format!(
                    "unreachable by more runs: the error stalls (a = {} > {STALL_EXPONENT})",
                    a_runs.show()
                )
            } else if runs > t.max_runs as f64 {
                format!("beyond max_runs = {}", t.max_runs)
            } else if budget.is_some_and(|h| cpu_hours > h) {
                format!("beyond max_cpu_hours = {}", budget.unwrap_or(f64::NAN))
            } else {
                "reachable".into()
            } + &assumed;
            targets.push(TargetPlan {
                target: ch.target.label(),
                tolerance: ch.target.tolerance.to_string(),
                value: ch.value,
                error: ch.error,
                allowed: ch.allowed,
                error_half: e_half,
                a_runs,
                b_t_run,
                runs,
                cpu_hours,
                best_t_run: best.0,
                best_runs: best.1,
                best_cpu_hours: best.2,
                verdict,
            });
        }
        let runs = targets.iter().map(|x| x.runs).fold(t.batch as f64, |a, b| {
            if b.is_nan() || a.is_nan() {
                f64::NAN
            } else {
                a.max(b)
            }
        });
        out.push(PointPlan {
            eta,
            eps,
            pilot_runs: p,
            t_run,
            cpu_per_run_s: (cpu_full, cpu_half),
            pilot_cpu_s: cpu_full * full.len() as f64 + cpu_half * short.len() as f64,
            batch: t.batch,
            max_runs: t.max_runs,
            targets,
            runs,
            cpu_hours: runs * cpu_full / 3600.0,
        });
    }
    Ok(out)
}

/// The plan as Markdown: one table row per target, then one line per point.
pub fn plan_md(c: &Campaign, plans: &[PointPlan]) -> String {
    use crate::render::{MdTable, num, pm_sig, sig};
    let mut s = format!(
        "# Plan of campaign {} (`granfluid campaign plan`)\n\nPilot per point: P runs at t_run (the campaign's own runs 0 … P−1) and P at t_run/2 (`pilot/`). \
         a: err ∝ runs^a from subsets of ⌈P/2⌉ … P of the P runs (rms error over {ORDERINGS} orderings; ± the sem of the per-ordering slopes); b: err ∝ t_run^b from the two lengths. \
         Runs: at the campaign's t_run, in whole batches; best t_run: the cheapest of {:?} × t_run (other than 0.5 and 1: extrapolated).\n\n",
        c.name, T_RUN_FACTORS
    );
    let mut t = MdTable::new(&[
        "eta",
        "eps",
        "target",
        "pilot (P runs)",
        "error",
        "a (runs)",
        "b (t_run)",
        "runs",
        "CPU h",
        "best t_run",
        "runs there",
        "CPU h there",
        "verdict",
    ]);
    for p in plans {
        for x in &p.targets {
            t.row(&[
                p.eta.to_string(),
                p.eps.to_string(),
                format!("{} to {}", x.target, x.tolerance),
                format!("{} ({})", pm_sig(x.value, x.error), p.pilot_runs),
                format!("{}%", sig(100.0 * x.error / x.value.abs(), 2)),
                x.a_runs.show(),
                x.b_t_run.show(),
                num(x.runs, 0),
                sig(x.cpu_hours, 3),
                x.best_t_run.to_string(),
                num(x.best_runs, 0),
                sig(x.best_cpu_hours, 3),
                x.verdict.clone(),
            ]);
        }
    }
    s.push_str(&t.finish());
    s.push('\n');
    for p in plans {
        s.push_str(&format!(
            "- eta = {}, eps = {}: {} runs predicted ({} CPU h) at t_run = {} in batches of {} (max_runs {}); CPU per run {:.2} s at t_run, {:.2} s at t_run/2; the pilot used {:.1} CPU s.\n",
            p.eta,
            p.eps,
            num(p.runs, 0),
            sig(p.cpu_hours, 3),
            p.t_run,
            p.batch,
            p.max_runs,
            p.cpu_per_run_s.0,
            p.cpu_per_run_s.1,
            p.pilot_cpu_s
        ));
    }
    s
}

/// Write `RESULTS/NAME/plan.md` and `plan.json` (atomically); returns their paths.
pub fn write_plan(
    c: &Campaign,
    results: &Path,
    plans: &[PointPlan],
) -> Result<Vec<PathBuf>, CampaignError> {
    let dir = results.join(&c.name);
    let md = dir.join("plan.md");
    granfluid_io::write_atomic(&md, plan_md(c, plans).as_bytes())?;
    let js = dir.join("plan.json");
    let v = serde_json::to_string_pretty(plans).expect("plan serialises");
    granfluid_io::write_atomic(&js, v.as_bytes())?;
    Ok(vec![md, js])
}

/// The rounds of batches the plan `campaign plan` wrote for campaign `c` predicts
/// (`RESULTS/NAME/plan.json`): the largest ⌈runs / batch⌉ over its points; `None` without a
/// plan or when a point's runs are not predicted (an unreachable target: null in the file).
pub fn predicted_rounds(c: &Campaign, results: &Path) -> Option<u32> {
    let text = std::fs::read_to_string(results.join(&c.name).join("plan.json")).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    let mut r = 0;
    for p in v.as_array()? {
        let runs = p.get("runs")?.as_f64()?;
        let batch = p.get("batch")?.as_f64()?;
        r = r.max((runs / batch).ceil() as u32);
    }
    Some(r)
}
