//! `granfluid describe FILE`: what a Parquet table of granfluid holds (its provenance and the
//! unit and definition of every column, [`granfluid::provenance`]).

use anyhow::Result;
use clap::Args;
use granfluid_io::ColumnData;
use std::path::PathBuf;

/// Options of `granfluid describe`.
#[derive(Debug, Args)]
pub struct DescribeArgs {
    /// A Parquet file written by granfluid (per-run, ensemble or table).
    pub file: PathBuf,
    /// Print every metadata value in full (long ones are shortened otherwise).
    #[arg(long)]
    pub full: bool,
    /// Print one JSON object: rows, columns (name, type, unit, definition) and metadata.
    #[arg(long)]
    pub json: bool,
}

fn type_name(c: &ColumnData) -> &'static str {
    match c {
        ColumnData::F64(_) => "double",
        ColumnData::I64(_) => "int64",
        ColumnData::U64(_) => "uint64",
        ColumnData::Str(_) => "string",
    }
}

/// Print the description of `a.file`.
pub fn run(a: &DescribeArgs) -> Result<()> {
    // The reader's errors name the file.
    let (table, meta) = granfluid_io::read_parquet(&a.file)?;
    let get = |k: &str| {
        meta.iter()
            .find(|(key, _)| key == k)
            .map(|(_, v)| v.as_str())
    };
    let stem = get("granfluid.table")
        .map(str::to_string)
        .or_else(|| a.file.file_stem().map(|s| s.to_string_lossy().into_owned()))
        .unwrap_or_default();
    // The file's own dictionary when it has one (files of granfluid ≤ 0.1 do not), else ours.
    let stored: Vec<serde_json::Value> = get("granfluid.columns")
        .and_then(|s| serde_json::from_str(s).ok())
        .unwrap_or_default();
    let columns: Vec<(String, &'static str, String, String)> = table
        .columns
        .iter()
        .map(|c| {
            let from_file = stored.iter().find(|v| v["name"] == c.name.as_str());
            let (unit, def) = match from_file {
                Some(v) => (
                    v["unit"].as_str().unwrap_or("").to_string(),
                    v["definition"].as_str().unwrap_or("").to_string(),
                ),
                None => granfluid::provenance::column_doc(&stem, &c.name)
                    .map_or((String::new(), String::new()), |d| {
                        (d.unit.to_string(), d.definition)
                    }),
            };
            (c.name.clone(), type_name(&c.data), unit, def)
        })
        .collect();
    if a.json {
        let v = serde_json::json!({
            "file": a.file,
            "rows": table.rows(),
            "columns": columns.iter().map(|(n, t, u, d)| serde_json::json!({
                "name": n, "type": t, "unit": u, "definition": d})).collect::<Vec<_>>(),
            "metadata": meta.iter().map(|(k, v)| (k.clone(), serde_json::Value::from(v.as_str())))
                .collect::<serde_json::Map<_, _>>(),
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    println!("{}: table {stem}, {} rows", a.file.display(), table.rows());
    if let Some(v) = get("granfluid.version") {
        println!(
            "granfluid {v}, commit {}",
            get("granfluid.commit").unwrap_or("?")
        );
    }
    if let Some(u) = get("granfluid.units") {
        println!("units: {u}");
    }
    println!();
    println!("| column | type | unit | definition |");
    println!("|---|---|---|---|");
    for (n, t, u, d) in &columns {
        println!("| {n} | {t} | {u} | {d} |");
    }
    println!("\nMissing values are nulls (never NaN).\n");
    let shown = |v: &str| {
        if a.full || v.chars().count() <= 160 {
            v.to_string()
        } else {
            format!(
                "{}… ({} characters; --full shows all)",
                v.chars().take(160).collect::<String>(),
                v.chars().count()
            )
        }
    };
    for (k, v) in &meta {
        if matches!(
            k.as_str(),
            "granfluid.version"
                | "granfluid.commit"
                | "granfluid.units"
                | "granfluid.columns"
                | "granfluid.table"
        ) {
            continue;
        }
        println!("{k}: {}", shown(v));
    }
    Ok(())
}
