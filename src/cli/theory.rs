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
use granfluid::theory::basics::{
    a2_hcs, chi, dchi_deta, dissipation_rate, gamma0, n_dlnchi_dn, number_density, omega_e,
    pressure, temperature_relaxation_rate, v_th2, xi0_sq,
};
use granfluid::theory::diffusion::{
    ENSKOG_DRIVEN_NOTE, GARZO_D_NOTE, d_enskog_driven, d_enskog_elastic, d_garzo,
};
use granfluid::theory::enskog::{EnskogElastic, enskog_elastic};
use granfluid::theory::sound::{c1, c2, sound_damping};
use granfluid::theory::transport::TransportTheory;
use granfluid::theory::{TheoryError, q_c, validate_state};
use serde::Serialize;
use std::fmt::Write as _;

/// The paper's grid of volume fractions.
pub const PAPER_ETAS: [f64; 3] = [0.05, 0.1, 0.2];
/// The paper's grid of restitution coefficients.
pub const PAPER_EPSS: [f64; 2] = [0.8, 0.9];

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

/// One labelled transport theory at a state point, with the sound damping γ it implies.
#[derive(Debug, Clone, Serialize)]
pub struct TransportRow {
    /// Name as in the paper ("Brilliantov et al.", …).
    pub theory: &'static str,
    /// Shear viscosity η_s.
    pub eta_s: f64,
    /// Heat conductivity κ.
    pub kappa: f64,
    /// Bulk viscosity ζ_b.
    pub zeta_b: f64,
    /// Thermal diffusivity D_T.
    pub d_t: f64,
    /// Longitudinal viscosity ν_l.
    pub nu_l: f64,
    /// Sound damping γ of ω_s = ±c1 q − iγq² with this ν_l (null at ε = 1, where it diverges).
    pub sound_damping: Option<f64>,
}

/// Self-diffusion predictions (theory.md §4) with their caveats.
#[derive(Debug, Clone, Serialize)]
pub struct DiffusionRow {
    /// Elastic Enskog D_E.
    pub enskog_elastic: f64,
    /// Driven Enskog D_E·2/(1+ε).
    pub enskog_driven: f64,
    /// Garzó (reconstructed form).
    pub garzo: f64,
    /// Caveats on the cited forms.
    pub notes: [&'static str; 2],
}

/// Every closed-form quantity at one state point (m = a = T0 = 1).
#[derive(Debug, Clone, Serialize)]
pub struct StatePoint {
    /// Volume fraction η.
    pub eta: f64,
    /// Restitution coefficient ε.
    pub eps: f64,
    /// Temperature T0.
    pub t0: f64,
    /// Number density n.
    pub n: f64,
    /// Carnahan–Starling χ.
    pub chi: f64,
    /// dχ/dη.
    pub dchi_deta: f64,
    /// (n/χ)∂χ/∂n.
    pub n_dlnchi_dn: f64,
    /// Pressure p = nT[1 + 2(1+ε)ηχ].
    pub p: f64,
    /// v_th² = (1/m)(∂p/∂n)_T.
    pub v_th2: f64,
    /// Enskog collision frequency ω_E.
    pub omega_e: f64,
    /// Dissipation rate Γ0.
    pub dissipation_rate: f64,
    /// Temperature relaxation rate 3Γ0/(2T0).
    pub temperature_relaxation_rate: f64,
    /// Driving strength ξ0².
    pub xi0_sq: f64,
    /// γ0 = (1−ε²)/(2d).
    pub gamma0: f64,
    /// Sonine a2 of the homogeneous cooling state (used by Garzó).
    pub a2_hcs: f64,
    /// Crossover wave number q_c (Eq. eq:qc).
    pub q_c: f64,
    /// Sound speed of Eq. (c1).
    pub c1: f64,
    /// Sound speed of Eq. (c2).
    pub c2: f64,
    /// The three labelled transport theories.
    pub transport: Vec<TransportRow>,
    /// Self-diffusion predictions.
    pub self_diffusion: DiffusionRow,
    /// Elastic Enskog references (ε = 1) at this η.
    pub enskog_elastic: EnskogElastic,
}

impl StatePoint {
    /// Evaluates everything at (η, ε) with T0 = 1, after validating the input.
    pub fn new(eta: f64, eps: f64) -> Result<Self> {
        let t0 = 1.0;
        validate_state(eta, eps, t0).map_err(|e| match e {
            TheoryError::OutOfRange { name, value, range } => {
                anyhow!("invalid --{name} {value}: allowed range is {range}")
            }
        })?;
        let transport = TransportTheory::ALL
            .into_iter()
            .map(|theory| {
                let t = theory.coefficients(eta, eps, t0);
                TransportRow {
                    theory: theory.name(),
                    eta_s: t.eta_s,
                    kappa: t.kappa,
                    zeta_b: t.zeta_b,
                    d_t: t.d_t,
                    nu_l: t.nu_l,
                    sound_damping: (eps < 1.0).then(|| sound_damping(eta, eps, t0, t.nu_l)),
                }
            })
            .collect();
        Ok(StatePoint {
            eta,
            eps,
            t0,
            n: number_density(eta),
            chi: chi(eta),
            dchi_deta: dchi_deta(eta),
            n_dlnchi_dn: n_dlnchi_dn(eta),
            p: pressure(eta, eps, t0),
            v_th2: v_th2(eta, eps, t0),
            omega_e: omega_e(eta, t0),
            dissipation_rate: dissipation_rate(eta, eps, t0),
            temperature_relaxation_rate: temperature_relaxation_rate(eta, eps, t0),
            xi0_sq: xi0_sq(eta, eps, t0),
            gamma0: gamma0(eps),
            a2_hcs: a2_hcs(eps),
            q_c: q_c(eta, eps),
            c1: c1(eta, eps, t0),
            c2: c2(eta, eps, t0),
            transport,
            self_diffusion: DiffusionRow {
                enskog_elastic: d_enskog_elastic(eta, t0),
                enskog_driven: d_enskog_driven(eta, eps, t0),
                garzo: d_garzo(eta, eps, t0),
                notes: [ENSKOG_DRIVEN_NOTE, GARZO_D_NOTE],
            },
            enskog_elastic: enskog_elastic(eta, t0),
        })
    }

    /// Readable multi-line text.
    pub fn to_text(&self) -> String {
        let mut s = String::new();
        let mut line = |name: &str, value: f64| {
            let _ = writeln!(s, "  {name:<34} {value:.6}");
        };
        line("n", self.n);
        line("chi", self.chi);
        line("dchi/deta", self.dchi_deta);
        line("(n/chi) dchi/dn", self.n_dlnchi_dn);
        line("p", self.p);
        line("v_th^2", self.v_th2);
        line("omega_E", self.omega_e);
        line("Gamma0", self.dissipation_rate);
        line("3 Gamma0/(2 T0)", self.temperature_relaxation_rate);
        line("xi0^2", self.xi0_sq);
        line("gamma0", self.gamma0);
        line("a2 (HCS)", self.a2_hcs);
        line("q_c a (Eq. eq:qc)", self.q_c);
        line("c1 (Eq. c1)", self.c1);
        line("c2 (Eq. c2)", self.c2);
        let mut out = format!(
            "granfluid theory: eta = {}, eps = {}, T0 = {} (m = a = 1)\n\nbasics\n{s}",
            self.eta, self.eps, self.t0
        );
        out.push_str("\ntransport coefficients\n");
        let _ = writeln!(
            out,
            "  {:<20} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10}",
            "theory", "eta_s", "kappa", "zeta_b", "D_T", "nu_l", "gamma"
        );
        for t in &self.transport {
            let gamma = t
                .sound_damping
                .map_or_else(|| "-".to_string(), |g| format!("{g:.6}"));
            let _ = writeln!(
                out,
                "  {:<20} {:>10.6} {:>10.6} {:>10.6} {:>10.6} {:>10.6} {:>10}",
                t.theory, t.eta_s, t.kappa, t.zeta_b, t.d_t, t.nu_l, gamma
            );
        }
        let d = &self.self_diffusion;
        out.push_str("\nself-diffusion D\n");
        let _ = writeln!(out, "  {:<34} {:.6}", "Enskog, elastic", d.enskog_elastic);
        let _ = writeln!(out, "  {:<34} {:.6}", "Enskog, driven", d.enskog_driven);
        let _ = writeln!(out, "  {:<34} {:.6}", "Garzó", d.garzo);
        for note in d.notes {
            let _ = writeln!(out, "  note: {note}");
        }
        let e = &self.enskog_elastic;
        out.push_str("\nelastic Enskog references (eps = 1)\n");
        let _ = writeln!(out, "  {:<34} {:.6}", "eta_s", e.eta_s);
        let _ = writeln!(out, "  {:<34} {:.6}", "zeta_bulk", e.zeta_bulk);
        let _ = writeln!(out, "  {:<34} {:.6}", "lambda", e.lambda);
        out
    }
}

/// The paper's grid, η-major (η = 0.05, 0.1, 0.2; ε = 0.8, 0.9).
fn paper_grid() -> Result<Vec<StatePoint>> {
    let mut points = Vec::new();
    for eta in PAPER_ETAS {
        for eps in PAPER_EPSS {
            points.push(StatePoint::new(eta, eps)?);
        }
    }
    Ok(points)
}

/// The q_c, sound-speed, transport and self-diffusion tables of the paper's grid as Markdown.
pub fn paper_tables_markdown(points: &[StatePoint]) -> String {
    let mut s = String::new();
    s.push_str("### Crossover wave number (Eq. eq:qc; paper Table qcvalues)\n\n");
    s.push_str("| η | ε | q_c a |\n|---|---|---|\n");
    for p in points {
        let _ = writeln!(s, "| {} | {} | {:.2} |", p.eta, p.eps, p.q_c);
    }
    s.push_str("\n### Speed of sound (Eqs. c1, c2; paper Table cvalues, theory columns)\n\n");
    s.push_str("| ε | η | c (Eq. c1) | c (Eq. c2) |\n|---|---|---|---|\n");
    for eps in PAPER_EPSS {
        for p in points.iter().filter(|p| p.eps == eps) {
            let _ = writeln!(s, "| {} | {} | {:.4} | {:.4} |", p.eps, p.eta, p.c1, p.c2);
        }
    }
    s.push_str("\n### Transport coefficients (paper Table DTnultable, theory rows)\n\n");
    s.push_str("| η | ε |");
    for theory in TransportTheory::ALL {
        let _ = write!(s, " D_T {0} | ν_l {0} |", theory.short());
    }
    s.push_str("\n|---|---|---|---|---|---|---|---|\n");
    for p in points {
        let _ = write!(s, "| {} | {} |", p.eta, p.eps);
        for t in &p.transport {
            let _ = write!(s, " {:.4} | {:.4} |", t.d_t, t.nu_l);
        }
        s.push('\n');
    }
    s.push_str("\nB = Brilliantov et al., D = Dufty et al., G = Garzó et al. (theory.md §3).\n");
    s.push_str("\n### Self-diffusion (paper Fig. Dofeta; the paper prints no numbers)\n\n");
    s.push_str("| η | ε | D_E elastic | D Enskog driven | D Garzó |\n|---|---|---|---|---|\n");
    for p in points {
        let d = &p.self_diffusion;
        let _ = writeln!(
            s,
            "| {} | {} | {:.4} | {:.4} | {:.4} |",
            p.eta, p.eps, d.enskog_elastic, d.enskog_driven, d.garzo
        );
    }
    s.push('\n');
    for note in [ENSKOG_DRIVEN_NOTE, GARZO_D_NOTE] {
        let _ = writeln!(s, "- {note}");
    }
    s
}

/// What `granfluid theory` prints for these arguments (without printing it).
pub fn render(args: &TheoryArgs) -> Result<String> {
    if let Some(TableKind::Paper) = args.table {
        if args.eta.is_some() || args.eps.is_some() {
            bail!("--table cannot be combined with --eta or --eps");
        }
        let points = paper_grid()?;
        return if args.json {
            Ok(
                serde_json::to_string_pretty(&points).context("serialising the paper tables")?
                    + "\n",
            )
        } else {
            Ok(paper_tables_markdown(&points))
        };
    }
    let (Some(eta), Some(eps)) = (args.eta, args.eps) else {
        bail!("granfluid theory needs both --eta and --eps (or --table paper)");
    };
    let point = StatePoint::new(eta, eps)?;
    if args.json {
        Ok(serde_json::to_string_pretty(&point).context("serialising the state point")? + "\n")
    } else {
        Ok(point.to_text())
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
        // theory.md §2 example and §3d row (η = 0.2, ε = 0.9).
        assert!((v["c2"].as_f64().unwrap() - 2.8571).abs() < 5e-5);
        assert!((v["transport"][1]["d_t"].as_f64().unwrap() - 2.0099).abs() < 5e-5);
    }

    #[test]
    fn text_and_table_render() {
        let text = render(&args(Some(0.05), Some(0.8), false, false)).unwrap();
        assert!(text.contains("c1 (Eq. c1)") && text.contains("Garzó"));
        let md = render(&args(None, None, false, true)).unwrap();
        assert!(md.contains("| 0.2 | 0.8 | 1.29 |"));
        assert!(
            md.contains("| 0.05 | 0.8 | 3.1929 | 2.2636 | 4.7052 | 2.8156 | 5.6181 | 2.7831 |")
        );
        let json = render(&args(None, None, true, true)).unwrap();
        let v: serde_json::Value = serde_json::from_str(&json).unwrap();
        assert_eq!(v.as_array().unwrap().len(), 6);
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
        assert_eq!(e, "invalid --eps -0.2: allowed range is 0 <= eps <= 1");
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
