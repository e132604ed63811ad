//! Command-line interface (clap); `main.rs` only calls `main_entry`.

mod campaign;
mod describe;
mod fit;
mod observe;
mod paper;
mod signals;
mod simulate;
mod sound;
mod theory;

use clap::{ArgAction, CommandFactory, FromArgMatches, Parser, Subcommand};
use std::sync::atomic::{AtomicI8, Ordering};

pub use signals::EXIT_INTERRUPTED;

/// The machines issue 12's reference figures were measured on, as `bench` and `bench-observe`
/// name them beside their goals.
const MACHINE_XEON: &str = "2-vCPU Intel Xeon, AVX-512, 2.6 GHz";
/// See [`MACHINE_XEON`].
const MACHINE_EPYC_ZEN2: &str = "2-vCPU AMD EPYC, Zen 2 class, AVX2";

/// How much a command prints besides its results and errors: −1 with `-q`, 0 by default, the
/// count of `-v` above that. Set once from the command line.
static VERBOSITY: AtomicI8 = AtomicI8::new(0);

/// `-q`: no progress bars, notes or lists of written files.
pub(crate) fn quiet() -> bool {
    VERBOSITY.load(Ordering::Relaxed) < 0
}

/// `-v`: details (per-run lines of campaigns, resolved parameters, timings).
pub(crate) fn verbose() -> bool {
    VERBOSITY.load(Ordering::Relaxed) > 0
}

/// Informational output on stdout (written files, counts), left out with `-q`.
macro_rules! info {
    ($($t:tt)*) => { if !$crate::cli::quiet() { println!($($t)*) } };
}

/// Notes on stderr, left out with `-q` (warnings and errors are always printed).
macro_rules! note {
    ($($t:tt)*) => { if !$crate::cli::quiet() { eprintln!($($t)*) } };
}

/// Details on stderr, printed only with `-v`.
macro_rules! detail {
    ($($t:tt)*) => { if $crate::cli::verbose() { eprintln!($($t)*) } };
}
pub(crate) use {detail, info, note};

/// granfluid: driven granular hard-sphere fluids by event-driven MD.
#[derive(Debug, Parser)]
#[command(name = "granfluid", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
    /// Print only results, warnings and errors: no progress bars, notes or lists of written
    /// files.
    #[arg(short, long, global = true, conflicts_with = "verbose")]
    quiet: bool,
    /// Print details too: per-run lines of a campaign, resolved parameters and timings.
    #[arg(short, long, global = true, action = ArgAction::Count)]
    verbose: u8,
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
    /// What a Parquet file of granfluid holds: provenance, and unit and definition of each column.
    Describe(describe::DescribeArgs),
    /// Print the kinetic-theory and hydrodynamic predictions for a state point (or the paper's tables).
    Theory(theory::TheoryArgs),
}

/// The command line of every subcommand, with negative numbers read as values: `--eta -0.1`
/// reaches the range check (`invalid eta = -0.1: allowed range is …`) instead of being taken
/// for an option `-0`.
pub fn command() -> clap::Command {
    fn negative_numbers(cmd: clap::Command) -> clap::Command {
        cmd.mut_args(|a| {
            if a.get_action().takes_values() {
                a.allow_negative_numbers(true)
            } else {
                a
            }
        })
        .mut_subcommands(negative_numbers)
    }
    negative_numbers(Cli::command())
}

/// Parse `args` (the program name first) as [`command`] does.
#[cfg(test)]
pub fn parse_from<I, T>(args: I) -> Result<Cli, clap::Error>
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    Cli::from_arg_matches(&command().try_get_matches_from(args)?)
}

/// Parse the command line and run the command.
pub fn main_entry() -> anyhow::Result<()> {
    // A closed pipe (`granfluid … | head`) ends the process quietly, as for any Unix tool,
    // instead of a panic on the next print.
    #[cfg(unix)]
    // SAFETY: resetting a signal's disposition to its default before any thread is started.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let matches = command().get_matches();
    let cli = Cli::from_arg_matches(&matches).unwrap_or_else(|e| e.exit());
    let level = if cli.quiet {
        -1
    } else {
        cli.verbose.min(i8::MAX as u8) as i8
    };
    VERBOSITY.store(level, Ordering::Relaxed);
    // `simulate` and `campaign run` install the cooperative handler themselves.
    let cooperative = matches!(&cli.command, Command::Simulate(_))
        || matches!(&cli.command, Command::Campaign(c) if c.stops_cleanly());
    if cooperative {
        signals::cooperative();
    } else {
        signals::immediate();
    }
    match cli.command {
        Command::Simulate(a) => simulate::run(&a),
        Command::Bench(a) => simulate::bench(&a),
        Command::Campaign(a) => campaign::run(&a),
        Command::Fit(a) => fit::run(&a),
        Command::Sound(a) => sound::run(&a),
        Command::Theory(a) => theory::run(&a),
        Command::Describe(a) => describe::run(&a),
        Command::BenchObserve(a) => observe::bench(&a),
        Command::Paper(a) => paper::run_paper(&a),
        Command::Plot(a) => paper::run_plot(&a),
        Command::Diffusion(a) => paper::run_diffusion(&a),
    }
}

/// The process exit code for an error: [`EXIT_INTERRUPTED`] when a signal stopped the command,
/// 1 otherwise.
pub fn exit_code(e: &anyhow::Error) -> i32 {
    use granfluid::campaign::CampaignError;
    use granfluid::sim::SimError;
    // The chain reaches a run's SimError through CampaignError::Sim, its source.
    let interrupted = e.chain().any(|c| {
        matches!(
            c.downcast_ref::<SimError>(),
            Some(SimError::Interrupted | SimError::Checkpointed)
        ) || matches!(
            c.downcast_ref::<CampaignError>(),
            Some(CampaignError::Interrupted { .. })
        )
    });
    if interrupted { EXIT_INTERRUPTED } else { 1 }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every option of every subcommand that takes a value accepts a negative number, so that
    /// the value reaches its range check.
    #[test]
    fn every_value_option_accepts_negative_numbers() {
        fn walk(cmd: &clap::Command, path: &str, missing: &mut Vec<String>) {
            for a in cmd.get_arguments() {
                if a.get_action().takes_values() && !a.is_allow_negative_numbers_set() {
                    missing.push(format!("{path} --{}", a.get_id()));
                }
            }
            for s in cmd.get_subcommands() {
                walk(s, &format!("{path} {}", s.get_name()), missing);
            }
        }
        let mut missing = Vec::new();
        walk(&command(), "granfluid", &mut missing);
        assert!(
            missing.is_empty(),
            "options without negative numbers: {missing:?}"
        );
        let cli = parse_from([
            "granfluid",
            "simulate",
            "--n",
            "100",
            "--eta",
            "-0.1",
            "--eps",
            "-2",
        ])
        .unwrap();
        match cli.command {
            Command::Simulate(a) => assert_eq!((a.eta, a.eps), (-0.1, -2.0)),
            other => panic!("parsed as {other:?}"),
        }
    }
}
