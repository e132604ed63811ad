//! The EDMD engine: driven inelastic hard spheres with virtual hulls (paper, Sec. II).
//!
//! Layers, after DynamO's split of roles:
//! - [`params`]: inputs, their ranges and defaults; [`init`]: lattice, velocities, pairing;
//! - [`particle`]: one sphere's state at its local clock and its scheduled events;
//! - [`memory`]: the large arrays on huge pages; [`geometry`]: the periodic box; [`cells`]: the cell list; [`queue`]: event queues;
//! - [`kernel`]: pair prediction (when two spheres meet); [`predict`]: every particle's next
//!   pair event and cell crossing, and the queue;
//! - [`rules`]: what happens when they do (restitution, virtual hulls, the TC model);
//!   [`merge`]: a hull exit executed at its core contact;
//! - [`drive`]: momentum-conserving pair kicks;
//! - [`systems`]: synchronisation points, observer samples, energy books, diagnostics;
//! - [`engine`]: the state and the event loop, which dispatches to [`events`] (crossings, pair
//!   events, kicks) and [`systems`];
//! - [`checkpoint`]: the state saved at a synchronisation point;
//! - [`observer`]: the sampling hook; [`stats`]: on-the-fly scalars; [`run`]: the three phases
//!   of a run.

pub mod cells;
pub mod checkpoint;
pub mod drive;
pub mod engine;
pub mod error;
pub mod events;
pub mod geometry;
pub mod init;
pub mod kernel;
pub mod memory;
pub mod merge;
pub mod observer;
pub mod params;
pub mod particle;
pub mod predict;
pub mod queue;
pub mod rules;
pub mod run;
pub mod stats;
pub mod systems;

pub use checkpoint::EngineState;
pub use engine::{Engine, PauseCheck, RunEnd, StartState, SyncSample};
pub use error::SimError;
pub use observer::{Needs, Observer, Snapshot};
pub use params::{Dissipation, KernelKind, Phases, QueueKind, SimParams};
pub use run::{
    Control, Phase, RunCheckpoint, RunCursor, RunOutcome, RunSummary, run_phases,
    run_phases_controlled, run_phases_from, run_phases_with,
};
pub use stats::PhaseStats;
