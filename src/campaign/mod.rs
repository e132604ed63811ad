//! Campaigns: ensembles of independent runs over a grid of (η, ε), run on a rayon pool, stored
//! per run, resumable, reduced to ensemble means with standard errors.
//!
//! [`spec`] (campaign files) → [`plan`] (tasks with stable ids and seeds) → [`runner`] (pool,
//! locks, atomic writes) → [`store`] (the results folder) → [`reduce`] (ensemble averages) →
//! [`tables`] (scalar tables); [`status`] reports progress; [`slurm`] writes job-array scripts.
//! [`target`] runs a point in batches until its accuracy targets are met, and [`pilot`]
//! (`campaign plan`) predicts their cost. This is the only layer that touches the file system
//! and threads.

pub mod checkpoint;
pub mod derived;
pub mod error;
pub mod pilot;
pub mod plan;
pub mod reduce;
pub mod runner;
pub mod slurm;
pub mod sound_study;
pub mod spec;
pub mod status;
pub mod store;
pub mod tables;
pub mod target;

pub use error::CampaignError;
pub use plan::{Shard, Task};
pub use runner::{NoProgress, Progress, RunControl, RunReport, run_campaign};
pub use spec::Campaign;
