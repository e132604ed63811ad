//! Ensemble reduction: mean, standard error of the mean and number of runs for every scalar
//! and every row of every per-run table, per (η, ε).
//!
//! Runs are independent by construction, so SEM = s/√n_runs with the sample standard deviation
//! s (n − 1 in the denominator); SEM is NaN for a single run. Runs are combined in run-index
//! order, so the result is bit-identical whatever the number of workers or interruptions.
//!
//! Per-run tables other than `summary` are reduced by their observable's schema: the value
//! columns ([`Observable::value_columns`]) are averaged; every other column is a key that must
//! agree row by row across runs (except the run identity `seed`, `run`, which is dropped). Each
//! value column `v` becomes `v_mean`, `v_sem`.

use super::error::CampaignError;
use super::plan::{Task, tasks};
use super::runner::{SCALARS, scalar};
use super::spec::Campaign;
use super::store::{RunRecord, Store};
use granfluid_io::{ColumnData, Table};

use crate::analysis::mean_sem;
use crate::observe::Observable;

/// Complete runs of one state point, in run order: every complete run of a point without
/// targets; at a point with accuracy targets the runs that count, those of its batches
/// evaluated so far ([`super::target::progress`]), whatever else is on disk.
pub fn complete_runs(
    store: &Store,
    c: &Campaign,
    eta: f64,
    eps: f64,
) -> Result<Vec<(Task, RunRecord)>, CampaignError> {
    let counted = super::target::progress(c, store, eta, eps)?.map(|p| p.counted());
    Ok(tasks(c)
        .into_iter()
        .filter(|t| t.eta == eta && t.eps == eps && counted.is_none_or(|n| t.run < n))
        .filter_map(|t| store.complete_record(&t).map(|r| (t, r)))
        .collect())
}

/// What `reduce` wrote.
#[derive(Debug, Clone, Default)]
pub struct ReduceReport {
    /// (η, ε, runs reduced) per state point.
    pub points: Vec<(f64, f64, usize)>,
    /// Files written.
    pub files: Vec<std::path::PathBuf>,
}

/// Reduce every state point of the campaign into `ensemble/`.
pub fn reduce(c: &Campaign, results: &std::path::Path) -> Result<ReduceReport, CampaignError> {
    let store = Store::new(results, c);
    store.migrate_layout()?;
    let dir = store.ensemble_dir();
    let mut report = ReduceReport::default();
    // Scalars.
    let (mut e_eta, mut e_eps, mut e_q, mut e_mean, mut e_sem, mut e_n) = (
        Vec::new(),
        Vec::new(),
        Vec::new(),
        Vec::new(),
        Vec::new(),
        Vec::new(),
    );
    // Other tables: stem → rows accumulated over state points.
    let mut others: Vec<(String, Table)> = Vec::new();
    for &eta in &c.eta {
        for &eps in &c.eps {
            let runs = complete_runs(&store, c, eta, eps)?;
            report.points.push((eta, eps, runs.len()));
            if runs.is_empty() {
                continue;
            }
            for name in SCALARS {
                let x: Vec<f64> = runs.iter().map(|(_, r)| scalar(&r.summary, name)).collect();
                let (m, s) = mean_sem(&x);
                e_eta.push(eta);
                e_eps.push(eps);
                e_q.push(name.to_string());
                e_mean.push(m);
                e_sem.push(s);
                e_n.push(runs.len() as u64);
            }
            let stems: Vec<String> = runs[0]
                .1
                .files
                .iter()
                .map(|f| f.name.trim_end_matches(".parquet").to_string())
                .filter(|s| s != "summary")
                // A table that not every run has (runs of an older version, without
                // `timeseries`) is left out rather than averaged over some runs.
                .filter(|s| {
                    runs.iter()
                        .all(|(_, r)| r.files.iter().any(|f| f.name == format!("{s}.parquet")))
                })
                .collect();
            for stem in stems {
                let t = reduce_table(&store, &runs, &stem, eta, eps)?;
                match others.iter_mut().find(|(s, _)| *s == stem) {
                    Some((_, acc)) => append(acc, t)?,
                    None => others.push((stem, t)),
                }
            }
        }
    }
    if e_n.is_empty() {
        // Nothing finished: refuse rather than write empty ensemble files.
        return Err(CampaignError::NoCompleteRuns {
            path: store.root.clone(),
        });
    }
    std::fs::create_dir_all(&dir).map_err(super::error::io_err(&dir))?;
    let units = e_q
        .iter()
        .map(|q| crate::provenance::quantity_unit(q).to_string())
        .collect();
    let scalars = Table::new()
        .f64("eta", e_eta)
        .f64("eps", e_eps)
        .str("quantity", e_q)
        .str("unit", units)
        .f64("mean", e_mean)
        .f64("sem", e_sem)
        .u64("n_runs", e_n);
    let mut meta = c.provenance();
    meta.push((
        "granfluid.reduction".to_string(),
        "mean and SEM = s/sqrt(n_runs) over independent runs".to_string(),
    ));
    let path = dir.join("scalars.parquet");
    crate::provenance::write_table(&path, "scalars", &scalars, &meta)?;
    report.files.push(path);
    for (stem, t) in others {
        let path = dir.join(format!("{stem}.parquet"));
        crate::provenance::write_table(&path, &stem, &t, &meta)?;
        report.files.push(path);
    }
    Ok(report)
}

fn append(acc: &mut Table, t: Table) -> Result<(), CampaignError> {
    for (a, b) in acc.columns.iter_mut().zip(t.columns) {
        match (&mut a.data, b.data) {
            (ColumnData::F64(x), ColumnData::F64(y)) => x.extend(y),
            (ColumnData::I64(x), ColumnData::I64(y)) => x.extend(y),
            (ColumnData::U64(x), ColumnData::U64(y)) => x.extend(y),
            (ColumnData::Str(x), ColumnData::Str(y)) => x.extend(y),
            _ => {
                return Err(CampaignError::Table(granfluid_io::IoError::Shape(format!(
                    "column {} changes type",
                    a.name
                ))));
            }
        }
    }
    Ok(())
}

fn reduce_table(
    store: &Store,
    runs: &[(Task, RunRecord)],
    stem: &str,
    eta: f64,
    eps: f64,
) -> Result<Table, CampaignError> {
    let shape_err =
        |msg: String| CampaignError::Table(granfluid_io::IoError::Shape(format!("{stem}: {msg}")));
    let value_cols: &[&str] = if stem == crate::schema::TIMESERIES {
        &crate::schema::TIMESERIES_VALUES
    } else {
        Observable::from_name(stem)
            .ok_or_else(|| shape_err("not a table of an observable".into()))?
            .value_columns()
    };
    let mut tables = Vec::new();
    for (t, _) in runs {
        let (tab, _) =
            granfluid_io::read_parquet(&store.run_dir(t).join(format!("{stem}.parquet")))?;
        tables.push(tab);
    }
    let first = &tables[0];
    let rows = first.rows();
    let mut out = Table::new()
        .f64("eta", vec![eta; rows])
        .f64("eps", vec![eps; rows]);
    for col in &first.columns {
        // Value columns are averaged; the run identity (seed, run) differs by construction and
        // the state point is written anew.
        if value_cols.contains(&col.name.as_str())
            || ["seed", "run", "eta", "eps"].contains(&col.name.as_str())
        {
            continue;
        }
        for t in &tables[1..] {
            if t.column(&col.name) != Some(&col.data) {
                return Err(shape_err(format!(
                    "key column {} differs between runs",
                    col.name
                )));
            }
        }
        out.columns.push(col.clone());
    }
    for &v in value_cols {
        let cols: Vec<&[f64]> = tables
            .iter()
            .map(|t| {
                t.f64_column(v)
                    .ok_or_else(|| shape_err(format!("value column {v} missing or not f64")))
            })
            .collect::<Result<_, _>>()?;
        let (mut m, mut s) = (Vec::with_capacity(rows), Vec::with_capacity(rows));
        for r in 0..rows {
            let x: Vec<f64> = cols.iter().map(|c| c[r]).collect();
            let (a, b) = mean_sem(&x);
            m.push(a);
            s.push(b);
        }
        out = out.f64(&format!("{v}_mean"), m).f64(&format!("{v}_sem"), s);
    }
    Ok(out.u64("n_runs", vec![runs.len() as u64; rows]))
}
