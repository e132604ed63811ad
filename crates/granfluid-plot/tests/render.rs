//! Renders whole figures into a temporary folder and checks the PNG files.

use std::fs;
use std::path::Path;

use granfluid_plot::{
    Arrow, Axis, BoxKind, Figure, Inset, LegendPos, Panel, Series, Style, layout, render,
    render_twins,
};

/// Width and height of a PNG file, after checking its signature and that it decodes.
fn png_size(path: &Path) -> (u32, u32) {
    let bytes = fs::read(path).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
    let decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    (info.width, info.height)
}

/// Only `expected` is in `dir`: no temporary file is left behind.
fn assert_only(dir: &Path, expected: &[&str]) {
    let mut names: Vec<String> = fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, expected);
}

fn styles_panel() -> Panel {
    let x: Vec<f64> = (0..60).map(|i| i as f64 * 0.1).collect();
    let curve = |k: f64| x.iter().map(|t| (k * t).sin() + k).collect::<Vec<_>>();
    let styles = [
        Style::Line,
        Style::Dashed,
        Style::DashDot,
        Style::Points,
        Style::OpenPoints,
        Style::LinePoints,
    ];
    let series = styles
        .iter()
        .enumerate()
        .map(|(i, &style)| {
            let label = format!("{style:?} η = 0.{i}");
            Series::new(label, x.clone(), curve(i as f64 * 0.5 + 0.5), style, i)
        })
        .collect();
    Panel {
        title: "all styles: η ε ω τ ν_l ⟨Δr²⟩".into(),
        x: Axis::lin("t / t_E"),
        y: Axis::lin("⟨Δr²⟩ − D_T t"),
        series,
        legend: LegendPos::LowerRight,
        note: Some("q = 6.8, N = 200000\nε = 0.9".into()),
        ..Panel::default()
    }
}

fn log_panel() -> Panel {
    let q: Vec<f64> = (0..40).map(|i| 0.3 * 1.12f64.powi(i)).collect();
    let mut s: Vec<f64> = q.iter().map(|q| 2.0 / (1.0 + q * q)).collect();
    let mut err: Vec<f64> = s.iter().map(|v| 0.6 * v).collect();
    err[30] = 3.0 * s[30]; // reaches below zero: cut at the bottom of the frame
    err[31] = f64::NAN; // no bar
    s[5] = f64::NAN;
    s[9] = -1.0;
    s[12] = 0.0;
    s[20] = f64::INFINITY;
    let mut q2 = q.clone();
    q2[3] = -2.0;
    let fit: Vec<f64> = q.iter().map(|q| 2.0 / (1.0 + q * q)).collect();
    Panel {
        title: "log-log with error bars".into(),
        x: Axis::log("q σ"),
        y: Axis::log("S(q)"),
        series: vec![
            Series::new("simulation", q2, s, Style::OpenPoints, 1).with_err(err),
            Series::new("Lorentzian", q, fit, Style::Dashed, 0),
        ],
        arrows: vec![
            Arrow {
                x: 1.0,
                label: "q_c".into(),
                color: 2,
            },
            Arrow {
                x: 1e6,
                label: "off the axis".into(),
                color: 3,
            },
        ],
        legend: LegendPos::LowerLeft,
        note: Some("N = 200000".into()),
    }
}

fn inset_panel() -> Panel {
    let x: Vec<f64> = (1..30).map(|i| i as f64).collect();
    let y = x.iter().map(|v| v.sqrt()).collect();
    Panel {
        x: Axis::lin("ω"),
        y: Axis::lin("ν_l").range(0.0, 6.0),
        series: vec![Series::new("", x, y, Style::LinePoints, 4)],
        legend: LegendPos::None,
        ..Panel::default()
    }
}

#[test]
fn grid_with_every_feature() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("sub/folder/grid.png");
    let empty = Panel {
        title: "empty".into(),
        x: Axis::log("x"),
        y: Axis::lin("y"),
        series: vec![Series::new(
            "nothing",
            vec![-1.0, f64::NAN],
            vec![1.0, 2.0],
            Style::Line,
            0,
        )],
        ..Panel::default()
    };
    let ranged = Panel {
        title: "explicit ranges".into(),
        x: Axis::lin("x").range(2.0, 4.0),
        y: Axis::lin("y").range(-0.5, 0.5),
        ..styles_panel()
    };
    let under_inset = Panel {
        note: None,
        ..log_panel()
    };
    let mut fig = Figure::grid(vec![styles_panel(), under_inset, ranged, empty], 2);
    fig.inset = Some(Inset {
        panel: 1,
        rect: (0.55, 0.05, 0.42, 0.4),
        content: inset_panel(),
    });
    render(&fig, &path).unwrap();
    assert_eq!(png_size(&path), (fig.width, fig.height));
    assert_eq!((fig.width, fig.height), (1280, 960));
    assert_only(path.parent().unwrap(), &["grid.png"]);

    // Rendering again replaces the file.
    render(&Figure::single(log_panel()), &path).unwrap();
    assert_eq!(png_size(&path), (900, 650));
    assert_only(path.parent().unwrap(), &["grid.png"]);
    if let Ok(out) = std::env::var("GRANFLUID_PLOT_EXAMPLES") {
        fs::create_dir_all(&out).unwrap();
        render(&fig, &Path::new(&out).join("grid.png")).unwrap();
        render(
            &Figure::single(log_panel()),
            &Path::new(&out).join("loglog.png"),
        )
        .unwrap();
        render(
            &Figure::single(styles_panel()),
            &Path::new(&out).join("styles.png"),
        )
        .unwrap();
        render_twins(&fig, &Path::new(&out).join("grid.png")).unwrap();
        render_twins(&crowded_figure(), &Path::new(&out).join("crowded.png")).unwrap();
    }
}

#[test]
fn empty_panel_renders() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("empty.png");
    render(&Figure::single(Panel::default()), &path).unwrap();
    assert_eq!(png_size(&path), (900, 650));
    let nan_only = Panel {
        y: Axis::log("y"),
        series: vec![Series::new(
            "a",
            vec![1.0],
            vec![f64::NAN],
            Style::Points,
            0,
        )],
        ..Panel::default()
    };
    let path2 = dir.path().join("nan.png");
    render(&Figure::single(nan_only), &path2).unwrap();
    assert_only(dir.path(), &["empty.png", "nan.png"]);
}

#[test]
fn bad_input_is_an_error_and_leaves_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.png");
    let bad_len = Panel {
        series: vec![Series::new("a", vec![1.0, 2.0], vec![1.0], Style::Line, 0)],
        ..Panel::default()
    };
    assert!(render(&Figure::single(bad_len), &path).is_err());
    let bad_range = Panel {
        x: Axis::log("x").range(-1.0, 1.0),
        ..Panel::default()
    };
    assert!(render(&Figure::single(bad_range), &path).is_err());
    let mut no_columns = Figure::single(Panel::default());
    no_columns.columns = 0;
    assert!(render(&no_columns, &path).is_err());
    assert_only(dir.path(), &[]);
}

/// A panel whose corners are all full of data, so that the legend cannot take the upper right
/// corner of old.
fn crowded_panel() -> Panel {
    let x: Vec<f64> = (0..80).map(|i| i as f64 * 0.05).collect();
    let rising = x.iter().map(|t| t * t).collect();
    let falling = x.iter().map(|t| (4.0 - t).powi(2)).collect();
    let scatter: Vec<f64> = x.iter().map(|t| 4.0 * t).collect();
    Panel {
        title: "crowded: F_{incoh}(q, t)".into(),
        x: Axis::lin("t (a (m/T)^{1/2})"),
        y: Axis::lin("⟨Δr^2⟩ (a^2)"),
        series: vec![
            Series::new("C_l(q, t)", x.clone(), rising, Style::Line, 0),
            Series::new("D_T(q)", x.clone(), falling, Style::Dashed, 1),
            Series::new("ω_{max}", x, scatter, Style::Points, 2),
        ],
        arrows: vec![Arrow {
            x: 2.0,
            label: "q_c".into(),
            color: 3,
        }],
        note: Some("N = 200000\nε = 0.9".into()),
        ..Panel::default()
    }
}

fn crowded_figure() -> Figure {
    let mut fig = Figure::single(crowded_panel());
    fig.inset = Some(Inset::auto(0, 0.3, 0.3, inset_panel()));
    fig
}

#[test]
fn automatic_boxes_avoid_the_data() {
    let fig = crowded_figure();
    assert_eq!(fig.panels[0].legend, LegendPos::Auto);
    let lay = layout(&fig).unwrap();
    assert_eq!(lay.panels.len(), 2, "host and inset");
    let host = &lay.panels[0];
    assert!(!host.points.is_empty());
    let kinds: Vec<BoxKind> = host.boxes.iter().map(|b| b.kind).collect();
    assert_eq!(kinds, [BoxKind::Legend, BoxKind::Note, BoxKind::Inset]);
    // No box covers any data.
    assert_eq!(lay.overlaps(), []);
    // The boxes do not overlap each other.
    for (i, a) in host.boxes.iter().enumerate() {
        for b in &host.boxes[i + 1..] {
            assert!(!a.rect.intersects(&b.rect), "{a:?} {b:?}");
        }
    }
    // The layout is deterministic and what gets drawn.
    assert_eq!(layout(&fig).unwrap(), lay);
    let dir = tempfile::tempdir().unwrap();
    render(&fig, &dir.path().join("crowded.png")).unwrap();
}

#[test]
fn legend_leaves_a_full_upper_right_corner() {
    let panel = Panel {
        note: None,
        ..crowded_panel()
    };
    let lay = layout(&Figure::single(panel)).unwrap();
    let host = &lay.panels[0];
    assert_eq!(host.boxes.len(), 1);
    let legend = host.boxes[0].rect;
    // The upper right corner, 10 pixels in from the frame, was the default of old.
    let corner = host.plot.right - 10.0 - (legend.right - legend.left);
    assert!(
        legend.left < corner - 1.0 || legend.top > host.plot.top + 11.0,
        "{legend:?} in {:?}",
        host.plot
    );
    assert_eq!(lay.overlaps(), []);
}

#[test]
fn explicit_corner_over_data_is_reported() {
    let panel = Panel {
        legend: LegendPos::UpperRight,
        note: None,
        ..crowded_panel()
    };
    let lay = layout(&Figure::single(panel)).unwrap();
    let overlaps = lay.overlaps();
    assert!(!overlaps.is_empty());
    assert!(
        overlaps
            .iter()
            .all(|o| o.kind == BoxKind::Legend && o.panel == 0)
    );
    assert!(overlaps.iter().any(|o| o.label == "C_l(q, t)"));
}

#[test]
fn svg_and_png_twins() {
    let dir = tempfile::tempdir().unwrap();
    let fig = crowded_figure();
    let [png, svg] = render_twins(&fig, &dir.path().join("twins.png")).unwrap();
    assert_eq!(png, dir.path().join("twins.png"));
    assert_eq!(svg, dir.path().join("twins.svg"));
    assert_eq!(png_size(&png), (900, 650));
    let first = fs::read_to_string(&svg).unwrap();
    assert!(first.starts_with("<svg"), "{}", &first[..50]);
    assert!(first.trim_end().ends_with("</svg>"));
    assert!(first.contains("\nmax\n</text>"), "legend subscript");
    assert!(first.contains("\nD\n</text>"), "legend text");
    assert_only(dir.path(), &["twins.png", "twins.svg"]);
    render(&fig, &svg).unwrap();
    assert_eq!(fs::read_to_string(&svg).unwrap(), first, "deterministic");
    assert_only(dir.path(), &["twins.png", "twins.svg"]);
}
