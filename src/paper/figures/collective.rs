//! Sec. IV, collective dynamics: F(q,t), the longitudinal current correlation C_l(q,t), its
//! spectrum C_l(q,ω) and the peak position ω_max(q) that gives the speed of sound, from the
//! collective campaign's `fqt`, `cl`, `clw` and derived `omega_max`, `c`.

use super::units;
use super::{
    Fig, Part, eta_eps, has, line, nearest, of_omega, of_t, or_first, over_q, panel, point, points,
    series, shells, style_of, with_err,
};
use crate::paper::PaperError;
use crate::paper::data::Tab;
use granfluid_plot::{Axis, LegendPos, Style};

/// The Sec. IV figures the campaign supports, in the paper's order.
pub(super) fn all(c: &Part) -> Result<Vec<Fig>, PaperError> {
    let figs = [fqt(c)?, clt(c)?, clomega(c)?, omegamax(c)?, crossover(c)?];
    Ok(figs.into_iter().flatten().collect())
}

/// The available q_targets nearest to each wanted value, without repeats.
fn pick(avail: &[f64], want: &[f64]) -> Vec<f64> {
    let mut v: Vec<f64> = want.iter().filter_map(|&q| nearest(avail, q)).collect();
    v.sort_by(f64::total_cmp);
    v.dedup();
    v
}

/// The shells of `t` at (η, ε) nearest to the wanted q (see [`super::shells`]).
fn picked(t: &Tab, eta: f64, eps: f64, want: &[f64]) -> Result<Vec<(usize, f64, f64)>, PaperError> {
    shells(t, eta, eps, &pick(&t.q_targets(eta, eps)?, want))
}

/// Number of runs at (η, ε), from the derived table (NaN if it has no row there).
fn runs(c: &Part, eta: f64, eps: f64) -> f64 {
    c.derived
        .rows
        .iter()
        .find(|r| r.eta == eta && r.eps == eps)
        .map_or(f64::NAN, |r| r.n_runs as f64)
}

/// Fig. Fqt: the coherent intermediate scattering function F(q,t) at η = 0.1, ε = 0.9 for
/// several q.
fn fqt(c: &Part) -> Result<Option<Fig>, PaperError> {
    let Some(t) = &c.fqt else { return Ok(None) };
    let (eta, eps) = point(c, 0.1, 0.9);
    let mut sv = Vec::new();
    for (ci, q, qm) in picked(t, eta, eps, &[0.2, 0.3, 0.5, 0.7, 1.0, 1.5, 2.0, 3.0])? {
        let cv = of_t(t, eta, eps, q)?;
        sv.push(series(format!("q = {qm:.2}"), &cv, Style::Line, ci));
    }
    let title = format!("F(q,t), η = {eta}, ε = {eps}");
    let p = panel(
        title,
        Axis::lin(units::T),
        Axis::lin("F(q, t)"),
        LegendPos::Auto,
        sv,
    );
    let caption = format!(
        "Coherent intermediate scattering function F(q,t) at η = {eta}, ε = {eps} for several q (mean of {} runs of N = {}).",
        runs(c, eta, eps),
        c.n
    );
    Ok(Some(Fig::single("Fqt", caption, p)))
}

/// Fig. Clt: the longitudinal current correlation C_l(q,t) at q ≈ 0.5 for every η and ε < 1;
/// inset: several q at η = 0.1, ε = 0.9.
fn clt(c: &Part) -> Result<Option<Fig>, PaperError> {
    let Some(t) = &c.cl else { return Ok(None) };
    let (mut sv, mut qn) = (Vec::new(), f64::NAN);
    for (ci, eta, eps) in points(c).filter(|&(_, _, eps)| eps < 1.0) {
        let Some(q) = nearest(&t.q_targets(eta, eps)?, 0.5) else {
            continue;
        };
        qn = t.q_of(eta, eps, q)?;
        let cv = of_t(t, eta, eps, q)?;
        sv.push(series(eta_eps(eta, eps), &cv, style_of(eps), ci));
    }
    let title = format!("Longitudinal current correlation, q ≈ {qn:.2}");
    let main = panel(
        title,
        Axis::lin(units::T),
        Axis::lin("C_l(q, t) [T/m]"),
        LegendPos::Auto,
        sv,
    );
    let (eta, eps) = point(c, 0.1, 0.9);
    let mut sv = Vec::new();
    for (ci, q, qm) in picked(t, eta, eps, &[0.3, 0.5, 1.0, 2.0])? {
        let cv = of_t(t, eta, eps, q)?;
        sv.push(series(format!("q = {qm:.1}"), &cv, Style::Line, ci + 3));
    }
    let inset = panel(
        eta_eps(eta, eps),
        Axis::lin(units::T),
        Axis::lin("C_l [T/m]"),
        LegendPos::Auto,
        sv,
    );
    let styles: Vec<String> = c
        .eps
        .iter()
        .map(|&e| match e {
            0.8 => "0.8 (solid)".to_string(),
            0.9 => "0.9 (dashed)".to_string(),
            1.0 => "1 (dash-dotted)".to_string(),
            e => format!("{e} (line with points)"),
        })
        .collect();
    let caption = format!(
        "C_l(q,t) at q ≈ {qn:.2} for all η and ε = {}; inset: several q at η = {eta}, ε = {eps}. N = {}.",
        styles.join(", "),
        c.n
    );
    Ok(Some(
        Fig::single("Clt", caption, main).inset((0.48, 0.42), inset),
    ))
}

/// Fig. Clomega: the longitudinal current spectrum C_l(q,ω) (unwindowed transform of C_l(q,t))
/// at η = 0.1, ε = 0.9 for several q, ω ≤ 8.
fn clomega(c: &Part) -> Result<Option<Fig>, PaperError> {
    let Some(t) = &c.clw else { return Ok(None) };
    let (eta, eps) = point(c, 0.1, 0.9);
    let mut sv = Vec::new();
    for (ci, q, qm) in picked(t, eta, eps, &[0.3, 0.5, 0.7, 1.0, 1.5, 2.0])? {
        let cv = of_omega(t, eta, eps, q)?.where_x(|w| (0.0..=8.0).contains(&w));
        sv.push(with_err(format!("q = {qm:.2}"), &cv, Style::LinePoints, ci));
    }
    let title = format!("C_l(q, ω), η = {eta}, ε = {eps}");
    let p = panel(
        title,
        Axis::lin(units::OMEGA),
        Axis::lin("C_l(q, ω) [a√(T/m)]"),
        LegendPos::Auto,
        sv,
    );
    let caption = format!(
        "Longitudinal current spectrum C_l(q,ω) at η = {eta}, ε = {eps} (unwindowed transform of C_l(q,t); error bars: standard error over runs)."
    );
    Ok(Some(Fig::single("Clomega", caption, p)))
}

/// Fig. omegamax: the position ω_max(q) of the peak of C_l(q,ω) at ε = 0.9 for every η, with
/// the linear fits ω_max = c q that give the speed of sound c (set against Eqs. c1, c2 in the
/// report); inset: ε = 0.9 against ε = 0.8.
fn omegamax(c: &Part) -> Result<Option<Fig>, PaperError> {
    if !has(c, "omega_max") {
        return Ok(None);
    }
    let eps_main = or_first(&c.eps, 0.9);
    let (mut sv, mut qmax) = (Vec::new(), 0.0_f64);
    for (ci, &eta) in c.eta.iter().enumerate() {
        let w = over_q(c, eta, eps_main, "omega_max");
        qmax = w.x.iter().copied().fold(qmax, f64::max);
        sv.push(with_err(format!("η = {eta}"), &w, Style::LinePoints, ci));
        if let Some(r) = c
            .derived
            .one(eta, eps_main, "c", None)
            .filter(|r| r.est.value.is_finite())
        {
            let (label, q) = (format!("c = {:.3}", r.est.value), vec![0.0, qmax.max(1.0)]);
            sv.push(line(label, q, |q| r.est.value * q, Style::Dashed, ci));
        }
    }
    let (x, y) = (Axis::lin(units::Q), Axis::lin("ω_{max} [√(T/m)/a]"));
    let title = format!("Peak of C_l(q, ω), ε = {eps_main}");
    let main = panel(title, x.clone(), y.clone(), LegendPos::Auto, sv);
    let mut sv = Vec::new();
    for (ci, eta, eps) in points(c).filter(|&(_, _, eps)| eps == 0.8 || eps == 0.9) {
        let style = if eps == 0.9 {
            Style::Line
        } else {
            Style::DashDot
        };
        sv.push(series("", &over_q(c, eta, eps, "omega_max"), style, ci));
    }
    let caption = format!(
        "Position ω_max(q) of the maximum of C_l(q,ω) at ε = {eps_main} (symbols, jackknife errors) with the linear fits ω_max = c q (dashed)"
    );
    // The inset compares ε = 0.9 with 0.8: only when the campaign has both.
    let fig = Fig::single("omegamax", caption.clone() + ".", main);
    if !(c.eps.contains(&0.8) && c.eps.contains(&0.9)) {
        return Ok(Some(fig));
    }
    let inset = panel("ε = 0.9 solid, 0.8 dash-dot", x, y, LegendPos::None, sv);
    Ok(Some(Fig {
        caption: caption + "; inset: ε = 0.9 (solid) against ε = 0.8 (dash-dotted).",
        ..fig.inset((0.38, 0.32), inset)
    }))
}

/// The sound-speed crossover (issue 13; not a figure of the paper): c(q) = ω_s/q from the
/// time-domain fit of C_l(q,t) over the adiabatic c2 (Eq. c2), against q/q_c (Eq. qc) for every
/// driven state point, with c1/c2 (Eq. c1, the isothermal limit below q_c) marked dashed and 1
/// dash-dotted. Fluctuating hydrodynamics predicts c1 for q ≪ q_c and c2 for q ≫ q_c.
fn crossover(c: &Part) -> Result<Option<Fig>, PaperError> {
    use crate::theory::crossover::q_c;
    use crate::theory::sound::{c1, c2};
    if !has(c, "c_q") {
        return Ok(None);
    }
    let mut sv = Vec::new();
    // Common length of the guide lines: the largest q/q_c shown.
    let x_hi = points(c)
        .filter(|&(_, _, eps)| eps < 1.0)
        .flat_map(|(_, eta, eps)| {
            let qc = q_c(eta, eps);
            over_q(c, eta, eps, "c_q")
                .x
                .into_iter()
                .filter(|&q| q <= crate::campaign::derived::SOUND_Q_MAX)
                .map(move |q| q / qc)
        })
        .fold(1.0_f64, f64::max);
    for (ci, eta, eps) in points(c).filter(|&(_, _, eps)| eps < 1.0) {
        let (qc, v2) = (q_c(eta, eps), c2(eta, eps, 1.0));
        let w = over_q(c, eta, eps, "c_q");
        // Only a·q ≤ 1 (the range of the q → 0 limit, SOUND_Q_MAX): beyond it the modes are not
        // hydrodynamic.
        let keep: Vec<usize> = (0..w.x.len())
            .filter(|&k| w.x[k] <= crate::campaign::derived::SOUND_Q_MAX)
            .collect();
        let scaled = crate::paper::data::XY {
            x: keep.iter().map(|&k| w.x[k] / qc).collect(),
            y: keep.iter().map(|&k| w.y[k] / v2).collect(),
            err: keep.iter().map(|&k| w.err[k] / v2).collect(),
        };
        let style = if eps == 0.8 {
            Style::Points
        } else {
            Style::LinePoints
        };
        sv.push(with_err(
            format!("η = {eta}, ε = {eps}"),
            &scaled,
            style,
            ci,
        ));
        let r = c1(eta, eps, 1.0) / v2;
        sv.push(line("", vec![0.0, x_hi], |_| r, Style::Dashed, ci));
    }
    if sv.is_empty() {
        return Ok(None);
    }
    sv.push(line("c_2", vec![0.0, x_hi], |_| 1.0, Style::DashDot, 0));
    let main = panel(
        "Sound speed c(q) = ω_s/q over c_2".to_string(),
        Axis::lin("q / q_c"),
        Axis::lin("c(q) / c_2"),
        LegendPos::Auto,
        sv,
    );
    let caption = "Speed of sound c(q) = ω_s/q from the time-domain mode fit of C_l(q,t) (symbols, jackknife errors) over the adiabatic sound speed c2 of the paper's Eq. (29), against q/q_c with the crossover wave number q_c of Eq. (32), for every driven state point at a·q ≤ 1 (ε = 0.9 joined, ε = 0.8 filled circles); dashed: c1/c2 with c1 of Eq. (27), the isothermal limit expected for q ≪ q_c; dash-dotted: 1.".to_string();
    Ok(Some(Fig::single("soundcrossover", caption, main)))
}
