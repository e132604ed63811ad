//! Campaign files (`campaigns/*.toml`): parsing, validation and the normalised [`Campaign`].
//!
//! Unknown keys are errors (with the line, from the TOML parser); out-of-range values are errors
//! naming the key, the value, the allowed range and the line.

use super::error::CampaignError;
use super::target::{ErrorTarget, TargetSpec, Tolerance};
use crate::limits::{self, Limit};
use crate::observe::{Correlators, ObserveSettings, RunMeta};
use crate::sim::params::{DEFAULT_DELTA, DEFAULT_SYNC_DT, DEFAULT_TC_TIME};
use crate::sim::{Dissipation, Phases, SimParams};
use serde::{Deserialize, Serialize};
use std::path::Path;
use toml::Spanned;

/// The campaign file as written (every number keeps its position for error messages).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCampaign {
    name: Spanned<String>,
    seed: Spanned<i64>,
    n: Spanned<i64>,
    eta: Vec<Spanned<f64>>,
    eps: Vec<Spanned<f64>>,
    runs: Spanned<i64>,
    #[serde(default)]
    above_freezing: bool,
    phases: RawPhases,
    #[serde(default)]
    driving: RawDriving,
    #[serde(default)]
    engine: RawEngine,
    observe: Option<ObserveSettings>,
    target: Option<RawTarget>,
    #[serde(default)]
    point: Vec<RawPoint>,
}

/// A `[target]` table as written: quantity = tolerance, and the limits.
type RawTarget = std::collections::BTreeMap<String, Spanned<toml::Value>>;

/// A `[[point]]` table: other phase lengths or run counts for one η (optionally one ε).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPoint {
    eta: Option<Spanned<f64>>,
    eps: Option<Spanned<f64>>,
    runs: Option<Spanned<i64>>,
    t_eq: Option<Spanned<f64>>,
    t_relax: Option<Spanned<f64>>,
    t_run: Option<Spanned<f64>>,
    target: Option<RawTarget>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPhases {
    t_eq: Spanned<f64>,
    t_relax: Spanned<f64>,
    t_run: Spanned<f64>,
    #[serde(default)]
    calibrate: bool,
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawDriving {
    drive: Option<bool>,
    f_dr: Option<Spanned<f64>>,
    xi0_sq: Option<Spanned<f64>>,
    pairing: Option<crate::sim::drive::Pairing>,
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawEngine {
    delta: Option<Spanned<f64>>,
    dissipation: Option<Dissipation>,
    tc_time: Option<Spanned<f64>>,
    sync_dt: Option<Spanned<f64>>,
    cell_side: Option<Spanned<f64>>,
    merge_exits: Option<bool>,
}

/// Driving settings of a campaign.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Driving {
    /// Pair driving on during relaxation and production.
    pub drive: bool,
    /// Kick rate per particle; `None` = ω_E(η, T = 1) for each η.
    pub f_dr: Option<f64>,
    /// Driving strength; `None` = the Enskog value for each (η, ε).
    pub xi0_sq: Option<f64>,
    /// How kicks choose their pairs: "global" (default, the paper's) or "local".
    #[serde(default, skip_serializing_if = "crate::sim::drive::Pairing::is_global")]
    pub pairing: crate::sim::drive::Pairing,
}

/// Engine settings of a campaign.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EngineSettings {
    /// Relative hull width δ.
    pub delta: f64,
    /// Dissipation rule.
    pub dissipation: Dissipation,
    /// TC time.
    pub tc_time: f64,
    /// Synchronisation interval.
    pub sync_dt: f64,
    /// Smallest cell side of the cell list; `None` = the engine's choice.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cell_side: Option<f64>,
    /// Hull exits executed at their core contact where possible (default true; false: every
    /// exit an event of its own, [`crate::sim::merge`]).
    #[serde(default = "merge_default", skip_serializing_if = "is_merge_default")]
    pub merge_exits: bool,
}

fn merge_default() -> bool {
    true
}

fn is_merge_default(b: &bool) -> bool {
    *b
}

/// A validated, normalised campaign (η and ε sorted ascending).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Campaign {
    /// Name: also the results folder name.
    pub name: String,
    /// Master seed.
    pub seed: u64,
    /// Spheres per run.
    pub n: usize,
    /// Volume fractions.
    pub eta: Vec<f64>,
    /// Restitution coefficients.
    pub eps: Vec<f64>,
    /// Independent runs per (η, ε).
    pub runs: u32,
    /// η above freezing is intended: no warning for it ([`crate::limits::eta_warning`]).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub above_freezing: bool,
    /// Phase durations.
    pub phases: Phases,
    /// Driving.
    pub driving: Driving,
    /// Engine settings.
    pub engine: EngineSettings,
    /// Correlation functions measured in production (`[observe]`; none if absent).
    pub observe: Option<ObserveSettings>,
    /// Per-state-point overrides (`[[point]]` tables), in file order; a later table wins.
    #[serde(default)]
    pub points: Vec<PointOverride>,
    /// Accuracy targets (`[target]`, [`super::target`]): the errors to reach and the limits.
    /// Left out of the serialised form when absent, so campaigns without targets keep their
    /// identity.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target: Option<TargetSpec>,
}

/// Other phase lengths or run counts at one η or every η, and one ε or every ε:
/// a `[[point]]` table of a campaign file. Lets a campaign spend its time where the physics
/// needs it (long productions at low η, where the mean free time is long; more runs where an
/// ensemble must be larger).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PointOverride {
    /// The volume fraction it applies to (one of the campaign's; `None`: every η).
    pub eta: Option<f64>,
    /// The restitution it applies to (`None`: every ε).
    pub eps: Option<f64>,
    /// Independent runs at this point.
    pub runs: Option<u32>,
    /// Elastic equilibration.
    pub t_eq: Option<f64>,
    /// Relaxation.
    pub t_relax: Option<f64>,
    /// Production.
    pub t_run: Option<f64>,
    /// Accuracy targets at this point (its `target` table).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target: Option<TargetSpec>,
}

impl PointOverride {
    pub(crate) fn applies(&self, eta: f64, eps: f64) -> bool {
        self.eta.is_none_or(|x| x == eta) && self.eps.is_none_or(|e| e == eps)
    }
}

/// The line of the `[observe]` entry an observation error is about: the line that names the
/// unknown observable, or the line of the key of an out-of-range option (`sample-dt` is the
/// key `sample_dt`). `None` when the file does not set it (an error of a default).
fn observe_line(src: &str, e: &crate::observe::ObserveError) -> Option<usize> {
    use crate::observe::ObserveError as E;
    let lines: Vec<&str> = src.lines().collect();
    let start = lines.iter().position(|l| l.trim() == "[observe]")?;
    let end = lines[start + 1..]
        .iter()
        .position(|l| l.trim_start().starts_with('['))
        .map_or(lines.len(), |k| start + 1 + k);
    let section = (start + 1..end).map(|i| (i + 1, lines[i]));
    let hit = |(_, l): &(usize, &str)| match e {
        E::UnknownObservable(name) => {
            l.contains(&format!("\"{name}\"")) || l.contains(&format!("'{name}'"))
        }
        E::OutOfRange { name, .. } => {
            let key = name.replace('-', "_");
            let l = l.trim_start();
            l.strip_prefix(key.as_str())
                .is_some_and(|rest| rest.trim_start().starts_with('='))
        }
        E::EmptyShell { .. } => {
            let l = l.trim_start();
            l.strip_prefix('q')
                .is_some_and(|rest| rest.trim_start().starts_with('='))
        }
        E::Memory { .. } => false,
    };
    section.filter(hit).map(|(n, _)| n).next()
}

fn line_of(src: &str, span: std::ops::Range<usize>) -> usize {
    src[..span.start.min(src.len())].matches('\n').count() + 1
}

struct Checker<'a> {
    file: &'a str,
    src: &'a str,
}

impl Checker<'_> {
    fn err<T: std::fmt::Display>(&self, key: &str, v: &Spanned<T>, range: &str) -> CampaignError {
        CampaignError::Invalid {
            file: self.file.to_string(),
            line: Some(line_of(self.src, v.span())),
            key: key.to_string(),
            value: v.get_ref().to_string(),
            range: range.to_string(),
        }
    }

    fn f64_in(
        &self,
        key: &str,
        v: &Spanned<f64>,
        ok: impl Fn(f64) -> bool,
        range: &str,
    ) -> Result<f64, CampaignError> {
        let x = *v.get_ref();
        if x.is_finite() && ok(x) {
            Ok(x)
        } else {
            Err(self.err(key, v, range))
        }
    }

    /// A number against its limit in the validation table; `key` is its path in the file.
    fn limit(&self, key: &str, v: &Spanned<f64>, limit: &Limit) -> Result<f64, CampaignError> {
        let x = *v.get_ref();
        if limit.contains(x) {
            Ok(x)
        } else {
            Err(self.err(key, v, &limit.range()))
        }
    }

    /// A `[target]` table (`key` is its path: `target` or `point[k].target`): every entry a
    /// quantity the observables derive, with a positive tolerance, or one of the limits.
    fn target(
        &self,
        key: &str,
        raw: &RawTarget,
        observe: Option<&ObserveSettings>,
    ) -> Result<TargetSpec, CampaignError> {
        use super::derived::{QUANTITIES, SOUND_Q_MAX, source_of};
        use toml::Value;
        let mut spec = TargetSpec::default();
        let observed: Vec<&str> = observe
            .and_then(|o| crate::observe::Observable::parse_list(&o.observables.join(",")).ok())
            .unwrap_or_default()
            .into_iter()
            .map(|o| o.name())
            .collect();
        let qs: Vec<f64> = observe.map(|o| o.q.clone()).unwrap_or_default();
        let positive_int = |k: &str, v: &Spanned<Value>, lo: i64| match v.get_ref() {
            Value::Integer(x) if (lo..=1_000_000).contains(x) => Ok(*x as u32),
            _ => Err(self.err(
                &format!("{key}.{k}"),
                v,
                &format!("an integer {lo} ≤ {k} ≤ 1000000"),
            )),
        };
        for (name, v) in raw {
            let path = format!("{key}.{name}");
            match name.as_str() {
                "batch" => spec.batch = Some(positive_int("batch", v, 2)?),
                "max_runs" => spec.max_runs = Some(positive_int("max_runs", v, 2)?),
                "max_cpu_hours" => {
                    let x = match v.get_ref() {
                        Value::Float(x) => *x,
                        Value::Integer(x) => *x as f64,
                        _ => f64::NAN,
                    };
                    if !(x.is_finite() && x > 0.0) {
                        return Err(self.err(&path, v, "a number of hours > 0"));
                    }
                    spec.max_cpu_hours = Some(x);
                }
                q if QUANTITIES.contains(&q) => {
                    let source = source_of(q).expect("every quantity has a source");
                    if !observed.contains(&source) {
                        return Err(self.err(
                            &path,
                            v,
                            &format!("a target on {q} needs the observable \"{source}\" in [observe] observables"),
                        ));
                    }
                    let per_q = !matches!(
                        q,
                        "D" | "D_secant"
                            | "D_GK"
                            | "psi_alpha"
                            | "psi_A"
                            | "c"
                            | "c_fit"
                            | "c_peak_fit"
                    );
                    let forms = match v.get_ref() {
                        Value::Array(a) => a.clone(),
                        other => vec![other.clone()],
                    };
                    let form_help = if per_q {
                        format!(
                            "{{ q = Q, rel = R }} or {{ q = Q, abs = A }} (or a list of them) with Q one of [observe] q = {qs:?}{}, R, A > 0",
                            if matches!(q, "D_T_time" | "nu_l_time" | "nu_T") {
                                format!(" and Q ≤ {SOUND_Q_MAX}")
                            } else {
                                String::new()
                            }
                        )
                    } else {
                        "an absolute error A > 0, a relative one \"R%\", or { rel = R } / { abs = A }".to_string()
                    };
                    let bad = || self.err(&path, v, &form_help);
                    for f in forms {
                        let pos = |x: &Value| match x {
                            Value::Float(x) if x.is_finite() && *x > 0.0 => Some(*x),
                            Value::Integer(x) if *x > 0 => Some(*x as f64),
                            _ => None,
                        };
                        let (tq, tol) = match &f {
                            Value::String(s) if !per_q => {
                                let r = s
                                    .trim()
                                    .strip_suffix('%')
                                    .and_then(|x| x.trim().parse::<f64>().ok())
                                    .filter(|x| x.is_finite() && *x > 0.0)
                                    .ok_or_else(bad)?;
                                (None, Tolerance::Rel(r / 100.0))
                            }
                            x if !per_q && pos(x).is_some() => {
                                (None, Tolerance::Abs(pos(x).expect("checked")))
                            }
                            Value::Table(t) => {
                                if t.keys().any(|k| !["q", "rel", "abs"].contains(&k.as_str())) {
                                    return Err(bad());
                                }
                                let tol = match (t.get("rel").map(pos), t.get("abs").map(pos)) {
                                    (Some(Some(r)), None) => Tolerance::Rel(r),
                                    (None, Some(Some(a))) => Tolerance::Abs(a),
                                    _ => return Err(bad()),
                                };
                                let tq = match t.get("q") {
                                    None if !per_q => None,
                                    Some(x) if per_q => {
                                        let qv = pos(x).ok_or_else(bad)?;
                                        let time_limited =
                                            matches!(q, "D_T_time" | "nu_l_time" | "nu_T");
                                        if !qs.contains(&qv) || (time_limited && qv > SOUND_Q_MAX) {
                                            return Err(bad());
                                        }
                                        Some(qv)
                                    }
                                    _ => return Err(bad()),
                                };
                                (tq, tol)
                            }
                            _ => return Err(bad()),
                        };
                        if spec.errors.iter().any(|e| e.quantity == q && e.q == tq) {
                            return Err(self.err(&path, v, "each (quantity, q) at most once"));
                        }
                        spec.errors.push(ErrorTarget {
                            quantity: q.to_string(),
                            q: tq,
                            tolerance: tol,
                        });
                    }
                }
                _ => {
                    return Err(self.err(
                        &path,
                        v,
                        &format!(
                            "a key of [target]: batch, max_runs, max_cpu_hours, or a derived quantity ({})",
                            QUANTITIES.join(", ")
                        ),
                    ));
                }
            }
        }
        if let (Some(b), Some(m)) = (spec.batch, spec.max_runs)
            && m < b
        {
            let v = &raw["max_runs"];
            return Err(self.err(
                &format!("{key}.max_runs"),
                v,
                &format!("max_runs ≥ batch = {b}"),
            ));
        }
        Ok(spec)
    }

    /// The limits `batch` and `max_runs` at state point (η, ε) as the `tables` that apply to it
    /// combine them ((path, table): `[target]`, then [`Campaign::points_at`]): refused where
    /// they would be ignored (no error target applies to the point) or where `max_runs` falls
    /// below the batch (an explicit one or the point's `runs`), instead of silently raising it.
    fn target_limits<'t>(
        &self,
        c: &Campaign,
        tables: impl Iterator<Item = (String, Option<&'t RawTarget>)>,
        eta: f64,
        eps: f64,
    ) -> Result<(), CampaignError> {
        let mut batch: Option<(String, &Spanned<toml::Value>)> = None;
        let mut max_runs: Option<(String, &Spanned<toml::Value>)> = None;
        let mut point_cpu: Option<(String, &Spanned<toml::Value>)> = None;
        for (path, raw) in tables {
            let Some(raw) = raw else { continue };
            // A point's CPU limit is one of its targets' limits; the top-level one is the
            // whole campaign's and needs no target.
            if path != "target"
                && let Some(v) = raw.get("max_cpu_hours")
            {
                point_cpu = Some((format!("{path}.max_cpu_hours"), v));
            }
            if let Some(v) = raw.get("batch") {
                batch = Some((format!("{path}.batch"), v));
            }
            if let Some(v) = raw.get("max_runs") {
                max_runs = Some((format!("{path}.max_runs"), v));
            }
        }
        let as_int = |v: &Spanned<toml::Value>| v.get_ref().as_integer().unwrap_or(0);
        let Some(t) = c.targets_at(eta, eps) else {
            if let Some((key, v)) = batch.or(max_runs).or(point_cpu) {
                return Err(self.err(
                    &key,
                    v,
                    &format!(
                        "a limit of the error targets, but none applies at eta = {eta}, eps = {eps}: \
                         name a derived quantity in [target] or in this point's target"
                    ),
                ));
            }
            return Ok(());
        };
        if let Some((key, v)) = max_runs
            && as_int(v) < t.batch as i64
        {
            let of = match &batch {
                Some((k, _)) => k.clone(),
                None => "the point's runs".to_string(),
            };
            return Err(self.err(
                &key,
                v,
                &format!(
                    "max_runs ≥ batch = {} ({of}) at eta = {eta}, eps = {eps}",
                    t.batch
                ),
            ));
        }
        Ok(())
    }

    /// An integer against its limit in the validation table.
    fn int_limit(&self, key: &str, v: &Spanned<i64>, limit: &Limit) -> Result<i64, CampaignError> {
        let x = *v.get_ref();
        if limit.contains(x as f64) {
            Ok(x)
        } else {
            Err(self.err(key, v, &limit.range()))
        }
    }
}

/// Check a campaign name: it becomes a folder under the results folder, so it must be a single
/// plain path component.
pub fn valid_name(name: &str) -> bool {
    !name.is_empty()
        && name.len() <= 100
        && !name.starts_with('.')
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_' || c == '.')
        && !name.contains("..")
}

impl Campaign {
    /// Parse and validate a campaign from TOML text; `file` names it in error messages.
    pub fn from_toml(src: &str, file: &str) -> Result<Campaign, CampaignError> {
        let raw: RawCampaign = toml::from_str(src).map_err(|e| CampaignError::Toml {
            file: file.to_string(),
            msg: e.to_string(),
        })?;
        let ck = Checker { file, src };
        let name = raw.name.get_ref().clone();
        if !valid_name(&name) {
            return Err(ck.err(
                "name",
                &raw.name,
                "1–100 characters from A–Z a–z 0–9 - _ . (no path separators, no '..', not starting with '.')",
            ));
        }
        if *raw.seed.get_ref() < 0 {
            return Err(ck.err("seed", &raw.seed, "seed ≥ 0"));
        }
        let n = ck.int_limit("n", &raw.n, &limits::N)?;
        let runs = ck.int_limit("runs", &raw.runs, &limits::RUNS)?;
        let mut eta = Vec::new();
        for (k, v) in raw.eta.iter().enumerate() {
            eta.push(ck.limit(&format!("eta[{k}]"), v, &limits::ETA)?);
        }
        let mut eps = Vec::new();
        for (k, v) in raw.eps.iter().enumerate() {
            eps.push(ck.limit(&format!("eps[{k}]"), v, &limits::EPS)?);
        }
        for (key, list) in [("eta", &mut eta), ("eps", &mut eps)] {
            if list.is_empty() {
                return Err(CampaignError::Invalid {
                    file: file.into(),
                    line: None,
                    key: key.into(),
                    value: "[]".into(),
                    range: "a non-empty list".into(),
                });
            }
            list.sort_by(|a, b| a.partial_cmp(b).expect("finite"));
        }
        for (key, raw_list) in [("eta", &raw.eta), ("eps", &raw.eps)] {
            // The second occurrence of a repeated value, with its line.
            for (k, v) in raw_list.iter().enumerate() {
                if raw_list[..k].iter().any(|u| u.get_ref() == v.get_ref()) {
                    return Err(ck.err(&format!("{key}[{k}]"), v, "each value at most once"));
                }
            }
        }
        let phases = Phases {
            t_eq: ck.limit("phases.t_eq", &raw.phases.t_eq, &limits::T_EQ)?,
            t_relax: ck.limit("phases.t_relax", &raw.phases.t_relax, &limits::T_RELAX)?,
            t_run: ck.limit("phases.t_run", &raw.phases.t_run, &limits::T_RUN)?,
            calibrate: raw.phases.calibrate,
        };
        let drive = raw.driving.drive.unwrap_or(true);
        if drive && n % 2 == 1 {
            return Err(ck.err("n", &raw.n, limits::EVEN_N_WHEN_DRIVEN));
        }
        let optional = |key: &str, v: &Option<Spanned<f64>>, limit: &Limit| {
            v.as_ref().map(|v| ck.limit(key, v, limit)).transpose()
        };
        let f_dr = optional("driving.f_dr", &raw.driving.f_dr, &limits::F_DR)?;
        let xi0_sq = optional("driving.xi0_sq", &raw.driving.xi0_sq, &limits::XI0_SQ)?;
        let e = &raw.engine;
        let delta = optional("engine.delta", &e.delta, &limits::DELTA)?.unwrap_or(DEFAULT_DELTA);
        let dissipation = e.dissipation.unwrap_or_default();
        let tc_time =
            optional("engine.tc_time", &e.tc_time, &limits::TC_TIME)?.unwrap_or(DEFAULT_TC_TIME);
        let sync_dt =
            optional("engine.sync_dt", &e.sync_dt, &limits::SYNC_DT)?.unwrap_or(DEFAULT_SYNC_DT);
        let cell_side = optional("engine.cell_side", &e.cell_side, &limits::CELL_SIDE)?;
        let mut points = Vec::new();
        for (k, pt) in raw.point.iter().enumerate() {
            let key = |f: &str| format!("point[{k}].{f}");
            // A point names one of the campaign's values of η or ε.
            let member = |name: &str, v: &Option<Spanned<f64>>, list: &[f64]| {
                v.as_ref()
                    .map(|v| {
                        let range = format!("one of {name} = {list:?}");
                        ck.f64_in(&key(name), v, |x| list.contains(&x), &range)
                    })
                    .transpose()
            };
            let p_eta = member("eta", &pt.eta, &eta)?;
            let p_eps = member("eps", &pt.eps, &eps)?;
            let p_runs = pt
                .runs
                .as_ref()
                .map(|v| ck.int_limit(&key("runs"), v, &limits::RUNS))
                .transpose()?
                .map(|r| r as u32);
            points.push(PointOverride {
                eta: p_eta,
                eps: p_eps,
                runs: p_runs,
                t_eq: optional(&key("t_eq"), &pt.t_eq, &limits::T_EQ)?,
                t_relax: optional(&key("t_relax"), &pt.t_relax, &limits::T_RELAX)?,
                t_run: optional(&key("t_run"), &pt.t_run, &limits::T_RUN)?,
                target: pt
                    .target
                    .as_ref()
                    .map(|t| ck.target(&key("target"), t, raw.observe.as_ref()))
                    .transpose()?,
            });
        }
        let c = Campaign {
            name,
            seed: *raw.seed.get_ref() as u64,
            n: n as usize,
            eta,
            eps,
            runs: runs as u32,
            above_freezing: raw.above_freezing,
            phases,
            driving: Driving {
                drive,
                f_dr,
                xi0_sq,
                pairing: raw.driving.pairing.unwrap_or_default(),
            },
            engine: EngineSettings {
                delta,
                dissipation,
                tc_time,
                sync_dt,
                cell_side,
                merge_exits: e.merge_exits.unwrap_or(true),
            },
            target: raw
                .target
                .as_ref()
                .map(|t| ck.target("target", t, raw.observe.as_ref()))
                .transpose()?,
            observe: raw.observe,
            points,
        };
        // The batch limits of every targeted point, once the tables that apply are combined.
        for &eta in &c.eta {
            for &eps in &c.eps {
                let tables = std::iter::once(("target".to_string(), raw.target.as_ref()))
                    .chain(c.points_at(eta, eps).map(|(k, _)| {
                        (format!("point[{k}].target"), raw.point[k].target.as_ref())
                    }));
                ck.target_limits(&c, tables, eta, eps)?;
            }
        }
        // Every state point must be realisable (box large enough for the cell list, lattice fits).
        for &eta in &c.eta {
            let p = c.sim_params(eta, c.eps[0], 0);
            p.validate().map_err(|e| CampaignError::Sim {
                context: format!("{file}: eta = {eta}"),
                source: e,
            })?;
            crate::sim::Engine::check_feasible(&p).map_err(|e| CampaignError::Sim {
                context: format!("{file}: eta = {eta}"),
                source: e,
            })?;
            // The observation settings resolve and every requested q has lattice vectors.
            if let Some(o) = &c.observe {
                let obs_err = |e| CampaignError::Observe {
                    context: match observe_line(src, &e) {
                        Some(line) => format!("{file}:{line}: [observe] at eta = {eta}"),
                        None => format!("{file}: [observe] at eta = {eta}"),
                    },
                    source: e,
                };
                let t_run = c.eps.iter().map(|&e| c.phases_at(eta, e).t_run);
                let t_run = t_run.fold(f64::INFINITY, f64::min);
                let cfg = o.to_config(t_run).map_err(obs_err)?;
                let meta = RunMeta {
                    eta,
                    eps: c.eps[0],
                    n: c.n,
                    seed: 0,
                    run: 0,
                };
                Correlators::new(cfg, meta, p.box_side()).map_err(obs_err)?;
            }
        }
        Ok(c)
    }

    /// Key–value metadata of the campaign's reduced files (ensemble, tables): its name and the
    /// normalised campaign (`campaign.json`, compact) they were reduced from.
    /// The CPU limits (`max_cpu_hours`) are left out: they stop a campaign but never change
    /// its result, so raising one keeps the reduced files' bytes.
    pub fn provenance(&self) -> Vec<(String, String)> {
        let mut spec = self.clone();
        let strip = |t: &mut Option<TargetSpec>| {
            if let Some(x) = t {
                x.max_cpu_hours = None;
                if x == &TargetSpec::default() {
                    *t = None;
                }
            }
        };
        strip(&mut spec.target);
        for p in &mut spec.points {
            strip(&mut p.target);
        }
        vec![
            ("granfluid.campaign".into(), self.name.clone()),
            (
                "granfluid.campaign_spec".into(),
                serde_json::to_string(&spec).expect("campaign serialises"),
            ),
        ]
    }

    /// Warnings about the campaign's state points (η above freezing, unless `above_freezing`).
    pub fn warnings(&self) -> Vec<String> {
        if self.above_freezing {
            return Vec::new();
        }
        self.eta
            .iter()
            .filter_map(|&e| limits::eta_warning(e))
            .collect()
    }

    /// Read and validate a campaign file.
    pub fn load(path: &Path) -> Result<Campaign, CampaignError> {
        let src = std::fs::read_to_string(path).map_err(|e| CampaignError::Io {
            path: path.to_path_buf(),
            source: e,
        })?;
        Campaign::from_toml(&src, &path.display().to_string())
    }

    /// The `[[point]]` tables that apply at (η, ε), with their indices, in file order (a later
    /// one wins): the one walk behind every per-point setting (phases, runs, targets, and the
    /// checks of the targets' limits).
    pub fn points_at(&self, eta: f64, eps: f64) -> impl Iterator<Item = (usize, &PointOverride)> {
        self.points
            .iter()
            .enumerate()
            .filter(move |(_, o)| o.applies(eta, eps))
    }

    /// Phase durations at (η, ε): `[phases]` with the `[[point]]` overrides applied in order.
    pub fn phases_at(&self, eta: f64, eps: f64) -> Phases {
        let mut p = self.phases;
        for (_, o) in self.points_at(eta, eps) {
            p.t_eq = o.t_eq.unwrap_or(p.t_eq);
            p.t_relax = o.t_relax.unwrap_or(p.t_relax);
            p.t_run = o.t_run.unwrap_or(p.t_run);
        }
        p
    }

    /// Runs the campaign may make at (η, ε): [`Self::base_runs_at`], or `max_runs` at a point
    /// with accuracy targets (of which only the batches up to the first that meets them count,
    /// [`super::target`]).
    pub fn runs_at(&self, eta: f64, eps: f64) -> u32 {
        match self.targets_at(eta, eps) {
            Some(t) => t.max_runs,
            None => self.base_runs_at(eta, eps),
        }
    }

    /// Independent runs at (η, ε): `runs` with the `[[point]]` overrides applied in order
    /// (the batch size at a point with targets).
    pub fn base_runs_at(&self, eta: f64, eps: f64) -> u32 {
        let mut r = self.runs;
        for (_, o) in self.points_at(eta, eps) {
            r = o.runs.unwrap_or(r);
        }
        r
    }

    /// Total number of runs over all state points.
    pub fn total_runs(&self) -> usize {
        let mut n = 0;
        for &eta in &self.eta {
            for &eps in &self.eps {
                n += self.runs_at(eta, eps) as usize;
            }
        }
        n
    }

    /// Simulation parameters of one task.
    pub fn sim_params(&self, eta: f64, eps: f64, seed: u64) -> SimParams {
        let mut p = SimParams::new(self.n, eta, eps, seed);
        p.delta = self.engine.delta;
        p.dissipation = self.engine.dissipation;
        p.tc_time = self.engine.tc_time;
        p.sync_dt = self.engine.sync_dt;
        p.cell_side = self.engine.cell_side;
        p.merge_exits = self.engine.merge_exits;
        p.drive = self.driving.drive;
        p.f_dr = self.driving.f_dr;
        p.xi0_sq = self.driving.xi0_sq;
        p.pairing = self.driving.pairing;
        p
    }

    /// Whether `self` only adds work to `old` (same settings; η, ε supersets; at least as many
    /// runs). Otherwise returns the keys that differ, each as "key: OLD in the results folder,
    /// NEW in the file", or the η, ε or runs that were taken away.
    pub fn extends(&self, old: &Campaign) -> Result<(), String> {
        // Every setting but the lists that may grow, compared key by key.
        let settings = |c: &Campaign| {
            let mut v = serde_json::to_value(c).expect("campaign serialises");
            if let serde_json::Value::Object(m) = &mut v {
                for grows in ["eta", "eps", "runs", "above_freezing", "target"] {
                    m.remove(grows);
                }
                // Targets and limits decide how many runs count, never what a run is.
                if let Some(serde_json::Value::Array(points)) = m.get_mut("points") {
                    for p in points {
                        if let serde_json::Value::Object(p) = p {
                            p.remove("target");
                        }
                    }
                }
            }
            v
        };
        let mut diffs = Vec::new();
        json_diff("", &settings(old), &settings(self), &mut diffs);
        if !diffs.is_empty() {
            return Err(diffs.join("; "));
        }
        if let Some(x) = old.eta.iter().find(|x| !self.eta.contains(x)) {
            return Err(format!(
                "eta = {x} is in the results folder but not in the file (values may only be added)"
            ));
        }
        if let Some(x) = old.eps.iter().find(|x| !self.eps.contains(x)) {
            return Err(format!(
                "eps = {x} is in the results folder but not in the file (values may only be added)"
            ));
        }
        if self.runs < old.runs {
            return Err(format!(
                "runs = {} in the file but {} in the results folder (runs may only grow)",
                self.runs, old.runs
            ));
        }
        Ok(())
    }
}

/// The leaves in which `old` and `new` differ, as "key: OLD in the results folder, NEW in the
/// file" (keys dotted, list entries by index).
fn json_diff(key: &str, old: &serde_json::Value, new: &serde_json::Value, out: &mut Vec<String>) {
    json_diff_labelled(key, old, new, ("in the results folder", "in the file"), out)
}

/// [`json_diff`] with the two sides named by `labels` ("KEY: OLD labels.0, NEW labels.1").
pub(crate) fn json_diff_labelled(
    key: &str,
    old: &serde_json::Value,
    new: &serde_json::Value,
    labels: (&str, &str),
    out: &mut Vec<String>,
) {
    use serde_json::Value;
    let sub = |k: &str| {
        if key.is_empty() {
            k.to_string()
        } else {
            format!("{key}.{k}")
        }
    };
    match (old, new) {
        (Value::Object(a), Value::Object(b)) => {
            let mut keys: Vec<&String> = a.keys().chain(b.keys()).collect();
            keys.sort();
            keys.dedup();
            for k in keys {
                let (x, y) = (
                    a.get(k).unwrap_or(&Value::Null),
                    b.get(k).unwrap_or(&Value::Null),
                );
                json_diff_labelled(&sub(k), x, y, labels, out);
            }
        }
        (Value::Array(a), Value::Array(b)) if a.len() == b.len() => {
            for (i, (x, y)) in a.iter().zip(b).enumerate() {
                json_diff_labelled(&format!("{key}[{i}]"), x, y, labels, out);
            }
        }
        _ if old == new => {}
        _ => {
            let show = |v: &Value| match v {
                Value::Null => "(not set)".to_string(),
                v => v.to_string(),
            };
            out.push(format!(
                "{key}: {} {}, {} {}",
                show(old),
                labels.0,
                show(new),
                labels.1
            ));
        }
    }
}
