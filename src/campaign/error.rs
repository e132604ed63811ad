//! Typed errors of the campaign layer.

use crate::sim::SimError;
use std::path::PathBuf;
use thiserror::Error;

/// What can go wrong with a campaign.
#[derive(Debug, Error)]
pub enum CampaignError {
    /// The file is not valid TOML or has unknown keys / wrong types (the message has the line).
    #[error("{file}: {msg}")]
    Toml {
        /// Campaign file.
        file: String,
        /// Parser message.
        msg: String,
    },
    /// A value out of its allowed range.
    #[error("{file}{}: invalid {key} = {value}: allowed range is {range}", line.map(|l| format!(":{l}")).unwrap_or_default())]
    Invalid {
        /// Campaign file.
        file: String,
        /// Line of the value, when known.
        line: Option<usize>,
        /// Key (dotted path, list index in brackets).
        key: String,
        /// The value.
        value: String,
        /// The allowed range.
        range: String,
    },
    /// The results folder belongs to a different campaign.
    #[error(
        "results folder {path} holds a different campaign ({why}); use another campaign name or --results folder"
    )]
    Mismatch {
        /// Results folder.
        path: PathBuf,
        /// The differences, key by key.
        why: String,
    },
    /// A simulation parameter problem.
    #[error("{context}")]
    Sim {
        /// Which task or state point.
        context: String,
        /// The engine's error.
        source: SimError,
    },
    /// An observation-settings problem.
    #[error("{context}")]
    Observe {
        /// Which file / state point.
        context: String,
        /// The observation layer's error.
        source: crate::observe::ObserveError,
    },
    /// File-system error.
    #[error("{path}")]
    Io {
        /// Path involved.
        path: PathBuf,
        /// Underlying error.
        source: std::io::Error,
    },
    /// Parquet layer error.
    #[error(transparent)]
    Table(#[from] granfluid_io::IoError),
    /// Malformed JSON in the results folder.
    #[error("{path}: {msg}")]
    Json {
        /// File.
        path: PathBuf,
        /// Parser message.
        msg: String,
    },
    /// The campaign was stopped (Ctrl-C) before all tasks finished; finished runs are kept.
    #[error(
        "campaign interrupted: {done} runs finished in this session, the rest will be done by the next `campaign run`"
    )]
    Interrupted {
        /// Runs finished before the stop.
        done: usize,
    },
    /// `reduce` or `tables` found no complete run to average.
    #[error(
        "{path} holds no complete run of this campaign: nothing to reduce (run `granfluid campaign run` first; `campaign status` shows what is done)"
    )]
    NoCompleteRuns {
        /// The campaign's results folder.
        path: PathBuf,
    },
    /// A checkpoint that belongs to another build or another run: it is kept, and the run is
    /// not started over it.
    #[error(
        "{path}: refusing this checkpoint: {reason} (delete it to start the run from the beginning)"
    )]
    CheckpointRefused {
        /// The checkpoint file.
        path: PathBuf,
        /// What differs.
        reason: String,
    },
    /// Bad command-line value.
    #[error("invalid {name} = {value}: allowed range is {range}")]
    Option {
        /// Option name.
        name: String,
        /// Its value.
        value: String,
        /// Allowed range.
        range: String,
    },
    /// An estimator could not be applied to the data.
    #[error(transparent)]
    Analysis(#[from] crate::analysis::AnalysisError),
}

/// An error and its causes in one line, "error: cause: cause" (for messages kept as text).
pub fn chain(e: &dyn std::error::Error) -> String {
    let mut s = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        s = format!("{s}: {c}");
        cause = c.source();
    }
    s
}

pub(crate) fn io_err(path: &std::path::Path) -> impl FnOnce(std::io::Error) -> CampaignError + '_ {
    move |source| CampaignError::Io {
        path: path.to_path_buf(),
        source,
    }
}
