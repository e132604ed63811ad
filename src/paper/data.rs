//! Reading the reduced Parquet tables of a campaign (`ensemble/*.parquet`, `tables/*.parquet`)
//! back into curves and derived values, for the figures and the report. Nothing here recomputes
//! physics: every number comes from the tables.

use super::PaperError;
use crate::schema::DerivedRow;
use granfluid_io::{Table, read_parquet};
use std::path::{Path, PathBuf};

/// One reduced table with its file name for messages.
#[derive(Debug, Clone)]
pub struct Tab {
    /// Where it was read from.
    pub path: PathBuf,
    /// The table.
    pub table: Table,
}

/// A curve y(x) ± σ, sorted by x.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct XY {
    /// Abscissa (t or ω).
    pub x: Vec<f64>,
    /// Ensemble mean.
    pub y: Vec<f64>,
    /// Standard error of the mean.
    pub err: Vec<f64>,
}

impl XY {
    /// True if the curve has no points.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// The points whose abscissa satisfies `keep`.
    pub fn where_x(&self, keep: impl Fn(f64) -> bool) -> XY {
        let rows: Vec<usize> = (0..self.x.len()).filter(|&i| keep(self.x[i])).collect();
        XY {
            x: rows.iter().map(|&i| self.x[i]).collect(),
            y: rows.iter().map(|&i| self.y[i]).collect(),
            err: rows.iter().map(|&i| self.err[i]).collect(),
        }
    }
}

impl Tab {
    /// Read `path`; `Ok(None)` if the file does not exist.
    pub fn read(path: &Path) -> Result<Option<Tab>, PaperError> {
        if !path.exists() {
            return Ok(None);
        }
        let (table, _) = read_parquet(path)?;
        Ok(Some(Tab {
            path: path.to_path_buf(),
            table,
        }))
    }

    /// The float column `name`, or an error naming the table and the column.
    pub fn f64s(&self, name: &str) -> Result<&[f64], PaperError> {
        self.table
            .f64_column(name)
            .ok_or_else(|| PaperError::Column {
                path: self.path.clone(),
                column: name.to_string(),
            })
    }

    /// The string column `name`, if the table has one.
    pub fn strs(&self, name: &str) -> Option<&[String]> {
        self.table.str_column(name)
    }

    /// Distinct `q_target` values at (η, ε), ascending.
    pub fn q_targets(&self, eta: f64, eps: f64) -> Result<Vec<f64>, PaperError> {
        let (e, p, q) = (self.f64s("eta")?, self.f64s("eps")?, self.f64s("q_target")?);
        let mut v: Vec<f64> = (0..e.len())
            .filter(|&i| e[i] == eta && p[i] == eps)
            .map(|i| q[i])
            .collect();
        v.sort_by(f64::total_cmp);
        v.dedup();
        Ok(v)
    }

    /// The mean |q| of the shell with target `q_target` at (η, ε) (NaN if absent).
    pub fn q_of(&self, eta: f64, eps: f64, q_target: f64) -> Result<f64, PaperError> {
        let (e, p, qt, q) = (
            self.f64s("eta")?,
            self.f64s("eps")?,
            self.f64s("q_target")?,
            self.f64s("q")?,
        );
        Ok((0..e.len())
            .find(|&i| e[i] == eta && p[i] == eps && qt[i] == q_target)
            .map_or(f64::NAN, |i| q[i]))
    }

    /// The curve `value` against `x` at (η, ε), optionally one q shell and one spectral window.
    pub fn curve(
        &self,
        x: &str,
        value: &str,
        eta: f64,
        eps: f64,
        q_target: Option<f64>,
        window: Option<&str>,
    ) -> Result<XY, PaperError> {
        let (e, p) = (self.f64s("eta")?, self.f64s("eps")?);
        let xs = self.f64s(x)?;
        let m = self.f64s(&format!("{value}_mean"))?;
        let s = self.f64s(&format!("{value}_sem"))?;
        let qt = match q_target {
            Some(_) => Some(self.f64s("q_target")?),
            None => None,
        };
        let win = window.and_then(|_| crate::schema::window_column(&self.table));
        let mut rows: Vec<usize> = (0..e.len())
            .filter(|&i| e[i] == eta && p[i] == eps)
            .filter(|&i| match (q_target, qt) {
                (Some(q), Some(col)) => col[i] == q,
                _ => true,
            })
            .filter(|&i| match (window, win) {
                (Some(w), Some(col)) => col[i] == w,
                _ => true,
            })
            .collect();
        rows.sort_by(|&a, &b| xs[a].total_cmp(&xs[b]));
        Ok(XY {
            x: rows.iter().map(|&i| xs[i]).collect(),
            y: rows.iter().map(|&i| m[i]).collect(),
            err: rows.iter().map(|&i| s[i]).collect(),
        })
    }

    /// A scalar of `ensemble/scalars.parquet` (mean, sem) at (η, ε); NaN if absent.
    pub fn scalar(&self, eta: f64, eps: f64, quantity: &str) -> Result<(f64, f64), PaperError> {
        let (e, p) = (self.f64s("eta")?, self.f64s("eps")?);
        let (m, s) = (self.f64s("mean")?, self.f64s("sem")?);
        let qn = self.strs("quantity").ok_or_else(|| PaperError::Column {
            path: self.path.clone(),
            column: "quantity".into(),
        })?;
        Ok((0..e.len())
            .find(|&i| e[i] == eta && p[i] == eps && qn[i] == quantity)
            .map_or((f64::NAN, f64::NAN), |i| (m[i], s[i])))
    }
}

/// All rows of a campaign's `tables/derived.parquet`.
#[derive(Debug, Clone, Default)]
pub struct Derived {
    /// The rows in file order.
    pub rows: Vec<DerivedRow>,
}

impl Derived {
    /// Read `tables/derived.parquet`; empty if the file does not exist.
    pub fn read(path: &Path) -> Result<Derived, PaperError> {
        let Some(t) = Tab::read(path)? else {
            return Ok(Derived::default());
        };
        let rows = DerivedRow::from_table(&t.table).map_err(|e| PaperError::Column {
            path: t.path.clone(),
            column: e.column.to_string(),
        })?;
        Ok(Derived { rows })
    }

    /// Rows of one quantity at (η, ε), ascending in q.
    pub fn of(&self, eta: f64, eps: f64, quantity: &str) -> Vec<&DerivedRow> {
        let mut v: Vec<&DerivedRow> = self
            .rows
            .iter()
            .filter(|r| r.eta == eta && r.eps == eps && r.quantity == quantity)
            .collect();
        v.sort_by(|a, b| a.q_target.total_cmp(&b.q_target));
        v
    }

    /// The single row of a q-independent quantity (D, c) or of one q shell.
    pub fn one(
        &self,
        eta: f64,
        eps: f64,
        quantity: &str,
        q_target: Option<f64>,
    ) -> Option<&DerivedRow> {
        self.of(eta, eps, quantity)
            .into_iter()
            .find(|r| q_target.is_none_or(|q| r.q_target == q))
    }
}
