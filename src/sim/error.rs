//! Typed errors of the engine: every message names the parameter, its value and the allowed range.

use thiserror::Error;

/// Invalid simulation input.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SimError {
    /// A parameter lies outside its physically allowed range.
    #[error("invalid {name} = {value}: allowed range is {range}")]
    OutOfRange {
        /// Parameter name as the user gives it (e.g. `eta`).
        name: &'static str,
        /// The offending value, formatted.
        value: String,
        /// The allowed range in words.
        range: String,
    },
    /// The parameters are individually valid but cannot be realised together.
    #[error("{0}")]
    Infeasible(String),
    /// The run was stopped by its progress hook (e.g. Ctrl-C) before it finished.
    #[error("run interrupted")]
    Interrupted,
    /// The run was stopped by a signal after it had written a checkpoint to resume from.
    #[error("run stopped after writing a checkpoint")]
    Checkpointed,
    /// A checkpoint could not be written, or a saved state does not fit the run.
    #[error("checkpoint: {0}")]
    Checkpoint(String),
}

impl SimError {
    pub(crate) fn range(
        name: &'static str,
        value: impl ToString,
        range: impl Into<String>,
    ) -> Self {
        SimError::OutOfRange {
            name,
            value: value.to_string(),
            range: range.into(),
        }
    }

    /// Check `x` against a limit of the validation table ([`crate::limits`]).
    pub(crate) fn check(limit: &crate::limits::Limit, x: f64) -> Result<f64, SimError> {
        limit.check(x, SimError::range)
    }
}
