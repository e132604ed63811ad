//! The diffusion study of issue 14 (`results/diffusion/`): why D of the paper's driven fluid
//! depends on the fit window and on the box, and how local pairs make it converge. Reads the
//! reduced campaigns `campaigns/diffusion-*.toml` and the first probe (`scripts/diffusion-probe.sh`,
//! folders `probe-N*-{global,local}`), computes the mode-coupling predictions of
//! [`crate::theory::tails`] with no fitted parameter, and writes `figures/*.png` and `tables.md`
//! (the report itself, `report.md`, is the prose around them). `granfluid diffusion` runs it;
//! `granfluid paper` adds the tail and box-size figures to its report when the study is present.
//!
//! Inputs of the mode-coupling curves, all measured in the same campaign: n0 and L of the box,
//! the temperature T and ξ0² of the run (scalars), ν from C_T(q,t) (`nu_T`, weighted mean over
//! q ≤ [`NU_Q_MAX`]), D at the fixed window (`D_secant`), the ages of the modes from the campaign's
//! phases (relaxation start to the first and last time origin), and for local pairs ⟨d²⟩ of the
//! kicked pairs (`kick_d2_mean` of the run summaries).

use super::PaperError;
use super::data::{Derived, Tab, XY};
use crate::campaign::Campaign;
use crate::render::{MdTable, pm_fixed};
use crate::schema::DerivedRow;
use crate::theory::tails::{Excess, TailModel};
use crate::theory::{self, transverse};
use std::path::{Path, PathBuf};

/// Largest q of the shells whose ν(q) enter the mode-coupling ν ([`Case::nu`]): q ℓ ≈ 0.2 at
/// η = 0.2, where ν(q) is within its errors of its q → 0 limit.
pub const NU_Q_MAX: f64 = 0.7;

/// Phases of the first probe (scripts/diffusion-probe.sh): relaxation and production.
pub const PROBE_PHASES: (f64, f64) = (100.0, 50.0);

/// One reduced campaign of the study at one state point.
#[derive(Debug, Clone)]
pub struct Case {
    /// Campaign (folder) name.
    pub name: String,
    /// "global" or "local".
    pub pairing: String,
    /// N.
    pub n: usize,
    /// Volume fraction.
    pub eta: f64,
    /// Restitution.
    pub eps: f64,
    /// Relaxation and production time units.
    pub phases: (f64, f64),
    /// ψ(t) (`ensemble/vacf.parquet`).
    pub psi: XY,
    /// The MSD (`ensemble/msd.parquet`).
    pub msd: XY,
    /// Measured temperature and ξ0² (ensemble means).
    pub temperature: f64,
    /// ξ0² of the driving.
    pub xi0_sq: f64,
    /// ⟨d²⟩ of the kicked pairs (local pairs; NaN otherwise or when unknown).
    pub d2_mean: f64,
    /// The derived rows of this state point.
    pub derived: Vec<DerivedRow>,
}

impl Case {
    /// The single derived row `quantity` (q-independent) or at the smallest shell.
    pub fn row(&self, quantity: &str) -> Option<&DerivedRow> {
        self.derived
            .iter()
            .filter(|r| r.quantity == quantity)
            .min_by(|a, b| a.q.total_cmp(&b.q))
    }

    /// (value, jackknife error) of [`Self::row`], NaN when absent.
    pub fn value(&self, quantity: &str) -> (f64, f64) {
        self.row(quantity).map_or((f64::NAN, f64::NAN), |r| {
            (r.est.value, r.est.sigma_jackknife)
        })
    }

    /// Box side L = (N π/(6η))^{1/3} (a = 1).
    pub fn box_length(&self) -> f64 {
        (self.n as f64 * std::f64::consts::PI / (6.0 * self.eta)).cbrt()
    }

    /// ν for the mode-coupling curves: the error-weighted mean of `nu_T` over the shells with
    /// q ≤ [`NU_Q_MAX`] (the smallest shell alone has the largest error: ±7 % at N = 16000),
    /// else Enskog's elastic ν.
    pub fn nu(&self) -> f64 {
        let (mut sw, mut swv) = (0.0, 0.0);
        for r in self
            .derived
            .iter()
            .filter(|r| r.quantity == "nu_T" && r.q <= NU_Q_MAX)
        {
            let (v, e) = (r.est.value, r.est.sigma_jackknife);
            if v.is_finite() && v > 0.0 && e.is_finite() && e > 0.0 {
                sw += 1.0 / (e * e);
                swv += v / (e * e);
            }
        }
        if sw > 0.0 {
            swv / sw
        } else {
            theory::enskog::enskog_elastic(self.eta, self.temperature).eta_s
                / theory::number_density(self.eta)
        }
    }

    /// ν(q) from C_T at the shell nearest to q, else [`Self::nu`].
    pub fn nu_at(&self, q: f64) -> f64 {
        self.derived
            .iter()
            .filter(|r| r.quantity == "nu_T" && r.est.value.is_finite() && r.est.value > 0.0)
            .min_by(|a, b| (a.q - q).abs().total_cmp(&(b.q - q).abs()))
            .map_or_else(|| self.nu(), |r| r.est.value)
    }

    /// The mode-coupling model of this case (module docs).
    pub fn tail_model(&self) -> TailModel {
        let (d, _) = self.value("D_secant");
        let excess = if self.xi0_sq <= 0.0 {
            Excess::None
        } else if self.pairing == "local" {
            Excess::Local {
                // NaN when unknown: the curves and tables then show no value.
                d2_mean: self.d2_mean,
            }
        } else {
            Excess::Global {
                a1: self.phases.0,
                a2: self.phases.0 + self.phases.1,
            }
        };
        TailModel {
            n0: theory::number_density(self.eta),
            box_length: self.box_length(),
            t0: self.temperature,
            nu: self.nu(),
            d_self: if d.is_finite() { d } else { 0.0 },
            xi0_sq: self.xi0_sq,
            excess,
        }
    }

    /// The closed-form C_T(q,0) of [`transverse::ct_static`] with this case's T, ξ0², ν(q) and
    /// pairing (local: pairs at the separation √⟨d²⟩), relaxed for the age of the modes
    /// (1 − e^{−2νq²A} at the middle of the production).
    pub fn ct_closed_form(&self, q: f64) -> f64 {
        self.ct_closed_form_with(q, self.nu_at(q))
    }

    /// [`Self::ct_closed_form`] with a given ν (the smooth curve of the figure: [`Self::nu`]).
    pub fn ct_closed_form_with(&self, q: f64, nu: f64) -> f64 {
        let pairing = if self.pairing == "local" {
            transverse::Pairing::LocalShell {
                d: self.d2_mean.sqrt(),
            }
        } else {
            transverse::Pairing::Global
        };
        let stationary =
            transverse::ct_static(self.temperature, self.xi0_sq, nu, pairing, q) - self.temperature;
        let age = self.phases.0 + 0.5 * self.phases.1;
        self.temperature + stationary * (1.0 - (-2.0 * nu * q * q * age).exp())
    }
}

/// The study: every case found under `results/diffusion/`.
#[derive(Debug, Clone, Default)]
pub struct Study {
    /// All cases, campaign by campaign.
    pub cases: Vec<Case>,
    /// (campaign, CPU seconds, wall seconds) from `cost.tsv`.
    pub costs: Vec<(String, f64, f64)>,
}

impl Study {
    /// The cases of one campaign (name) at (η, ε).
    pub fn case(&self, name: &str, eta: f64, eps: f64) -> Option<&Case> {
        self.cases
            .iter()
            .find(|c| c.name == name && c.eta == eta && c.eps == eps)
    }
}

/// The file beside a campaign's tables that keeps ⟨d²⟩ of its kicks once the run files are
/// gone (written by [`make`]): one line "η ε ⟨d²⟩" per state point.
const KICK_FILE: &str = "kick_d2_mean.txt";

/// ⟨d²⟩ of the kicked pairs averaged over the run summaries of a local-pairing campaign, or from
/// [`KICK_FILE`] when the runs are not on disk (NaN if neither is).
fn kick_d2(root: &Path, eta: f64, eps: f64) -> f64 {
    let dir = root
        .join("runs")
        .join(crate::campaign::plan::point_dir(eta, eps));
    let Ok(entries) = std::fs::read_dir(&dir) else {
        let text = std::fs::read_to_string(root.join("tables").join(KICK_FILE)).unwrap_or_default();
        return text
            .lines()
            .filter_map(|l| {
                let f: Vec<f64> = l
                    .split_whitespace()
                    .filter_map(|x| x.parse().ok())
                    .collect();
                (f.len() == 3 && f[0] == eta && f[1] == eps).then(|| f[2])
            })
            .next()
            .unwrap_or(f64::NAN);
    };
    let mut v = Vec::new();
    for e in entries.flatten() {
        let Ok(text) = std::fs::read_to_string(e.path().join("run.json")) else {
            continue;
        };
        let Ok(j) = serde_json::from_str::<serde_json::Value>(&text) else {
            continue;
        };
        if let Some(x) = j["summary"]["kick_d2_mean"].as_f64() {
            v.push(x);
        }
    }
    if v.is_empty() {
        f64::NAN
    } else {
        v.iter().sum::<f64>() / v.len() as f64
    }
}

/// Load one reduced campaign folder of the study; `None` if it is not reduced.
fn load_folder(
    root: &Path,
    name: &str,
    pairing: &str,
    phases: impl Fn(f64, f64) -> (f64, f64),
) -> Result<Vec<Case>, PaperError> {
    let ens = root.join("ensemble");
    let Some(scalars) = Tab::read(&ens.join("scalars.parquet"))? else {
        return Ok(Vec::new());
    };
    let derived = Derived::read(&root.join("tables").join("derived.parquet"))?;
    let vacf = Tab::read(&ens.join("vacf.parquet"))?;
    let msd = Tab::read(&ens.join("msd.parquet"))?;
    let n = vacf
        .as_ref()
        .or(msd.as_ref())
        .and_then(|t| t.table.u64_column("n").and_then(|c| c.first().copied()))
        .unwrap_or(0);
    let mut points: Vec<(f64, f64)> = derived.rows.iter().map(|r| (r.eta, r.eps)).collect();
    points.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    points.dedup();
    let mut out: Vec<Case> = Vec::new();
    for (eta, eps) in points {
        let curve = |t: &Option<Tab>, value: &str| -> Result<XY, PaperError> {
            t.as_ref().map_or(Ok(XY::default()), |t| {
                t.curve("t", value, eta, eps, None, None)
            })
        };
        out.push(Case {
            name: name.to_string(),
            pairing: pairing.to_string(),
            n: n as usize,
            eta,
            eps,
            phases: phases(eta, eps),
            psi: curve(&vacf, "value")?,
            msd: curve(&msd, "msd")?,
            temperature: scalars.scalar(eta, eps, "temperature")?.0,
            xi0_sq: scalars.scalar(eta, eps, "xi0_sq")?.0,
            d2_mean: if pairing == "local" {
                kick_d2(root, eta, eps)
            } else {
                f64::NAN
            },
            derived: derived
                .rows
                .iter()
                .filter(|r| r.eta == eta && r.eps == eps)
                .cloned()
                .collect(),
        });
        if let Some(c) = out.last_mut() {
            secant_from_means(c);
        }
    }
    Ok(out)
}

/// The lags (t_a, t_b) of the secant D_secant on the MSD's lags `t` (as `campaign tables`).
pub fn secant_window(t: &[f64]) -> Option<(f64, f64)> {
    let t_last = *t.last()?;
    let want = t_last / crate::campaign::derived::SECANT_SPAN;
    let a = (0..t.len()).min_by(|&i, &j| (t[i] - want).abs().total_cmp(&(t[j] - want).abs()))?;
    (t[a] < t_last).then_some((t[a], t_last))
}

/// The mode-coupling finite-box term of D_secant: the mean over the secant's window of
/// D(L, t) − D(∞, t) ([`TailModel::box_correction`]); D_secant minus it is the infinite-box D
/// at the same window (the Yeh–Hummer term is its t → ∞ limit for the elastic fluid).
pub fn secant_box_term(c: &Case) -> Option<f64> {
    let (ta, tb) = secant_window(&c.msd.x)?;
    let m = c.tail_model();
    let k = 12;
    let h = (tb - ta) / k as f64;
    let f: Vec<f64> = (0..=k)
        .map(|i| m.box_correction(ta + h * i as f64))
        .collect();
    let trap = h * (f.iter().sum::<f64>() - 0.5 * (f[0] + f[k]));
    Some(trap / (tb - ta))
}

/// Folders reduced before `D_secant` existed (the first probe, whose run files are gone): the
/// same secant from the ensemble means, with the error of the difference taken as the two
/// standard errors added in quadrature (an upper bound: the two lags are positively correlated).
fn secant_from_means(c: &mut Case) {
    if c.row("D_secant").is_some() || c.msd.x.len() < 2 {
        return;
    }
    let t = &c.msd.x;
    let Some((ta, _)) = secant_window(t) else {
        return;
    };
    let (a, b) = (t.iter().position(|&x| x == ta).unwrap_or(0), t.len() - 1);
    let dt = 6.0 * (t[b] - t[a]);
    let value = (c.msd.y[b] - c.msd.y[a]) / dt;
    let sigma = c.msd.err[b].hypot(c.msd.err[a]) / dt;
    let n_runs = c.row("D").map_or(0, |r| r.n_runs);
    c.derived.push(DerivedRow {
        eta: c.eta,
        eps: c.eps,
        quantity: "D_secant".into(),
        q_target: f64::NAN,
        q: f64::NAN,
        est: crate::analysis::Estimate {
            value,
            sigma_cov: sigma,
            sigma_jackknife: sigma,
        },
        n_runs,
        note: format!(
            "secant of the ensemble-mean MSD between t = {:.3} and {:.3} (error: the two SEMs in quadrature, an upper bound)",
            t[a], t[b]
        ),
    });
}

/// The campaigns of the study, in the order of `scripts/diffusion-study.sh`.
pub const CAMPAIGNS: [&str; 5] = [
    "diffusion-tails-global",
    "diffusion-tails-local",
    "diffusion-size-N200000",
    "diffusion-eta-global",
    "diffusion-eta-local",
];

/// Load the study from `results/diffusion/` with the campaign files from `campaigns`.
pub fn load(results: &Path, campaigns: &Path) -> Result<Study, PaperError> {
    let dir = results.join("diffusion");
    let mut study = Study::default();
    for name in CAMPAIGNS {
        let file = campaigns.join(format!("{name}.toml"));
        if !file.exists() {
            continue;
        }
        let c = Campaign::load(&file).map_err(|e| PaperError::Study {
            path: file.clone(),
            reason: crate::campaign::error::chain(&e),
        })?;
        let pairing = if c.driving.pairing.is_global() {
            "global"
        } else {
            "local"
        };
        let phases = |eta: f64, eps: f64| {
            let p = c.phases_at(eta, eps);
            (p.t_relax, p.t_run)
        };
        study
            .cases
            .extend(load_folder(&dir.join(name), name, pairing, phases)?);
    }
    for n in [2000, 16000, 128000] {
        for pairing in ["global", "local"] {
            let name = format!("probe-N{n}-{pairing}");
            study
                .cases
                .extend(load_folder(&dir.join(&name), &name, pairing, |_, _| {
                    PROBE_PHASES
                })?);
        }
    }
    // ⟨d²⟩ of the kicks depends on the state (the nearest-neighbour distances at η), not on N:
    // local cases without their own (the first probe's, whose run files are gone) take it from
    // a local campaign of the study at the same (η, ε).
    let known: Vec<(f64, f64, f64)> = study
        .cases
        .iter()
        .filter(|c| c.d2_mean.is_finite())
        .map(|c| (c.eta, c.eps, c.d2_mean))
        .collect();
    for c in study.cases.iter_mut().filter(|c| c.pairing == "local") {
        if !c.d2_mean.is_finite()
            && let Some(&(_, _, d2)) = known.iter().find(|k| k.0 == c.eta && k.1 == c.eps)
        {
            c.d2_mean = d2;
        }
    }
    if let Ok(text) = std::fs::read_to_string(dir.join("cost.tsv")) {
        for line in text.lines() {
            let f: Vec<&str> = line.split('\t').collect();
            if f.len() >= 4 {
                let num = |s: &str| s.trim().parse::<f64>().unwrap_or(f64::NAN);
                study.costs.push((f[0].to_string(), num(f[2]), num(f[3])));
            }
        }
    }
    Ok(study)
}

fn pm(v: (f64, f64), decimals: usize) -> String {
    if v.0.is_finite() {
        pm_fixed(v.0, v.1, decimals)
    } else {
        "–".into()
    }
}

/// The local slope of the MSD, D(t) = Δ⟨Δr²⟩/(6Δt) between neighbouring lags, at the
/// geometric mid-points, with the error of the difference of two (correlated, so overstated)
/// standard errors.
pub fn local_slope(msd: &XY) -> XY {
    let mut out = XY::default();
    for k in 1..msd.x.len() {
        let (t0, t1) = (msd.x[k - 1], msd.x[k]);
        if t0 <= 0.0 {
            continue;
        }
        out.x.push((t0 * t1).sqrt());
        out.y.push((msd.y[k] - msd.y[k - 1]) / (6.0 * (t1 - t0)));
        out.err
            .push(msd.err[k].hypot(msd.err[k - 1]) / (6.0 * (t1 - t0)));
    }
    out
}

/// The running Green–Kubo integral D(t) = ∫₀^t ψ of a ψ curve ([`crate::analysis::green_kubo`],
/// the rule of `D_GK`), from the first lag after t = 0; empty if the curve does not start at 0.
pub fn running_integral(psi: &XY) -> XY {
    let Ok(g) = crate::analysis::green_kubo(&psi.x, &psi.y) else {
        return XY::default();
    };
    XY {
        x: psi.x[1..].to_vec(),
        y: g[1..].to_vec(),
        err: vec![f64::NAN; g.len() - 1],
    }
}

/// The effective exponent of the mode-coupling ψ on the lags of the measured tail fit (the
/// window of [`crate::analysis::tail_window`] with the options of `campaign tables`).
pub fn mc_exponent(c: &Case) -> Option<f64> {
    use crate::analysis::{TailOptions, fit_line, tail_window};
    let opts = TailOptions::starting_at(
        crate::campaign::derived::TAIL_START / theory::omega_e(c.eta, 1.0),
    );
    let (a, b) = tail_window(&c.psi.x, &c.psi.y, &c.psi.err, &opts).ok()?;
    let m = c.tail_model();
    let x: Vec<f64> = c.psi.x[a..b].iter().map(|t| t.ln()).collect();
    let y: Vec<f64> = c.psi.x[a..b].iter().map(|&t| m.psi(t).ln()).collect();
    let f = fit_line("psi_tail", &x, &y, &vec![1.0; x.len()], false).ok()?;
    Some(-f.slope)
}

/// The Markdown tables of the study (`tables.md`).
pub fn tables(study: &Study) -> String {
    let mut md = String::from(
        "# Diffusion study — generated tables (`granfluid diffusion`)\n\n\
         Errors: jackknife over the runs (Student t for few runs: read ± as one standard error \
         of n − 1 degrees of freedom). D = automatic MSD window, D_secant = MSD secant over \
         [t_last/5, t_last] (t = [3.75, 20] in the size and η studies, [8, 40] in the tails), D_GK = ∫₀^t_last ψ, α = tail exponent of ψ ≈ A t^−α.\n\n",
    );
    // 1. Tails.
    md.push_str("## The tail of ψ(t) (η = 0.2)\n\n");
    let mut t = MdTable::new(&[
        "campaign",
        "N",
        "ε",
        "runs",
        "T",
        "α (fit)",
        "α of mode coupling (same lags)",
        "A (fit)",
        "fit window",
        "ψ(t) / MC at t = 4, 8, 16",
    ]);
    for c in study
        .cases
        .iter()
        .filter(|c| c.name.starts_with("diffusion-tails") || c.name.starts_with("diffusion-size"))
    {
        let m = c.tail_model();
        let ratio = [4.0, 8.0, 16.0]
            .iter()
            .map(|&x| {
                let k = c.psi.x.iter().position(|&t| t >= x);
                k.map_or("–".into(), |k| {
                    format!(
                        "{:.2} ± {:.2}",
                        c.psi.y[k] / m.psi(c.psi.x[k]),
                        c.psi.err[k] / m.psi(c.psi.x[k])
                    )
                })
            })
            .collect::<Vec<_>>()
            .join(", ");
        let alpha = c.row("psi_alpha");
        let alpha_mc = mc_exponent(c).map_or("–".into(), |a| format!("{a:.3}"));
        t.row(&[
            c.name.clone(),
            c.n.to_string(),
            format!("{}", c.eps),
            alpha.map_or("–".into(), |r| r.n_runs.to_string()),
            format!("{:.4}", c.temperature),
            pm(c.value("psi_alpha"), 3),
            alpha_mc,
            pm(c.value("psi_A"), 4),
            alpha.map_or("–".into(), |r| r.note.clone()),
            ratio,
        ]);
    }
    md.push_str(&t.finish());
    // 2. D against N.
    md.push_str("\n## D against N (η = 0.2)\n\n");
    let mut t = MdTable::new(&[
        "N",
        "L",
        "pairing",
        "ε",
        "runs",
        "relax / run",
        "D_secant",
        "+ Yeh–Hummer",
        "MC box term at the window",
        "D_secant − MC box term",
        "D (auto window)",
        "D_GK",
        "C_T(q_min,0)/T (measured)",
        "closed form",
    ]);
    let mut size: Vec<&Case> = study
        .cases
        .iter()
        .filter(|c| c.name.starts_with("probe-") || c.name.starts_with("diffusion-size"))
        .collect();
    size.sort_by(|a, b| {
        (a.pairing.as_str(), a.eps, a.n)
            .partial_cmp(&(b.pairing.as_str(), b.eps, b.n))
            .expect("finite")
    });
    for c in size {
        let ds = c.value("D_secant");
        let yh = if c.eps == 1.0 {
            let eta_s = theory::enskog::enskog_elastic(c.eta, c.temperature).eta_s;
            pm(
                (
                    theory::enskog::d_infinite(ds.0, c.temperature, eta_s, c.box_length()),
                    ds.1,
                ),
                4,
            )
        } else {
            "–".into()
        };
        let ct = c.row("C_T0");
        let bt = secant_box_term(c);
        t.row(&[
            c.n.to_string(),
            format!("{:.1}", c.box_length()),
            c.pairing.clone(),
            format!("{}", c.eps),
            c.row("D").map_or("–".into(), |r| r.n_runs.to_string()),
            format!("{} / {}", c.phases.0, c.phases.1),
            pm(ds, 4),
            yh,
            bt.map_or("–".into(), |b| format!("{b:+.4}")),
            bt.map_or("–".into(), |b| pm((ds.0 - b, ds.1), 4)),
            pm(c.value("D"), 4),
            pm(c.value("D_GK"), 4),
            ct.map_or("–".into(), |r| {
                format!(
                    "{} (q = {:.3})",
                    pm_fixed(
                        r.est.value / c.temperature,
                        r.est.sigma_jackknife / c.temperature,
                        2
                    ),
                    r.q
                )
            }),
            ct.map_or("–".into(), |r| {
                format!("{:.2}", c.ct_closed_form(r.q) / c.temperature)
            }),
        ]);
    }
    md.push_str(&t.finish());
    // 3. D against η.
    md.push_str("\n## D against η (N = 16000)\n\n");
    let mut t = MdTable::new(&[
        "η",
        "ε",
        "pairing",
        "runs",
        "T",
        "D (auto window)",
        "D_secant",
        "D_GK",
        "α",
        "Garzó",
        "Enskog driven",
        "Enskog elastic",
    ]);
    for c in study
        .cases
        .iter()
        .filter(|c| c.name.starts_with("diffusion-eta"))
    {
        t.row(&[
            format!("{}", c.eta),
            format!("{}", c.eps),
            c.pairing.clone(),
            c.row("D").map_or("–".into(), |r| r.n_runs.to_string()),
            format!("{:.4}", c.temperature),
            pm(c.value("D"), 4),
            pm(c.value("D_secant"), 4),
            pm(c.value("D_GK"), 4),
            pm(c.value("psi_alpha"), 2),
            format!("{:.4}", theory::d_garzo(c.eta, c.eps, c.temperature)),
            format!(
                "{:.4}",
                theory::d_enskog_driven(c.eta, c.eps, c.temperature)
            ),
            format!("{:.4}", theory::d_enskog_elastic(c.eta, c.temperature)),
        ]);
    }
    md.push_str(&t.finish());
    // 4. C_T(q,0) and ν(q).
    md.push_str("\n## C_T(q,0) and ν(q) against the closed forms\n\n");
    let mut t = MdTable::new(&[
        "campaign",
        "η",
        "ε",
        "q",
        "C_T(q,0)/T",
        "closed form",
        "pull",
        "ν(q) from C_T",
        "ν Enskog elastic",
        "ν Garzó",
    ]);
    for c in study
        .cases
        .iter()
        .filter(|c| c.name.starts_with("diffusion-tails") || c.name.starts_with("diffusion-eta"))
    {
        let mut rows: Vec<&DerivedRow> =
            c.derived.iter().filter(|r| r.quantity == "C_T0").collect();
        rows.sort_by(|a, b| a.q.total_cmp(&b.q));
        for r in rows {
            let nu = c
                .derived
                .iter()
                .find(|x| x.quantity == "nu_T" && x.q_target == r.q_target)
                .map(|x| (x.est.value, x.est.sigma_jackknife));
            let closed = c.ct_closed_form(r.q);
            let n0 = theory::number_density(c.eta);
            t.row(&[
                c.name.clone(),
                format!("{}", c.eta),
                format!("{}", c.eps),
                format!("{:.3}", r.q),
                pm_fixed(
                    r.est.value / c.temperature,
                    r.est.sigma_jackknife / c.temperature,
                    3,
                ),
                format!("{:.3}", closed / c.temperature),
                format!("{:+.1}", (r.est.value - closed) / r.est.sigma_jackknife),
                nu.map_or("–".into(), |v| pm(v, 3)),
                format!(
                    "{:.3}",
                    theory::enskog::enskog_elastic(c.eta, c.temperature).eta_s / n0
                ),
                format!(
                    "{:.3}",
                    theory::TransportTheory::Garzo
                        .coefficients(c.eta, c.eps, c.temperature)
                        .eta_s
                        / n0
                ),
            ]);
        }
    }
    md.push_str(&t.finish());
    md.push_str(
        "\nThe closed form is T + ξ0² g(q)/(2νq²) (1 − e^{−2νq²A}) with the run's T and ξ0², ν = \
         ν(q) from C_T at that shell (Enskog's where not measured), g = 1 (global) or 1 − sin(qd)/(qd) with \
         d = √⟨d²⟩ of the kicked pairs (local), and A the modes' age at mid-production. The pull \
         is (measured − closed form)/σ.\n",
    );
    // 5. Costs.
    if !study.costs.is_empty() {
        md.push_str("\n## CPU cost (2-vCPU Xeon, `scripts/diffusion-study.sh`)\n\n");
        let mut t = MdTable::new(&["campaign", "CPU s", "wall s"]);
        for (name, cpu, wall) in &study.costs {
            t.row(&[name.clone(), format!("{cpu:.0}"), format!("{wall:.0}")]);
        }
        md.push_str(&t.finish());
    }
    md
}

/// Figures and tables of the study into `results/diffusion/{figures/, tables.md}`; returns the
/// files written.
pub fn make(results: &Path, campaigns: &Path) -> Result<Vec<PathBuf>, PaperError> {
    let study = load(results, campaigns)?;
    let root = results.join("diffusion");
    let mut files = Vec::new();
    // Keep the local pairs' ⟨d²⟩ beside their tables (the run files are not committed).
    for name in CAMPAIGNS {
        let lines: String = study
            .cases
            .iter()
            .filter(|c| c.name == name && c.d2_mean.is_finite())
            .map(|c| format!("{} {} {}\n", c.eta, c.eps, c.d2_mean))
            .collect();
        if !lines.is_empty() {
            let p = root.join(name).join("tables").join(KICK_FILE);
            granfluid_io::write_atomic(&p, lines.as_bytes())?;
            files.push(p);
        }
    }
    for f in super::figures::diffusion::all(&study) {
        let path = root.join("figures").join(format!("{}.png", f.stem));
        let twins =
            granfluid_plot::render_twins(&f.figure, &path).map_err(|e| PaperError::Plot {
                stem: f.stem.clone(),
                source: e,
            })?;
        files.extend(twins);
    }
    let p = root.join("tables.md");
    granfluid_io::write_atomic(&p, tables(&study).as_bytes())?;
    files.push(p);
    Ok(files)
}
