//! The paper, regenerated: figures (PNG) and the report (`report.md` with the paper's tables)
//! from the reduced tables of the self-part campaign (Sec. III) and the collective campaign
//! (Secs. IV, VI). `granfluid paper` writes `results/NAME/{report.md, figures/, tables/}`;
//! `granfluid plot CAMPAIGN` draws the figures of one campaign into its own `figures/`.
//!
//! Everything is read from `ensemble/*.parquet` and `tables/derived.parquet` (written by
//! `campaign reduce` and `campaign tables`); the theory columns are the closed forms of
//! [`crate::theory`]. Run costs come from the runs' records when they are present.

pub mod data;
pub mod diffusion;
pub mod figures;
pub mod report;

use crate::campaign::Campaign;
use crate::campaign::status::status;
use data::{Derived, Tab};
use figures::Part;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Errors of the figure and report generation.
#[derive(Debug, Error)]
pub enum PaperError {
    /// Reading or writing a table.
    #[error(transparent)]
    Io(#[from] granfluid_io::IoError),
    /// Drawing a figure.
    #[error("figure {stem}")]
    Plot {
        /// The figure.
        stem: String,
        /// Why.
        source: granfluid_plot::PlotError,
    },
    /// A table lacks a column the figures need.
    #[error("{path}: no column {column:?} (was it written by this version of granfluid?)")]
    Column {
        /// The table.
        path: PathBuf,
        /// The column.
        column: String,
    },
    /// A campaign file of the diffusion study exists but cannot be read.
    #[error("diffusion study: {path}: {reason}")]
    Study {
        /// The campaign file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// A campaign has not been reduced.
    #[error(
        "campaign {name}: no reduced tables under {path} (run `granfluid campaign reduce` and `campaign tables` first)"
    )]
    NotReduced {
        /// Campaign name.
        name: String,
        /// Its results folder.
        path: PathBuf,
    },
}

/// The campaigns a paper is made of, with their reduced data.
pub struct Sources {
    /// Sec. III campaign (msd, fs).
    pub self_part: Option<Part>,
    /// Secs. IV, VI campaign (fqt, cl, sqw, clw).
    pub collective: Option<Part>,
    /// CPU seconds per campaign (name, N, runs, CPU s), where the run records are present.
    pub costs: Vec<(String, usize, usize, f64)>,
    /// `results/speed-accuracy/study.parquet`, if present.
    pub study: Option<Tab>,
    /// The diffusion study under `results/diffusion/` ([`diffusion`]), if present.
    pub diffusion: Option<diffusion::Study>,
}

/// Load the reduced tables of one campaign.
pub fn load_part(c: &Campaign, results: &Path) -> Result<Part, PaperError> {
    let root = results.join(&c.name);
    let ens = root.join("ensemble");
    let derived_path = root.join("tables").join("derived.parquet");
    if !ens.exists() || !derived_path.exists() {
        return Err(PaperError::NotReduced {
            name: c.name.clone(),
            path: root,
        });
    }
    let t = |stem: &str| Tab::read(&ens.join(format!("{stem}.parquet")));
    Ok(Part {
        name: c.name.clone(),
        n: c.n,
        eta: c.eta.clone(),
        eps: c.eps.clone(),
        msd: t("msd")?,
        fs: t("fs")?,
        fqt: t("fqt")?,
        cl: t("cl")?,
        sqw: t("sqw")?,
        clw: t("clw")?,
        timeseries: t(crate::schema::TIMESERIES)?,
        phases: c
            .eta
            .iter()
            .flat_map(|&eta| c.eps.iter().map(move |&eps| (eta, eps)))
            .map(|(eta, eps)| ((eta, eps), c.phases_at(eta, eps)))
            .collect(),
        derived: Derived::read(&derived_path)?,
    })
}

/// Total CPU seconds and runs of a campaign's complete runs (none when its status cannot be
/// read: the paper's campaigns have no accuracy targets, so only those evaluate runs).
pub fn cost(c: &Campaign, results: &Path) -> (usize, f64) {
    let pts = status(c, results, 1).map(|(p, _)| p).unwrap_or_default();
    (
        pts.iter().map(|p| p.done).sum(),
        pts.iter().map(|p| p.cpu_s).sum(),
    )
}

/// Sort the campaigns into the self and the collective part by what they measured.
pub fn sources(campaigns: &[Campaign], results: &Path) -> Result<Sources, PaperError> {
    let mut s = Sources {
        self_part: None,
        collective: None,
        costs: Vec::new(),
        study: Tab::read(&results.join("speed-accuracy").join("study.parquet"))?,
        diffusion: None,
    };
    for c in campaigns {
        let p = load_part(c, results)?;
        let (runs, cpu) = cost(c, results);
        s.costs.push((c.name.clone(), c.n, runs, cpu));
        // A campaign that measures both parts (the default one does) serves both.
        let is_self = p.fs.is_some() || p.msd.is_some();
        let is_collective = p.sqw.is_some() || p.clw.is_some() || p.fqt.is_some();
        if is_self && is_collective {
            s.collective = Some(load_part(c, results)?);
        }
        if is_self {
            s.self_part = Some(p);
        } else if is_collective {
            s.collective = Some(p);
        }
    }
    Ok(s)
}

/// Draw every figure the sources support into `dir`; returns (stem, caption) per figure.
pub fn draw(src: &Sources, dir: &Path) -> Result<Vec<(String, String)>, PaperError> {
    let mut out = Vec::new();
    for f in figure_list(src)? {
        // A PNG for viewing and its SVG twin for publication.
        let path = dir.join(format!("{}.png", f.stem));
        granfluid_plot::render_twins(&f.figure, &path).map_err(|e| PaperError::Plot {
            stem: f.stem.clone(),
            source: e,
        })?;
        out.push((f.stem, f.caption));
    }
    Ok(out)
}

/// Every figure [`draw`] draws from `src`, not yet rendered (tests check their layout).
pub fn figure_list(src: &Sources) -> Result<Vec<figures::Fig>, PaperError> {
    let mut all = figures::all(src)?;
    if let Some(study) = &src.study {
        all.extend(figures::speed_accuracy(study)?);
    }
    // The diffusion study (issue 14) where it belongs, next to Sec. III's D (`make_paper` only).
    if let Some(d) = &src.diffusion {
        all.extend(figures::diffusion::all(d).into_iter().filter(|f| {
            ["diffusion_psi", "diffusion_size", "diffusion_eta"].contains(&f.stem.as_str())
        }));
    }
    Ok(all)
}

/// Figures, tables and report of a paper made of `campaigns`, into `results/name/`.
/// Returns the files written.
/// The diffusion study's campaign files (`diffusion-*.toml`) are looked up in `study_dir`.
pub fn make_paper(
    campaigns: &[Campaign],
    results: &Path,
    name: &str,
    study_dir: &Path,
) -> Result<Vec<PathBuf>, PaperError> {
    let mut src = sources(campaigns, results)?;
    let study = diffusion::load(results, study_dir)?;
    src.diffusion = Some(study).filter(|d| !d.cases.is_empty());
    let root = results.join(name);
    let figs = draw(&src, &root.join("figures"))?;
    let mut files: Vec<PathBuf> = figs
        .iter()
        .flat_map(|(s, _)| ["png", "svg"].map(|x| root.join("figures").join(format!("{s}.{x}"))))
        .collect();
    files.extend(report::write(&src, &figs, &root)?);
    Ok(files)
}
