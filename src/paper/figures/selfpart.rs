//! Sec. III, the self part: F_incoh(q,t), its relaxation time τ, the MSD, the Gaussian
//! approximation, the self-diffusion constant D(η) and time–density superposition, from the
//! self campaign's `msd`, `fs` and derived `tau`, `D`.

use super::units;
use super::{
    Fig, Part, eta_eps, has, lin_grid, line, log_grid, of_t, or_first, over_eta, panel, point,
    points, rows_xy, series, shells, style_of, with_err, with_n,
};
use crate::paper::PaperError;
use crate::paper::data::{Tab, XY};
use crate::theory::{d_enskog_driven, d_enskog_elastic, d_garzo};
use granfluid_plot::{Axis, LegendPos, Series, Style};

/// The Sec. III figures the campaign supports, in the paper's order.
pub(super) fn all(s: &Part) -> Result<Vec<Fig>, PaperError> {
    let figs = [
        fsqt(s)?,
        tau(s)?,
        msd_eps08(s)?,
        gaussian(s)?,
        d_of_eta(s)?,
        superpos(s)?,
    ];
    Ok(figs.into_iter().flatten().collect())
}

/// Drop the t = 0 point (log time axes).
fn positive_x(c: XY) -> XY {
    c.where_x(|x| x > 0.0)
}

/// The main q of F_incoh: the largest requested q (≈ the first peak of S(q)).
fn main_q(fs: &Tab, eta: f64, eps: f64) -> Result<Option<f64>, PaperError> {
    Ok(fs.q_targets(eta, eps)?.last().copied())
}

/// A column of `msd.parquet` (`msd`, `alpha2`) against the lag t > 0.
fn of_lag(msd: &Tab, value: &str, eta: f64, eps: f64) -> Result<XY, PaperError> {
    Ok(positive_x(msd.curve("t", value, eta, eps, None, None)?))
}

/// The F_incoh axis of Figs. fsqt, Gaussian and superpos.
fn f_incoh_axis() -> Axis {
    Axis::lin("F_{incoh}(q, t)").range(0.0, 1.02)
}

/// Fig. fsqt: the incoherent scattering function F_incoh(q,t) (Eq. fqtdef) at the main q, for
/// every (η, ε).
fn fsqt(s: &Part) -> Result<Option<Fig>, PaperError> {
    let Some(fs) = &s.fs else { return Ok(None) };
    let (mut sv, mut qs) = (Vec::new(), Vec::new());
    for (ci, eta, eps) in points(s) {
        let Some(q) = main_q(fs, eta, eps)? else {
            continue;
        };
        qs.push(fs.q_of(eta, eps, q)?);
        let c = positive_x(of_t(fs, eta, eps, q)?);
        sv.push(series(eta_eps(eta, eps), &c, style_of(eps), ci));
    }
    let qn = qs.first().copied().unwrap_or(f64::NAN);
    let title = format!("Incoherent scattering function, q = {qn:.2}");
    let p = panel(
        title,
        Axis::log(units::T),
        f_incoh_axis(),
        LegendPos::Auto,
        sv,
    );
    let caption = format!(
        "F_incoh(q,t) at q = {qn:.2} (first peak of S(q)) for all η (colour) and ε = 0.8 (solid), 0.9 (dashed), 1.0 (dash-dotted); N = {}.",
        s.n
    );
    Ok(Some(Fig::single("fsqt", caption, with_n(p, s))))
}

/// Fig. tau: the relaxation time τ(η) of F_incoh, defined by F_incoh(q, τ) = 1/e, per ε; one
/// panel at the main q and one at the smallest q.
fn tau(s: &Part) -> Result<Option<Fig>, PaperError> {
    let Some(fs) = &s.fs else { return Ok(None) };
    let avail = fs.q_targets(s.eta[0], s.eps[0])?;
    // The main q (first peak of S(q)) and the smallest q, where F_incoh decays diffusively.
    let mut qsel: Vec<f64> = avail.last().copied().into_iter().collect();
    if let Some(&q0) = avail.first()
        && !qsel.contains(&q0)
    {
        qsel.push(q0);
    }
    let mut panels = Vec::new();
    for &qt in &qsel {
        let (mut sv, mut qn) = (Vec::new(), f64::NAN);
        for (ci, &eps) in s.eps.iter().enumerate() {
            let rows = over_eta(s, eps, "tau", Some(qt));
            qn = rows.last().map_or(qn, |r| r.q);
            let c = rows_xy(&rows, |r| r.eta);
            sv.push(with_err(format!("ε = {eps}"), &c, Style::LinePoints, ci));
        }
        let title = format!("τ at q = {qn:.2}");
        let p = panel(
            title,
            Axis::lin("η"),
            Axis::log("τ [a√(m/T)]"),
            LegendPos::Auto,
            sv,
        );
        panels.push(with_n(p, s));
    }
    let caption = "Relaxation time τ of F_incoh (F_incoh(q,τ) = 1/e) against η per ε, at the main q (first peak of S(q), left) and at the smallest q (right); error bars: jackknife over the runs (smaller than the symbols).";
    let n = panels.len();
    Ok(Some(Fig::grid("tau", caption, panels, n)))
}

/// Fig. msdeps08: the mean-square displacement ⟨Δr²(t)⟩ (Eq. msd) at ε = 0.8 for every η, with
/// the ballistic limit 3T t².
fn msd_eps08(s: &Part) -> Result<Option<Fig>, PaperError> {
    let Some(msd) = &s.msd else { return Ok(None) };
    let eps = or_first(&s.eps, 0.8);
    let (mut sv, mut tmin) = (Vec::new(), f64::INFINITY);
    for (ci, &eta) in s.eta.iter().enumerate() {
        let c = of_lag(msd, "msd", eta, eps)?;
        tmin = tmin.min(c.x.first().copied().unwrap_or(f64::INFINITY));
        sv.push(with_err(format!("η = {eta}"), &c, Style::Line, ci));
    }
    // Guide: the ballistic 3T t² (T = 1) over three decades from the first lag.
    if tmin.is_finite() {
        let t = log_grid(tmin, 30);
        sv.push(line(
            "3T t² (ballistic)",
            t,
            |t| 3.0 * t * t,
            Style::Dashed,
            6,
        ));
    }
    let title = format!("Mean-square displacement, ε = {eps}");
    let p = panel(
        title,
        Axis::log(units::T),
        Axis::log("⟨Δr²(t)⟩ [a²]"),
        LegendPos::Auto,
        sv,
    );
    let caption = format!(
        "Mean-square displacement ⟨Δr²(t)⟩ for ε = {eps} and all η, with the ballistic limit 3Tt²; N = {}.",
        s.n
    );
    // The paper's label at its ε = 0.8; another ε drawn gets its own name (msdeps09 for 0.9),
    // so that a file never claims data it does not show.
    let stem = format!("msdeps{}", format!("{eps}").replace('.', ""));
    Ok(Some(Fig::single(&stem, caption, with_n(p, s))))
}

/// Fig. Gaussian: F_incoh(q,t) at every q against its Gaussian approximation
/// exp(−q²⟨Δr²(t)⟩/6) (Eq. Gaussian) at η = 0.2, ε = 0.8; inset: the non-Gaussian parameter
/// α2(t) = 3⟨Δr⁴⟩/(5⟨Δr²⟩²) − 1 that measures the deviation.
fn gaussian(s: &Part) -> Result<Option<Fig>, PaperError> {
    let (Some(fs), Some(msd)) = (&s.fs, &s.msd) else {
        return Ok(None);
    };
    let (eta, eps) = point(s, 0.2, 0.8);
    let m = of_lag(msd, "msd", eta, eps)?;
    let mut sv = Vec::new();
    for (k, (ci, q, qm)) in shells(fs, eta, eps, &fs.q_targets(eta, eps)?)?
        .into_iter()
        .enumerate()
    {
        let f = positive_x(of_t(fs, eta, eps, q)?);
        sv.push(series(format!("q = {qm:.2}"), &f, Style::Line, ci));
        // Gaussian approximation on the MSD's lags (the self part samples both on one grid);
        // the legend names the dashed style once.
        let g = m.y.iter().map(|r2| (-qm * qm * r2 / 6.0).exp()).collect();
        let label = if k == 0 {
            "dashed: exp(−q²⟨Δr²⟩/6)"
        } else {
            ""
        };
        sv.push(Series::new(label, m.x.clone(), g, Style::Dashed, ci));
    }
    let title = format!("Gaussian approximation, η = {eta}, ε = {eps}");
    let main = panel(
        title,
        Axis::log(units::T),
        f_incoh_axis(),
        LegendPos::Auto,
        sv,
    );
    let a2 = vec![with_err(
        "",
        &of_lag(msd, "alpha2", eta, eps)?,
        Style::Line,
        6,
    )];
    let inset = panel(
        "α_2(t)",
        Axis::log(units::T),
        Axis::lin("α_2"),
        LegendPos::None,
        a2,
    );
    let runs = s
        .derived
        .one(eta, eps, "D", None)
        .map_or(f64::NAN, |r| r.n_runs as f64);
    let caption = format!(
        "F_incoh(q,t) (solid) and its Gaussian approximation exp(−q²⟨Δr²(t)⟩/6) (dashed) at η = {eta}, ε = {eps}, {runs} runs of N = {}; inset: the non-Gaussian parameter α2(t).",
        s.n
    );
    Ok(Some(
        Fig::single("Gaussian", caption, main).inset((0.28, 0.28), inset),
    ))
}

/// Fig. Dofeta: the self-diffusion constant D(η) from linear fits to the long-time MSD, per
/// ε < 1, against the driven Enskog D = 3T/[(1+ε)ω_E] and Garzó's D; inset: ε = 1 against the
/// elastic Enskog D.
fn d_of_eta(s: &Part) -> Result<Option<Fig>, PaperError> {
    if !has(s, "D") {
        return Ok(None);
    }
    // The theory curves span the campaign's η; with a single η they are short segments
    // (±5 %) around it, so that every line the legend lists is drawn.
    let (lo, hi) = (s.eta[0], s.eta[s.eta.len() - 1]);
    let fine = if hi > lo {
        lin_grid(lo, hi, 40)
    } else {
        lin_grid(0.95 * lo, 1.05 * lo, 4)
    };
    let data = |eps: f64| rows_xy(&over_eta(s, eps, "D", None), |r| r.eta);
    let mut sv = Vec::new();
    for (ci, &eps) in s.eps.iter().filter(|&&e| e < 1.0).enumerate() {
        let theory = |name: &str, d: fn(f64, f64, f64) -> f64, style: Style| {
            line(
                format!("{name} ε = {eps}"),
                fine.clone(),
                |h| d(h, eps, 1.0),
                style,
                ci,
            )
        };
        sv.push(with_err(
            format!("simulation ε = {eps}"),
            &data(eps),
            Style::LinePoints,
            ci,
        ));
        sv.push(theory("Enskog", d_enskog_driven, Style::Dashed));
        sv.push(theory("Garzó", d_garzo, Style::DashDot));
    }
    let (x, y) = (Axis::lin("η"), Axis::log("D [a√(T/m)]"));
    let main = panel(
        "Self-diffusion constant",
        x.clone(),
        y.clone(),
        LegendPos::Auto,
        sv,
    );
    let caption = format!(
        "Self-diffusion D from linear fits to the long-time MSD (symbols, jackknife errors) against η, with the driven Enskog D = 3T/[(1+ε)ω_E] (dashed) and Garzó's D (dash-dotted){}. N = {}.",
        if s.eps.contains(&1.0) {
            "; inset: ε = 1 with the elastic Enskog D"
        } else {
            ""
        },
        s.n
    );
    let fig = Fig::single("Dofeta", caption, main);
    if !s.eps.contains(&1.0) {
        return Ok(Some(fig));
    }
    let elastic = vec![
        with_err("", &data(1.0), Style::Points, 2),
        line("", fine, |h| d_enskog_elastic(h, 1.0), Style::Dashed, 2),
    ];
    let inset = panel("ε = 1", x, y, LegendPos::None, elastic);
    Ok(Some(fig.inset((0.42, 0.36), inset)))
}

/// Fig. superpos: time–density superposition, F_incoh(q, t/τ) at the main q and ε = 0.9 for every
/// η, with t scaled by the τ of Fig. tau.
fn superpos(s: &Part) -> Result<Option<Fig>, PaperError> {
    let Some(fs) = &s.fs else { return Ok(None) };
    let eps = or_first(&s.eps, 0.9);
    let (mut sv, mut qn) = (Vec::new(), f64::NAN);
    for (ci, &eta) in s.eta.iter().enumerate() {
        let Some(q) = main_q(fs, eta, eps)? else {
            continue;
        };
        let tau = s.derived.one(eta, eps, "tau", Some(q));
        let Some(r) = tau.filter(|r| r.est.value.is_finite()) else {
            continue;
        };
        qn = r.q;
        let c = positive_x(of_t(fs, eta, eps, q)?);
        let x = c.x.iter().map(|t| t / r.est.value).collect();
        sv.push(Series::new(format!("η = {eta}"), x, c.y, Style::Line, ci));
    }
    let title = format!("Time–density superposition, ε = {eps}");
    let p = panel(
        title,
        Axis::log("t / τ"),
        f_incoh_axis(),
        LegendPos::Auto,
        sv,
    );
    let caption = format!(
        "Time–density superposition: F_incoh(q, t/τ) at q = {qn:.2}, ε = {eps}, for all η."
    );
    Ok(Some(Fig::single("superpos", caption, p)))
}
