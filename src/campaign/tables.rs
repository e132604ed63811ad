//! Scalar tables per (η, ε): `tables/scalars.parquet` and its Markdown rendering
//! `tables/scalars.md`, from the reduced `ensemble/scalars.parquet`, next to the closed-form
//! references (the paper's equation of state for Z, Enskog ω_E at the measured T).

use super::error::{CampaignError, io_err};
use super::spec::Campaign;
use super::store::Store;
use crate::render::{self, ScalarsRow};
use granfluid_io::Table;
use std::path::{Path, PathBuf};

fn lookup(t: &Table, eta: f64, eps: f64, q: &str) -> Option<(f64, f64, u64)> {
    let (ce, cp) = (t.f64_column("eta")?, t.f64_column("eps")?);
    let names = t.str_column("quantity")?;
    let n = t.u64_column("n_runs")?;
    let (m, s) = (t.f64_column("mean")?, t.f64_column("sem")?);
    (0..t.rows())
        .find(|&r| ce[r] == eta && cp[r] == eps && names[r] == q)
        .map(|r| (m[r], s[r], n[r]))
}

/// Write the scalar tables; returns the files written.
pub fn write_tables(c: &Campaign, results: &Path) -> Result<Vec<PathBuf>, CampaignError> {
    let store = Store::new(results, c);
    let (ens, _) = granfluid_io::read_parquet(&store.ensemble_dir().join("scalars.parquet"))?;
    let dir = store.tables_dir();
    std::fs::create_dir_all(&dir).map_err(io_err(&dir))?;
    let cols = [
        "temperature",
        "z_pressure",
        "collision_rate",
        "a2",
        "xi0_sq",
    ];
    let mut t_eta = Vec::new();
    let mut t_eps = Vec::new();
    let mut t_n = Vec::new();
    let mut vals: Vec<(Vec<f64>, Vec<f64>)> = vec![(Vec::new(), Vec::new()); cols.len()];
    let (mut z_eos, mut w_e) = (Vec::new(), Vec::new());
    let mut md_rows = Vec::new();
    for &eta in &c.eta {
        for &eps in &c.eps {
            let Some((_, _, n)) = lookup(&ens, eta, eps, "temperature") else {
                continue;
            };
            t_eta.push(eta);
            t_eps.push(eps);
            t_n.push(n);
            let mut scalars = [(f64::NAN, f64::NAN); 5];
            for (k, q) in cols.iter().enumerate() {
                let (m, s, _) = lookup(&ens, eta, eps, q).unwrap_or((f64::NAN, f64::NAN, 0));
                vals[k].0.push(m);
                vals[k].1.push(s);
                scalars[k] = (m, s);
            }
            let (z, w) = render::scalar_references(eta, eps, scalars[0].0);
            z_eos.push(z);
            w_e.push(w);
            md_rows.push(ScalarsRow {
                eta,
                eps,
                n_runs: n,
                scalars,
            });
        }
    }
    let md = render::scalars_md(&c.name, c.n, c.phases.t_run, &md_rows);
    let mut tab = Table::new()
        .f64("eta", t_eta)
        .f64("eps", t_eps)
        .u64("n_runs", t_n);
    for (k, q) in cols.iter().enumerate() {
        tab = tab
            .f64(q, vals[k].0.clone())
            .f64(&format!("{q}_sem"), vals[k].1.clone());
    }
    tab = tab.f64("z_eos", z_eos).f64("omega_e", w_e);
    let p1 = dir.join("scalars.parquet");
    crate::provenance::write_table(&p1, "scalars", &tab, &c.provenance())?;
    let p2 = dir.join("scalars.md");
    granfluid_io::write_atomic(&p2, md.as_bytes())?;
    Ok(vec![p1, p2])
}
