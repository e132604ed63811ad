//! Figures of the diffusion study (issue 14, [`crate::paper::diffusion`]): the tail of ψ(t),
//! the growth of D(t), C_T(q,0) against its closed form, D against N and against η. Symbols
//! with error bars are data (jackknife or standard error over runs); lines are the closed forms
//! and the mode-coupling predictions of [`crate::theory::tails`] (no fitted parameter).

use super::units;
use super::{Fig, line, log_grid, panel, with_err};
use crate::paper::data::XY;
use crate::paper::diffusion::{Case, Study, local_slope, running_integral, secant_box_term};
use crate::theory;
use granfluid_plot::{Axis, LegendPos, Series, Style};

/// Every figure the study supports.
pub fn all(study: &Study) -> Vec<Fig> {
    [
        psi_tail(study),
        d_of_t(study),
        ct_static(study),
        d_vs_n(study),
        d_vs_eta(study),
    ]
    .into_iter()
    .flatten()
    .collect()
}

/// The three tail cases at η = 0.2: (label, case, colour).
fn tail_cases(study: &Study) -> Vec<(&'static str, &Case, usize)> {
    [
        ("global pairs, ε = 0.8", "diffusion-tails-global", 0.8, 0),
        ("local pairs, ε = 0.8", "diffusion-tails-local", 0.8, 1),
        ("elastic, ε = 1", "diffusion-tails-global", 1.0, 2),
    ]
    .into_iter()
    .filter_map(|(label, name, eps, colour)| study.case(name, 0.2, eps).map(|c| (label, c, colour)))
    .collect()
}

/// Fig. diffusion_psi: ψ(t)/T on log–log axes for global pairs, local pairs and the elastic
/// fluid, with the mode-coupling ψ of each (dashed) and guides t^−1/2, t^−1, t^−3/2.
pub fn psi_tail(study: &Study) -> Option<Fig> {
    let cases = tail_cases(study);
    if cases.is_empty() {
        return None;
    }
    let mut sv = Vec::new();
    for &(label, c, colour) in &cases {
        let t_min = 2.0 / theory::omega_e(c.eta, 1.0);
        let d = c.psi.where_x(|t| t >= t_min);
        let keep: Vec<usize> = (0..d.x.len()).filter(|&k| d.y[k] > d.err[k]).collect();
        let pos = XY {
            x: keep.iter().map(|&k| d.x[k]).collect(),
            y: keep.iter().map(|&k| d.y[k] / c.temperature).collect(),
            err: keep.iter().map(|&k| d.err[k] / c.temperature).collect(),
        };
        sv.push(with_err(label, &pos, Style::Points, colour));
        let m = c.tail_model();
        let t0 = 10.0 / theory::omega_e(c.eta, 1.0);
        let t_end = c.psi.x.last().copied().unwrap_or(10.0);
        let grid: Vec<f64> = log_grid(t0, 40)
            .into_iter()
            .filter(|&t| t <= t_end)
            .collect();
        sv.push(line(
            format!("mode coupling, {label}"),
            grid,
            |t| m.psi(t) / c.temperature,
            Style::Dashed,
            colour,
        ));
    }
    // Guides through ψ = 0.01 at t = 2.
    for (k, (p, name)) in [(0.5, "t^{−1/2}"), (1.0, "t^{−1}"), (1.5, "t^{−3/2}")]
        .iter()
        .enumerate()
    {
        sv.push(line(
            *name,
            log_grid(1.0, 17),
            |t| 0.01 * (t / 2.0).powf(-p),
            Style::DashDot,
            6 + k,
        ));
    }
    let p = panel(
        "velocity autocorrelation, η = 0.2, N = 16000",
        Axis::log(units::T),
        Axis::log("m ψ(t)/T"),
        LegendPos::Auto,
        sv,
    );
    Some(Fig::single(
        "diffusion_psi",
        "ψ(t) = ⟨v(t)·v(0)⟩/3 over T at η = 0.2, N = 16000 (8 runs each; points with ψ > σ): the paper's global pairs at ε = 0.8, local pairs at ε = 0.8 and the elastic fluid. Dashed: mode coupling with the run's own T, ξ0², ν (mean of ν(q) over q ≤ 0.7) and D, the box's lattice of q and the modes' age (no fitted parameter). Dash-dotted guides: t^−1/2, t^−1, t^−3/2.",
        p,
    ))
}

/// Fig. diffusion_dt: the MSD's local slope D(t) against ln t for the three tail cases, with the
/// mode-coupling growth from t = 15/ω_E on.
pub fn d_of_t(study: &Study) -> Option<Fig> {
    let cases = tail_cases(study);
    if cases.is_empty() {
        return None;
    }
    let mut sv = Vec::new();
    for &(label, c, colour) in &cases {
        let s = local_slope(&c.msd).where_x(|t| t >= 0.5);
        sv.push(with_err(
            format!("{label}: MSD slope"),
            &s,
            Style::LinePoints,
            colour,
        ));
        let gk = running_integral(&c.psi).where_x(|t| t >= 0.5);
        sv.push(Series::new(
            format!("{label}: ∫ψ"),
            gk.x.clone(),
            gk.y.clone(),
            Style::Line,
            colour,
        ));
        // Mode coupling from t0 on, anchored at the measured ∫ψ at t0.
        let t0 = 15.0 / theory::omega_e(c.eta, 1.0);
        if let Some(k) = gk.x.iter().position(|&t| t >= t0) {
            let m = c.tail_model();
            let (ta, da) = (gk.x[k], gk.y[k]);
            let t_end = gk.x.last().copied().unwrap_or(ta);
            let grid: Vec<f64> = log_grid(ta, 30)
                .into_iter()
                .filter(|&t| t <= t_end)
                .collect();
            sv.push(line(
                format!("{label}: mode coupling"),
                grid,
                |t| da + m.d_growth(ta, t.max(ta * (1.0 + 1e-9))),
                Style::Dashed,
                colour,
            ));
        }
    }
    let p = panel(
        "local slope of the MSD, η = 0.2, N = 16000",
        Axis::log(units::T),
        Axis::lin("D(t) = d⟨Δr²⟩/6dt [a√(T/m)]"),
        LegendPos::Auto,
        sv,
    );
    Some(Fig::single(
        "diffusion_dt",
        "D(t): the local slope of the MSD between neighbouring lags (points) and the running Green–Kubo integral ∫₀^t ψ (lines) at η = 0.2, N = 16000, against ln t. A t^−1 tail of ψ makes D grow linearly in ln t, t^−1/2 like √t, t^−3/2 saturates. Dashed: the mode-coupling growth from t = 15/ω_E on, anchored at the measured ∫ψ there.",
        p,
    ))
}

/// Fig. diffusion_ct: C_T(q,0)/T against q for global and local pairs (ε = 0.8) at η = 0.2 and
/// 0.4, with the closed form of each.
pub fn ct_static(study: &Study) -> Option<Fig> {
    let mut panels = Vec::new();
    for (eta, names) in [
        (0.2, ["diffusion-tails-global", "diffusion-tails-local"]),
        (0.4, ["diffusion-eta-global", "diffusion-eta-local"]),
    ] {
        let mut sv = Vec::new();
        for (colour, name) in names.iter().enumerate() {
            let Some(c) = study.case(name, eta, 0.8) else {
                continue;
            };
            let mut rows: Vec<_> = c.derived.iter().filter(|r| r.quantity == "C_T0").collect();
            rows.sort_by(|a, b| a.q.total_cmp(&b.q));
            if rows.is_empty() {
                continue;
            }
            let d = XY {
                x: rows.iter().map(|r| r.q).collect(),
                y: rows.iter().map(|r| r.est.value / c.temperature).collect(),
                err: rows
                    .iter()
                    .map(|r| r.est.sigma_jackknife / c.temperature)
                    .collect(),
            };
            let (lo, hi) = (d.x[0], d.x[d.x.len() - 1]);
            sv.push(with_err(
                format!("{} pairs", c.pairing),
                &d,
                Style::Points,
                colour,
            ));
            let grid: Vec<f64> = (0..=40)
                .map(|k| lo * (hi / lo).powf(k as f64 / 40.0))
                .collect();
            sv.push(line(
                format!("closed form, {} pairs", c.pairing),
                grid,
                |q| c.ct_closed_form_with(q, c.nu()) / c.temperature,
                Style::Dashed,
                colour,
            ));
        }
        if sv.is_empty() {
            continue;
        }
        panels.push(panel(
            format!("η = {eta}, ε = 0.8, N = 16000"),
            Axis::log(units::Q),
            Axis::log("m C_T(q, 0)/T"),
            LegendPos::Auto,
            sv,
        ));
    }
    if panels.is_empty() {
        return None;
    }
    let n = panels.len();
    Some(Fig::grid(
        "diffusion_ct",
        "Equal-time transverse current C_T(q,0)/T against q for the paper's global pairs and for local pairs (ε = 0.8, N = 16000): the global pairs' white momentum noise gives the excess ξ0²/(2νq²) (dashed: closed form with the run's T, ξ0², ν (the mean of ν(q) over q ≤ 0.7) and the modes' age; results/diffusion/tables.md compares each shell with its own ν(q)); local pairs conserve momentum on the scale of a diameter and stay near equipartition.",
        panels,
        n,
    ))
}

/// Fig. diffusion_size: D at the fixed window against N (η = 0.2), global and local pairs at
/// ε = 0.8 and the elastic fluid with and without the Yeh–Hummer correction.
pub fn d_vs_n(study: &Study) -> Option<Fig> {
    let mut sv = Vec::new();
    for (colour, (pairing, eps, label)) in [
        ("global", 0.8, "global pairs, ε = 0.8"),
        ("local", 0.8, "local pairs, ε = 0.8"),
        ("global", 1.0, "elastic, ε = 1"),
    ]
    .into_iter()
    .enumerate()
    {
        let mut cs: Vec<&Case> = study
            .cases
            .iter()
            .filter(|c| {
                (c.name.starts_with("probe-") || c.name.starts_with("diffusion-size"))
                    && c.pairing == pairing
                    && c.eps == eps
                    && c.eta == 0.2
            })
            .collect();
        cs.sort_by_key(|c| c.n);
        let pick = |f: &dyn Fn(&Case) -> (f64, f64)| {
            let v: Vec<(f64, f64)> = cs.iter().map(|c| f(c)).collect();
            XY {
                x: cs.iter().map(|c| c.n as f64).collect(),
                y: v.iter().map(|p| p.0).collect(),
                err: v.iter().map(|p| p.1).collect(),
            }
        };
        let d = pick(&|c| c.value("D_secant"));
        if d.is_empty() {
            continue;
        }
        sv.push(with_err(label, &d, Style::LinePoints, colour));
        if pairing == "global" {
            // The same with the mode-coupling finite-box term at this window removed.
            let mc = pick(&|c| {
                let (v, e) = c.value("D_secant");
                let b = secant_box_term(c).unwrap_or(f64::NAN);
                (v - b, e)
            });
            sv.push(with_err(
                format!("{label} − box term (mode coupling)"),
                &mc,
                Style::Points,
                colour,
            ));
        }
        if eps == 1.0 {
            let yh = pick(&|c| {
                let (v, e) = c.value("D_secant");
                let eta_s = theory::enskog::enskog_elastic(c.eta, c.temperature).eta_s;
                (
                    theory::enskog::d_infinite(v, c.temperature, eta_s, c.box_length()),
                    e,
                )
            });
            sv.push(with_err(
                "elastic + Yeh–Hummer",
                &yh,
                Style::OpenPoints,
                colour,
            ));
        }
    }
    if sv.is_empty() {
        return None;
    }
    let p = panel(
        "D at the fixed window t = [3.75, 20], η = 0.2",
        Axis::log("N"),
        Axis::lin("D_{secant} [a√(T/m)]"),
        LegendPos::Auto,
        sv,
    );
    Some(Fig::single(
        "diffusion_size",
        "D from the MSD's secant over t = [3.75, 20] against N at η = 0.2 (2–8 runs per point; N = 2000, 16000, 128000 from the first probe, relaxed 100 time units, N = 200000 relaxed 260 ≈ 3/(2ν q_min²)). Global pairs: D grows with the box, and removing the mode-coupling box term D(L,t) − D(∞,t) at this window (filled symbols without line; no fitted parameter) leaves a flat D. Local pairs and the elastic fluid: flat; the Yeh–Hummer correction ξ_EW T/(6π η_s L) (open symbols) is the t → ∞ limit of the elastic box term and over-corrects at a finite window.",
        p,
    ))
}

/// Fig. diffusion_eta: D against η (N = 16000) for global and local pairs at ε = 0.8 and the
/// elastic fluid, with Garzó's, the driven Enskog and the elastic Enskog D.
pub fn d_vs_eta(study: &Study) -> Option<Fig> {
    let mut sv = Vec::new();
    for (colour, (name, eps, label)) in [
        ("diffusion-eta-global", 0.8, "global pairs, ε = 0.8"),
        ("diffusion-eta-local", 0.8, "local pairs, ε = 0.8"),
        ("diffusion-eta-global", 1.0, "elastic, ε = 1"),
    ]
    .into_iter()
    .enumerate()
    {
        let mut cs: Vec<&Case> = study
            .cases
            .iter()
            .filter(|c| c.name == name && c.eps == eps)
            .collect();
        cs.sort_by(|a, b| a.eta.total_cmp(&b.eta));
        if cs.is_empty() {
            continue;
        }
        let d = XY {
            x: cs.iter().map(|c| c.eta).collect(),
            y: cs.iter().map(|c| c.value("D_secant").0).collect(),
            err: cs.iter().map(|c| c.value("D_secant").1).collect(),
        };
        sv.push(with_err(label, &d, Style::Points, colour));
    }
    if sv.is_empty() {
        return None;
    }
    let grid: Vec<f64> = (0..=35).map(|k| 0.05 + 0.01 * k as f64).collect();
    sv.push(line(
        "Garzó, ε = 0.8",
        grid.clone(),
        |e| theory::d_garzo(e, 0.8, 1.0),
        Style::Line,
        0,
    ));
    sv.push(line(
        "Enskog driven, ε = 0.8",
        grid.clone(),
        |e| theory::d_enskog_driven(e, 0.8, 1.0),
        Style::Dashed,
        1,
    ));
    sv.push(line(
        "Enskog elastic",
        grid,
        |e| theory::d_enskog_elastic(e, 1.0),
        Style::DashDot,
        2,
    ));
    let p = panel(
        "D against η, N = 16000",
        Axis::lin("η"),
        Axis::log("D_{secant} [a√(T/m)]"),
        LegendPos::Auto,
        sv,
    );
    Some(Fig::single(
        "diffusion_eta",
        "D (MSD secant over t = [3.75, 20]) against η at N = 16000 (3 runs per point) for global and local pairs at ε = 0.8 and the elastic fluid, with Garzó's D (T = 1), the driven Enskog D and the elastic Enskog D.",
        p,
    ))
}
