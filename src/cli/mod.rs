//! Command-line interface (clap); `main.rs` only calls `main_entry`.

mod campaign;
mod fit;
mod observe;
mod paper;
mod simulate;
mod sound;
mod theory;

use clap::{Parser, Subcommand};

/// granfluid: driven granular hard-sphere fluids by event-driven MD.
#[derive(Debug, Parser)]
#[command(name = "granfluid", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run one simulation (equilibration → relaxation → production) and report its scalars.
    Simulate(Box<simulate::SimulateArgs>),
    /// Derived quantities (D, τ, ω_max, c, D_T, ν_l with errors) of one state point of a campaign.
    Fit(fit::FitArgs),
    /// Sound-speed study on run folders: ω_max(q) and c against the lag window, raw peak and time-domain fit side by side.
    Sound(sound::SoundArgs),
    /// Campaigns: ensembles of runs over (η, ε), resumable, reduced with error bars.
    Campaign(campaign::CampaignArgs),
    /// Measure engine throughput (collisions per second) on a grid of densities.
    Bench(simulate::BenchArgs),
    /// Time the phase sums ρ_q, j_q of the correlators (ns per particle per vector per sample).
    BenchObserve(observe::BenchObserveArgs),
    /// The paper's figures, tables and report from reduced campaigns into results/NAME/.
    Paper(paper::PaperArgs),
    /// The figures a reduced campaign supports, into results/NAME/figures/.
    Plot(paper::PlotArgs),
    /// Figures and tables of the diffusion study (issue 14) into results/diffusion/.
    Diffusion(paper::DiffusionArgs),
    /// Print the kinetic-theory and hydrodynamic predictions for a state point (or the paper's tables).
    Theory(theory::TheoryArgs),
}

/// Parse the command line and run the command.
pub fn main_entry() -> anyhow::Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Simulate(a) => simulate::run(&a),
        Command::Bench(a) => simulate::bench(&a),
        Command::Campaign(a) => campaign::run(&a),
        Command::Fit(a) => fit::run(&a),
        Command::Sound(a) => sound::run(&a),
        Command::Theory(a) => theory::run(&a),
        Command::BenchObserve(a) => observe::bench(&a),
        Command::Paper(a) => paper::run_paper(&a),
        Command::Plot(a) => paper::run_plot(&a),
        Command::Diffusion(a) => paper::run_diffusion(&a),
    }
}
