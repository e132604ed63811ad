//! Parameters of one simulation, with documented defaults and validation.

use super::error::SimError;
use crate::theory;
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
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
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

impl std::str::FromStr for Dissipation {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "hull" => Ok(Dissipation::Hull),
            "tc" => Ok(Dissipation::Tc),
            _ => Err(format!(
                "invalid dissipation = {s}: allowed values are hull, tc"
            )),
        }
    }
}

/// Which event queue the engine uses. Both give bit-identical trajectories.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum QueueKind {
    /// Calendar queue after Paul (2007): O(1) amortised.
    #[default]
    Calendar,
    /// Complete binary tournament tree (Marín et al. 1993): O(log N), the reference.
    Tree,
}

/// Which pair-prediction kernel the engine uses. All give bit-identical trajectories.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum KernelKind {
    /// AVX-512 when the processor has it, otherwise scalar.
    #[default]
    Auto,
    /// Portable branch-free scalar code.
    Scalar,
    /// AVX-512 (an error where the processor lacks it).
    Avx512,
}

impl std::str::FromStr for KernelKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "auto" => Ok(KernelKind::Auto),
            "scalar" => Ok(KernelKind::Scalar),
            "avx512" => Ok(KernelKind::Avx512),
            _ => Err(format!(
                "invalid kernel = {s}: allowed values are auto, scalar, avx512"
            )),
        }
    }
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
    /// Interval between synchronisation points (rebasing, scalar samples); default 1.
    pub sync_dt: f64,
    /// Event queue.
    pub queue: QueueKind,
    /// Pair-prediction kernel.
    pub kernel: KernelKind,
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
            sync_dt: DEFAULT_SYNC_DT,
            queue: QueueKind::Calendar,
            kernel: KernelKind::Auto,
        }
    }

    /// Box side L from N and η: η = Nπa³/(6L³).
    pub fn box_side(&self) -> f64 {
        super::geometry::PeriodicBox::side_for(self.n, self.eta)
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

    /// Check every parameter against its physical range.
    pub fn validate(&self) -> Result<(), SimError> {
        if self.n < 2 {
            return Err(SimError::range("n", self.n, "n ≥ 2"));
        }
        if self.n > (u32::MAX / 2) as usize {
            return Err(SimError::range("n", self.n, "n < 2^31"));
        }
        if !(self.eta > 0.0 && self.eta < 0.74) {
            return Err(SimError::range(
                "eta",
                self.eta,
                "0 < eta < 0.74 (close packing)",
            ));
        }
        Self::check_eps(self.eps)?;
        if !(self.delta > 0.0 && self.delta < 0.1) {
            return Err(SimError::range("delta", self.delta, "0 < delta < 0.1"));
        }
        if !(self.tc_time >= 0.0 && self.tc_time.is_finite()) {
            return Err(SimError::range("tc_time", self.tc_time, "tc_time ≥ 0"));
        }
        if !(self.sync_dt > 0.0 && self.sync_dt.is_finite()) {
            return Err(SimError::range("sync_dt", self.sync_dt, "sync_dt > 0"));
        }
        if self.drive {
            Self::check_driving(self.n, self.f_dr, self.xi0_sq)?;
        }
        Ok(())
    }

    /// The range of the restitution ε.
    pub fn check_eps(eps: f64) -> Result<(), SimError> {
        if !(0.0..=1.0).contains(&eps) {
            return Err(SimError::range("eps", eps, "0 ≤ eps ≤ 1"));
        }
        Ok(())
    }

    /// The ranges of the pair driving: an even N, f_Dr > 0 and ξ0² ≥ 0 (where given).
    pub fn check_driving(n: usize, f_dr: Option<f64>, xi0_sq: Option<f64>) -> Result<(), SimError> {
        if n % 2 == 1 {
            return Err(SimError::range("n", n, "an even n when pair driving is on"));
        }
        if let Some(f) = f_dr
            && !(f > 0.0 && f.is_finite())
        {
            return Err(SimError::range("f_dr", f, "f_dr > 0"));
        }
        if let Some(x) = xi0_sq
            && !(x >= 0.0 && x.is_finite())
        {
            return Err(SimError::range("xi0_sq", x, "xi0_sq ≥ 0"));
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
    /// Check that every duration is finite and non-negative (production > 0).
    pub fn validate(&self) -> Result<(), SimError> {
        for (name, v) in [("t_eq", self.t_eq), ("t_relax", self.t_relax)] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(SimError::range(name, v, "a finite duration ≥ 0"));
            }
        }
        if !(self.t_run > 0.0 && self.t_run.is_finite()) {
            return Err(SimError::range(
                "t_run",
                self.t_run,
                "a finite duration > 0",
            ));
        }
        Ok(())
    }
}
