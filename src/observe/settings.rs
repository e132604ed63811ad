//! User-facing observation settings, shared by `granfluid simulate --observe …` and the
//! `[observe]` table of a campaign file: every field is optional and falls back to the
//! documented default, and [`ObserveSettings::to_config`] validates and resolves them into an
//! [`ObserveConfig`] for a production of a given length.

use super::collective::{IntervalScaling, LagScaling};
use super::error::ObserveError;
use super::spectrum::Window;
use super::{Observable, ObserveConfig};
use serde::{Deserialize, Serialize};

/// Observation settings as a user writes them (campaign `[observe]` keys = CLI option names with
/// `_` for `-`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObserveSettings {
    /// Observables: msd, fs, fqt, cl, sq, sqw, clw, or all.
    pub observables: Vec<String>,
    /// Requested |q| values (> 0).
    #[serde(default)]
    pub q: Vec<f64>,
    /// Shell width Δq (default 2π/L).
    pub dq: Option<f64>,
    /// Requests with q ≤ this select one pure lattice shell (default
    /// [`super::DEFAULT_PURE_Q_MAX`]; 0: bins at every q). Left out of the serialised form
    /// when unset, so campaign files written before it existed keep their identity.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pure_q_max: Option<f64>,
    /// Vectors per shell, collective part (default [`super::DEFAULT_Q_CAP`]).
    pub q_cap: Option<usize>,
    /// Vectors per shell, self part (default [`super::DEFAULT_SELF_Q_CAP`]).
    pub self_q_cap: Option<usize>,
    /// Base sample interval of the collective part at q ≥ q_ref (default 0.1).
    pub sample_dt: Option<f64>,
    /// Maximum lag of F(q,t), C_l(q,t) at q ≥ q_ref (default min(10, t_run/4)).
    pub max_lag: Option<f64>,
    /// Reference |q| of the interval and lag scalings (default 3).
    pub q_ref: Option<f64>,
    /// Upper bound of any shell's maximum lag (default t_run/4).
    pub max_lag_cap: Option<f64>,
    /// `inv-q` (default) or `fixed`.
    pub interval_scaling: Option<IntervalScaling>,
    /// `inv-q2` (default) or `fixed`.
    pub lag_scaling: Option<LagScaling>,
    /// Spectral window: none (default), hann, gaussian:SIGMA.
    pub window: Option<String>,
    /// Largest lag of the self part (default t_run/2).
    pub self_max_lag: Option<f64>,
    /// Smallest lag and time quantum of the self part.
    pub self_lag_min: Option<f64>,
    /// Lags per decade of the self part.
    pub lags_per_decade: Option<usize>,
    /// Interval between time origins of the self part (default self_max_lag/10).
    pub origin_dt: Option<f64>,
    /// Memory limit of the self part's stored origins [MiB].
    pub self_mem_mib: Option<f64>,
}

impl ObserveSettings {
    /// Resolve and validate for a production of length `t_run`.
    pub fn to_config(&self, t_run: f64) -> Result<ObserveConfig, ObserveError> {
        let obs = Observable::parse_list(&self.observables.join(","))?;
        if obs.is_empty() {
            return Err(ObserveError::UnknownObservable(String::new()));
        }
        let mut c = ObserveConfig::new(obs, self.q.clone(), t_run);
        c.dq = self.dq;
        if let Some(v) = self.pure_q_max {
            c.pure_q_max = v;
        }
        if let Some(v) = self.q_cap {
            c.q_cap = v;
        }
        if let Some(v) = self.self_q_cap {
            c.self_q_cap = v;
        }
        let col = &mut c.collective;
        if let Some(v) = self.sample_dt {
            col.sample_dt = v;
        }
        if let Some(v) = self.max_lag {
            col.max_lag = v;
            col.max_lag_cap = col.max_lag_cap.max(v);
        }
        if let Some(v) = self.max_lag_cap {
            col.max_lag_cap = v;
        }
        if let Some(v) = self.q_ref {
            col.q_ref = v;
        }
        if let Some(v) = self.interval_scaling {
            col.interval_scaling = v;
        }
        if let Some(v) = self.lag_scaling {
            col.lag_scaling = v;
        }
        if let Some(w) = &self.window {
            col.window = Window::parse(w)?;
        }
        col.validate()?;
        let s = &mut c.self_part;
        if let Some(v) = self.self_lag_min {
            s.lag_min = v;
        }
        if let Some(v) = self.self_max_lag {
            s.lag_max = v;
            s.origin_dt = (v / 10.0).max(s.lag_min);
        }
        if let Some(v) = self.origin_dt {
            s.origin_dt = v;
        }
        if let Some(v) = self.lags_per_decade {
            s.lags_per_decade = v;
        }
        if let Some(v) = self.self_mem_mib {
            s.mem_limit_mib = v;
        }
        s.validate()?;
        Ok(c)
    }
}
