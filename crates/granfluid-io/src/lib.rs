//! Tidy Parquet tables for granfluid.
//!
//! A [`Table`] is a list of named, typed, equally long columns (long/"tidy" format: one row per
//! observation, e.g. (eta, eps, run, q, n_vectors, t, value)). Files are written atomically:
//! to a unique `NAME.HOST-PID.K.tmp` first, closed (which writes the Parquet footer), flushed to disk and renamed, so
//! a file under its final name is always complete. Key–value metadata (provenance, conventions)
//! goes into the Parquet footer.
//!
//! **Missing values are nulls.** Every float column is written nullable, and a NaN (the physics
//! code's "no value": a failed fit, the SEM of one run, α₂ at lag 0) is written as null, so that
//! no NaN ever reaches a file and SQL, pandas, polars and pyarrow see a missing value as
//! missing. Reading turns nulls back into NaN. ±∞ are written as they are.
//!
//! This crate knows nothing of the physics and exposes no Arrow generics: edits to the physics
//! crate never re-instantiate the Arrow writers.

use arrow_array::{
    Array, ArrayRef, Float64Array, Int64Array, RecordBatch, StringArray, UInt64Array,
};
use arrow_schema::{DataType, Field, Schema};
use parquet::arrow::ArrowWriter;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use parquet::basic::Compression;
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;
use std::fs::{self, File};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use thiserror::Error;

/// Errors of reading and writing tables.
#[derive(Debug, Error)]
pub enum IoError {
    /// File-system error, with the path involved.
    #[error("{path}")]
    Fs {
        /// File or folder.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// Parquet or Arrow error, with the path involved.
    #[error("{path}: parquet: {msg}")]
    Parquet {
        /// File.
        path: PathBuf,
        /// What went wrong.
        msg: String,
    },
    /// Columns of unequal length or an unsupported column type.
    #[error("table: {0}")]
    Shape(String),
}

/// The values of one column.
#[derive(Debug, Clone, PartialEq)]
pub enum ColumnData {
    /// 64-bit floats.
    F64(Vec<f64>),
    /// Signed integers.
    I64(Vec<i64>),
    /// Unsigned integers.
    U64(Vec<u64>),
    /// Strings.
    Str(Vec<String>),
}

impl ColumnData {
    /// Number of values.
    pub fn len(&self) -> usize {
        match self {
            ColumnData::F64(v) => v.len(),
            ColumnData::I64(v) => v.len(),
            ColumnData::U64(v) => v.len(),
            ColumnData::Str(v) => v.len(),
        }
    }

    /// True if the column has no values.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// A named column.
#[derive(Debug, Clone, PartialEq)]
pub struct Column {
    /// Column name.
    pub name: String,
    /// Values.
    pub data: ColumnData,
}

/// A tidy table: equally long named columns.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Table {
    /// The columns in order.
    pub columns: Vec<Column>,
}

impl Table {
    /// An empty table.
    pub fn new() -> Self {
        Table::default()
    }

    /// Append a column (builder style).
    pub fn with(mut self, name: &str, data: ColumnData) -> Self {
        self.columns.push(Column {
            name: name.to_string(),
            data,
        });
        self
    }

    /// Append a float column.
    pub fn f64(self, name: &str, v: Vec<f64>) -> Self {
        self.with(name, ColumnData::F64(v))
    }

    /// Append a signed integer column.
    pub fn i64(self, name: &str, v: Vec<i64>) -> Self {
        self.with(name, ColumnData::I64(v))
    }

    /// Append an unsigned integer column.
    pub fn u64(self, name: &str, v: Vec<u64>) -> Self {
        self.with(name, ColumnData::U64(v))
    }

    /// Append a string column.
    pub fn str(self, name: &str, v: Vec<String>) -> Self {
        self.with(name, ColumnData::Str(v))
    }

    /// Number of rows (0 for a table without columns).
    pub fn rows(&self) -> usize {
        self.columns.first().map_or(0, |c| c.data.len())
    }

    /// The column called `name`.
    pub fn column(&self, name: &str) -> Option<&ColumnData> {
        self.columns
            .iter()
            .find(|c| c.name == name)
            .map(|c| &c.data)
    }

    /// The float column called `name`.
    pub fn f64_column(&self, name: &str) -> Option<&[f64]> {
        match self.column(name)? {
            ColumnData::F64(v) => Some(v),
            _ => None,
        }
    }

    /// The u64 column `name`, if present with that type.
    pub fn u64_column(&self, name: &str) -> Option<&[u64]> {
        match self.column(name)? {
            ColumnData::U64(v) => Some(v),
            _ => None,
        }
    }

    /// The string column `name`, if present with that type.
    pub fn str_column(&self, name: &str) -> Option<&[String]> {
        match self.column(name)? {
            ColumnData::Str(v) => Some(v),
            _ => None,
        }
    }

    fn check(&self) -> Result<(), IoError> {
        let n = self.rows();
        for c in &self.columns {
            if c.data.len() != n {
                return Err(IoError::Shape(format!(
                    "column {} has {} rows, expected {n}",
                    c.name,
                    c.data.len()
                )));
            }
        }
        Ok(())
    }

    fn to_batch(
        &self,
        units: &[(String, String)],
        metadata: &[(String, String)],
    ) -> Result<RecordBatch, IoError> {
        self.check()?;
        let mut fields = Vec::new();
        let mut arrays: Vec<ArrayRef> = Vec::new();
        for c in &self.columns {
            let (dt, arr): (DataType, ArrayRef) = match &c.data {
                ColumnData::F64(v) => (
                    DataType::Float64,
                    Arc::new(
                        v.iter()
                            .map(|x| (!x.is_nan()).then_some(*x))
                            .collect::<Float64Array>(),
                    ),
                ),
                ColumnData::I64(v) => (DataType::Int64, Arc::new(Int64Array::from(v.clone()))),
                ColumnData::U64(v) => (DataType::UInt64, Arc::new(UInt64Array::from(v.clone()))),
                ColumnData::Str(v) => (DataType::Utf8, Arc::new(StringArray::from(v.clone()))),
            };
            let nullable = matches!(c.data, ColumnData::F64(_));
            let mut field = Field::new(&c.name, dt, nullable);
            if let Some((_, u)) = units.iter().find(|(n, _)| *n == c.name) {
                field = field.with_metadata([("unit".to_string(), u.clone())]);
            }
            fields.push(field);
            arrays.push(arr);
        }
        // The key–value metadata goes into the Arrow schema too: pyarrow's `schema.metadata`
        // reads it from there (the stored Arrow schema), DuckDB's `parquet_kv_metadata` and
        // other Parquet readers from the footer.
        let meta: std::collections::BTreeMap<String, String> = metadata.iter().cloned().collect();
        RecordBatch::try_new(Arc::new(Schema::new_with_metadata(fields, meta)), arrays)
            .map_err(|e| IoError::Shape(e.to_string()))
    }
}

fn fs_err(path: &Path) -> impl FnOnce(std::io::Error) -> IoError + '_ {
    move |source| IoError::Fs {
        path: path.to_path_buf(),
        source,
    }
}

/// This process as `HOST-PID` (the host name with every character other than a letter, digit
/// or `-` replaced by `-`): unique across the nodes that share a results folder, and what
/// temporary names carry so that a clean-up can tell a dead writer on this host from a live one
/// elsewhere.
pub fn writer_tag() -> String {
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .or_else(|| std::env::var("HOSTNAME").ok())
        .unwrap_or_else(|| "host".into());
    let host: String = host
        .trim()
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' {
                c
            } else {
                '-'
            }
        })
        .collect();
    format!("{host}-{}", std::process::id())
}

/// A temporary name beside `path` (`NAME.HOST-PID.K.tmp`), unique per host, process and call, so
/// that concurrent writers of the same file (e.g. two Slurm array tasks creating a campaign
/// folder) never share one.
fn tmp_path(path: &Path) -> PathBuf {
    use std::sync::atomic::{AtomicU64, Ordering};
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let mut s = path.as_os_str().to_owned();
    s.push(format!(
        ".{}.{}.tmp",
        writer_tag(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    ));
    PathBuf::from(s)
}

/// Write `table` to `path` as Parquet (snappy), atomically, with key–value `metadata`.
/// The output bytes depend only on the table and the metadata (no timestamps).
pub fn write_parquet(
    path: &Path,
    table: &Table,
    metadata: &[(String, String)],
) -> Result<(), IoError> {
    write_parquet_with_units(path, table, metadata, &[])
}

/// [`write_parquet`] with a unit per column: `units` holds (column, unit) pairs, stored as the
/// Arrow field metadata `unit` of each named column (`pyarrow.parquet.read_schema(path)
/// .field(name).metadata`).
pub fn write_parquet_with_units(
    path: &Path,
    table: &Table,
    metadata: &[(String, String)],
    units: &[(String, String)],
) -> Result<(), IoError> {
    let batch = table.to_batch(units, metadata)?;
    let tmp = tmp_path(path);
    let perr = |e: parquet::errors::ParquetError| IoError::Parquet {
        path: path.to_path_buf(),
        msg: e.to_string(),
    };
    let result = (|| {
        let file = File::create(&tmp).map_err(fs_err(&tmp))?;
        let kv: Vec<KeyValue> = metadata
            .iter()
            .map(|(k, v)| KeyValue::new(k.clone(), v.clone()))
            .collect();
        let props = WriterProperties::builder()
            .set_compression(Compression::SNAPPY)
            .set_created_by(format!("granfluid-io {}", env!("CARGO_PKG_VERSION")))
            .set_key_value_metadata(Some(kv))
            .build();
        let mut w = ArrowWriter::try_new(file, batch.schema(), Some(props)).map_err(perr)?;
        w.write(&batch).map_err(perr)?;
        let file = w.into_inner().map_err(perr)?;
        file.sync_all().map_err(fs_err(&tmp))?;
        fs::rename(&tmp, path).map_err(fs_err(path))
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result
}

/// Write `bytes` to `path` atomically (temporary file, fsync, rename).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), IoError> {
    let tmp = tmp_path(path);
    let result = (|| {
        let mut f = File::create(&tmp).map_err(fs_err(&tmp))?;
        f.write_all(bytes).map_err(fs_err(&tmp))?;
        f.sync_all().map_err(fs_err(&tmp))?;
        fs::rename(&tmp, path).map_err(fs_err(path))
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result
}

/// The column `arr` as its concrete Arrow array type, or a type-mismatch error naming `name`.
fn downcast<'a, A: Array + 'static>(arr: &'a ArrayRef, name: &str) -> Result<&'a A, IoError> {
    arr.as_any()
        .downcast_ref::<A>()
        .ok_or_else(|| IoError::Shape(format!("column {name}: type mismatch")))
}

/// Read a table written by [`write_parquet`] (or any flat Parquet file of the supported types),
/// with its key–value metadata (Arrow's own schema entry left out). A truncated or corrupted file is an error.
pub fn read_parquet(path: &Path) -> Result<(Table, Vec<(String, String)>), IoError> {
    let perr = |e: String| IoError::Parquet {
        path: path.to_path_buf(),
        msg: e,
    };
    let file = File::open(path).map_err(fs_err(path))?;
    let builder =
        ParquetRecordBatchReaderBuilder::try_new(file).map_err(|e| perr(e.to_string()))?;
    let meta: Vec<(String, String)> = builder
        .metadata()
        .file_metadata()
        .key_value_metadata()
        .map(|kv| {
            kv.iter()
                .filter(|k| k.key != "ARROW:schema")
                .map(|k| (k.key.clone(), k.value.clone().unwrap_or_default()))
                .collect()
        })
        .unwrap_or_default();
    let schema = builder.schema().clone();
    let reader = builder.build().map_err(|e| perr(e.to_string()))?;
    let mut cols: Vec<Column> = schema
        .fields()
        .iter()
        .map(|f| {
            let data = match f.data_type() {
                DataType::Float64 => Ok(ColumnData::F64(Vec::new())),
                DataType::Int64 => Ok(ColumnData::I64(Vec::new())),
                DataType::UInt64 => Ok(ColumnData::U64(Vec::new())),
                DataType::Utf8 => Ok(ColumnData::Str(Vec::new())),
                other => Err(IoError::Shape(format!(
                    "column {}: unsupported type {other}",
                    f.name()
                ))),
            }?;
            Ok(Column {
                name: f.name().clone(),
                data,
            })
        })
        .collect::<Result<_, IoError>>()?;
    for batch in reader {
        let batch = batch.map_err(|e| perr(e.to_string()))?;
        for (c, arr) in cols.iter_mut().zip(batch.columns()) {
            match &mut c.data {
                ColumnData::F64(v) => {
                    let a = downcast::<Float64Array>(arr, &c.name)?;
                    v.extend(a.iter().map(|x| x.unwrap_or(f64::NAN)))
                }
                ColumnData::I64(v) => {
                    v.extend(downcast::<Int64Array>(arr, &c.name)?.values().iter())
                }
                ColumnData::U64(v) => {
                    v.extend(downcast::<UInt64Array>(arr, &c.name)?.values().iter())
                }
                ColumnData::Str(v) => {
                    let a = downcast::<StringArray>(arr, &c.name)?;
                    v.extend((0..a.len()).map(|k| a.value(k).to_string()));
                }
            }
        }
    }
    Ok((Table { columns: cols }, meta))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Temporary files (`*.tmp`) left in `dir`.
    fn temporaries(dir: &Path) -> usize {
        fs::read_dir(dir)
            .unwrap()
            .filter(|e| {
                e.as_ref()
                    .unwrap()
                    .path()
                    .to_string_lossy()
                    .ends_with(".tmp")
            })
            .count()
    }

    #[test]
    fn roundtrip_is_exact_and_deterministic() {
        let dir = std::env::temp_dir().join(format!("granfluid-io-test-{}", std::process::id()));
        fs::create_dir_all(&dir).unwrap();
        let t = Table::new()
            .f64("t", vec![0.0, 0.5, 1.0e-300, f64::MAX])
            .i64("k", vec![-1, 0, 1, i64::MAX])
            .u64("n", vec![0, 1, 2, u64::MAX])
            .str("s", vec!["a".into(), "".into(), "η".into(), "x".into()]);
        let meta = vec![(
            "convention".to_string(),
            "S(q,w) = int dt e^{iwt} F".to_string(),
        )];
        let p1 = dir.join("a.parquet");
        let p2 = dir.join("b.parquet");
        write_parquet(&p1, &t, &meta).unwrap();
        write_parquet(&p2, &t, &meta).unwrap();
        assert_eq!(fs::read(&p1).unwrap(), fs::read(&p2).unwrap());
        assert_eq!(temporaries(&dir), 0);
        let (back, m) = read_parquet(&p1).unwrap();
        assert_eq!(back, t);
        assert_eq!(m, meta);
        // A truncated file is refused.
        let bytes = fs::read(&p1).unwrap();
        fs::write(&p2, &bytes[..bytes.len() / 2]).unwrap();
        assert!(read_parquet(&p2).is_err());
        // Unequal columns are refused and nothing is left behind.
        // NaN is written as null (and read back as NaN); ±∞ stay.
        let t = Table::new().f64("x", vec![f64::NAN, 1.0, f64::INFINITY, f64::NEG_INFINITY]);
        write_parquet(&p1, &t, &[]).unwrap();
        let file = File::open(&p1).unwrap();
        let b = ParquetRecordBatchReaderBuilder::try_new(file).unwrap();
        assert!(b.schema().field(0).is_nullable());
        let batch = b.build().unwrap().next().unwrap().unwrap();
        assert_eq!(batch.column(0).null_count(), 1);
        let (back, _) = read_parquet(&p1).unwrap();
        let x = back.f64_column("x").unwrap();
        assert!(x[0].is_nan() && x[1..] == [1.0, f64::INFINITY, f64::NEG_INFINITY]);
        let bad = Table::new().f64("a", vec![1.0]).f64("b", vec![]);
        let p3 = dir.join("c.parquet");
        assert!(write_parquet(&p3, &bad, &[]).is_err());
        assert!(!p3.exists());
        assert_eq!(temporaries(&dir), 0);
        fs::remove_dir_all(&dir).unwrap();
    }
}
