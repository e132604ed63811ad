//! Small PNG (and SVG) figures for granfluid: line and point series with error bars on linear
//! or logarithmic axes, legends, notes, arrows, grids of panels and insets.
//!
//! Everything is drawn from plain paths with `plotters`' bitmap rasteriser or SVG backend; the
//! PNG text uses DejaVu Sans embedded in the crate, so no system font is needed and the output
//! does not depend on the machine (SVG files name the font "DejaVu Sans"). Text accepts
//! `_{sub}`, `^{sup}`, `_x`, `^x` and the escapes `\_`, `\^`. Legends, notes and insets can be
//! placed automatically where they cover no data; [`layout`] tells where everything went.
//!
//! ```no_run
//! use granfluid_plot::{Axis, Figure, Panel, Series, Style, render};
//! let x: Vec<f64> = (1..50).map(|i| i as f64 * 0.1).collect();
//! let y = x.iter().map(|t| (-t).exp()).collect();
//! let panel = Panel {
//!     title: "decay".into(),
//!     x: Axis::lin("τ"),
//!     y: Axis::log("F(q, τ)"),
//!     series: vec![Series::new("η = 0.3", x, y, Style::Line, 0)],
//!     ..Panel::default()
//! };
//! render(&Figure::single(panel), std::path::Path::new("decay.png")).unwrap();
//! ```

#![warn(missing_docs)]

mod axis;
mod draw;
mod geom;
mod layout;
mod markup;

pub use layout::{BoxKind, DataPoint, Layout, Overlap, PanelLayout, PlacedBox, PxRect};

use std::fs;
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Style {
    /// Solid line.
    Line,
    /// Dashed line.
    Dashed,
    /// Dash-dotted line.
    DashDot,
    /// Filled circles.
    Points,
    /// Open circles.
    OpenPoints,
    /// Solid line with filled circles at the data points.
    LinePoints,
}

/// One data series of a panel.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend text; an empty label keeps the series out of the legend.
    pub label: String,
    /// Abscissae.
    pub x: Vec<f64>,
    /// Ordinates, as many as `x`.
    pub y: Vec<f64>,
    /// Symmetric error bars (one standard deviation), as many as `y`, drawn as vertical bars
    /// with caps.
    pub yerr: Option<Vec<f64>>,
    /// How the series is drawn.
    pub style: Style,
    /// Index into [`PALETTE`]; wraps around.
    pub color: usize,
}

impl Series {
    /// A series without error bars.
    pub fn new(
        label: impl Into<String>,
        x: Vec<f64>,
        y: Vec<f64>,
        style: Style,
        color: usize,
    ) -> Series {
        Series {
            label: label.into(),
            x,
            y,
            yerr: None,
            style,
            color,
        }
    }

    /// The same series with symmetric error bars `yerr` (one standard deviation).
    pub fn with_err(self, yerr: Vec<f64>) -> Series {
        Series {
            yerr: Some(yerr),
            ..self
        }
    }
}

/// One axis of a panel.
#[derive(Debug, Clone, Default)]
pub struct Axis {
    /// Axis label (Unicode allowed, e.g. "⟨Δr²⟩").
    pub label: String,
    /// Logarithmic (base 10) axis.
    pub log: bool,
    /// Explicit range `(lo, hi)`; `None` covers all finite data with a small margin.
    pub range: Option<(f64, f64)>,
}

impl Axis {
    /// A linear axis with an automatic range.
    pub fn lin(label: impl Into<String>) -> Axis {
        Axis {
            label: label.into(),
            log: false,
            range: None,
        }
    }

    /// A logarithmic axis with an automatic range (snapped to decades when the data span one).
    pub fn log(label: impl Into<String>) -> Axis {
        Axis {
            label: label.into(),
            log: true,
            range: None,
        }
    }

    /// The same axis with the explicit range `lo..hi` (`lo < hi`, both positive on a log axis).
    pub fn range(self, lo: f64, hi: f64) -> Axis {
        Axis {
            range: Some((lo, hi)),
            ..self
        }
    }
}

/// A vertical arrow at `x` pointing down at the x axis, with a short label above it (used for
/// crossover wave numbers q_c). Arrows outside the x range are not drawn.
#[derive(Debug, Clone)]
pub struct Arrow {
    /// Abscissa the arrow points at.
    pub x: f64,
    /// Text above the arrow.
    pub label: String,
    /// Index into [`PALETTE`]; wraps around.
    pub color: usize,
}

/// Where the legend goes in the plotting area.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum LegendPos {
    /// The first place that covers no drawn data among the four corners (upper right, upper
    /// left, lower right, lower left), the upper and lower centre and the centre left and
    /// right; when none is free and the y range is automatic, the range is extended upwards a
    /// few times, and at last the place covering the fewest data points is taken.
    #[default]
    Auto,
    /// Upper right corner.
    UpperRight,
    /// Upper left corner.
    UpperLeft,
    /// Lower right corner.
    LowerRight,
    /// Lower left corner.
    LowerLeft,
    /// No legend.
    None,
}

/// One set of axes with its series.
#[derive(Debug, Clone, Default)]
pub struct Panel {
    /// Title above the plotting area; empty for none.
    pub title: String,
    /// Horizontal axis.
    pub x: Axis,
    /// Vertical axis.
    pub y: Axis,
    /// Data series, drawn in order (later ones on top).
    pub series: Vec<Series>,
    /// Arrows pointing down at the x axis.
    pub arrows: Vec<Arrow>,
    /// Legend position (series with an empty label are left out).
    pub legend: LegendPos,
    /// Small text, one or more lines separated by '\n' (e.g. "q = 6.8, N = 200000"), placed
    /// like [`LegendPos::Auto`] but trying the upper left corner first, and never over the
    /// legend.
    pub note: Option<String>,
}

/// A whole picture: panels in a grid, optionally an inset in one of them.
#[derive(Debug, Clone)]
pub struct Figure {
    /// Panels, laid out in a grid row by row.
    pub panels: Vec<Panel>,
    /// Number of grid columns (at least 1).
    pub columns: usize,
    /// Optional inset drawn inside one panel.
    pub inset: Option<Inset>,
    /// Width of the whole figure in pixels.
    pub width: u32,
    /// Height of the whole figure in pixels.
    pub height: u32,
}

/// A small panel drawn inside the plotting area of another one.
#[derive(Debug, Clone)]
pub struct Inset {
    /// Index of the host panel in [`Figure::panels`].
    pub panel: usize,
    /// `(x0, y0, w, h)` as fractions of the host panel's plotting area, origin top-left.
    /// With `x0` and `y0` both NaN (see [`Inset::auto`]) the box of size `w`×`h` is placed
    /// automatically where it covers none of the host's data, legend and note.
    pub rect: (f64, f64, f64, f64),
    /// What the inset shows.
    pub content: Panel,
}

impl Inset {
    /// An inset of `w`×`h` (fractions of the host panel's plotting area) in panel `panel`,
    /// placed automatically like [`LegendPos::Auto`] away from the host's data, legend and note.
    pub fn auto(panel: usize, w: f64, h: f64, content: Panel) -> Inset {
        Inset {
            panel,
            rect: (f64::NAN, f64::NAN, w, h),
            content,
        }
    }

    /// Whether the inset is placed automatically (see [`Inset::auto`]).
    pub fn is_auto(&self) -> bool {
        self.rect.0.is_nan() && self.rect.1.is_nan()
    }
}

/// Pixel size of one grid cell made by [`Figure::grid`].
const CELL: (u32, u32) = (640, 480);

impl Figure {
    /// One panel on a 900×650 figure.
    pub fn single(p: Panel) -> Figure {
        Figure {
            panels: vec![p],
            columns: 1,
            inset: None,
            width: 900,
            height: 650,
        }
    }

    /// Panels in a grid of `columns` columns (0 is taken as 1), 640×480 pixels per cell.
    pub fn grid(panels: Vec<Panel>, columns: usize) -> Figure {
        let columns = columns.max(1);
        let rows = panels.len().div_ceil(columns).max(1);
        Figure {
            panels,
            columns,
            inset: None,
            width: CELL.0 * columns as u32,
            height: CELL.1 * rows as u32,
        }
    }
}

/// Colour-blind-safe palette (Okabe & Ito) as RGB, in the order series colours index it:
/// blue, vermillion, bluish green, reddish purple, orange, sky blue, black, yellow.
pub const PALETTE: [(u8, u8, u8); 8] = [
    (0x00, 0x72, 0xB2),
    (0xD5, 0x5E, 0x00),
    (0x00, 0x9E, 0x73),
    (0xCC, 0x79, 0xA7),
    (0xE6, 0x9F, 0x00),
    (0x56, 0xB4, 0xE9),
    (0x00, 0x00, 0x00),
    (0xF0, 0xE4, 0x42),
];

/// Why a figure could not be rendered.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The figure itself is malformed (no columns, zero size, inset in a missing panel...).
    #[error("invalid figure: {0}")]
    Figure(String),
    /// A series has vectors of different lengths.
    #[error("series {series:?}: {what} has {got} values but x has {expected}")]
    Length {
        /// Label of the series.
        series: String,
        /// Which vector is off ("y" or "yerr").
        what: &'static str,
        /// Length of `x`.
        expected: usize,
        /// Length of the offending vector.
        got: usize,
    },
    /// An explicit axis range is empty, not finite, or not positive on a log axis.
    #[error("invalid range {lo}..{hi} for axis {axis:?}")]
    Range {
        /// Label of the axis.
        axis: String,
        /// Lower end given.
        lo: f64,
        /// Upper end given.
        hi: f64,
    },
    /// The embedded font could not be loaded.
    #[error("embedded font could not be loaded")]
    Font,
    /// Drawing failed inside plotters.
    #[error("drawing failed: {0}")]
    Draw(String),
    /// PNG encoding failed.
    #[error("PNG encoding failed")]
    Encode(#[from] png::EncodingError),
    /// Writing the file failed.
    #[error("{path}")]
    Io {
        /// File or folder that could not be written.
        path: PathBuf,
        /// The underlying error.
        source: io::Error,
    },
}

impl<E: std::error::Error + Send + Sync> From<plotters::drawing::DrawingAreaErrorKind<E>>
    for PlotError
{
    fn from(e: plotters::drawing::DrawingAreaErrorKind<E>) -> PlotError {
        PlotError::Draw(e.to_string())
    }
}

/// Renders `fig` at `path`, creating the parent folder if needed: as SVG when the extension
/// of `path` is `svg` (any case), otherwise as PNG.
///
/// The file is written to a temporary file in the same folder and renamed onto `path`, so a
/// reader never sees a half-written file; on error the temporary file is removed. Both formats
/// are deterministic: the same figure gives the same bytes.
pub fn render(fig: &Figure, path: &Path) -> Result<(), PlotError> {
    check_figure(fig)?;
    let svg = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("svg"));
    if svg {
        let doc = draw::figure_svg(fig)?;
        write_atomically(path, |out| {
            out.write_all(doc.as_bytes())
                .map_err(|source| PlotError::Io {
                    path: path.to_path_buf(),
                    source,
                })
        })
    } else {
        let pixels = draw::figure_png(fig)?;
        write_atomically(path, |out| encode_png(out, &pixels, fig.width, fig.height))
    }
}

/// Renders `fig` twice, as `X.png` and `X.svg` where `X` is `png_path` without its extension,
/// and returns the two paths (PNG first).
pub fn render_twins(fig: &Figure, png_path: &Path) -> Result<[PathBuf; 2], PlotError> {
    let png = png_path.with_extension("png");
    let svg = png_path.with_extension("svg");
    render(fig, &png)?;
    render(fig, &svg)?;
    Ok([png, svg])
}

/// Where the panels, their legends, notes and inset and their drawn data go when `fig` is
/// rendered (computed by the same pass that [`render`] draws from).
pub fn layout(fig: &Figure) -> Result<Layout, PlotError> {
    check_figure(fig)?;
    draw::layout(fig)
}

fn check_figure(fig: &Figure) -> Result<(), PlotError> {
    if fig.columns == 0 {
        return Err(PlotError::Figure("columns must be at least 1".into()));
    }
    if fig.width < 50 || fig.height < 50 {
        return Err(PlotError::Figure(format!(
            "size {}×{} is too small",
            fig.width, fig.height
        )));
    }
    if let Some(inset) = &fig.inset {
        if inset.panel >= fig.panels.len() {
            return Err(PlotError::Figure(format!(
                "inset in panel {} of {}",
                inset.panel,
                fig.panels.len()
            )));
        }
        let (x0, y0, w, h) = inset.rect;
        let origin_ok = inset.is_auto() || (x0.is_finite() && y0.is_finite());
        let ok = origin_ok && w.is_finite() && h.is_finite() && w > 0.0 && h > 0.0;
        if !ok {
            return Err(PlotError::Figure(format!(
                "inset rectangle {:?}",
                inset.rect
            )));
        }
    }
    Ok(())
}

/// Writes a fresh temporary file beside `path` with `fill`, syncs it and renames it onto
/// `path`; the temporary file is removed on error.
fn write_atomically(
    path: &Path,
    fill: impl FnOnce(&mut io::BufWriter<fs::File>) -> Result<(), PlotError>,
) -> Result<(), PlotError> {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let io_err = |p: &Path| {
        let p = p.to_path_buf();
        move |source| PlotError::Io { path: p, source }
    };
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    fs::create_dir_all(&dir).map_err(io_err(&dir))?;
    let name = path.file_name().ok_or_else(|| PlotError::Io {
        path: path.to_path_buf(),
        source: io::Error::new(io::ErrorKind::InvalidInput, "no file name"),
    })?;
    let tmp = dir.join(format!(
        ".{}.{}-{}.tmp",
        name.to_string_lossy(),
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    ));
    let file = fs::File::create_new(&tmp).map_err(io_err(&tmp))?;
    let mut out = io::BufWriter::new(file);
    let result = fill(&mut out)
        .and_then(|()| {
            let mut file = out.into_inner().map_err(|e| PlotError::Io {
                path: tmp.clone(),
                source: e.into_error(),
            })?;
            file.flush()
                .and_then(|()| file.sync_all())
                .map_err(io_err(&tmp))
        })
        .and_then(|()| fs::rename(&tmp, path).map_err(io_err(path)));
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result
}

/// Encodes RGB `pixels` as PNG into `out`.
fn encode_png(
    out: &mut impl Write,
    pixels: &[u8],
    width: u32,
    height: u32,
) -> Result<(), PlotError> {
    let mut encoder = png::Encoder::new(out, width, height);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header()?;
    writer.write_image_data(pixels)?;
    writer.finish()?;
    Ok(())
}
