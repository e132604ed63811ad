//! Sec. VI, generalized hydrodynamics: S(q,ω) against the closed form of Eqs.
//! (S8fitnumerator, S8fitdenominator) fitted with D_T and ν_l free, and the fitted D_T(q),
//! ν_l(q) against the crossover q_c, from the collective campaign's `sqw` and derived `D_T`,
//! `nu_l`.

use super::units;
use super::{
    Fig, Part, eta_eps, has, lin_grid, line, nearest, of_omega, over_q, panel, points, shells,
    with_err,
};
use crate::paper::PaperError;
use crate::paper::data::XY;
use crate::schema::DerivedRow;
use crate::theory::hydro::HydroModel;
use crate::theory::q_c;
use granfluid_plot::{Arrow, Axis, LegendPos, Panel, Style};

/// One S(q,ω) figure of the paper: η, ε, the q range (from, to) and the figure label.
type SqwFig = (f64, f64, f64, f64, &'static str);

/// The paper's S(q,ω) figures.
const SQW_FIGS: [SqwFig; 4] = [
    (0.05, 0.8, 0.2, 0.5, "Sofom_eta005eps08q02-05"),
    (0.05, 0.8, 1.0, 3.0, "Sofom_eta005eps08q1-3"),
    (0.2, 0.9, 0.5, 0.7, "Sofom_eta02eps09q05-07"),
    (0.2, 0.9, 0.8, 1.5, "Sofom_eta02eps09q08-15"),
];

/// The Sec. VI figures the campaign supports, in the paper's order.
pub(super) fn all(c: &Part) -> Result<Vec<Fig>, PaperError> {
    let mut v = Vec::new();
    for f in SQW_FIGS {
        v.extend(sqw_fit(c, f)?);
    }
    v.extend(transport_of_q(c, "D_T", "DTofq")?);
    v.extend(transport_of_q(c, "nu_l", "nulofq")?);
    Ok(v)
}

/// The q_target values within [lo, hi] (with 5 % slack), or the nearest one if none is.
fn q_range(avail: &[f64], lo: f64, hi: f64) -> Vec<f64> {
    let v: Vec<f64> = avail
        .iter()
        .copied()
        .filter(|&q| q >= lo * 0.95 && q <= hi * 1.05)
        .collect();
    if v.is_empty() {
        nearest(avail, lo).into_iter().collect()
    } else {
        v
    }
}

/// The ω range of the peaks of S(q,ω): 1.3 × the largest ω ≥ 0 where S is still at 2 % of its
/// maximum (at least 1.3 × 10⁻³).
fn peak_range(d: &XY) -> f64 {
    let smax = d.y.iter().copied().fold(0.0, f64::max);
    d.x.iter()
        .zip(&d.y)
        .filter(|(w, s)| **w >= 0.0 && **s >= 0.02 * smax)
        .map(|(w, _)| *w)
        .fold(0.0, f64::max)
        .max(1e-3)
        * 1.3
}

/// Figs. Sofom_*: S(q,ω) (unwindowed transform of F(q,t)) at one (η, ε), one panel per shell
/// in q = lo–hi, with the closed form of Eqs. (S8fitnumerator, S8fitdenominator) at the fitted
/// D_T and ν_l.
fn sqw_fit(c: &Part, (eta, eps, lo, hi, stem): SqwFig) -> Result<Option<Fig>, PaperError> {
    let Some(t) = &c.sqw else { return Ok(None) };
    if !(c.eta.contains(&eta) && c.eps.contains(&eps)) {
        return Ok(None);
    }
    let Ok(model) = HydroModel::new(eta, eps, 1.0) else {
        return Ok(None);
    };
    let qs = q_range(&t.q_targets(eta, eps)?, lo, hi);
    let mut panels = Vec::new();
    for (_, q, qm) in shells(t, eta, eps, &qs)? {
        let d = of_omega(t, eta, eps, q)?;
        let fit = (
            c.derived.one(eta, eps, "D_T", Some(q)),
            c.derived.one(eta, eps, "nu_l", Some(q)),
        );
        panels.push(sqw_panel(&d, qm, &model, fit));
    }
    if panels.is_empty() {
        return Ok(None);
    }
    let columns = panels.len().min(2);
    let shells_list: Vec<String> = qs.iter().map(|q| format!("{q}")).collect();
    let caption = format!(
        "S(q,ω) at η = {eta}, ε = {eps}, q = {lo}–{hi} (available shells {}): simulation (unwindowed transform of F(q,t), standard errors over runs) and the fit of fluctuating hydrodynamics, paper Eqs. (33)-(34), with D_T, ν_l free.",
        shells_list.join(", ")
    );
    Ok(Some(Fig::grid(stem, caption, panels, columns)))
}

/// One panel of Figs. Sofom_*: the simulated S(q,ω) `d` of the shell of mean |q| `qm` over the
/// range of its peaks and, where both fitted values (D_T, ν_l) are finite, the closed form with
/// them, quoted in the note.
fn sqw_panel(
    d: &XY,
    qm: f64,
    model: &HydroModel,
    fit: (Option<&DerivedRow>, Option<&DerivedRow>),
) -> Panel {
    let w_hi = peak_range(d);
    let dk = d.where_x(|w| (0.0..=w_hi).contains(&w));
    let mut sv = vec![with_err("simulation", &dk, Style::OpenPoints, 0)];
    let mut note = None;
    if let (Some(a), Some(b)) = fit
        && a.est.value.is_finite()
        && b.est.value.is_finite()
    {
        let s = |w: f64| model.s_closed(qm, w, a.est.value, b.est.value);
        sv.push(line("fit", lin_grid(0.0, w_hi, 200), s, Style::Line, 1));
        note = Some(format!(
            "D_T = {}\nν_l = {}",
            crate::render::pm_sig(a.est.value, a.est.sigma_jackknife),
            crate::render::pm_sig(b.est.value, b.est.sigma_jackknife)
        ));
    }
    let title = format!("q = {qm:.2}");
    let p = panel(
        title,
        Axis::lin(units::OMEGA),
        Axis::lin("S(q, ω) [a√(m/T)]"),
        LegendPos::Auto,
        sv,
    );
    Panel { note, ..p }
}

/// Figs. DTofq, nulofq: the transport coefficient D_T(q) or ν_l(q) (`quantity` `D_T`, `nu_l`)
/// from the S(q,ω) fits for every (η, ε), with arrows at the crossover q_c(η, ε) of
/// Eq. (eq:qc).
fn transport_of_q(c: &Part, quantity: &str, stem: &str) -> Result<Option<Fig>, PaperError> {
    if !has(c, quantity) {
        return Ok(None);
    }
    let sym = if quantity == "D_T" { "D_T" } else { "ν_l" };
    let mut sv = Vec::new();
    for (ci, eta, eps) in points(c) {
        let style = if eps == 0.8 {
            Style::LinePoints
        } else if eps == 0.9 {
            Style::Points
        } else {
            Style::OpenPoints
        };
        let cv = over_q(c, eta, eps, quantity);
        sv.push(with_err(eta_eps(eta, eps), &cv, style, ci));
    }
    let arrows = points(c)
        .filter(|&(_, _, eps)| eps < 1.0)
        .map(|(ci, eta, eps)| Arrow {
            x: q_c(eta, eps),
            label: format!("{eps}"),
            color: ci,
        })
        .collect();
    let title = format!("{sym}(q) from the S(q,ω) fits");
    let x = Axis::log(units::Q).range(0.1, 4.0);
    let p = panel(
        title,
        x,
        Axis::log(format!("{sym}(q) [a√(T/m)]")),
        LegendPos::Auto,
        sv,
    );
    let caption = format!(
        "{sym}(q) from the fits to S(q,ω) (jackknife errors) for all η (colour) and ε = 0.8 (filled, joined), 0.9 (filled), 1.0 (open); the arrows mark the crossover wave number q_c(η, ε) of paper Eq. (32), labelled with ε."
    );
    let note = Some("arrows: crossover wave number q_c(η, ε),\nlabelled with ε".to_string());
    Ok(Some(Fig::single(
        stem,
        caption,
        Panel { arrows, note, ..p },
    )))
}
