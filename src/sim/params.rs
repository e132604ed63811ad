//! Parameters of one simulation, with documented defaults and validation against the table
//! of [`crate::limits`]. The choices (dissipation rule, queue, kernel) are plain enums that
//! serde (campaign files, run.json) and clap (the command line) parse by their lowercase names.

use super::error::SimError;
use crate::{limits, theory};
use clap::ValueEnum;
use serde::{Deserialize, Serialize};

/// Default relative hull width δ: dissipation happens at (1+δ)a (paper, Sec. II).
pub const DEFAULT_DELTA: f64 = 1e-4;
/// Default TC time t_c of the Luding–McNamara model, in units a√(m/T): comparable to the time a
/// colliding pair spends inside a hull of width δ = 10⁻⁴ (≈ δ·√π/2), so both rules switch off
/// dissipation for a similar set of rapid recollisions.
pub const DEFAULT_TC_TIME: f64 = 1e-4;
/// Default interval between synchronisation points (time rebasing, scalar samples), a√(m/T).
pub const DEFAULT_SYNC_DT: f64 = 1.0;

/// How dissipation is applied.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Dissipation {
    /// Virtual hulls (Fiege et al.; methods.md §1(a)): elastic core contact, restitution once per
    /// contact episode when the receding pair crosses (1+δ)a.
    #[default]
    Hull,
    /// TC model (Luding & McNamara 1998): restitution at contact unless either particle collided
    /// less than t_c ago, in which case the collision is elastic.
    Tc,
}

/// Which event queue the engine uses. Both give bit-identical trajectories.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum QueueKind {
    /// Calendar queue after Paul (2007): O(1) amortised.
    #[default]
    Calendar,
    /// Complete binary tournament tree (Marín et al. 1993): O(log N), the reference.
    Tree,
}

/// Which pair-prediction kernel the engine uses. All give bit-identical trajectories.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum KernelKind {
    /// AVX-512 when the processor has it, else AVX2, else scalar.
    #[default]
    Auto,
    /// Portable branch-free scalar code.
    Scalar,
    /// AVX2 (an error where the processor lacks it).
    Avx2,
    /// AVX-512 (an error where the processor lacks it).
    Avx512,
}

/// Everything that defines the dynamics of one simulation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimParams {
    /// Number of spheres N (≥ 2; even when driven).
    pub n: usize,
    /// Volume fraction η ∈ (0, 0.74).
    pub eta: f64,
    /// Coefficient of normal restitution ε ∈ [0, 1] used after the elastic equilibration.
    pub eps: f64,
    /// Seed of all random streams.
    pub seed: u64,
    /// Relative hull width δ > 0 (default 10⁻⁴).
    pub delta: f64,
    /// Dissipation rule (default hull).
    pub dissipation: Dissipation,
    /// TC time t_c for [`Dissipation::Tc`] (default 10⁻⁴).
    pub tc_time: f64,
    /// Momentum-conserving pair driving on (true) or free cooling (false) after equilibration.
    pub drive: bool,
    /// Kick rate per particle f_Dr; `None` = the Enskog collision frequency ω_E(η, T = 1).
    pub f_dr: Option<f64>,
    /// Driving strength ξ0²; `None` = the Enskog value (1 − ε²) ω_E T/(3m) with T = 1.
    pub xi0_sq: Option<f64>,
    /// How kicks choose their pairs (default global, the paper's; [`super::drive::Pairing`]).
    #[serde(default, skip_serializing_if = "super::drive::Pairing::is_global")]
    pub pairing: super::drive::Pairing,
    /// Interval between synchronisation points (rebasing, scalar samples); default 1.
    pub sync_dt: f64,
    /// Event queue.
    pub queue: QueueKind,
    /// Pair-prediction kernel.
    pub kernel: KernelKind,
    /// Smallest cell side of the cell list [a]; `None` = (1+δ)a, the measured optimum for
    /// η ≥ 0.1 (README, "Cell size"). Any side ≥ (1+δ)a gives the same physics and trajectories
    /// that differ only at round-off (predictions are made at other event times), except with
    /// local pairing, whose partner search covers the 3×3×3 cells around a particle.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cell_side: Option<f64>,
    /// Execute a pending pair's hull exit at its core contact when nothing can reach the pair
    /// before the exit ([`super::merge`]; default true). False: every exit is an event of its
    /// own (the reference; the trajectories of the two differ at round-off).
    #[serde(default = "yes", skip_serializing_if = "is_true")]
    pub merge_exits: bool,
}

fn yes() -> bool {
    true
}

fn is_true(b: &bool) -> bool {
    *b
}

impl SimParams {
    /// Parameters with every default filled in.
    pub fn new(n: usize, eta: f64, eps: f64, seed: u64) -> Self {
        SimParams {
            n,
            eta,
            eps,
            seed,
            delta: DEFAULT_DELTA,
            dissipation: Dissipation::Hull,
            tc_time: DEFAULT_TC_TIME,
            drive: true,
            f_dr: None,
            xi0_sq: None,
            pairing: super::drive::Pairing::Global,
            sync_dt: DEFAULT_SYNC_DT,
            queue: QueueKind::Calendar,
            kernel: KernelKind::Auto,
            cell_side: None,
            merge_exits: true,
        }
    }

    /// Box side L from N and η: η = Nπa³/(6L³).
    pub fn box_side(&self) -> f64 {
        super::geometry::PeriodicBox::side_for(self.n, self.eta)
    }

    /// The smallest cell side the cell list is built with [a]: the one asked for, else
    /// (1+δ)a (the smallest the method allows). Never below (1+δ)a; a box too small for three
    /// such cells per axis gets the largest side that fits ([`super::cells::CellList`]).
    pub fn cell_side_value(&self) -> f64 {
        let hull = 1.0 + self.delta;
        self.cell_side.unwrap_or(hull).max(hull)
    }

    /// The kick rate per particle actually used.
    pub fn f_dr_value(&self) -> f64 {
        self.f_dr.unwrap_or_else(|| theory::omega_e(self.eta, 1.0))
    }

    /// The driving strength ξ0² actually used (before any calibration).
    pub fn xi0_sq_value(&self) -> f64 {
        self.xi0_sq
            .unwrap_or_else(|| theory::xi0_sq(self.eta, self.eps, 1.0))
    }

    /// Check every parameter against its range in the validation table ([`crate::limits`]).
    pub fn validate(&self) -> Result<(), SimError> {
        SimError::check(&limits::N, self.n as f64)?;
        SimError::check(&limits::ETA, self.eta)?;
        Self::check_eps(self.eps)?;
        SimError::check(&limits::DELTA, self.delta)?;
        SimError::check(&limits::TC_TIME, self.tc_time)?;
        if let Some(s) = self.cell_side {
            SimError::check(&limits::CELL_SIDE, s)?;
        }
        SimError::check(&limits::SYNC_DT, self.sync_dt)?;
        if self.drive {
            Self::check_driving(self.n, self.f_dr, self.xi0_sq)?;
        }
        Ok(())
    }

    /// The range of the restitution ε.
    pub fn check_eps(eps: f64) -> Result<(), SimError> {
        SimError::check(&limits::EPS, eps).map(|_| ())
    }

    /// The ranges of the pair driving: an even N, and f_Dr and ξ0² where given.
    pub fn check_driving(n: usize, f_dr: Option<f64>, xi0_sq: Option<f64>) -> Result<(), SimError> {
        if n % 2 == 1 {
            return Err(SimError::range("n", n, limits::EVEN_N_WHEN_DRIVEN));
        }
        if let Some(f) = f_dr {
            SimError::check(&limits::F_DR, f)?;
        }
        if let Some(x) = xi0_sq {
            SimError::check(&limits::XI0_SQ, x)?;
        }
        Ok(())
    }
}

/// Durations of the three phases of a run (paper, Sec. II), in units a√(m/T).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Phases {
    /// Elastic equilibration (ε = 1, no driving) from the initial lattice.
    pub t_eq: f64,
    /// Relaxation at ε with driving to the stationary state (the paper uses ≥ 100).
    pub t_relax: f64,
    /// Production: the phase that is measured.
    pub t_run: f64,
    /// Calibrate ξ0² during relaxation so that the stationary T is 1 (then frozen).
    pub calibrate: bool,
}

impl Phases {
    /// Phases of the given durations, without calibration.
    pub fn new(t_eq: f64, t_relax: f64, t_run: f64) -> Phases {
        Phases {
            t_eq,
            t_relax,
            t_run,
            calibrate: false,
        }
    }

    /// The same phases with ξ0² calibrated during the relaxation.
    pub fn calibrated(self) -> Phases {
        Phases {
            calibrate: true,
            ..self
        }
    }

    /// Check every duration against the validation table: finite, ≥ 0, production > 0.
    pub fn validate(&self) -> Result<(), SimError> {
        SimError::check(&limits::T_EQ, self.t_eq)?;
        SimError::check(&limits::T_RELAX, self.t_relax)?;
        SimError::check(&limits::T_RUN, self.t_run)?;
        Ok(())
    }
}
