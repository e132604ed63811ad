//! Drawing figures and panels onto an RGB pixel buffer.

use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::{FontTransform, RGBAColor};

use crate::axis::{self, Scale, Tick};
use crate::geom::{self, P, Rect};
use crate::{Figure, LegendPos, PALETTE, Panel, PlotError, Series, Style};

type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;

static FONT_BYTES: &[u8] = include_bytes!("../fonts/DejaVuSans.ttf");

/// Registers the embedded font as plotters' "sans-serif" family (once per process).
fn register_font() -> Result<(), PlotError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = REGISTERED.get_or_init(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, FONT_BYTES).is_ok()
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
pub(crate) fn figure(fig: &Figure) -> Result<Vec<u8>, PlotError> {
    register_font()?;
    let (w, h) = (fig.width, fig.height);
    let mut pixels = vec![255u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, (w, h)).into_drawing_area();
        let rows = fig.panels.len().div_ceil(fig.columns).max(1);
        let cell_w = w as f64 / fig.columns as f64;
        let cell_h = h as f64 / rows as f64;
        for (i, panel) in fig.panels.iter().enumerate() {
            let (col, row) = ((i % fig.columns) as f64, (i / fig.columns) as f64);
            let cell = Rect {
                left: col * cell_w,
                top: row * cell_h,
                right: (col + 1.0) * cell_w,
                bottom: (row + 1.0) * cell_h,
            };
            let plot = draw_panel(&root, panel, cell, &PANEL)?;
            if let Some(inset) = fig.inset.as_ref().filter(|inset| inset.panel == i) {
                let (x0, y0, fw, fh) = inset.rect;
                let outer = Rect {
                    left: plot.left + x0 * plot.width(),
                    top: plot.top + y0 * plot.height(),
                    right: plot.left + (x0 + fw) * plot.width(),
                    bottom: plot.top + (y0 + fh) * plot.height(),
                };
                root.draw(&Rectangle::new(
                    [px(outer.left, outer.top), px(outer.right, outer.bottom)],
                    WHITE.filled(),
                ))?;
                draw_panel(&root, &inset.content, outer, &INSET)?;
            }
        }
        root.present()?;
    }
    Ok(pixels)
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
    FontDesc::new(FontFamily::SansSerif, size, FontStyle::Normal)
}

fn text_width(root: &Area, s: &str, size: f64) -> Result<f64, PlotError> {
    Ok(root.estimate_text_size(s, &TextStyle::from(font(size)))?.0 as f64)
}

/// Draws `s` at `at`, horizontally aligned by `h` and vertically by `v`; `rotated` text runs
/// upwards, and then `v` applies to the horizontal direction (its "top" is on the left).
fn text(
    root: &Area,
    s: &str,
    at: P,
    size: f64,
    (h, v): (HPos, VAlign),
    c: RGBColor,
    rotated: bool,
) -> Result<(), PlotError> {
    // The embedded-font renderer puts the baseline half a font size below the anchor; capitals
    // of DejaVu Sans are 0.626 of the font size tall.
    let shift = match v {
        VAlign::Top => 0.126 * size,
        VAlign::Middle => -0.187 * size,
        VAlign::Baseline => -0.5 * size,
    };
    let mut f = font(size);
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

fn path(root: &Area, pts: &[P], style: ShapeStyle) -> Result<(), PlotError> {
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

/// Draws one panel into the cell `cell` and returns its plotting rectangle.
fn draw_panel(root: &Area, panel: &Panel, cell: Rect, m: &Metrics) -> Result<Rect, PlotError> {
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
    let yscale = axis::scale(&panel.y, ys)?;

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
        ylabel_w = ylabel_w.max(text_width(root, &t.label, m.tick)?);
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
    let xticks = axis::ticks(&xscale, rect.width());
    let map = Mapper {
        x: xscale,
        y: yscale,
        rect,
    };

    draw_axes(root, panel, &map, &xticks, &yticks, m, ylabel_w)?;
    for p in &prepared {
        draw_series(root, p, &map, m)?;
    }
    draw_arrows(root, panel, &map, m)?;
    if !has_data {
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
    let legend_corner = draw_legend(root, panel, &rect, m)?;
    draw_note(root, panel, &rect, m, legend_corner)?;
    Ok(rect)
}

fn draw_axes(
    root: &Area,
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
        text(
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
        text(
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
        text(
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
fn draw_line(
    root: &Area,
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

fn draw_marker(
    root: &Area,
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
fn draw_error_bar(
    root: &Area,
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
    let cap = 4.0;
    for y in [lo, hi] {
        if clip.contains((x, y), 0.0) {
            path(root, &[(x - cap, y), (x + cap, y)], style)?;
        }
    }
    Ok(())
}

fn has_markers(style: Style) -> bool {
    matches!(style, Style::Points | Style::OpenPoints | Style::LinePoints)
}

fn draw_series(root: &Area, p: &Prepared, map: &Mapper, m: &Metrics) -> Result<(), PlotError> {
    let s = p.series;
    let c = color(s.color);
    if s.style != Style::Points && s.style != Style::OpenPoints {
        for run in &p.runs {
            let pts: Vec<P> = run.iter().map(|&(x, y, _)| map.to_px(x, y)).collect();
            draw_line(root, &pts, s.style, c, &map.rect)?;
        }
    }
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
        draw_error_bar(root, px_x, lo, map.px_y(y + e), c, &map.rect)?;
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

fn draw_arrows(root: &Area, panel: &Panel, map: &Mapper, m: &Metrics) -> Result<(), PlotError> {
    let r = map.rect;
    let length = (0.22 * r.height()).clamp(25.0, 60.0);
    for a in &panel.arrows {
        if !map.x.accepts(a.x) {
            continue;
        }
        let x = map.px_x(a.x);
        if x < r.left || x > r.right {
            continue;
        }
        let c = color(a.color);
        let tip = r.bottom - 2.0;
        let tail = tip - length;
        let head = 11.0;
        path(root, &[(x, tail), (x, tip - head + 1.0)], line_style(c))?;
        root.draw(&Polygon::new(
            vec![px(x, tip), px(x - 5.5, tip - head), px(x + 5.5, tip - head)],
            c.filled(),
        ))?;
        if !a.label.is_empty() {
            let at = (x, tail - 4.0);
            text(
                root,
                &a.label,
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
fn backdrop(root: &Area, r: &Rect, border: bool) -> Result<(), PlotError> {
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

/// A box of size `w`×`h` in the corner `pos` of `plot`, `inset` pixels from its edges.
fn corner_box(plot: &Rect, pos: LegendPos, w: f64, h: f64, inset: f64) -> Rect {
    let left_side = matches!(pos, LegendPos::UpperLeft | LegendPos::LowerLeft);
    let upper = matches!(pos, LegendPos::UpperLeft | LegendPos::UpperRight);
    let left = if left_side {
        plot.left + inset
    } else {
        plot.right - inset - w
    };
    let top = if upper {
        plot.top + inset
    } else {
        plot.bottom - inset - h
    };
    Rect {
        left,
        top,
        right: left + w,
        bottom: top + h,
    }
}

/// Draws the legend and returns the corner it took (`LegendPos::None` when there is none).
fn draw_legend(
    root: &Area,
    panel: &Panel,
    plot: &Rect,
    m: &Metrics,
) -> Result<LegendPos, PlotError> {
    let entries: Vec<&Series> = panel
        .series
        .iter()
        .filter(|s| !s.label.is_empty())
        .collect();
    if panel.legend == LegendPos::None || entries.is_empty() {
        return Ok(LegendPos::None);
    }
    let row = m.legend * 1.35;
    let sample = 2.4 * m.legend;
    let gap = 0.5 * m.legend;
    let mut text_w: f64 = 0.0;
    for s in &entries {
        text_w = text_w.max(text_width(root, &s.label, m.legend)?);
    }
    let w = gap + sample + gap + text_w + gap;
    let h = row * entries.len() as f64 + gap;
    let b = corner_box(plot, panel.legend, w, h, m.pad);
    backdrop(root, &b, true)?;
    for (i, s) in entries.iter().enumerate() {
        let y = b.top + gap * 0.5 + row * (i as f64 + 0.5);
        let (x0, x1) = (b.left + gap, b.left + gap + sample);
        let c = color(s.color);
        if !matches!(s.style, Style::Points | Style::OpenPoints) {
            draw_line(root, &[(x0, y), (x1, y)], s.style, c, &b)?;
        }
        if has_markers(s.style) {
            let mid = (x0 + x1) / 2.0;
            if s.yerr.is_some() {
                draw_error_bar(root, mid, y + 0.4 * row, y - 0.4 * row, c, &b)?;
            }
            draw_marker(root, (mid, y), s.style, c, m)?;
        }
        let at = (x1 + gap, y);
        text(
            root,
            &s.label,
            at,
            m.legend,
            (HPos::Left, VAlign::Middle),
            BLACK,
            false,
        )?;
    }
    Ok(panel.legend)
}

/// Draws the note in an upper corner, on the side away from the legend.
fn draw_note(
    root: &Area,
    panel: &Panel,
    plot: &Rect,
    m: &Metrics,
    legend: LegendPos,
) -> Result<(), PlotError> {
    let Some(note) = panel.note.as_deref().filter(|n| !n.trim().is_empty()) else {
        return Ok(());
    };
    let lines: Vec<&str> = note.lines().collect();
    let corner = match legend {
        LegendPos::UpperLeft | LegendPos::LowerLeft => LegendPos::UpperRight,
        _ => LegendPos::UpperLeft,
    };
    let row = m.note * 1.3;
    let gap = 0.4 * m.note;
    let mut w: f64 = 0.0;
    for l in &lines {
        w = w.max(text_width(root, l, m.note)?);
    }
    let b = corner_box(
        plot,
        corner,
        w + 2.0 * gap,
        row * lines.len() as f64 + gap,
        m.pad,
    );
    backdrop(root, &b, false)?;
    let grey = RGBColor(60, 60, 60);
    for (i, l) in lines.iter().enumerate() {
        let at = (b.left + gap, b.top + gap * 0.5 + row * (i as f64 + 0.5));
        text(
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
