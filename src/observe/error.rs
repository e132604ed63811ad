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
        "the self part needs {need_mib:.1} MiB for {origins} stored time origins of N = {n} positions \
         (24·N bytes each), more than --self-mem-mib = {limit_mib}; raise --origin-dt or lower --self-max-lag"
    )]
    Memory {
        /// Bytes needed, in MiB.
        need_mib: f64,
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
}
