//! The paper's figures, drawn from the reduced tables alone (ensemble curves, derived values)
//! plus the closed-form theory curves of [`crate::theory`]. One function per figure, one file
//! per section of the paper: `selfpart.rs` (Sec. III), `collective.rs` (Sec. IV), `hydro.rs`
//! (Sec. VI) and `speed.rs` (the speed/accuracy study of the README). Each figure function
//! returns `None` when the campaigns at hand lack its data (e.g. the self campaign alone has no
//! F(q,t)).
//!
//! This file holds what the figures share: the campaign data ([`Part`]), the small figure
//! builder (`Fig::single`, `Fig::grid`, `Fig::inset`, `panel`, `with_n`), series from curves
//! and closed forms (`series`, `with_err`, `line`), and the choice of state points, q shells
//! and derived values (`points`, `point`, `shells`, `over_eta`, `over_q`).
//!
//! Conventions: colour = η (in the order of the campaign), line style = ε (0.8 solid, 0.9 dashed,
//! 1.0 dash-dotted, others dotted as points); symbols with error bars (one jackknife or standard
//! error over the independent runs) are data, lines through them are for the eye unless stated.

mod collective;
pub mod diffusion;
mod hydro;
mod selfpart;
mod speed;
mod steady;

/// Axis labels with their units. granfluid's units are m = a = k_B T = 1 (the driven steady
/// state holds T = 1), so times are in a√(m/T), wave numbers in 1/a and frequencies in
/// √(T/m)/a. `_x`, `_{…}` and `^{…}` in labels are drawn as sub- and superscripts.
mod units {
    /// Time.
    pub const T: &str = "t [a√(m/T)]";
    /// Wave number.
    pub const Q: &str = "q [1/a]";
    /// Angular frequency.
    pub const OMEGA: &str = "ω [√(T/m)/a]";
}

pub use speed::speed_accuracy;

use super::data::{Derived, Tab, XY};
use super::{PaperError, Sources};
use crate::schema::DerivedRow;
use granfluid_plot::{Axis, Figure, Inset, LegendPos, Panel, Series, Style};

/// A finished figure: file stem, caption for the report, and the figure.
pub struct Fig {
    /// File name without `.png` (the paper's figure label).
    pub stem: String,
    /// Caption (Markdown).
    pub caption: String,
    /// The figure.
    pub figure: Figure,
}

/// All figures the sources support, in the paper's order.
pub fn all(src: &Sources) -> Result<Vec<Fig>, PaperError> {
    let mut v = Vec::new();
    if let Some(s) = &src.self_part {
        v.extend(selfpart::all(s)?);
        v.extend(steady::timeseries(s)?);
    }
    if let Some(c) = &src.collective {
        v.extend(collective::all(c)?);
        v.extend(hydro::all(c)?);
        if src.self_part.as_ref().is_none_or(|s| s.name != c.name) {
            v.extend(steady::timeseries(c)?);
        }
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
    /// `ensemble/timeseries.parquet` (the scalars at every synchronisation point).
    pub timeseries: Option<Tab>,
    /// The phase durations at each (η, ε).
    pub phases: Vec<((f64, f64), crate::sim::Phases)>,
    /// `tables/derived.parquet`.
    pub derived: Derived,
}

// ---- The figure builder ----

impl Fig {
    /// A one-panel figure (900×650).
    fn single(stem: &str, caption: impl Into<String>, panel: Panel) -> Fig {
        Fig {
            stem: stem.into(),
            caption: caption.into(),
            figure: Figure::single(panel),
        }
    }

    /// Panels in a grid of `columns` columns (640×480 per cell).
    fn grid(stem: &str, caption: impl Into<String>, panels: Vec<Panel>, columns: usize) -> Fig {
        Fig {
            stem: stem.into(),
            caption: caption.into(),
            figure: Figure::grid(panels, columns),
        }
    }

    /// The same figure with `content` drawn inside its first panel, `w` × `h` (fractions of the
    /// plotting area), placed where it hides no data, legend or note.
    fn inset(mut self, (w, h): (f64, f64), content: Panel) -> Fig {
        self.figure.inset = Some(Inset::auto(0, w, h, content));
        self
    }
}

/// A panel with its title, axes, legend corner and series (no note, no arrows: add them with
/// `Panel { note, ..panel(…) }`).
fn panel(
    title: impl Into<String>,
    x: Axis,
    y: Axis,
    legend: LegendPos,
    series: Vec<Series>,
) -> Panel {
    Panel {
        title: title.into(),
        x,
        y,
        series,
        legend,
        ..Panel::default()
    }
}

/// The same panel with the campaign's N as its note.
fn with_n(panel: Panel, part: &Part) -> Panel {
    Panel {
        note: Some(format!("N = {}", part.n)),
        ..panel
    }
}

// ---- Series ----

/// Line style of a restitution: 0.8 solid, 0.9 dashed, 1.0 dash-dotted, others line + points.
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

/// Legend text of one state point.
fn eta_eps(eta: f64, eps: f64) -> String {
    format!("η = {eta}, ε = {eps}")
}

/// A curve as a series without error bars.
fn series(label: impl Into<String>, c: &XY, style: Style, color: usize) -> Series {
    Series::new(label, c.x.clone(), c.y.clone(), style, color)
}

/// A curve as a series with its error bars.
fn with_err(label: impl Into<String>, c: &XY, style: Style, color: usize) -> Series {
    series(label, c, style, color).with_err(c.err.clone())
}

/// A theory curve or guide: the closed form `f` on the abscissae `x`.
fn line(
    label: impl Into<String>,
    x: Vec<f64>,
    f: impl Fn(f64) -> f64,
    style: Style,
    color: usize,
) -> Series {
    let y = x.iter().map(|&x| f(x)).collect();
    Series::new(label, x, y, style, color)
}

/// `n + 1` equally spaced abscissae from `lo` to `hi`.
fn lin_grid(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    (0..=n)
        .map(|k| lo + (hi - lo) * k as f64 / n as f64)
        .collect()
}

/// `n` abscissae from `x0` up, ten per decade (for guides on log axes).
fn log_grid(x0: f64, n: usize) -> Vec<f64> {
    (0..n).map(|k| x0 * 10f64.powf(k as f64 / 10.0)).collect()
}

// ---- State points, q shells, curves ----

/// The (colour, η, ε) of every state point of the campaign, η outer: colour = η's index.
fn points(p: &Part) -> impl Iterator<Item = (usize, f64, f64)> + '_ {
    p.eta
        .iter()
        .enumerate()
        .flat_map(move |(ci, &eta)| p.eps.iter().map(move |&eps| (ci, eta, eps)))
}

/// `want` if the campaign has it, else its first value.
fn or_first(avail: &[f64], want: f64) -> f64 {
    if avail.contains(&want) {
        want
    } else {
        avail[0]
    }
}

/// (η, ε) of a figure: the paper's if the campaign has it, else the first.
fn point(c: &Part, eta: f64, eps: f64) -> (f64, f64) {
    (or_first(&c.eta, eta), or_first(&c.eps, eps))
}

/// The q_target nearest to `q` among `avail` (None if `avail` is empty).
fn nearest(avail: &[f64], q: f64) -> Option<f64> {
    avail
        .iter()
        .copied()
        .min_by(|a, b| (a - q).abs().total_cmp(&(b - q).abs()))
}

/// The shells `targets` of `t` at (η, ε): (colour = position in `targets`, q_target, mean |q|).
fn shells(
    t: &Tab,
    eta: f64,
    eps: f64,
    targets: &[f64],
) -> Result<Vec<(usize, f64, f64)>, PaperError> {
    targets
        .iter()
        .enumerate()
        .map(|(ci, &q)| Ok((ci, q, t.q_of(eta, eps, q)?)))
        .collect()
}

/// `value` against t of one q shell (F_incoh(q,t), F(q,t), C_l(q,t)).
fn of_t(t: &Tab, eta: f64, eps: f64, q: f64) -> Result<XY, PaperError> {
    t.curve("t", "value", eta, eps, Some(q), None)
}

/// `value` against ω of one q shell, from the unwindowed transform (S(q,ω), C_l(q,ω)).
fn of_omega(t: &Tab, eta: f64, eps: f64, q: f64) -> Result<XY, PaperError> {
    t.curve("omega", "value", eta, eps, Some(q), Some("none"))
}

// ---- Derived values ----

/// True if the campaign's derived table has any value of `quantity`.
fn has(p: &Part, quantity: &str) -> bool {
    p.derived.rows.iter().any(|r| r.quantity == quantity)
}

/// Derived rows as a curve: abscissa `x` of each row, its value and jackknife error.
fn rows_xy(rows: &[&DerivedRow], x: impl Fn(&DerivedRow) -> f64) -> XY {
    XY {
        x: rows.iter().map(|&r| x(r)).collect(),
        y: rows.iter().map(|r| r.est.value).collect(),
        err: rows.iter().map(|r| r.est.sigma_jackknife).collect(),
    }
}

/// The row of `quantity` (of shell `q_target`, if given) at ε for each η of the campaign that
/// has one, in the campaign's order of η.
fn over_eta<'a>(
    p: &'a Part,
    eps: f64,
    quantity: &str,
    q_target: Option<f64>,
) -> Vec<&'a DerivedRow> {
    p.eta
        .iter()
        .filter_map(|&eta| p.derived.one(eta, eps, quantity, q_target))
        .collect()
}

/// `quantity` against q at (η, ε) (ω_max, D_T, ν_l).
fn over_q(p: &Part, eta: f64, eps: f64, quantity: &str) -> XY {
    rows_xy(&p.derived.of(eta, eps, quantity), |r| r.q)
}
