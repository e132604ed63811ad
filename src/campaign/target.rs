//! Accuracy targets: a campaign that asks for an error bar instead of a number of runs.
//!
//! A `[target]` table (and a `target` table in a `[[point]]`) names the jackknife error each
//! derived quantity must reach ([`crate::campaign::derived`]: `D = "0.5%"` relative,
//! `c = 0.01` absolute, `D_T = { q = 0.3, rel = 0.05 }` at one shell) and the limits
//! `max_runs` and `max_cpu_hours`. Such a state point runs in fixed batches of `batch` runs
//! (default: the point's `runs`): after each complete batch the target quantities are derived
//! from the runs 0 … k·batch − 1 and the point stops at the first batch whose errors all meet
//! their targets, or at `max_runs`.
//!
//! Which runs count is therefore a function of the campaign and the run data only (the runs
//! are bit-identical whatever `--jobs`, sharding or interruptions): a point's progress is
//! recomputed from disk ([`progress`]) and never recorded. `max_cpu_hours` only stops a
//! `campaign run` (runs in progress checkpoint); it never decides which runs count, so a
//! later run with a larger limit continues to the same result.
//!
//! The error of a quantity is assumed to fall as a power of the runs, err ∝ n^a, with the
//! exponent measured, not assumed: from the batches so far ([`fit_exponent`]; 1/√n gives
//! a = −½) or from a pilot (`campaign plan`, [`crate::campaign::pilot`]). An error that
//! falls slower than n^[`STALL_EXPONENT`] is reported as stalled: more runs will not reach
//! its target (the estimator's own scatter or bias dominates).

use super::derived::derive_runs;
use super::error::CampaignError;
use super::plan::Task;
use super::spec::Campaign;
use super::store::{RunRecord, Store};
use serde::{Deserialize, Serialize};

/// The largest exponent a of err ∝ n^a that still counts as converging; above it (an error
/// falling slower than n^−0.15, i.e. less than 10 % per doubling of the runs) a target is
/// reported as stalled.
pub const STALL_EXPONENT: f64 = -0.15;

/// `max_runs` when a target does not set it: this many batches.
pub const DEFAULT_MAX_BATCHES: u32 = 10;

/// How large an error may be.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Tolerance {
    /// Relative to |value| (`"0.5%"` or `{ rel = 0.005 }`).
    Rel(f64),
    /// Absolute, in the quantity's unit (`0.01` or `{ abs = 0.01 }`).
    Abs(f64),
}

impl Tolerance {
    /// The allowed absolute error at `value`.
    pub fn allowed(&self, value: f64) -> f64 {
        match *self {
            Tolerance::Rel(r) => r * value.abs(),
            Tolerance::Abs(a) => a,
        }
    }
}

impl std::fmt::Display for Tolerance {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            Tolerance::Rel(r) => write!(f, "{}%", (100.0 * r * 1e9).round() / 1e9),
            Tolerance::Abs(a) => write!(f, "{a}"),
        }
    }
}

/// One error target: a derived quantity (at one shell `q` for the per-q ones) and its tolerance.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ErrorTarget {
    /// A name of [`crate::campaign::derived::QUANTITIES`].
    pub quantity: String,
    /// The requested |q| of the shell (one of `[observe] q`), for per-q quantities.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub q: Option<f64>,
    /// The allowed jackknife error.
    pub tolerance: Tolerance,
}

impl ErrorTarget {
    /// `D`, `D_T(q=0.3)`.
    pub fn label(&self) -> String {
        match self.q {
            Some(q) => format!("{}(q={q})", self.quantity),
            None => self.quantity.clone(),
        }
    }
}

/// A `[target]` table as validated: the campaign's or a point's.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct TargetSpec {
    /// Error targets (a point's replace the campaign's of the same quantity and q).
    #[serde(default)]
    pub errors: Vec<ErrorTarget>,
    /// Runs per batch (default: the point's `runs`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub batch: Option<u32>,
    /// Most runs a point may use (default [`DEFAULT_MAX_BATCHES`] batches).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_runs: Option<u32>,
    /// CPU hours: of the whole campaign in the top-level `[target]`, of one point in a
    /// `[[point]]`'s `target`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_cpu_hours: Option<f64>,
}

/// The targets of one state point, resolved.
#[derive(Debug, Clone, PartialEq)]
pub struct PointTargets {
    /// Error targets.
    pub errors: Vec<ErrorTarget>,
    /// Runs per batch.
    pub batch: u32,
    /// Most runs.
    pub max_runs: u32,
    /// CPU hours this point may use (its own `[[point]]` limit).
    pub max_cpu_hours: Option<f64>,
}

impl PointTargets {
    /// The run count at the end of batch k (1-based): min(k·batch, max_runs).
    pub fn batch_end(&self, k: u32) -> u32 {
        (k.saturating_mul(self.batch)).min(self.max_runs)
    }

    /// The quantities the targets need (for [`derive_runs`]'s `only`).
    pub fn quantities(&self) -> Vec<&str> {
        let mut v: Vec<&str> = self.errors.iter().map(|e| e.quantity.as_str()).collect();
        v.sort();
        v.dedup();
        v
    }
}

impl Campaign {
    /// The targets of state point (η, ε), if it has any: the campaign's `[target]` with the
    /// matching `[[point]]` tables' `target` applied in order.
    pub fn targets_at(&self, eta: f64, eps: f64) -> Option<PointTargets> {
        let mut errors: Vec<ErrorTarget> = Vec::new();
        let mut batch = None;
        let mut max_runs = None;
        let mut max_cpu_hours = None;
        let specs = self.target.iter().map(|t| (t, false)).chain(
            self.points_at(eta, eps)
                .filter_map(|(_, o)| o.target.as_ref().map(|t| (t, true))),
        );
        for (t, is_point) in specs {
            for e in &t.errors {
                match errors
                    .iter_mut()
                    .find(|x| x.quantity == e.quantity && x.q == e.q)
                {
                    Some(x) => *x = e.clone(),
                    None => errors.push(e.clone()),
                }
            }
            batch = t.batch.or(batch);
            max_runs = t.max_runs.or(max_runs);
            if is_point {
                max_cpu_hours = t.max_cpu_hours.or(max_cpu_hours);
            }
        }
        if errors.is_empty() {
            return None;
        }
        let batch = batch.unwrap_or_else(|| self.base_runs_at(eta, eps)).max(2);
        Some(PointTargets {
            errors,
            batch,
            max_runs: max_runs.unwrap_or(DEFAULT_MAX_BATCHES * batch).max(batch),
            max_cpu_hours,
        })
    }

    /// CPU hours the whole campaign may use (the top-level `[target] max_cpu_hours`).
    pub fn max_cpu_hours(&self) -> Option<f64> {
        self.target.as_ref().and_then(|t| t.max_cpu_hours)
    }

    /// Whether any state point has targets.
    pub fn has_targets(&self) -> bool {
        self.eta
            .iter()
            .any(|&e| self.eps.iter().any(|&p| self.targets_at(e, p).is_some()))
    }
}

/// One target checked on a batch.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ErrorCheck {
    /// The target.
    pub target: ErrorTarget,
    /// The quantity's value (NaN if its estimator failed).
    pub value: f64,
    /// Its jackknife error.
    pub error: f64,
    /// The allowed absolute error at this value.
    pub allowed: f64,
    /// error ≤ allowed (false when either is NaN).
    pub met: bool,
    /// The estimator's note (fit window, or why there is no value).
    pub note: String,
}

/// The targets evaluated on the runs 0 … n_runs − 1.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BatchEval {
    /// Runs used.
    pub n_runs: u32,
    /// One check per target, in the targets' order.
    pub checks: Vec<ErrorCheck>,
}

impl BatchEval {
    /// Every target met.
    pub fn met(&self) -> bool {
        self.checks.iter().all(|c| c.met)
    }
}

/// Where a targeted state point stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PointOutcome {
    /// The batch ending at `batch_end` runs is incomplete: its missing runs are to be made.
    Running {
        /// Runs 0 … batch_end − 1 make up the current batch.
        batch_end: u32,
    },
    /// Every target met with `n_runs` runs.
    Met {
        /// Runs that count.
        n_runs: u32,
    },
    /// `max_runs` reached with some target unmet.
    MaxRuns {
        /// Runs that count (= max_runs).
        n_runs: u32,
    },
}

/// A targeted state point's batches so far and its outcome.
#[derive(Debug, Clone, PartialEq)]
pub struct PointProgress {
    /// Volume fraction.
    pub eta: f64,
    /// Restitution.
    pub eps: f64,
    /// Its targets.
    pub targets: PointTargets,
    /// The complete batches, evaluated, in order.
    pub evals: Vec<BatchEval>,
    /// Where it stands.
    pub outcome: PointOutcome,
}

impl PointProgress {
    /// Record the evaluation of the current batch and decide: every target met, `max_runs`
    /// reached, or the next batch (the one rule of [`progress`] and `campaign run`).
    pub fn record(&mut self, ev: BatchEval) {
        let end = ev.n_runs;
        let met = ev.met();
        self.evals.push(ev);
        self.outcome = if met {
            PointOutcome::Met { n_runs: end }
        } else if end >= self.targets.max_runs {
            PointOutcome::MaxRuns { n_runs: end }
        } else {
            PointOutcome::Running {
                batch_end: self.targets.batch_end(self.evals.len() as u32 + 1),
            }
        };
    }

    /// Runs in scope: those of the current batch while it runs, else those that count.
    pub fn runs_in_scope(&self) -> u32 {
        match self.outcome {
            PointOutcome::Running { batch_end } => batch_end,
            _ => self.counted(),
        }
    }

    /// Runs that count: those of the last evaluated batch (0 before the first is complete).
    pub fn counted(&self) -> u32 {
        self.evals.last().map_or(0, |e| e.n_runs)
    }

    /// Whether the point needs no more runs.
    pub fn finished(&self) -> bool {
        !matches!(self.outcome, PointOutcome::Running { .. })
    }

    /// The exponent a of err ∝ n^a of target `k` over the evaluated batches, when two or more
    /// have a finite error.
    pub fn scaling(&self, k: usize) -> Option<Exponent> {
        let (n, e): (Vec<f64>, Vec<f64>) = self
            .evals
            .iter()
            .map(|b| (b.n_runs as f64, b.checks[k].error))
            .filter(|(_, e)| e.is_finite() && *e > 0.0)
            .unzip();
        fit_exponent(&n, &e)
    }

    /// Runs predicted for target `k` (n·(err/allowed)^(−1/a) at the last batch, with the
    /// batches' exponent, or a = −½ before there are two), `None` if the error stalls or the
    /// last batch has no error.
    pub fn runs_needed(&self, k: usize) -> Option<(f64, Exponent)> {
        let last = self.evals.last()?;
        let c = &last.checks[k];
        let a = self.scaling(k).unwrap_or(Exponent::ASSUMED);
        runs_needed(last.n_runs as f64, c.error, c.allowed, a.a).map(|n| (n, a))
    }
}

/// A measured exponent of err ∝ x^a.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Exponent {
    /// The exponent.
    pub a: f64,
    /// Its standard error (NaN from two points).
    pub sigma: f64,
    /// Points fitted (0: assumed).
    pub points: usize,
}

impl Exponent {
    /// The central-limit exponent −½, used before anything is measured.
    pub const ASSUMED: Exponent = Exponent {
        a: -0.5,
        sigma: f64::NAN,
        points: 0,
    };

    /// The error falls slower than n^[`STALL_EXPONENT`].
    pub fn stalled(&self) -> bool {
        self.a > STALL_EXPONENT
    }

    /// `-0.48 ± 0.06` (or `-0.5 (assumed)`).
    pub fn show(&self) -> String {
        if self.points == 0 {
            format!("{} (assumed)", self.a)
        } else if self.sigma.is_finite() {
            format!("{:.2} ± {:.2}", self.a, self.sigma)
        } else {
            format!("{:.2}", self.a)
        }
    }
}

/// Least-squares slope of ln e against ln x, with its standard error from the residuals
/// (NaN with two points); `None` with fewer than two distinct x.
pub fn fit_exponent(x: &[f64], e: &[f64]) -> Option<Exponent> {
    let pts: Vec<(f64, f64)> = x
        .iter()
        .zip(e)
        .filter(|(x, e)| **x > 0.0 && **e > 0.0 && e.is_finite())
        .map(|(x, e)| (x.ln(), e.ln()))
        .collect();
    let m = pts.len();
    if m < 2 {
        return None;
    }
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / m as f64;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / m as f64;
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    if sxx <= 0.0 {
        return None;
    }
    let a = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum::<f64>() / sxx;
    let sigma = if m > 2 {
        let rss: f64 = pts
            .iter()
            .map(|p| (p.1 - my - a * (p.0 - mx)).powi(2))
            .sum();
        (rss / (m as f64 - 2.0) / sxx).sqrt()
    } else {
        f64::NAN
    };
    Some(Exponent {
        a,
        sigma,
        points: m,
    })
}

/// Runs for an error `err` at `n` runs to fall to `allowed` as n^a: n·(allowed/err)^(1/a);
/// `n` itself if already met; `None` if it does not fall fast enough ([`STALL_EXPONENT`]) or
/// the errors are not finite.
pub fn runs_needed(n: f64, err: f64, allowed: f64, a: f64) -> Option<f64> {
    if !(err.is_finite() && allowed.is_finite() && allowed > 0.0) {
        return None;
    }
    if err <= allowed {
        return Some(n);
    }
    if a.is_nan() || a > STALL_EXPONENT {
        return None;
    }
    Some(n * (allowed / err).powf(1.0 / a))
}

/// Check the targets on the given runs (the first n of the point).
pub fn evaluate(
    store: &Store,
    eta: f64,
    eps: f64,
    targets: &PointTargets,
    runs: &[(Task, RunRecord)],
) -> Result<BatchEval, CampaignError> {
    let rows = derive_runs(store, eta, eps, runs, Some(&targets.quantities()))?;
    let checks = targets
        .errors
        .iter()
        .map(|t| {
            let row = rows
                .iter()
                .find(|r| r.quantity == t.quantity && t.q.is_none_or(|q| r.q_target == q));
            let (value, error, note) = match row {
                Some(r) => (r.est.value, r.est.sigma_jackknife, r.note.clone()),
                None => (
                    f64::NAN,
                    f64::NAN,
                    format!("{} was not derived from these runs", t.label()),
                ),
            };
            let allowed = t.tolerance.allowed(value);
            ErrorCheck {
                target: t.clone(),
                value,
                error,
                allowed,
                met: error.is_finite() && allowed.is_finite() && error <= allowed,
                note,
            }
        })
        .collect();
    Ok(BatchEval {
        n_runs: runs.len() as u32,
        checks,
    })
}

/// The progress of a targeted state point, recomputed from the runs on disk: every complete
/// batch evaluated in order, up to the first that meets the targets, the limit `max_runs`, or
/// the first incomplete batch. `None` if the point has no targets.
pub fn progress(
    c: &Campaign,
    store: &Store,
    eta: f64,
    eps: f64,
) -> Result<Option<PointProgress>, CampaignError> {
    let Some(targets) = c.targets_at(eta, eps) else {
        return Ok(None);
    };
    let mut p = PointProgress {
        eta,
        eps,
        outcome: PointOutcome::Running {
            batch_end: targets.batch_end(1),
        },
        targets,
        evals: Vec::new(),
    };
    let mut runs: Vec<(Task, RunRecord)> = Vec::new();
    while let PointOutcome::Running { batch_end } = p.outcome {
        while (runs.len() as u32) < batch_end {
            let t = Task::new(c.seed, eta, eps, runs.len() as u32);
            match store.complete_record(&t) {
                Some(r) => runs.push((t, r)),
                None => return Ok(Some(p)),
            }
        }
        let ev = evaluate(store, eta, eps, &p.targets, &runs)?;
        p.record(ev);
    }
    Ok(Some(p))
}

/// One line per target of a point's last batch: value ± error against the target, met or
/// not, and for an unmet one the measured exponent and the runs it predicts (or that it
/// stalls).
pub fn describe(p: &PointProgress) -> Vec<String> {
    let Some(last) = p.evals.last() else {
        return vec![format!(
            "eta = {}, eps = {}: first batch ({} runs) not complete",
            p.eta, p.eps, p.targets.batch
        )];
    };
    last.checks
        .iter()
        .enumerate()
        .map(|(k, ch)| {
            let rel = 100.0 * ch.error / ch.value.abs();
            let head = format!(
                "eta = {}, eps = {}: {} = {} ({}%) with {} runs, target {}",
                p.eta,
                p.eps,
                ch.target.label(),
                crate::render::pm_sig(ch.value, ch.error),
                crate::render::sig(rel, 2),
                last.n_runs,
                ch.target.tolerance
            );
            if ch.met {
                return format!("{head}: met");
            }
            if !ch.error.is_finite() {
                return format!("{head}: no error ({})", ch.note);
            }
            let a = p.scaling(k).unwrap_or(Exponent::ASSUMED);
            if a.stalled() {
                return format!(
                    "{head}: unreachable by more runs: the error stalls, err ∝ n^a with a = {} over {} batches (a > {STALL_EXPONENT})",
                    a.show(),
                    a.points
                );
            }
            match runs_needed(last.n_runs as f64, ch.error, ch.allowed, a.a) {
                Some(n) => format!(
                    "{head}: not met; err ∝ n^a with a = {} predicts {:.0} runs{}",
                    a.show(),
                    n.ceil(),
                    if n > p.targets.max_runs as f64 {
                        format!(", more than max_runs = {}", p.targets.max_runs)
                    } else {
                        String::new()
                    }
                ),
                None => format!("{head}: not met"),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exponent_of_a_power_law_is_recovered() {
        let n = [10.0, 20.0, 40.0, 80.0];
        let e: Vec<f64> = n.iter().map(|x: &f64| 0.3 * x.powf(-0.5)).collect();
        let a = fit_exponent(&n, &e).unwrap();
        assert!((a.a + 0.5).abs() < 1e-12 && a.sigma < 1e-10 && a.points == 4);
        assert!(!a.stalled());
        let flat = fit_exponent(&n, &[0.1, 0.1, 0.099, 0.1]).unwrap();
        assert!(flat.stalled(), "{flat:?}");
        assert!(fit_exponent(&[10.0], &[0.1]).is_none());
    }

    #[test]
    fn runs_needed_follows_the_exponent() {
        // Halving the error at a = -1/2 takes four times the runs.
        assert!((runs_needed(10.0, 0.02, 0.01, -0.5).unwrap() - 40.0).abs() < 1e-9);
        assert_eq!(runs_needed(10.0, 0.005, 0.01, -0.5), Some(10.0));
        assert_eq!(runs_needed(10.0, 0.02, 0.01, -0.1), None);
        assert_eq!(runs_needed(10.0, f64::NAN, 0.01, -0.5), None);
    }

    /// An error that does not fall with the batches is reported as unreachable, with its
    /// exponent.
    #[test]
    fn a_stalled_error_is_reported_with_its_exponent() {
        let target = ErrorTarget {
            quantity: "c".into(),
            q: None,
            tolerance: Tolerance::Abs(0.01),
        };
        let evals = [(10, 0.060), (20, 0.058), (30, 0.059), (40, 0.057)]
            .iter()
            .map(|&(n, e)| BatchEval {
                n_runs: n,
                checks: vec![ErrorCheck {
                    target: target.clone(),
                    value: 1.7,
                    error: e,
                    allowed: 0.01,
                    met: false,
                    note: String::new(),
                }],
            })
            .collect();
        let p = PointProgress {
            eta: 0.1,
            eps: 0.9,
            targets: PointTargets {
                errors: vec![target],
                batch: 10,
                max_runs: 40,
                max_cpu_hours: None,
            },
            evals,
            outcome: PointOutcome::MaxRuns { n_runs: 40 },
        };
        let a = p.scaling(0).unwrap();
        assert!(a.stalled() && a.a > -0.1, "{a:?}");
        assert!(p.runs_needed(0).is_none());
        let text = describe(&p).join("\n");
        assert!(
            text.contains("unreachable by more runs: the error stalls")
                && text.contains("a = -0.0"),
            "{text}"
        );
    }

    #[test]
    fn batches_end_at_max_runs() {
        let t = PointTargets {
            errors: vec![],
            batch: 4,
            max_runs: 10,
            max_cpu_hours: None,
        };
        assert_eq!((t.batch_end(1), t.batch_end(2), t.batch_end(3)), (4, 8, 10));
    }
}
