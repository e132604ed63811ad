//! Typed errors of the observation layer: every message names the option, its value and the
//! allowed range.

use thiserror::Error;

/// Invalid observation input.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ObserveError {
    /// An option lies outside its allowed range.
    #[error("invalid --{name} = {value}: allowed range is {range}")]
    OutOfRange {
        /// Option name as the user gives it on the command line (e.g. `sample-dt`).
        name: &'static str,
        /// The offending value, formatted.
        value: String,
        /// The allowed range in words.
        range: String,
    },
    /// An observable name that does not exist.
    #[error("invalid --observe = {0}: allowed values are {allowed}", allowed = super::Observable::ALLOWED)]
    UnknownObservable(String),
    /// A requested |q| whose bin holds no reciprocal-lattice vector.
    #[error(
        "invalid --q = {q}: no reciprocal-lattice vector 2π/L·(nx,ny,nz) has |q| in [{lo:.5}, {hi:.5}) \
         (box side L = {box_l:.5}, smallest |q| = 2π/L = {q_min:.5}); request q ≥ 2π/L or widen --dq"
    )]
    EmptyShell {
        /// Requested |q|.
        q: f64,
        /// Lower bin edge.
        lo: f64,
        /// Upper bin edge.
        hi: f64,
        /// Box side.
        box_l: f64,
        /// 2π/L.
        q_min: f64,
    },
    /// The self part would need more memory than allowed.
    #[error(
        "the self part needs {need_mib:.1} MiB for {origins} stored time origins of N = {n} {what} \
         ({bytes}·N bytes each), more than --self-mem-mib = {limit_mib}; raise --origin-dt or lower --self-max-lag"
    )]
    Memory {
        /// Bytes needed, in MiB.
        need_mib: f64,
        /// What an origin stores ("positions", or "positions and velocities" with the VACF).
        what: &'static str,
        /// Bytes per particle of one origin.
        bytes: usize,
        /// Simultaneously stored origins.
        origins: usize,
        /// Particles.
        n: usize,
        /// Limit in MiB.
        limit_mib: f64,
    },
}

impl ObserveError {
    pub(crate) fn range(name: &'static str, value: impl ToString, range: impl ToString) -> Self {
        ObserveError::OutOfRange {
            name,
            value: value.to_string(),
            range: range.to_string(),
        }
    }

    /// Require `x > 0` and finite (an interval, a rate or a limit of option `name`).
    pub(crate) fn positive(name: &'static str, x: f64) -> Result<(), Self> {
        if x > 0.0 && x.is_finite() {
            Ok(())
        } else {
            Err(Self::range(name, x, format!("{name} > 0")))
        }
    }

    /// Require `lo ≤ x < ∞`, where `lo` is the value of option `lo_name` (a maximum lag
    /// against its sample interval, an origin spacing against the smallest lag, …).
    pub(crate) fn at_least(name: &'static str, x: f64, lo_name: &str, lo: f64) -> Result<(), Self> {
        if x >= lo && x.is_finite() {
            Ok(())
        } else {
            Err(Self::range(
                name,
                x,
                format!("{lo_name} = {lo} ≤ {name} < ∞"),
            ))
        }
    }
}
