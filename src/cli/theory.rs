//! `granfluid theory`: every closed-form prediction for one state point, or the paper's tables.
//!
//! Wire it from `main.rs` with a subcommand holding [`TheoryArgs`] and call [`run`]. Units
//! m = a = T0 = 1.
//!
//! - `granfluid theory --eta 0.2 --eps 0.9 [--json]`: χ, p, v_th², ω_E, Γ0, ξ0², γ0, q_c, c1, c2,
//!   the three labelled transport theories, the self-diffusion predictions and the elastic Enskog
//!   references, as text or as one JSON object.
//! - `granfluid theory --table paper [--json]`: the q_c, sound-speed, transport and self-diffusion
//!   tables for the paper's grid η ∈ {0.05, 0.1, 0.2} × ε ∈ {0.8, 0.9}, as Markdown (or a JSON
//!   array of the state points).

use anyhow::{Context, Result, anyhow, bail};
use granfluid::render::{state_point_text, theory_tables};
use granfluid::theory::TheoryError;
use granfluid::theory::state::{StatePoint, paper_grid};

/// Arguments of `granfluid theory`.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct TheoryArgs {
    /// Volume fraction η (0 < η < 0.74).
    #[arg(long, allow_hyphen_values = true, conflicts_with = "table")]
    pub eta: Option<f64>,
    /// Coefficient of normal restitution ε (0 ≤ ε ≤ 1).
    #[arg(long, allow_hyphen_values = true, conflicts_with = "table")]
    pub eps: Option<f64>,
    /// Print JSON instead of text (Markdown for --table).
    #[arg(long)]
    pub json: bool,
    /// Print a set of tables instead of one state point.
    #[arg(long, value_enum)]
    pub table: Option<TableKind>,
}

/// Table sets that `--table` can print.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum TableKind {
    /// q_c, sound speeds, transport coefficients and self-diffusion on the paper's grid.
    Paper,
}

/// A theory input error, named as the option the user typed.
fn option_error(e: TheoryError) -> anyhow::Error {
    match e {
        TheoryError::OutOfRange { name, value, range } => {
            anyhow!("invalid --{name} {value}: allowed range is {range}")
        }
    }
}

/// What `granfluid theory` prints for these arguments (without printing it).
pub fn render(args: &TheoryArgs) -> Result<String> {
    if let Some(TableKind::Paper) = args.table {
        if args.eta.is_some() || args.eps.is_some() {
            bail!("--table cannot be combined with --eta or --eps");
        }
        let points = paper_grid().map_err(option_error)?;
        return if args.json {
            Ok(
                serde_json::to_string_pretty(&points).context("serialising the paper tables")?
                    + "\n",
            )
        } else {
            Ok(theory_tables(&points))
        };
    }
    let (Some(eta), Some(eps)) = (args.eta, args.eps) else {
        bail!("granfluid theory needs both --eta and --eps (or --table paper)");
    };
    let point = StatePoint::new(eta, eps).map_err(option_error)?;
    if args.json {
        Ok(serde_json::to_string_pretty(&point).context("serialising the state point")? + "\n")
    } else {
        Ok(state_point_text(&point))
    }
}

/// Runs `granfluid theory`: prints [`render`]'s output to standard output.
pub fn run(args: &TheoryArgs) -> Result<()> {
    print!("{}", render(args)?);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(eta: Option<f64>, eps: Option<f64>, json: bool, table: bool) -> TheoryArgs {
        TheoryArgs {
            eta,
            eps,
            json,
            table: table.then_some(TableKind::Paper),
        }
    }

    #[test]
    fn state_point_json_has_every_quantity() {
        let out = render(&args(Some(0.2), Some(0.9), true, false)).unwrap();
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        for key in [
            "chi",
            "p",
            "v_th2",
            "omega_e",
            "dissipation_rate",
            "xi0_sq",
            "gamma0",
            "q_c",
            "c1",
            "c2",
            "transport",
            "self_diffusion",
            "enskog_elastic",
        ] {
            assert!(v.get(key).is_some(), "missing {key}");
        }
        assert_eq!(v["transport"].as_array().unwrap().len(), 3);
        assert_eq!(v["transport"][1]["theory"], "Dufty et al.");
        // docs/theory.md §2 example and §3d row (η = 0.2, ε = 0.9).
        assert!((v["c2"].as_f64().unwrap() - 2.8571).abs() < 5e-5);
        assert!((v["transport"][1]["d_t"].as_f64().unwrap() - 2.0099).abs() < 5e-5);
    }

    #[test]
    fn text_and_table_render() {
        let text = render(&args(Some(0.05), Some(0.8), false, false)).unwrap();
        assert!(text.contains("paper Eq. (27)") && text.contains("Garzó"));
        let md = render(&args(None, None, false, true)).unwrap();
        assert!(md.contains("| 0.2 | 0.8 | 1.29 |"));
        assert!(
            md.contains("| 0.05 | 0.8 | 3.1929 | 2.2636 | 4.7052 | 2.8156 | 5.6181 | 2.7831 |")
        );
        let json = render(&args(None, None, true, true)).unwrap();
        let v: serde_json::Value = serde_json::from_str(&json).unwrap();
        assert_eq!(v.as_array().unwrap().len(), 6);
        // Words a reader can follow: equations by name and number, not by LaTeX labels, and
        // docs that are in the repository.
        for out in [&text, &md] {
            for raw in [
                "eq:",
                "Eq. qc",
                "Eq. c1",
                "Eq. c2",
                "S8fit",
                "(theory.md",
                " theory.md",
            ] {
                assert!(!out.contains(raw), "output cites {raw:?}:\n{out}");
            }
        }
        assert!(
            std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("docs/theory.md")
                .exists()
        );
    }

    #[test]
    fn input_errors_name_option_value_and_range() {
        let e = render(&args(Some(0.9), Some(0.8), false, false))
            .unwrap_err()
            .to_string();
        assert_eq!(e, "invalid --eta 0.9: allowed range is 0 < eta < 0.74");
        let e = render(&args(Some(0.1), Some(-0.2), false, false))
            .unwrap_err()
            .to_string();
        assert_eq!(e, "invalid --eps -0.2: allowed range is 0 ≤ eps ≤ 1");
        assert!(render(&args(Some(0.1), None, false, false)).is_err());
        assert!(render(&args(Some(0.1), None, false, true)).is_err());
    }

    #[test]
    fn clap_parses_the_documented_command_lines() {
        use clap::Parser;
        #[derive(Parser)]
        struct Cli {
            #[command(flatten)]
            theory: TheoryArgs,
        }
        let c = Cli::try_parse_from(["theory", "--eta", "0.1", "--eps", "-0.5", "--json"]).unwrap();
        assert_eq!(
            (c.theory.eta, c.theory.eps, c.theory.json),
            (Some(0.1), Some(-0.5), true)
        );
        let c = Cli::try_parse_from(["theory", "--table", "paper"]).unwrap();
        assert_eq!(c.theory.table, Some(TableKind::Paper));
        assert!(Cli::try_parse_from(["theory", "--table", "paper", "--eta", "0.1"]).is_err());
    }
}
