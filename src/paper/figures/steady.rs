//! Is the run in its steady state? The ensemble time series of the scalars at every
//! synchronisation point (`ensemble/timeseries.parquet`, [`crate::schema::timeseries_table`]):
//! the temperature and the compressibility factor over the whole run, equilibration, relaxation
//! and production one after the other, against the Carnahan–Starling Z.

use super::{Fig, Part, eta_eps, panel, points, style_of, with_err};
use crate::paper::PaperError;
use crate::paper::data::{Tab, XY};
use crate::sim::Phases;
use crate::theory::z_carnahan_starling as z_cs;
use granfluid_plot::{Axis, LegendPos, Series, Style};

/// `value` (mean ± SEM) at (η, ε) against the time since the start of the run, all phases in
/// order.
fn over_run(ts: &Tab, value: &str, eta: f64, eps: f64, phases: &Phases) -> Result<XY, PaperError> {
    let (e, p, t) = (ts.f64s("eta")?, ts.f64s("eps")?, ts.f64s("t")?);
    let (m, s) = (
        ts.f64s(&format!("{value}_mean"))?,
        ts.f64s(&format!("{value}_sem"))?,
    );
    let phase = ts.strs("phase").ok_or_else(|| PaperError::Column {
        path: ts.path.clone(),
        column: "phase".into(),
    })?;
    let offset = |name: &str| match name {
        "equilibration" => Some(0.0),
        "relaxation" => Some(phases.t_eq),
        "production" => Some(phases.t_eq + phases.t_relax),
        _ => None,
    };
    let mut rows: Vec<(f64, f64, f64)> = (0..e.len())
        .filter(|&i| e[i] == eta && p[i] == eps)
        .filter_map(|i| offset(&phase[i]).map(|o| (o + t[i], m[i], s[i])))
        .collect();
    rows.sort_by(|a, b| a.0.total_cmp(&b.0));
    Ok(XY {
        x: rows.iter().map(|r| r.0).collect(),
        y: rows.iter().map(|r| r.1).collect(),
        err: rows.iter().map(|r| r.2).collect(),
    })
}

/// Fig. timeseries_NAME: T(t) and Z(t) over the whole run, mean and standard error over the
/// runs at every synchronisation point, with the Carnahan–Starling Z of each η (horizontal lines).
pub(super) fn timeseries(s: &Part) -> Result<Option<Fig>, PaperError> {
    let Some(ts) = &s.timeseries else {
        return Ok(None);
    };
    let (mut sv_t, mut sv_z) = (Vec::new(), Vec::new());
    let mut t_max = 0.0_f64;
    for (ci, eta, eps) in points(s) {
        let Some((_, ph)) = s.phases.iter().find(|(k, _)| *k == (eta, eps)) else {
            continue;
        };
        let temperature = over_run(ts, "temperature", eta, eps, ph)?;
        let Some(&t_last) = temperature.x.last() else {
            continue;
        };
        t_max = t_max.max(t_last);
        let label = eta_eps(eta, eps);
        sv_t.push(with_err(label.clone(), &temperature, style_of(eps), ci));
        let z = over_run(ts, "z_pressure", eta, eps, ph)?;
        sv_z.push(with_err(label, &z, style_of(eps), ci));
    }
    if sv_t.is_empty() {
        return Ok(None);
    }
    for (ci, &eta) in s.eta.iter().enumerate() {
        sv_z.push(Series::new(
            format!("Carnahan–Starling, η = {eta}"),
            vec![0.0, t_max],
            vec![z_cs(eta); 2],
            Style::Dashed,
            ci,
        ));
    }
    let x = || Axis::lin("time since the start of the run, t [a√(m/T)]");
    let caption = format!(
        "Steady state of campaign `{}` (N = {}): granular temperature T and compressibility \
         factor Z at every synchronisation point, mean ± standard error over the runs; \
         equilibration (ε = 1), relaxation and production follow each other; the horizontal lines are Z of \
         Carnahan–Starling (elastic, equilibrium). T is instantaneous, Z averages the interval since the previous point.",
        s.name, s.n
    );
    Ok(Some(Fig::grid(
        &format!("timeseries_{}", s.name),
        caption,
        vec![
            panel(
                "Temperature",
                x(),
                Axis::lin("T / T₀"),
                LegendPos::Auto,
                sv_t,
            ),
            panel(
                "Compressibility factor",
                x(),
                Axis::lin("Z = pV / (N k_B T)"),
                LegendPos::Auto,
                sv_z,
            ),
        ],
        2,
    )))
}
