//! `granfluid fit`: the derived quantities of one state point of a campaign, for exploration.

use anyhow::{Result, bail};
use clap::Args;
use granfluid::campaign::Campaign;
use granfluid::campaign::derived::derive_point;
use std::path::PathBuf;

/// Options of `granfluid fit`.
#[derive(Debug, Args)]
pub struct FitArgs {
    /// Campaign file (TOML); its runs must have been run with an `[observe]` table.
    pub file: PathBuf,
    /// Volume fraction of the state point (one of the campaign's).
    #[arg(long)]
    pub eta: f64,
    /// Restitution of the state point (one of the campaign's).
    #[arg(long)]
    pub eps: f64,
    /// Results folder.
    #[arg(long, default_value = "results")]
    pub results: PathBuf,
    /// Only this quantity: D, D_GK, tau, omega_max, c, omega_max_fit, c_q, c_fit, c_peak_fit, D_T, nu_l,
    /// D_T_time, nu_l_time, C_T0 or nu_T.
    #[arg(long)]
    pub quantity: Option<String>,
    /// Print JSON lines instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// Fit and print.
pub fn run(a: &FitArgs) -> Result<()> {
    let c = Campaign::load(&a.file)?;
    if !c.eta.contains(&a.eta) || !c.eps.contains(&a.eps) {
        bail!(
            "invalid state point eta = {}, eps = {}: the campaign has eta in {:?} and eps in {:?}",
            a.eta,
            a.eps,
            c.eta,
            c.eps
        );
    }
    let known = granfluid::campaign::derived::QUANTITIES;
    if let Some(q) = &a.quantity
        && !known.contains(&q.as_str())
    {
        bail!(
            "invalid --quantity = {q}: allowed values are {}",
            known.join(", ")
        );
    }
    let rows = derive_point(&c, &a.results, a.eta, a.eps)?;
    if rows.is_empty() {
        bail!(
            "no derived quantities: fewer than 2 complete runs at eta = {}, eps = {} in {}",
            a.eta,
            a.eps,
            a.results.display()
        );
    }
    if !a.json {
        println!(
            "| quantity | q bin | q | value | jackknife error | covariance error | runs | note |"
        );
        println!("|---|---|---|---|---|---|---|---|");
    }
    for r in rows
        .iter()
        .filter(|r| a.quantity.as_ref().is_none_or(|q| *q == r.quantity))
    {
        if a.json {
            println!(
                "{}",
                serde_json::json!({"eta": r.eta, "eps": r.eps, "quantity": r.quantity, "q_target": r.q_target, "q": r.q,
                    "value": r.est.value, "sigma_jackknife": r.est.sigma_jackknife, "sigma_cov": r.est.sigma_cov,
                    "n_runs": r.n_runs, "note": r.note})
            );
        } else {
            use granfluid::render::num;
            println!(
                "| {} | {} | {} | {} | {} | {} | {} | {} |",
                r.quantity,
                if r.q_target.is_finite() {
                    r.q_target.to_string()
                } else {
                    "–".into()
                },
                num(r.q, 4),
                num(r.est.value, 5),
                num(r.est.sigma_jackknife, 5),
                num(r.est.sigma_cov, 5),
                r.n_runs,
                r.note
            );
        }
    }
    Ok(())
}
