//! Drawing figures and panels onto an RGB pixel buffer.

use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::{FontTransform, RGBAColor};

use crate::axis::{self, Scale, Tick};
use crate::geom::{self, P, Rect};
use crate::layout::{BoxKind, DataPoint, Layout, PanelLayout, PlacedBox, PxRect};
use crate::markup::{self, Level};
use crate::{Figure, LegendPos, PALETTE, Panel, PlotError, Series, Style};

type Area<DB> = DrawingArea<DB, Shift>;

/// What differs between the backends when drawing text: plotters' SVG backend writes
/// `font-size` as the given size / 1.24 and puts the baseline 0.76 em below the anchor, while the
/// embedded-font renderer scales the font so that ascent − descent equals the size and puts the
/// baseline half a size below the anchor.
pub(crate) trait Backend: DrawingBackend {
    /// Factor applied to the font size handed to plotters.
    const SIZE_SCALE: f64;
    /// Distance from the anchor plotters is given to the baseline, in units of the size.
    const BASELINE: f64;
}

impl Backend for BitMapBackend<'_> {
    const SIZE_SCALE: f64 = 1.0;
    const BASELINE: f64 = 0.5;
}

/// Em of the embedded renderer as a fraction of the size: DejaVu Sans has 2048 units per em
/// and ascent − descent = 1901 + 483 units.
const EM: f64 = 2048.0 / 2384.0;

impl Backend for SVGBackend<'_> {
    const SIZE_SCALE: f64 = 1.24 * EM;
    const BASELINE: f64 = 0.76 * EM;
}

static FONT_BYTES: &[u8] = include_bytes!("../fonts/DejaVuSans.ttf");

/// Family name the embedded font is registered under; SVG files ask for it by this name.
const FAMILY: &str = "DejaVu Sans";

/// Registers the embedded font as plotters' [`FAMILY`] family (once per process).
fn register_font() -> Result<(), PlotError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = REGISTERED.get_or_init(|| {
        plotters::style::register_font(FAMILY, FontStyle::Normal, FONT_BYTES).is_ok()
    });
    if *ok { Ok(()) } else { Err(PlotError::Font) }
}

/// Pixel sizes of text and spacing, for a full panel or for an inset.
struct Metrics {
    title: f64,
    label: f64,
    tick: f64,
    legend: f64,
    note: f64,
    pad: f64,
    marker: f64,
}

const PANEL: Metrics = Metrics {
    title: 20.0,
    label: 20.0,
    tick: 17.0,
    legend: 17.0,
    note: 15.0,
    pad: 10.0,
    marker: 4.5,
};

const INSET: Metrics = Metrics {
    title: 16.0,
    label: 16.0,
    tick: 14.0,
    legend: 14.0,
    note: 14.0,
    pad: 4.0,
    marker: 3.5,
};

const LINE_WIDTH: u32 = 2;
const MAJOR_TICK: f64 = 8.0;
const MINOR_TICK: f64 = 4.0;
const DASHED: [f64; 2] = [11.0, 7.0];
const DASH_DOT: [f64; 4] = [11.0, 5.0, 2.0, 5.0];

fn color(index: usize) -> RGBColor {
    let (r, g, b) = PALETTE[index % PALETTE.len()];
    RGBColor(r, g, b)
}

/// Draws the whole figure and returns its RGB pixels.
pub(crate) fn figure_png(fig: &Figure) -> Result<Vec<u8>, PlotError> {
    register_font()?;
    let (w, h) = (fig.width, fig.height);
    let mut pixels = vec![255u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, (w, h)).into_drawing_area();
        draw_figure(&root, fig)?;
    }
    Ok(pixels)
}

/// Draws the whole figure and returns it as an SVG document.
pub(crate) fn figure_svg(fig: &Figure) -> Result<String, PlotError> {
    register_font()?;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (fig.width, fig.height)).into_drawing_area();
        root.fill(&WHITE)?;
        draw_figure(&root, fig)?;
    }
    Ok(svg)
}

fn draw_figure<DB: Backend>(root: &Area<DB>, fig: &Figure) -> Result<(), PlotError> {
    for (host, inset) in plan_figure(fig)? {
        draw_panel(root, &host)?;
        if let Some(inset) = inset {
            let outer = inset.cell;
            root.draw(&Rectangle::new(
                [px(outer.left, outer.top), px(outer.right, outer.bottom)],
                WHITE.filled(),
            ))?;
            draw_panel(root, &inset)?;
        }
    }
    root.present()?;
    Ok(())
}

/// Plans every panel of `fig` (after the font is registered), each with the inset it hosts.
fn plan_figure(fig: &Figure) -> Result<Vec<(Plan<'_>, Option<Plan<'_>>)>, PlotError> {
    register_font()?;
    let rows = fig.panels.len().div_ceil(fig.columns).max(1);
    let cell_w = fig.width as f64 / fig.columns as f64;
    let cell_h = fig.height as f64 / rows as f64;
    let mut plans = Vec::new();
    for (i, panel) in fig.panels.iter().enumerate() {
        let (col, row) = ((i % fig.columns) as f64, (i / fig.columns) as f64);
        let cell = Rect {
            left: col * cell_w,
            top: row * cell_h,
            right: (col + 1.0) * cell_w,
            bottom: (row + 1.0) * cell_h,
        };
        let inset = fig.inset.as_ref().filter(|inset| inset.panel == i);
        let host = plan_panel(panel, cell, &PANEL, inset.map(|inset| inset.rect))?;
        let inset_plan = match (inset, host.inset) {
            (Some(inset), Some(outer)) => Some(plan_panel(&inset.content, outer, &INSET, None)?),
            _ => None,
        };
        plans.push((host, inset_plan));
    }
    Ok(plans)
}

/// The layout of `fig`, from the plans its drawing uses.
pub(crate) fn layout(fig: &Figure) -> Result<Layout, PlotError> {
    let mut panels = Vec::new();
    for (i, (host, inset)) in plan_figure(fig)?.into_iter().enumerate() {
        panels.push(host.layout(i, false));
        if let Some(inset) = inset {
            panels.push(inset.layout(i, true));
        }
    }
    Ok(Layout { panels })
}

fn px(x: f64, y: f64) -> (i32, i32) {
    (x.round() as i32, y.round() as i32)
}

/// Vertical placement of text relative to the glyphs actually drawn.
#[derive(Clone, Copy)]
enum VAlign {
    /// Top of capitals at the given coordinate.
    Top,
    /// Middle of capitals and digits at the given coordinate.
    Middle,
    /// Baseline at the given coordinate.
    Baseline,
}

fn font(size: f64) -> FontDesc<'static> {
    FontDesc::new(FontFamily::Name(FAMILY), size, FontStyle::Normal)
}

/// Width in pixels of plain text `s` (independent of the backend).
fn measure(s: &str, size: f64) -> Result<f64, PlotError> {
    let ((x0, _), (x1, _)) = font(size)
        .layout_box(s)
        .map_err(|e| PlotError::Draw(e.to_string()))?;
    Ok((x1 - x0) as f64)
}

/// Width in pixels of the marked-up text `s` (see [`crate::markup`]).
fn rich_width(s: &str, size: f64) -> Result<f64, PlotError> {
    let mut w = 0.0;
    for span in markup::parse(s) {
        w += measure(&span.text, size * span.level.scale())?;
    }
    Ok(w)
}

/// Draws `s` at `at`, horizontally aligned by `h` and vertically by `v`; `rotated` text runs
/// upwards, and then `v` applies to the horizontal direction (its "top" is on the left).
fn text<DB: Backend>(
    root: &Area<DB>,
    s: &str,
    at: P,
    size: f64,
    (h, v): (HPos, VAlign),
    c: RGBColor,
    rotated: bool,
) -> Result<(), PlotError> {
    // The embedded-font renderer puts the baseline half a font size below the anchor (other
    // backends are corrected by the second term); capitals of DejaVu Sans are 0.626 of the
    // font size tall.
    let shift = match v {
        VAlign::Top => 0.126 * size,
        VAlign::Middle => -0.187 * size,
        VAlign::Baseline => -0.5 * size,
    } + (0.5 - DB::BASELINE) * size;
    let mut f = font(size * DB::SIZE_SCALE);
    let at = if rotated {
        f = f.transform(FontTransform::Rotate270);
        (at.0 + shift, at.1)
    } else {
        (at.0, at.1 + shift)
    };
    let style = TextStyle::from(f).color(&c).pos(Pos::new(h, VPos::Top));
    root.draw(&Text::new(s.to_string(), px(at.0, at.1), style))?;
    Ok(())
}

/// Draws the marked-up text `s` like [`text`]: sub- and superscripts are smaller and shifted
/// off the baseline of the normal text, and the whole is aligned by its measured width.
fn rich<DB: Backend>(
    root: &Area<DB>,
    s: &str,
    at: P,
    size: f64,
    (h, v): (HPos, VAlign),
    c: RGBColor,
    rotated: bool,
) -> Result<(), PlotError> {
    let spans = markup::parse(s);
    if let [span] = spans.as_slice()
        && span.level == Level::Normal
    {
        return text(root, &span.text, at, size, (h, v), c, rotated);
    }
    let total = rich_width(s, size)?;
    let mut along = match h {
        HPos::Left => 0.0,
        HPos::Center => -total / 2.0,
        HPos::Right => -total,
    };
    let baseline = match v {
        VAlign::Top => 0.626 * size,
        VAlign::Middle => 0.313 * size,
        VAlign::Baseline => 0.0,
    };
    for span in &spans {
        let sz = size * span.level.scale();
        let down = baseline + span.level.drop() * size;
        let p = if rotated {
            (at.0 + down, at.1 - along)
        } else {
            (at.0 + along, at.1 + down)
        };
        text(
            root,
            &span.text,
            p,
            sz,
            (HPos::Left, VAlign::Baseline),
            c,
            rotated,
        )?;
        along += measure(&span.text, sz)?;
    }
    Ok(())
}

fn path<DB: Backend>(root: &Area<DB>, pts: &[P], style: ShapeStyle) -> Result<(), PlotError> {
    let pts: Vec<(i32, i32)> = pts.iter().map(|p| px(p.0, p.1)).collect();
    root.draw(&PathElement::new(pts, style))?;
    Ok(())
}

/// The points of one series that can be shown, grouped into runs between skipped points.
struct Prepared<'s> {
    series: &'s Series,
    /// Runs of `(x, y, yerr)`; a line is broken between runs.
    runs: Vec<Vec<(f64, f64, Option<f64>)>>,
}

fn prepare<'s>(series: &'s Series, xlog: bool, ylog: bool) -> Result<Prepared<'s>, PlotError> {
    let n = series.x.len();
    let mismatch = |what, got| PlotError::Length {
        series: series.label.clone(),
        what,
        expected: n,
        got,
    };
    if series.y.len() != n {
        return Err(mismatch("y", series.y.len()));
    }
    if let Some(e) = &series.yerr
        && e.len() != n
    {
        return Err(mismatch("yerr", e.len()));
    }
    let fine = |v: f64, log: bool| v.is_finite() && (!log || v > 0.0);
    let mut runs = Vec::new();
    let mut run = Vec::new();
    for i in 0..n {
        let (x, y) = (series.x[i], series.y[i]);
        if fine(x, xlog) && fine(y, ylog) {
            let err = series
                .yerr
                .as_ref()
                .map(|e| e[i].abs())
                .filter(|e| e.is_finite() && *e > 0.0);
            run.push((x, y, err));
        } else if !run.is_empty() {
            runs.push(std::mem::take(&mut run));
        }
    }
    if !run.is_empty() {
        runs.push(run);
    }
    Ok(Prepared { series, runs })
}

/// `[min, max]` of the finite data (with error bars) of all series along one axis.
fn data_extent(
    prepared: &[Prepared],
    log: bool,
    values: impl Fn(&(f64, f64, Option<f64>)) -> [f64; 3],
) -> Option<(f64, f64)> {
    let mut extent: Option<(f64, f64)> = None;
    for v in prepared.iter().flat_map(|p| p.runs.iter().flatten()) {
        for u in values(v) {
            if u.is_finite() && (!log || u > 0.0) {
                extent = Some(match extent {
                    Some((lo, hi)) => (lo.min(u), hi.max(u)),
                    None => (u, u),
                });
            }
        }
    }
    extent
}

/// Maps data to pixels inside the plotting rectangle.
struct Mapper {
    x: Scale,
    y: Scale,
    rect: Rect,
}

impl Mapper {
    fn to_px(&self, x: f64, y: f64) -> P {
        (self.px_x(x), self.px_y(y))
    }

    fn px_x(&self, x: f64) -> f64 {
        self.rect.left + self.x.frac(x) * self.rect.width()
    }

    fn px_y(&self, y: f64) -> f64 {
        self.rect.bottom - self.y.frac(y) * self.rect.height()
    }
}

/// How many times the y range may be extended to make room for boxes placed automatically.
const HEADROOM_STEPS: u32 = 3;

/// Everything needed to draw one panel, computed before anything is drawn.
struct Plan<'p> {
    panel: &'p Panel,
    m: &'static Metrics,
    /// The cell the panel fills (for an inset, its box in the host).
    cell: Rect,
    prepared: Vec<Prepared<'p>>,
    has_data: bool,
    map: Mapper,
    xticks: Vec<Tick>,
    yticks: Vec<Tick>,
    ylabel_w: f64,
    legend: Option<Rect>,
    note: Option<Rect>,
    /// Box of the inset this panel hosts.
    inset: Option<Rect>,
    points: Vec<DataPoint>,
}

impl Plan<'_> {
    fn layout(&self, panel: usize, inset: bool) -> PanelLayout {
        let mut boxes = Vec::new();
        for (kind, r) in [
            (BoxKind::Legend, self.legend),
            (BoxKind::Note, self.note),
            (BoxKind::Inset, self.inset),
        ] {
            if let Some(r) = r {
                boxes.push(PlacedBox {
                    kind,
                    rect: r.into(),
                });
            }
        }
        PanelLayout {
            panel,
            inset,
            plot: self.map.rect.into(),
            boxes,
            points: self.points.clone(),
        }
    }
}

/// Lays out one panel in `cell`: axes, ticks, and the legend, note and (with `inset`, the
/// host-relative rectangle of [`crate::Inset::rect`]) inset boxes. Boxes placed automatically
/// avoid the data; when none fits and the y range is automatic, the range is extended upwards.
fn plan_panel<'p>(
    panel: &'p Panel,
    cell: Rect,
    m: &'static Metrics,
    inset: Option<(f64, f64, f64, f64)>,
) -> Result<Plan<'p>, PlotError> {
    let prepared = panel
        .series
        .iter()
        .map(|s| prepare(s, panel.x.log, panel.y.log))
        .collect::<Result<Vec<_>, _>>()?;
    let has_data = prepared.iter().any(|p| !p.runs.is_empty());
    let xs = data_extent(&prepared, panel.x.log, |&(x, _, _)| [x, x, x]);
    let ys = data_extent(&prepared, panel.y.log, |&(_, y, e)| {
        let e = e.unwrap_or(0.0);
        [y, y - e, y + e]
    });
    let xscale = axis::scale(&panel.x, xs)?;
    let auto_y = panel.y.range.is_none() && ys.is_some();
    let legend_size = legend_size(panel, m)?;
    let note_size = note_size(panel, m)?;
    let mut step = 0;
    loop {
        let mut yscale = axis::scale(&panel.y, ys)?;
        if step > 0 {
            yscale = headroom(yscale, step);
        }
        let (map, yticks, ylabel_w) = frame(panel, cell, m, xscale, yscale)?;
        let xticks = axis::ticks(&map.x, map.rect.width());
        let points = data_points(panel, &prepared, &map, m)?;
        let rect = map.rect;
        let mut plan = Plan {
            panel,
            m,
            cell,
            prepared: Vec::new(),
            has_data,
            map,
            xticks,
            yticks,
            ylabel_w,
            legend: None,
            note: None,
            inset: None,
            points,
        };

        // Boxes in order: a fixed inset, the legend, the note, an automatic inset; each one
        // placed automatically avoids the data and the boxes before it.
        let mut placed: Vec<Rect> = Vec::new();
        let mut covered = 0;
        let fixed_inset = inset.filter(|r| r.0.is_finite() && r.1.is_finite());
        if let Some((x0, y0, fw, fh)) = fixed_inset {
            let b = Rect {
                left: rect.left + x0 * rect.width(),
                top: rect.top + y0 * rect.height(),
                right: rect.left + (x0 + fw) * rect.width(),
                bottom: rect.top + (y0 + fh) * rect.height(),
            };
            plan.inset = Some(b);
            placed.push(b);
        }
        if let Some((w, h)) = legend_size {
            let b = match corner(panel.legend) {
                Some(spot) => spot.place(&rect, w, h, m.pad),
                None => {
                    let (b, n) = choose(&LEGEND_SPOTS, &rect, (w, h), m.pad, &plan.points, &placed);
                    covered += n;
                    b
                }
            };
            plan.legend = Some(b);
            placed.push(b);
        }
        if let Some((w, h)) = note_size {
            let (b, n) = choose(&NOTE_SPOTS, &rect, (w, h), m.pad, &plan.points, &placed);
            covered += n;
            plan.note = Some(b);
            placed.push(b);
        }
        if let Some((_, _, fw, fh)) = inset.filter(|_| fixed_inset.is_none()) {
            let size = (fw * rect.width(), fh * rect.height());
            let (b, n) = choose(&INSET_SPOTS, &rect, size, m.pad, &plan.points, &placed);
            covered += n;
            plan.inset = Some(b);
        }
        if covered == 0 || !auto_y || step == HEADROOM_STEPS {
            plan.prepared = prepared;
            return Ok(plan);
        }
        step += 1;
    }
}

/// `scale` with its upper end raised by `step` steps: 15 % of the span each on a linear axis,
/// half a decade each on a log axis.
fn headroom(scale: Scale, step: u32) -> Scale {
    let k = step as f64;
    let hi = if scale.log {
        scale.hi * 10f64.powf(0.5 * k)
    } else {
        scale.hi + 0.15 * k * (scale.hi - scale.lo)
    };
    Scale { hi, ..scale }
}

/// The plotting rectangle of a panel in `cell` with its y ticks and the width of their labels.
fn frame(
    panel: &Panel,
    cell: Rect,
    m: &Metrics,
    xscale: Scale,
    yscale: Scale,
) -> Result<(Mapper, Vec<Tick>, f64), PlotError> {
    // Vertical layout first: it fixes the plot height and so the y ticks, whose labels then
    // fix the left margin.
    let top = cell.top
        + m.pad
        + if panel.title.is_empty() {
            m.tick * 0.5
        } else {
            m.title * 1.4
        };
    let bottom = cell.bottom
        - m.pad
        - MAJOR_TICK * 0.5
        - m.tick * 1.1
        - if panel.x.label.is_empty() {
            0.0
        } else {
            m.label * 1.25
        };
    let yticks = axis::ticks(&yscale, bottom - top);
    let mut ylabel_w: f64 = 0.0;
    for t in yticks.iter().filter(|t| t.major) {
        ylabel_w = ylabel_w.max(measure(&t.label, m.tick)?);
    }
    let left = cell.left
        + m.pad
        + ylabel_w
        + m.tick * 0.5
        + if panel.y.label.is_empty() {
            0.0
        } else {
            m.label * 1.25
        };
    let right = cell.right - m.pad - m.tick * 1.2;
    let rect = Rect {
        left: left.round(),
        top: top.round(),
        right: right.round(),
        bottom: bottom.round(),
    };
    if rect.width() < 20.0 || rect.height() < 20.0 {
        return Err(PlotError::Figure(format!(
            "panel {:?} is too small to draw",
            panel.title
        )));
    }
    let map = Mapper {
        x: xscale,
        y: yscale,
        rect,
    };
    Ok((map, yticks, ylabel_w))
}

/// Points at most 3 pixels apart along the polyline `pts`, its vertices included.
fn sample(pts: &[P], radius: f64, label: &str, out: &mut Vec<DataPoint>) {
    let mut push = |p: P| {
        out.push(DataPoint {
            x: p.0,
            y: p.1,
            radius,
            label: label.to_string(),
        })
    };
    if let Some(&first) = pts.first() {
        push(first);
    }
    for w in pts.windows(2) {
        let (a, b) = (w[0], w[1]);
        let len = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
        let n = (len / 3.0).ceil().max(1.0) as usize;
        for k in 1..=n {
            let t = k as f64 / n as f64;
            push((a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1)));
        }
    }
}

/// Everything [`draw_series`] and [`draw_arrows`] draw, as points clipped to the plot.
fn data_points(
    panel: &Panel,
    prepared: &[Prepared],
    map: &Mapper,
    m: &Metrics,
) -> Result<Vec<DataPoint>, PlotError> {
    let r = &map.rect;
    let half_line = LINE_WIDTH as f64 / 2.0;
    let mut out = Vec::new();
    for (i, p) in prepared.iter().enumerate() {
        let s = p.series;
        let label = if s.label.is_empty() {
            format!("series {i}")
        } else {
            s.label.clone()
        };
        if s.style != Style::Points && s.style != Style::OpenPoints {
            for run in &p.runs {
                let pts: Vec<P> = run.iter().map(|&(x, y, _)| map.to_px(x, y)).collect();
                for piece in geom::clip_polyline(&pts, r) {
                    sample(&piece, half_line, &label, &mut out);
                }
            }
        }
        for (x, lo, hi) in error_bars(p, map) {
            for piece in geom::clip_polyline(&[(x, lo), (x, hi)], r) {
                sample(&piece, half_line, &label, &mut out);
            }
            for y in [lo, hi] {
                if r.contains((x, y), 0.0) {
                    sample(&[(x - CAP, y), (x + CAP, y)], half_line, &label, &mut out);
                }
            }
        }
        if has_markers(s.style) {
            for &(x, y, _) in p.runs.iter().flatten() {
                let at = map.to_px(x, y);
                if r.contains(at, 0.5) {
                    sample(&[at], m.marker.round() + 1.0, &label, &mut out);
                }
            }
        }
    }
    for a in arrows(panel, map, m)? {
        let label = format!("arrow {}", a.label);
        sample(&[(a.x, a.tail), (a.x, a.tip)], 3.0, &label, &mut out);
        sample(
            &[(a.x - 5.5, a.head), (a.x + 5.5, a.head)],
            half_line,
            &label,
            &mut out,
        );
        if let Some(t) = a.text {
            let mut y = t.top;
            while y < t.bottom + 3.0 {
                sample(
                    &[(t.left, y.min(t.bottom)), (t.right, y.min(t.bottom))],
                    0.0,
                    &label,
                    &mut out,
                );
                y += 3.0;
            }
        }
    }
    out.retain(|d| r.contains((d.x, d.y), 0.0));
    Ok(out)
}

/// Draws a planned panel.
fn draw_panel<DB: Backend>(root: &Area<DB>, plan: &Plan) -> Result<(), PlotError> {
    let (panel, m, map) = (plan.panel, plan.m, &plan.map);
    let rect = map.rect;
    draw_axes(
        root,
        panel,
        map,
        &plan.xticks,
        &plan.yticks,
        m,
        plan.ylabel_w,
    )?;
    for p in &plan.prepared {
        draw_series(root, p, map, m)?;
    }
    draw_arrows(root, panel, map, m)?;
    if !plan.has_data {
        let centre = (
            rect.left + rect.width() / 2.0,
            rect.top + rect.height() / 2.0,
        );
        let grey = RGBColor(120, 120, 120);
        text(
            root,
            "no data",
            centre,
            m.label,
            (HPos::Center, VAlign::Middle),
            grey,
            false,
        )?;
    }
    if let Some(b) = plan.legend {
        draw_legend(root, panel, &b, m)?;
    }
    if let Some(b) = plan.note {
        draw_note(root, panel, &b, m)?;
    }
    Ok(())
}

fn draw_axes<DB: Backend>(
    root: &Area<DB>,
    panel: &Panel,
    map: &Mapper,
    xticks: &[Tick],
    yticks: &[Tick],
    m: &Metrics,
    ylabel_w: f64,
) -> Result<(), PlotError> {
    let r = map.rect;
    let thin = BLACK.stroke_width(1);
    for t in xticks {
        let x = map.px_x(t.value);
        if x < r.left - 0.5 || x > r.right + 0.5 {
            continue;
        }
        let len = if t.major { MAJOR_TICK } else { MINOR_TICK };
        path(root, &[(x, r.bottom), (x, r.bottom - len)], thin)?;
        path(root, &[(x, r.top), (x, r.top + len)], thin)?;
        if !t.label.is_empty() {
            let at = (x, r.bottom + MAJOR_TICK * 0.5);
            text(
                root,
                &t.label,
                at,
                m.tick,
                (HPos::Center, VAlign::Top),
                BLACK,
                false,
            )?;
        }
    }
    for t in yticks {
        let y = map.px_y(t.value);
        if y < r.top - 0.5 || y > r.bottom + 0.5 {
            continue;
        }
        let len = if t.major { MAJOR_TICK } else { MINOR_TICK };
        path(root, &[(r.left, y), (r.left + len, y)], thin)?;
        path(root, &[(r.right, y), (r.right - len, y)], thin)?;
        if !t.label.is_empty() {
            let at = (r.left - m.tick * 0.4, y);
            text(
                root,
                &t.label,
                at,
                m.tick,
                (HPos::Right, VAlign::Middle),
                BLACK,
                false,
            )?;
        }
    }
    root.draw(&Rectangle::new(
        [px(r.left, r.top), px(r.right, r.bottom)],
        thin,
    ))?;
    let mid_x = (r.left + r.right) / 2.0;
    let mid_y = (r.top + r.bottom) / 2.0;
    if !panel.x.label.is_empty() {
        let at = (
            mid_x,
            r.bottom + MAJOR_TICK * 0.5 + m.tick * 1.1 + m.label * 0.25,
        );
        rich(
            root,
            &panel.x.label,
            at,
            m.label,
            (HPos::Center, VAlign::Top),
            BLACK,
            false,
        )?;
    }
    if !panel.y.label.is_empty() {
        let at = (r.left - m.tick * 0.5 - ylabel_w - m.label * 1.05, mid_y);
        rich(
            root,
            &panel.y.label,
            at,
            m.label,
            (HPos::Center, VAlign::Top),
            BLACK,
            true,
        )?;
    }
    if !panel.title.is_empty() {
        let at = (mid_x, r.top - m.title * 0.45);
        rich(
            root,
            &panel.title,
            at,
            m.title,
            (HPos::Center, VAlign::Baseline),
            BLACK,
            false,
        )?;
    }
    Ok(())
}

fn line_style(c: RGBColor) -> ShapeStyle {
    c.stroke_width(LINE_WIDTH)
}

/// Draws a polyline (already in pixels) in `style`'s line pattern, clipped to `clip`.
fn draw_line<DB: Backend>(
    root: &Area<DB>,
    pts: &[P],
    style: Style,
    c: RGBColor,
    clip: &Rect,
) -> Result<(), PlotError> {
    for piece in geom::clip_polyline(pts, clip) {
        let pattern: &[f64] = match style {
            Style::Dashed => &DASHED,
            Style::DashDot => &DASH_DOT,
            _ => {
                path(root, &piece, line_style(c))?;
                continue;
            }
        };
        for dash in geom::dashes(&piece, pattern) {
            path(root, &dash, line_style(c))?;
        }
    }
    Ok(())
}

fn draw_marker<DB: Backend>(
    root: &Area<DB>,
    at: P,
    style: Style,
    c: RGBColor,
    m: &Metrics,
) -> Result<(), PlotError> {
    let centre = px(at.0, at.1);
    match style {
        Style::Points | Style::LinePoints => {
            root.draw(&Circle::new(centre, m.marker.round() as i32, c.filled()))?
        }
        Style::OpenPoints => {
            root.draw(&Circle::new(
                centre,
                m.marker.round() as i32,
                WHITE.filled(),
            ))?;
            root.draw(&Circle::new(
                centre,
                m.marker.round() as i32,
                c.stroke_width(2),
            ))?
        }
        Style::Line | Style::Dashed | Style::DashDot => {}
    }
    Ok(())
}

/// A vertical error bar from `lo` to `hi` (pixels, `lo` below) with caps, clipped to `clip`.
fn draw_error_bar<DB: Backend>(
    root: &Area<DB>,
    x: f64,
    lo: f64,
    hi: f64,
    c: RGBColor,
    clip: &Rect,
) -> Result<(), PlotError> {
    let style = c.stroke_width(LINE_WIDTH);
    for piece in geom::clip_polyline(&[(x, lo), (x, hi)], clip) {
        path(root, &piece, style)?;
    }
    for y in [lo, hi] {
        if clip.contains((x, y), 0.0) {
            path(root, &[(x - CAP, y), (x + CAP, y)], style)?;
        }
    }
    Ok(())
}

fn has_markers(style: Style) -> bool {
    matches!(style, Style::Points | Style::OpenPoints | Style::LinePoints)
}

/// Half the width of an error-bar cap in pixels.
const CAP: f64 = 4.0;

/// The error bars of a series as `(x, lo, hi)` in pixels (`lo` below), for bars whose x is
/// inside the plot.
fn error_bars(p: &Prepared, map: &Mapper) -> Vec<(f64, f64, f64)> {
    let mut out = Vec::new();
    for &(x, y, e) in p.runs.iter().flatten() {
        let Some(e) = e else { continue };
        let px_x = map.px_x(x);
        if px_x < map.rect.left || px_x > map.rect.right {
            continue;
        }
        // On a log axis a bar reaching zero or below is cut at the bottom of the frame.
        let lo = if map.y.accepts(y - e) {
            map.px_y(y - e)
        } else {
            map.rect.bottom + 1.0
        };
        out.push((px_x, lo, map.px_y(y + e)));
    }
    out
}

fn draw_series<DB: Backend>(
    root: &Area<DB>,
    p: &Prepared,
    map: &Mapper,
    m: &Metrics,
) -> Result<(), PlotError> {
    let s = p.series;
    let c = color(s.color);
    if s.style != Style::Points && s.style != Style::OpenPoints {
        for run in &p.runs {
            let pts: Vec<P> = run.iter().map(|&(x, y, _)| map.to_px(x, y)).collect();
            draw_line(root, &pts, s.style, c, &map.rect)?;
        }
    }
    for (x, lo, hi) in error_bars(p, map) {
        draw_error_bar(root, x, lo, hi, c, &map.rect)?;
    }
    if has_markers(s.style) {
        for &(x, y, _) in p.runs.iter().flatten() {
            let at = map.to_px(x, y);
            if map.rect.contains(at, 0.5) {
                draw_marker(root, at, s.style, c, m)?;
            }
        }
    }
    Ok(())
}

/// Where an arrow of a panel is drawn, in pixels.
struct ArrowPx<'a> {
    label: &'a str,
    color: usize,
    x: f64,
    tip: f64,
    tail: f64,
    /// Ordinate of the back of the head.
    head: f64,
    /// Box around the label, if any.
    text: Option<Rect>,
}

/// Size of the arrow head in pixels.
const HEAD: f64 = 11.0;

/// The arrows of `panel` that fall inside the x range.
fn arrows<'a>(panel: &'a Panel, map: &Mapper, m: &Metrics) -> Result<Vec<ArrowPx<'a>>, PlotError> {
    let r = map.rect;
    let length = (0.22 * r.height()).clamp(25.0, 60.0);
    let mut out = Vec::new();
    for a in &panel.arrows {
        if !map.x.accepts(a.x) {
            continue;
        }
        let x = map.px_x(a.x);
        if x < r.left || x > r.right {
            continue;
        }
        let tip = r.bottom - 2.0;
        let tail = tip - length;
        let text = if a.label.is_empty() {
            None
        } else {
            let w = rich_width(&a.label, m.tick)?;
            let baseline = tail - 4.0;
            Some(Rect {
                left: x - w / 2.0,
                top: baseline - 0.76 * m.tick,
                right: x + w / 2.0,
                bottom: baseline + 0.24 * m.tick,
            })
        };
        out.push(ArrowPx {
            label: &a.label,
            color: a.color,
            x,
            tip,
            tail,
            head: tip - HEAD,
            text,
        });
    }
    Ok(out)
}

fn draw_arrows<DB: Backend>(
    root: &Area<DB>,
    panel: &Panel,
    map: &Mapper,
    m: &Metrics,
) -> Result<(), PlotError> {
    for a in arrows(panel, map, m)? {
        let (x, tip, tail) = (a.x, a.tip, a.tail);
        let c = color(a.color);
        path(root, &[(x, tail), (x, tip - HEAD + 1.0)], line_style(c))?;
        root.draw(&Polygon::new(
            vec![px(x, tip), px(x - 5.5, a.head), px(x + 5.5, a.head)],
            c.filled(),
        ))?;
        if !a.label.is_empty() {
            let at = (x, tail - 4.0);
            rich(
                root,
                a.label,
                at,
                m.tick,
                (HPos::Center, VAlign::Baseline),
                c,
                false,
            )?;
        }
    }
    Ok(())
}

/// A semi-transparent white box behind legends and notes.
fn backdrop<DB: Backend>(root: &Area<DB>, r: &Rect, border: bool) -> Result<(), PlotError> {
    let fill = RGBAColor(255, 255, 255, 0.85);
    root.draw(&Rectangle::new(
        [px(r.left, r.top), px(r.right, r.bottom)],
        fill.filled(),
    ))?;
    if border {
        root.draw(&Rectangle::new(
            [px(r.left, r.top), px(r.right, r.bottom)],
            RGBColor(170, 170, 170).stroke_width(1),
        ))?;
    }
    Ok(())
}

/// A place for a box inside the plotting area.
#[derive(Debug, Clone, Copy)]
enum Spot {
    UpperRight,
    UpperLeft,
    LowerRight,
    LowerLeft,
    UpperCentre,
    LowerCentre,
    CentreLeft,
    CentreRight,
}

/// Candidates for an automatic legend, in order of preference.
const LEGEND_SPOTS: [Spot; 8] = [
    Spot::UpperRight,
    Spot::UpperLeft,
    Spot::LowerRight,
    Spot::LowerLeft,
    Spot::UpperCentre,
    Spot::LowerCentre,
    Spot::CentreLeft,
    Spot::CentreRight,
];

/// Candidates for a note: an upper left corner first, as before automatic placement.
const NOTE_SPOTS: [Spot; 8] = [
    Spot::UpperLeft,
    Spot::UpperRight,
    Spot::LowerLeft,
    Spot::LowerRight,
    Spot::UpperCentre,
    Spot::LowerCentre,
    Spot::CentreLeft,
    Spot::CentreRight,
];

/// Candidates for an automatic inset.
const INSET_SPOTS: [Spot; 8] = LEGEND_SPOTS;

impl Spot {
    /// A box of size `w`×`h` at this spot of `plot`, `pad` pixels from its edges.
    fn place(self, plot: &Rect, w: f64, h: f64, pad: f64) -> Rect {
        use Spot::*;
        let left = match self {
            UpperLeft | LowerLeft | CentreLeft => plot.left + pad,
            UpperRight | LowerRight | CentreRight => plot.right - pad - w,
            UpperCentre | LowerCentre => plot.left + (plot.width() - w) / 2.0,
        };
        let top = match self {
            UpperLeft | UpperRight | UpperCentre => plot.top + pad,
            LowerLeft | LowerRight | LowerCentre => plot.bottom - pad - h,
            CentreLeft | CentreRight => plot.top + (plot.height() - h) / 2.0,
        };
        Rect {
            left,
            top,
            right: left + w,
            bottom: top + h,
        }
    }
}

/// The spot of an explicit legend corner (`None` for [`LegendPos::Auto`] and no legend).
fn corner(pos: LegendPos) -> Option<Spot> {
    match pos {
        LegendPos::UpperRight => Some(Spot::UpperRight),
        LegendPos::UpperLeft => Some(Spot::UpperLeft),
        LegendPos::LowerRight => Some(Spot::LowerRight),
        LegendPos::LowerLeft => Some(Spot::LowerLeft),
        LegendPos::Auto | LegendPos::None => None,
    }
}

/// The first of `spots` where a box of `size` covers none of `points` and none of `placed`,
/// with 0; otherwise the one covering the fewest points (a box over another box counts as
/// covering very many), with that count.
fn choose(
    spots: &[Spot],
    plot: &Rect,
    (w, h): (f64, f64),
    pad: f64,
    points: &[DataPoint],
    placed: &[Rect],
) -> (Rect, usize) {
    let mut best: Option<(Rect, usize)> = None;
    for spot in spots {
        let b = spot.place(plot, w, h, pad);
        let pb = PxRect::from(b);
        let mut score = points
            .iter()
            .filter(|d| pb.covers(d.x, d.y, d.radius))
            .count();
        if placed.iter().any(|o| pb.intersects(&PxRect::from(*o))) {
            score += 1_000_000;
        }
        if score == 0 {
            return (b, 0);
        }
        if best.is_none_or(|(_, s)| score < s) {
            best = Some((b, score));
        }
    }
    best.expect("at least one spot")
}

impl From<Rect> for PxRect {
    fn from(r: Rect) -> PxRect {
        PxRect {
            left: r.left,
            top: r.top,
            right: r.right,
            bottom: r.bottom,
        }
    }
}

/// Series shown in the legend.
fn legend_entries(panel: &Panel) -> Vec<&Series> {
    panel
        .series
        .iter()
        .filter(|s| !s.label.is_empty())
        .collect()
}

/// Spacing of legend rows: row height, sample length, gap.
fn legend_metrics(m: &Metrics) -> (f64, f64, f64) {
    (m.legend * 1.35, 2.4 * m.legend, 0.5 * m.legend)
}

/// Size of the legend box, or `None` when there is no legend.
fn legend_size(panel: &Panel, m: &Metrics) -> Result<Option<(f64, f64)>, PlotError> {
    let entries = legend_entries(panel);
    if panel.legend == LegendPos::None || entries.is_empty() {
        return Ok(None);
    }
    let (row, sample, gap) = legend_metrics(m);
    let mut text_w: f64 = 0.0;
    for s in &entries {
        text_w = text_w.max(rich_width(&s.label, m.legend)?);
    }
    let w = gap + sample + gap + text_w + gap;
    let h = row * entries.len() as f64 + gap;
    Ok(Some((w, h)))
}

/// Draws the legend in the box `b`.
fn draw_legend<DB: Backend>(
    root: &Area<DB>,
    panel: &Panel,
    b: &Rect,
    m: &Metrics,
) -> Result<(), PlotError> {
    let (row, sample, gap) = legend_metrics(m);
    backdrop(root, b, true)?;
    for (i, s) in legend_entries(panel).iter().enumerate() {
        let y = b.top + gap * 0.5 + row * (i as f64 + 0.5);
        let (x0, x1) = (b.left + gap, b.left + gap + sample);
        let c = color(s.color);
        if !matches!(s.style, Style::Points | Style::OpenPoints) {
            draw_line(root, &[(x0, y), (x1, y)], s.style, c, b)?;
        }
        if has_markers(s.style) {
            let mid = (x0 + x1) / 2.0;
            if s.yerr.is_some() {
                draw_error_bar(root, mid, y + 0.4 * row, y - 0.4 * row, c, b)?;
            }
            draw_marker(root, (mid, y), s.style, c, m)?;
        }
        let at = (x1 + gap, y);
        rich(
            root,
            &s.label,
            at,
            m.legend,
            (HPos::Left, VAlign::Middle),
            BLACK,
            false,
        )?;
    }
    Ok(())
}

/// The lines of the note, or `None` when there is none.
fn note_lines(panel: &Panel) -> Option<Vec<&str>> {
    let note = panel.note.as_deref().filter(|n| !n.trim().is_empty())?;
    Some(note.lines().collect())
}

/// Spacing of note lines: row height, gap.
fn note_metrics(m: &Metrics) -> (f64, f64) {
    (m.note * 1.3, 0.4 * m.note)
}

/// Size of the note box, or `None` when there is no note.
fn note_size(panel: &Panel, m: &Metrics) -> Result<Option<(f64, f64)>, PlotError> {
    let Some(lines) = note_lines(panel) else {
        return Ok(None);
    };
    let (row, gap) = note_metrics(m);
    let mut w: f64 = 0.0;
    for l in &lines {
        w = w.max(rich_width(l, m.note)?);
    }
    Ok(Some((w + 2.0 * gap, row * lines.len() as f64 + gap)))
}

/// Draws the note in the box `b`.
fn draw_note<DB: Backend>(
    root: &Area<DB>,
    panel: &Panel,
    b: &Rect,
    m: &Metrics,
) -> Result<(), PlotError> {
    let Some(lines) = note_lines(panel) else {
        return Ok(());
    };
    let (row, gap) = note_metrics(m);
    backdrop(root, b, false)?;
    let grey = RGBColor(60, 60, 60);
    for (i, l) in lines.iter().enumerate() {
        let at = (b.left + gap, b.top + gap * 0.5 + row * (i as f64 + 0.5));
        rich(
            root,
            l,
            at,
            m.note,
            (HPos::Left, VAlign::Middle),
            grey,
            false,
        )?;
    }
    Ok(())
}
