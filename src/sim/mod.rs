//! The EDMD engine: driven inelastic hard spheres with virtual hulls (paper, Sec. II).
//!
//! Layers: [`params`] (inputs and their ranges), [`init`] (lattice, velocities, pairing),
//! [`cells`] (cell list), [`queue`] (event queues), [`kernel`] (pair prediction), [`engine`] (the event loop and the collision
//! rules), [`observer`] (the sampling hook), [`stats`] (on-the-fly scalars), [`run`] (the three
//! phases of a run).

pub mod cells;
pub mod engine;
pub mod error;
pub mod init;
pub mod kernel;
pub mod observer;
pub mod params;
pub mod queue;
pub mod run;
pub mod stats;

pub use engine::Engine;
pub use error::SimError;
pub use observer::{Observer, Snapshot};
pub use params::{Dissipation, KernelKind, Phases, QueueKind, SimParams};
pub use run::{Phase, RunOutcome, RunSummary, run_phases, run_phases_with};
pub use stats::PhaseStats;
