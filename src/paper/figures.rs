//! The paper's figures, drawn from the reduced tables alone (ensemble curves, derived values)
//! plus the closed-form theory curves of [`crate::theory`]. One function per figure; each returns
//! `None` when the campaigns at hand lack its data (e.g. the self campaign alone has no F(q,t)).
//!
//! Conventions: colour = η (in the order of the campaign), line style = ε (0.8 solid, 0.9 dashed,
//! 1.0 dash-dotted, others dotted as points); symbols with error bars (one jackknife or standard
//! error over the independent runs) are data, lines through them are for the eye unless stated.

use super::data::{Derived, Tab, XY};
use super::{PaperError, Sources};
use crate::theory::hydro::HydroModel;
use crate::theory::{d_enskog_driven, d_enskog_elastic, d_garzo, q_c};
use granfluid_plot::{Arrow, Axis, Figure, Inset, LegendPos, Panel, Series, Style};

/// A finished figure: file stem, caption for the report, and the figure.
pub struct Fig {
    /// File name without `.png` (the paper's figure label).
    pub stem: String,
    /// Caption (Markdown).
    pub caption: String,
    /// The figure.
    pub figure: Figure,
}

fn style_of(eps: f64) -> Style {
    if eps == 0.8 {
        Style::Line
    } else if eps == 0.9 {
        Style::Dashed
    } else if eps == 1.0 {
        Style::DashDot
    } else {
        Style::LinePoints
    }
}

fn series(label: String, c: &XY, style: Style, color: usize) -> Series {
    Series::new(label, c.x.clone(), c.y.clone(), style, color)
}

fn with_err(label: String, c: &XY, style: Style, color: usize) -> Series {
    series(label, c, style, color).with_err(c.err.clone())
}

/// Drop the t = 0 point (log time axes).
fn positive_x(c: XY) -> XY {
    c.where_x(|x| x > 0.0)
}

/// The q_target nearest to `q` among `avail` (None if `avail` is empty).
fn nearest(avail: &[f64], q: f64) -> Option<f64> {
    avail
        .iter()
        .copied()
        .min_by(|a, b| (a - q).abs().total_cmp(&(b - q).abs()))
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

/// Self-part figures need the main q of F_incoh: the largest requested q (≈ the S(q) peak).
fn main_q(fs: &Tab, eta: f64, eps: f64) -> Result<Option<f64>, PaperError> {
    Ok(fs.q_targets(eta, eps)?.last().copied())
}

/// All figures the sources support, in the paper's order.
pub fn all(src: &Sources) -> Result<Vec<Fig>, PaperError> {
    let mut v = Vec::new();
    if let Some(s) = &src.self_part {
        v.extend(fsqt(s)?);
        v.extend(tau(s)?);
        v.extend(msd_eps08(s)?);
        v.extend(gaussian(s)?);
        v.extend(d_of_eta(s)?);
        v.extend(superpos(s)?);
    }
    if let Some(c) = &src.collective {
        v.extend(fqt(c)?);
        v.extend(clt(c)?);
        v.extend(clomega(c)?);
        v.extend(omegamax(c)?);
        for (eta, eps, lo, hi, stem) in [
            (0.05, 0.8, 0.2, 0.5, "Sofom_eta005eps08q02-05"),
            (0.05, 0.8, 1.0, 3.0, "Sofom_eta005eps08q1-3"),
            (0.2, 0.9, 0.5, 0.7, "Sofom_eta02eps09q05-07"),
            (0.2, 0.9, 0.8, 1.5, "Sofom_eta02eps09q08-15"),
        ] {
            v.extend(sqw_fit(c, eta, eps, lo, hi, stem)?);
        }
        v.extend(transport_of_q(c, "D_T", "DTofq")?);
        v.extend(transport_of_q(c, "nu_l", "nulofq")?);
    }
    Ok(v)
}

/// Data of one campaign for the figures.
pub struct Part {
    /// Campaign name.
    pub name: String,
    /// N.
    pub n: usize,
    /// Volume fractions.
    pub eta: Vec<f64>,
    /// Restitutions.
    pub eps: Vec<f64>,
    /// `ensemble/msd.parquet`.
    pub msd: Option<Tab>,
    /// `ensemble/fs.parquet`.
    pub fs: Option<Tab>,
    /// `ensemble/fqt.parquet`.
    pub fqt: Option<Tab>,
    /// `ensemble/cl.parquet`.
    pub cl: Option<Tab>,
    /// `ensemble/sqw.parquet`.
    pub sqw: Option<Tab>,
    /// `ensemble/clw.parquet`.
    pub clw: Option<Tab>,
    /// `tables/derived.parquet`.
    pub derived: Derived,
}

fn fsqt(s: &Part) -> Result<Option<Fig>, PaperError> {
    let Some(fs) = &s.fs else { return Ok(None) };
    let mut series_v = Vec::new();
    let mut qs = Vec::new();
    for (ci, &eta) in s.eta.iter().enumerate() {
        for &eps in &s.eps {
            let Some(q) = main_q(fs, eta, eps)? else {
                continue;
            };
            qs.push(fs.q_of(eta, eps, q)?);
            let c = positive_x(fs.curve("t", "value", eta, eps, Some(q), None)?);
            series_v.push(series(
                format!("η = {eta}, ε = {eps}"),
                &c,
                style_of(eps),
                ci,
            ));
        }
    }
    let qn = qs.first().copied().unwrap_or(f64::NAN);
    Ok(Some(Fig {
        stem: "fsqt".into(),
        caption: format!(
            "F_incoh(q,t) at q = {qn:.2} (first peak of S(q)) for all η (colour) and ε = 0.8 (solid), 0.9 (dashed), 1.0 (dash-dotted); N = {}.",
            s.n
        ),
        figure: Figure::single(Panel {
            title: format!("Incoherent scattering function, q = {qn:.2}"),
            x: Axis::log("t"),
            y: Axis::lin("F_incoh(q, t)").range(0.0, 1.02),
            series: series_v,
            legend: LegendPos::UpperRight,
            note: Some(format!("N = {}", s.n)),
            ..Panel::default()
        }),
    }))
}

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
        let mut series_v = Vec::new();
        let mut qn = f64::NAN;
        for (ci, &eps) in s.eps.iter().enumerate() {
            let (mut x, mut y, mut e) = (Vec::new(), Vec::new(), Vec::new());
            for &eta in &s.eta {
                if let Some(r) = s.derived.one(eta, eps, "tau", Some(qt)) {
                    qn = r.q;
                    x.push(eta);
                    y.push(r.value);
                    e.push(r.err);
                }
            }
            series_v
                .push(Series::new(format!("ε = {eps}"), x, y, Style::LinePoints, ci).with_err(e));
        }
        panels.push(Panel {
            title: format!("τ at q = {qn:.2}"),
            x: Axis::lin("η"),
            y: Axis::log("τ"),
            series: series_v,
            legend: LegendPos::UpperLeft,
            note: Some(format!("N = {}", s.n)),
            ..Panel::default()
        });
    }
    let n = panels.len();
    Ok(Some(Fig {
        stem: "tau".into(),
        caption: "Relaxation time τ of F_incoh (F_incoh(q,τ) = 1/e) against η per ε, at the main q (first peak of S(q), left) and at the smallest q (right); error bars: jackknife over the runs (smaller than the symbols).".into(),
        figure: Figure::grid(panels, n.max(1)),
    }))
}

fn msd_eps08(s: &Part) -> Result<Option<Fig>, PaperError> {
    let Some(msd) = &s.msd else { return Ok(None) };
    let eps = if s.eps.contains(&0.8) { 0.8 } else { s.eps[0] };
    let mut series_v = Vec::new();
    let mut tmin = f64::INFINITY;
    for (ci, &eta) in s.eta.iter().enumerate() {
        let c = positive_x(msd.curve("t", "msd", eta, eps, None, None)?);
        tmin = tmin.min(c.x.first().copied().unwrap_or(f64::INFINITY));
        series_v.push(with_err(format!("η = {eta}"), &c, Style::Line, ci));
    }
    // Guides: ballistic 3T t² and, for the lowest η, the diffusive 6 D t.
    if tmin.is_finite() {
        let t: Vec<f64> = (0..30)
            .map(|k| tmin * 10f64.powf(k as f64 / 10.0))
            .collect();
        let y = t.iter().map(|t| 3.0 * t * t).collect();
        series_v.push(Series::new("3T t² (ballistic)", t, y, Style::Dashed, 6));
    }
    Ok(Some(Fig {
        stem: "msdeps08".into(),
        caption: format!(
            "Mean-square displacement ⟨Δr²(t)⟩ for ε = {eps} and all η, with the ballistic limit 3Tt²; N = {}.",
            s.n
        ),
        figure: Figure::single(Panel {
            title: format!("Mean-square displacement, ε = {eps}"),
            x: Axis::log("t"),
            y: Axis::log("⟨Δr²(t)⟩"),
            series: series_v,
            legend: LegendPos::LowerRight,
            note: Some(format!("N = {}", s.n)),
            ..Panel::default()
        }),
    }))
}

fn gaussian(s: &Part) -> Result<Option<Fig>, PaperError> {
    let (Some(fs), Some(msd)) = (&s.fs, &s.msd) else {
        return Ok(None);
    };
    let eta = if s.eta.contains(&0.2) { 0.2 } else { s.eta[0] };
    let eps = if s.eps.contains(&0.8) { 0.8 } else { s.eps[0] };
    let m = positive_x(msd.curve("t", "msd", eta, eps, None, None)?);
    let mut series_v = Vec::new();
    for (ci, q) in fs.q_targets(eta, eps)?.into_iter().enumerate() {
        let qm = fs.q_of(eta, eps, q)?;
        let f = positive_x(fs.curve("t", "value", eta, eps, Some(q), None)?);
        series_v.push(series(format!("q = {qm:.2}"), &f, Style::Line, ci));
        // Gaussian approximation on the MSD's lags (the self part samples both on one grid).
        let g: Vec<f64> = m.y.iter().map(|r2| (-qm * qm * r2 / 6.0).exp()).collect();
        series_v.push(Series::new("", m.x.clone(), g, Style::Dashed, ci));
    }
    let runs = s
        .derived
        .one(eta, eps, "D", None)
        .map_or(f64::NAN, |r| r.n_runs);
    // Inset: the non-Gaussian parameter α2(t) = 3⟨Δr⁴⟩/(5⟨Δr²⟩²) − 1 that measures the deviation.
    let a2 = positive_x(msd.curve("t", "alpha2", eta, eps, None, None)?);
    let mut figure = Figure::single(Panel {
        title: format!("Gaussian approximation, η = {eta}, ε = {eps}"),
        x: Axis::log("t"),
        y: Axis::lin("F_incoh(q, t)").range(0.0, 1.02),
        series: series_v,
        legend: LegendPos::LowerLeft,
        ..Panel::default()
    });
    figure.inset = Some(Inset {
        panel: 0,
        rect: (0.05, 0.3, 0.3, 0.36),
        content: Panel {
            title: "α2(t)".into(),
            x: Axis::log("t"),
            y: Axis::lin("α2"),
            series: vec![with_err(String::new(), &a2, Style::Line, 6)],
            legend: LegendPos::None,
            ..Panel::default()
        },
    });
    Ok(Some(Fig {
        stem: "Gaussian".into(),
        caption: format!(
            "F_incoh(q,t) (solid) and its Gaussian approximation exp(−q²⟨Δr²(t)⟩/6) (dashed) at η = {eta}, ε = {eps}, {runs} runs of N = {}; inset: the non-Gaussian parameter α2(t).",
            s.n
        ),
        figure,
    }))
}

fn d_of_eta(s: &Part) -> Result<Option<Fig>, PaperError> {
    if s.derived.rows.iter().all(|r| r.quantity != "D") {
        return Ok(None);
    }
    let fine: Vec<f64> = {
        let (lo, hi) = (s.eta[0], s.eta[s.eta.len() - 1]);
        (0..=40).map(|k| lo + (hi - lo) * k as f64 / 40.0).collect()
    };
    let data = |eps: f64| {
        let (mut x, mut y, mut e) = (Vec::new(), Vec::new(), Vec::new());
        for &eta in &s.eta {
            if let Some(r) = s.derived.one(eta, eps, "D", None) {
                x.push(eta);
                y.push(r.value);
                e.push(r.err);
            }
        }
        (x, y, e)
    };
    let mut main = Vec::new();
    for (ci, &eps) in s.eps.iter().filter(|&&e| e < 1.0).enumerate() {
        let (x, y, e) = data(eps);
        main.push(
            Series::new(format!("simulation ε = {eps}"), x, y, Style::LinePoints, ci).with_err(e),
        );
        let en: Vec<f64> = fine.iter().map(|&h| d_enskog_driven(h, eps, 1.0)).collect();
        main.push(Series::new(
            format!("Enskog ε = {eps}"),
            fine.clone(),
            en,
            Style::Dashed,
            ci,
        ));
        let ga: Vec<f64> = fine.iter().map(|&h| d_garzo(h, eps, 1.0)).collect();
        main.push(Series::new(
            format!("Garzó ε = {eps}"),
            fine.clone(),
            ga,
            Style::DashDot,
            ci,
        ));
    }
    let inset = if s.eps.contains(&1.0) {
        let (x, y, e) = data(1.0);
        let en: Vec<f64> = fine.iter().map(|&h| d_enskog_elastic(h, 1.0)).collect();
        Some(Inset {
            panel: 0,
            rect: (0.45, 0.04, 0.52, 0.45),
            content: Panel {
                title: "ε = 1".into(),
                x: Axis::lin("η"),
                y: Axis::log("D"),
                series: vec![
                    Series::new("", x, y, Style::Points, 2).with_err(e),
                    Series::new("", fine.clone(), en, Style::Dashed, 2),
                ],
                legend: LegendPos::None,
                ..Panel::default()
            },
        })
    } else {
        None
    };
    let mut figure = Figure::single(Panel {
        title: "Self-diffusion constant".into(),
        x: Axis::lin("η"),
        y: Axis::log("D"),
        series: main,
        legend: LegendPos::LowerLeft,
        ..Panel::default()
    });
    figure.inset = inset;
    Ok(Some(Fig {
        stem: "Dofeta".into(),
        caption: format!(
            "Self-diffusion D from linear fits to the long-time MSD (symbols, jackknife errors) against η, with the driven Enskog D = 3T/[(1+ε)ω_E] (dashed) and Garzó's D (dash-dotted); inset: ε = 1 with the elastic Enskog D. N = {}.",
            s.n
        ),
        figure,
    }))
}

fn superpos(s: &Part) -> Result<Option<Fig>, PaperError> {
    let Some(fs) = &s.fs else { return Ok(None) };
    let eps = if s.eps.contains(&0.9) { 0.9 } else { s.eps[0] };
    let mut series_v = Vec::new();
    let mut qn = f64::NAN;
    for (ci, &eta) in s.eta.iter().enumerate() {
        let Some(q) = main_q(fs, eta, eps)? else {
            continue;
        };
        let Some(r) = s.derived.one(eta, eps, "tau", Some(q)) else {
            continue;
        };
        if !r.value.is_finite() {
            continue;
        }
        qn = r.q;
        let c = positive_x(fs.curve("t", "value", eta, eps, Some(q), None)?);
        let x: Vec<f64> = c.x.iter().map(|t| t / r.value).collect();
        series_v.push(Series::new(
            format!("η = {eta}"),
            x,
            c.y.clone(),
            Style::Line,
            ci,
        ));
    }
    Ok(Some(Fig {
        stem: "superpos".into(),
        caption: format!(
            "Time–density superposition: F_incoh(q, t/τ) at q = {qn:.2}, ε = {eps}, for all η."
        ),
        figure: Figure::single(Panel {
            title: format!("Time–density superposition, ε = {eps}"),
            x: Axis::log("t / τ"),
            y: Axis::lin("F_incoh(q, t)").range(0.0, 1.02),
            series: series_v,
            legend: LegendPos::LowerLeft,
            ..Panel::default()
        }),
    }))
}

/// (η, ε) of a figure: the paper's if the campaign has it, else the first.
fn point(c: &Part, eta: f64, eps: f64) -> (f64, f64) {
    (
        if c.eta.contains(&eta) { eta } else { c.eta[0] },
        if c.eps.contains(&eps) { eps } else { c.eps[0] },
    )
}

fn fqt(c: &Part) -> Result<Option<Fig>, PaperError> {
    let Some(t) = &c.fqt else { return Ok(None) };
    let (eta, eps) = point(c, 0.1, 0.9);
    let avail = t.q_targets(eta, eps)?;
    let mut series_v = Vec::new();
    for (ci, q) in pick(&avail, &[0.2, 0.3, 0.5, 0.7, 1.0, 1.5, 2.0, 3.0])
        .into_iter()
        .enumerate()
    {
        let qm = t.q_of(eta, eps, q)?;
        let cv = t.curve("t", "value", eta, eps, Some(q), None)?;
        series_v.push(series(format!("q = {qm:.2}"), &cv, Style::Line, ci));
    }
    Ok(Some(Fig {
        stem: "Fqt".into(),
        caption: format!(
            "Coherent intermediate scattering function F(q,t) at η = {eta}, ε = {eps} for several q (mean of {} runs of N = {}).",
            runs(c, eta, eps),
            c.n
        ),
        figure: Figure::single(Panel {
            title: format!("F(q,t), η = {eta}, ε = {eps}"),
            x: Axis::lin("t"),
            y: Axis::lin("F(q, t)"),
            series: series_v,
            legend: LegendPos::UpperRight,
            ..Panel::default()
        }),
    }))
}

/// The available q_targets nearest to each wanted value, without repeats.
fn pick(avail: &[f64], want: &[f64]) -> Vec<f64> {
    let mut v: Vec<f64> = want.iter().filter_map(|&q| nearest(avail, q)).collect();
    v.sort_by(f64::total_cmp);
    v.dedup();
    v
}

fn runs(c: &Part, eta: f64, eps: f64) -> f64 {
    c.derived
        .rows
        .iter()
        .find(|r| r.eta == eta && r.eps == eps)
        .map_or(f64::NAN, |r| r.n_runs)
}

fn clt(c: &Part) -> Result<Option<Fig>, PaperError> {
    let Some(t) = &c.cl else { return Ok(None) };
    let q_want = 0.5;
    let mut series_v = Vec::new();
    let mut qn = f64::NAN;
    for (ci, &eta) in c.eta.iter().enumerate() {
        for &eps in c.eps.iter().filter(|&&e| e < 1.0) {
            let Some(q) = nearest(&t.q_targets(eta, eps)?, q_want) else {
                continue;
            };
            qn = t.q_of(eta, eps, q)?;
            let cv = t.curve("t", "value", eta, eps, Some(q), None)?;
            series_v.push(series(
                format!("η = {eta}, ε = {eps}"),
                &cv,
                style_of(eps),
                ci,
            ));
        }
    }
    let (eta, eps) = point(c, 0.1, 0.9);
    let mut inset_series = Vec::new();
    for (ci, q) in pick(&t.q_targets(eta, eps)?, &[0.3, 0.5, 1.0, 2.0])
        .into_iter()
        .enumerate()
    {
        let cv = t.curve("t", "value", eta, eps, Some(q), None)?;
        let qm = t.q_of(eta, eps, q)?;
        inset_series.push(series(format!("q = {qm:.1}"), &cv, Style::Line, ci + 3));
    }
    let mut figure = Figure::single(Panel {
        title: format!("Longitudinal current correlation, q ≈ {qn:.2}"),
        x: Axis::lin("t"),
        y: Axis::lin("C_l(q, t)"),
        series: series_v,
        legend: LegendPos::LowerLeft,
        ..Panel::default()
    });
    figure.inset = Some(Inset {
        panel: 0,
        rect: (0.5, 0.03, 0.48, 0.42),
        content: Panel {
            title: format!("η = {eta}, ε = {eps}"),
            x: Axis::lin("t"),
            y: Axis::lin("C_l"),
            series: inset_series,
            legend: LegendPos::UpperRight,
            ..Panel::default()
        },
    });
    Ok(Some(Fig {
        stem: "Clt".into(),
        caption: format!(
            "C_l(q,t) at q ≈ {qn:.2} for all η and ε = 0.8 (solid), 0.9 (dashed); inset: several q at η = {eta}, ε = {eps}. N = {}.",
            c.n
        ),
        figure,
    }))
}

fn clomega(c: &Part) -> Result<Option<Fig>, PaperError> {
    let Some(t) = &c.clw else { return Ok(None) };
    let (eta, eps) = point(c, 0.1, 0.9);
    let mut series_v = Vec::new();
    for (ci, q) in pick(&t.q_targets(eta, eps)?, &[0.3, 0.5, 0.7, 1.0, 1.5, 2.0])
        .into_iter()
        .enumerate()
    {
        let qm = t.q_of(eta, eps, q)?;
        let cv = t.curve("omega", "value", eta, eps, Some(q), Some("none"))?;
        let cv = cv.where_x(|w| (0.0..=8.0).contains(&w));
        series_v.push(with_err(format!("q = {qm:.2}"), &cv, Style::LinePoints, ci));
    }
    Ok(Some(Fig {
        stem: "Clomega".into(),
        caption: format!(
            "Longitudinal current spectrum C_l(q,ω) at η = {eta}, ε = {eps} (unwindowed transform of C_l(q,t); error bars: standard error over runs)."
        ),
        figure: Figure::single(Panel {
            title: format!("C_l(q, ω), η = {eta}, ε = {eps}"),
            x: Axis::lin("ω"),
            y: Axis::lin("C_l(q, ω)"),
            series: series_v,
            legend: LegendPos::UpperRight,
            ..Panel::default()
        }),
    }))
}

fn omegamax(c: &Part) -> Result<Option<Fig>, PaperError> {
    if c.derived.rows.iter().all(|r| r.quantity != "omega_max") {
        return Ok(None);
    }
    let curve = |eta: f64, eps: f64| {
        let rows = c.derived.of(eta, eps, "omega_max");
        (
            rows.iter().map(|r| r.q).collect::<Vec<f64>>(),
            rows.iter().map(|r| r.value).collect::<Vec<f64>>(),
            rows.iter().map(|r| r.err).collect::<Vec<f64>>(),
        )
    };
    let eps_main = if c.eps.contains(&0.9) { 0.9 } else { c.eps[0] };
    let mut main = Vec::new();
    let mut qmax: f64 = 0.0;
    for (ci, &eta) in c.eta.iter().enumerate() {
        let (x, y, e) = curve(eta, eps_main);
        qmax = x.iter().copied().fold(qmax, f64::max);
        main.push(Series::new(format!("η = {eta}"), x, y, Style::LinePoints, ci).with_err(e));
        if let Some(r) = c.derived.one(eta, eps_main, "c", None) {
            let xs = vec![0.0, qmax.max(1.0)];
            let ys = xs.iter().map(|q| r.value * q).collect();
            main.push(Series::new(
                format!("c = {:.3}", r.value),
                xs,
                ys,
                Style::Dashed,
                ci,
            ));
        }
    }
    let mut inset_series = Vec::new();
    for (ci, &eta) in c.eta.iter().enumerate() {
        for &eps in c.eps.iter().filter(|&&e| e == 0.8 || e == 0.9) {
            let (x, y, _) = curve(eta, eps);
            let st = if eps == 0.9 {
                Style::Line
            } else {
                Style::DashDot
            };
            inset_series.push(Series::new("", x, y, st, ci));
        }
    }
    let mut figure = Figure::single(Panel {
        title: format!("Peak of C_l(q, ω), ε = {eps_main}"),
        x: Axis::lin("q"),
        y: Axis::lin("ω_max"),
        series: main,
        legend: LegendPos::UpperLeft,
        ..Panel::default()
    });
    figure.inset = Some(Inset {
        panel: 0,
        rect: (0.6, 0.64, 0.38, 0.32),
        content: Panel {
            title: "ε = 0.9 solid, 0.8 dash-dot".into(),
            x: Axis::lin("q"),
            y: Axis::lin("ω_max"),
            series: inset_series,
            legend: LegendPos::None,
            ..Panel::default()
        },
    });
    Ok(Some(Fig {
        stem: "omegamax".into(),
        caption: format!(
            "Position ω_max(q) of the maximum of C_l(q,ω) at ε = {eps_main} (symbols, jackknife errors) with the linear fits ω_max = c q (dashed); inset: ε = 0.9 (solid) against ε = 0.8 (dash-dotted)."
        ),
        figure,
    }))
}

fn sqw_fit(
    c: &Part,
    eta: f64,
    eps: f64,
    lo: f64,
    hi: f64,
    stem: &str,
) -> Result<Option<Fig>, PaperError> {
    let Some(t) = &c.sqw else { return Ok(None) };
    if !(c.eta.contains(&eta) && c.eps.contains(&eps)) {
        return Ok(None);
    }
    let Ok(model) = HydroModel::new(eta, eps, 1.0) else {
        return Ok(None);
    };
    let mut panels = Vec::new();
    let qs = q_range(&t.q_targets(eta, eps)?, lo, hi);
    for q in &qs {
        let qm = t.q_of(eta, eps, *q)?;
        let d = t.curve("omega", "value", eta, eps, Some(*q), Some("none"))?;
        let fit_dt = c.derived.one(eta, eps, "D_T", Some(*q));
        let fit_nu = c.derived.one(eta, eps, "nu_l", Some(*q));
        // Show the ω range of the peaks: up to where S has dropped to 2 % of its maximum.
        let smax = d.y.iter().copied().fold(0.0, f64::max);
        let w_hi =
            d.x.iter()
                .zip(&d.y)
                .filter(|(w, s)| **w >= 0.0 && **s >= 0.02 * smax)
                .map(|(w, _)| *w)
                .fold(0.0, f64::max)
                .max(1e-3)
                * 1.3;
        let dk = d.where_x(|w| (0.0..=w_hi).contains(&w));
        let mut sv = vec![with_err("simulation".into(), &dk, Style::OpenPoints, 0)];
        let mut note = String::new();
        if let (Some(a), Some(b)) = (fit_dt, fit_nu)
            && a.value.is_finite()
            && b.value.is_finite()
        {
            let w: Vec<f64> = (0..=200).map(|k| w_hi * k as f64 / 200.0).collect();
            let s: Vec<f64> = w
                .iter()
                .map(|&w| model.s_closed(qm, w, a.value, b.value))
                .collect();
            sv.push(Series::new("fit", w, s, Style::Line, 1));
            note = format!(
                "D_T = {:.2} ± {:.2}\nν_l = {:.2} ± {:.2}",
                a.value, a.err, b.value, b.err
            );
        }
        panels.push(Panel {
            title: format!("q = {qm:.2}"),
            x: Axis::lin("ω"),
            y: Axis::lin("S(q, ω)"),
            series: sv,
            legend: LegendPos::UpperRight,
            note: (!note.is_empty()).then_some(note),
            ..Panel::default()
        });
    }
    if panels.is_empty() {
        return Ok(None);
    }
    let columns = if panels.len() > 2 { 2 } else { panels.len() };
    Ok(Some(Fig {
        stem: stem.into(),
        caption: format!(
            "S(q,ω) at η = {eta}, ε = {eps}, q = {lo}–{hi} (available shells {}): simulation (unwindowed transform of F(q,t), standard errors over runs) and the fit of Eqs. (S8fitnumerator, S8fitdenominator) with D_T, ν_l free.",
            qs.iter()
                .map(|q| format!("{q}"))
                .collect::<Vec<_>>()
                .join(", ")
        ),
        figure: Figure::grid(panels, columns),
    }))
}

fn transport_of_q(c: &Part, quantity: &str, stem: &str) -> Result<Option<Fig>, PaperError> {
    if c.derived.rows.iter().all(|r| r.quantity != quantity) {
        return Ok(None);
    }
    let sym = if quantity == "D_T" { "D_T" } else { "ν_l" };
    let mut sv = Vec::new();
    let mut arrows = Vec::new();
    for (ci, &eta) in c.eta.iter().enumerate() {
        for &eps in c.eps.iter() {
            let rows = c.derived.of(eta, eps, quantity);
            let x = rows.iter().map(|r| r.q).collect();
            let y = rows.iter().map(|r| r.value).collect();
            let e = rows.iter().map(|r| r.err).collect();
            let st = if eps == 0.8 {
                Style::LinePoints
            } else if eps == 0.9 {
                Style::Points
            } else {
                Style::OpenPoints
            };
            sv.push(Series::new(format!("η = {eta}, ε = {eps}"), x, y, st, ci).with_err(e));
            if eps < 1.0 {
                arrows.push(Arrow {
                    x: q_c(eta, eps),
                    label: format!("{eps}"),
                    color: ci,
                });
            }
        }
    }
    Ok(Some(Fig {
        stem: stem.into(),
        caption: format!(
            "{sym}(q) from the fits to S(q,ω) (jackknife errors) for all η (colour) and ε = 0.8 (filled, joined), 0.9 (filled), 1.0 (open); the arrows mark q_c(η, ε) of Eq. (qc), labelled with ε."
        ),
        figure: Figure::single(Panel {
            title: format!("{sym}(q) from the S(q,ω) fits"),
            x: Axis::log("q").range(0.1, 4.0),
            y: Axis::log(sym),
            series: sv,
            arrows,
            legend: LegendPos::UpperRight,
            ..Panel::default()
        }),
    }))
}

/// The speed/accuracy trade (README): relative error of D, c and D_T against the CPU seconds
/// spent, as N, the number of runs and the production time vary, from
/// `results/speed-accuracy/study.parquet` (written by `scripts/speed-accuracy.sh`).
pub fn speed_accuracy(study: &Tab) -> Result<Option<Fig>, PaperError> {
    let t = &study.table;
    let strs = |name: &str| match t.column(name) {
        Some(granfluid_io::ColumnData::Str(v)) => Some(v.clone()),
        _ => None,
    };
    let (Some(quantity), Some(axis)) = (strs("quantity"), strs("axis")) else {
        return Ok(None);
    };
    let col = |name: &str| t.f64_column(name).map(|v| v.to_vec());
    let (Some(cpu), Some(rel), Some(setting)) = (col("cpu_s"), col("rel_err"), col("setting"))
    else {
        return Ok(None);
    };
    let mut qs: Vec<String> = quantity.clone();
    qs.dedup();
    qs.sort();
    qs.dedup();
    let mut panels = Vec::new();
    for q in &qs {
        let mut sv = Vec::new();
        for (ci, ax) in ["N", "runs", "t_run"].iter().enumerate() {
            let mut rows: Vec<usize> = (0..quantity.len())
                .filter(|&i| &quantity[i] == q && axis[i] == *ax)
                .collect();
            rows.sort_by(|&a, &b| setting[a].total_cmp(&setting[b]));
            if rows.is_empty() {
                continue;
            }
            let x = rows.iter().map(|&i| cpu[i]).collect();
            let y = rows.iter().map(|&i| rel[i]).collect();
            sv.push(Series::new(
                format!("vary {ax}"),
                x,
                y,
                Style::LinePoints,
                ci,
            ));
        }
        // Guide: error ∝ CPU^(−1/2), through the first point of the runs axis.
        if let Some(i) = (0..quantity.len()).find(|&i| &quantity[i] == q && axis[i] == "runs") {
            let x: Vec<f64> = (0..=20)
                .map(|k| cpu[i] * 10f64.powf(k as f64 / 10.0))
                .collect();
            let y = x.iter().map(|c| rel[i] * (cpu[i] / c).sqrt()).collect();
            sv.push(Series::new("∝ CPU^(−1/2)", x, y, Style::Dashed, 6));
        }
        panels.push(Panel {
            title: q.clone(),
            x: Axis::log("CPU time [s]"),
            y: Axis::log("relative error"),
            series: sv,
            legend: LegendPos::UpperRight,
            ..Panel::default()
        });
    }
    if panels.is_empty() {
        return Ok(None);
    }
    let n = panels.len();
    Ok(Some(Fig {
        stem: "speed_accuracy".into(),
        caption: "Relative statistical error (jackknife over runs) against the CPU seconds of the runs, as N, the number of runs and the production time vary (scripts/speed-accuracy.sh); dashed: the ideal CPU^(−1/2).".into(),
        figure: Figure::grid(panels, n),
    }))
}
