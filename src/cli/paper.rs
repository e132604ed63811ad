//! `granfluid paper` and `granfluid plot`: figures and report from reduced campaigns.

use super::info;
use anyhow::Context;
use clap::Args;
use granfluid::campaign::Campaign;
use granfluid::paper;
use std::path::PathBuf;

/// Arguments of `granfluid paper`.
#[derive(Debug, Args)]
pub struct PaperArgs {
    /// The campaign files (a self-part and a collective campaign, reduced with `campaign tables`).
    #[arg(required = true)]
    files: Vec<PathBuf>,
    /// Name of the output folder: RESULTS/NAME/{report.md, figures/, tables/}.
    #[arg(long, default_value = "paper")]
    name: String,
    /// Results folder of the campaigns and of the output.
    #[arg(long, default_value = "results")]
    results: PathBuf,
}

/// Arguments of `granfluid diffusion`.
#[derive(Debug, Args)]
pub struct DiffusionArgs {
    /// Results folder: the study is read from and written to RESULTS/diffusion/.
    #[arg(long, default_value = "results")]
    results: PathBuf,
    /// Folder of the study's campaign files (diffusion-*.toml).
    #[arg(long, default_value = "campaigns")]
    campaigns: PathBuf,
}

/// Arguments of `granfluid plot`.
#[derive(Debug, Args)]
pub struct PlotArgs {
    /// Campaign file (reduced with `campaign tables`); figures go to RESULTS/NAME/figures/.
    file: PathBuf,
    /// Results folder.
    #[arg(long, default_value = "results")]
    results: PathBuf,
}

fn load(files: &[PathBuf]) -> anyhow::Result<Vec<Campaign>> {
    files
        .iter()
        .map(|f| Campaign::load(f).with_context(|| format!("reading {}", f.display())))
        .collect()
}

/// `granfluid paper`.
pub fn run_paper(a: &PaperArgs) -> anyhow::Result<()> {
    anyhow::ensure!(
        granfluid::campaign::spec::valid_name(&a.name),
        "--name {:?}: use 1–100 characters from A–Z a–z 0–9 - _ .",
        a.name
    );
    let cs = load(&a.files)?;
    // The diffusion study's campaign files sit next to the paper's (campaigns/).
    let study_dir = a.files[0]
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(std::path::Path::new("."));
    let files = paper::make_paper(&cs, &a.results, &a.name, study_dir)?;
    info!(
        "wrote {} files; report: {}",
        files.len(),
        a.results.join(&a.name).join("report.md").display()
    );
    Ok(())
}

/// `granfluid plot`.
pub fn run_plot(a: &PlotArgs) -> anyhow::Result<()> {
    let cs = load(std::slice::from_ref(&a.file))?;
    let src = paper::sources(&cs, &a.results)?;
    let dir = a.results.join(&cs[0].name).join("figures");
    let figs = paper::draw(&src, &dir)?;
    info!("wrote {} figures into {}", figs.len(), dir.display());
    Ok(())
}

/// `granfluid diffusion`.
pub fn run_diffusion(a: &DiffusionArgs) -> anyhow::Result<()> {
    let files = paper::diffusion::make(&a.results, &a.campaigns)?;
    info!(
        "wrote {} files into {}",
        files.len(),
        a.results.join("diffusion").display()
    );
    Ok(())
}
