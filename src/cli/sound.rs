//! `granfluid sound`: the sound-speed study of issue 13 on a set of run folders.

use anyhow::{Result, bail};
use clap::Args;
use granfluid::analysis::{CurrentFitOptions, CurrentModel, Estimate};
use granfluid::campaign::sound_study::{sound_study, transport_study};
use std::path::PathBuf;

/// Options of `granfluid sound`.
#[derive(Debug, Args)]
pub struct SoundArgs {
    /// Run folders (each with cl.parquet from `simulate --observe cl`), same shells in all.
    #[arg(required = true)]
    pub runs: Vec<PathBuf>,
    /// Lag windows T [time units]: C_l(q,t) is truncated at t ≤ T before each estimate.
    #[arg(long = "lag-max", value_delimiter = ',', default_values_t = [10.0, 20.0, 40.0])]
    pub lag_max: Vec<f64>,
    /// Mode content of the time-domain fit.
    #[arg(long, value_enum, default_value_t = CurrentModel::SoundHeat)]
    pub model: CurrentModel,
    /// Smallest lag fitted [time units].
    #[arg(long = "t-min", default_value_t = 0.0)]
    pub t_min: f64,
    /// Largest q of the q → 0 limit c + b q².
    #[arg(long = "q-max", default_value_t = 1.0)]
    pub q_max: f64,
    /// Volume fraction of the runs: with --eps, also fit (D_T, ν_l) to F(q,t) (fqt.parquet) by
    /// the spectrum and in the time domain.
    #[arg(long, requires = "eps")]
    pub eta: Option<f64>,
    /// Restitution of the runs (with --eta).
    #[arg(long, requires = "eta")]
    pub eps: Option<f64>,
}

fn fmt(e: &Result<Estimate, String>, scale: f64) -> String {
    match e {
        Ok(e) => format!("{:.4} ± {:.4}", e.value / scale, e.sigma_jackknife / scale),
        Err(m) => format!("— ({})", m.chars().take(40).collect::<String>()),
    }
}

/// Run the study and print Markdown tables.
pub fn run(a: &SoundArgs) -> Result<()> {
    let model = a.model;
    if a.runs.len() < 2 {
        bail!(
            "invalid number of run folders = {}: need at least 2 for error bars",
            a.runs.len()
        );
    }
    let paths: Vec<PathBuf> = a.runs.iter().map(|d| d.join("cl.parquet")).collect();
    let opts = CurrentFitOptions {
        model,
        t_min: a.t_min,
        ..Default::default()
    };
    let (shells, limits) = sound_study(&paths, &a.lag_max, &opts, a.q_max)?;
    println!("| T | q | raw ω_max/q | fit ω_max/q | fit ω_s/q | χ²/dof |");
    println!("|---|---|---|---|---|---|");
    for r in &shells {
        println!(
            "| {} | {:.4} | {} | {} | {} | {:.2} |",
            r.lag_max,
            r.q,
            fmt(&r.raw, r.q),
            fmt(&r.fit_peak, r.q),
            fmt(&r.fit_pole, r.q),
            r.chi2_per_dof
        );
    }
    println!();
    println!("| T | q range | raw c (ω_max = c q) | lim ω_s/q (fit) | lim ω_max/q (fit) |");
    println!("|---|---|---|---|---|");
    for l in &limits {
        println!(
            "| {} | {:.3}–{:.3} | {} | {} | {} |",
            l.lag_max,
            l.q_range.0,
            l.q_range.1,
            fmt(&l.c_raw, 1.0),
            fmt(&l.c_pole, 1.0),
            fmt(&l.c_peak, 1.0)
        );
    }
    if let (Some(eta), Some(eps)) = (a.eta, a.eps) {
        let paths: Vec<PathBuf> = a.runs.iter().map(|d| d.join("fqt.parquet")).collect();
        let rows = transport_study(&paths, &a.lag_max, (eta, eps), a.q_max)?;
        println!();
        println!("| T | q | D_T (S(q,ω)) | ν_l (S(q,ω)) | D_T (F(q,t)) | ν_l (F(q,t)) |");
        println!("|---|---|---|---|---|---|");
        let pair = |r: &Result<(Estimate, Estimate), String>| match r {
            Ok((a, b)) => (fmt(&Ok(*a), 1.0), fmt(&Ok(*b), 1.0)),
            Err(m) => (fmt(&Err(m.clone()), 1.0), String::new()),
        };
        for r in &rows {
            let (s1, s2) = pair(&r.spectrum);
            let (t1, t2) = pair(&r.time);
            println!("| {} | {:.4} | {s1} | {s2} | {t1} | {t2} |", r.lag_max, r.q);
        }
    }
    Ok(())
}
