//! The validation table: the allowed range of every physical and numerical input, written once.
//!
//! Each [`Limit`] names a parameter as the campaign file and the engine name it (`t_eq`,
//! `eta`, …), its unit and its interval. The engine ([`crate::sim::SimParams::validate`],
//! [`crate::sim::Phases::validate`]), the observation settings and the campaign file all check
//! against these constants, so a range and its message cannot drift apart; the campaign only
//! adds the file, the table path of the key and its line; the command line reaches the same
//! checks through the engine and the observation settings. Defaults live next to the code that
//! applies them (`sim::params::DEFAULT_*`, `observe::*::DEFAULT_*`) and are documented there.
//!
//! Ranges that depend on another value (max-lag ≥ sample-dt, an even N under driving, a point
//! table's η being one of the campaign's) are checked where both values are known.

use std::fmt;

/// One end of an interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum End {
    /// The value itself is allowed.
    Closed(f64),
    /// The value is excluded.
    Open(f64),
    /// No bound on this side (values must still be finite).
    Unbounded,
}

/// The allowed interval of one parameter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limit {
    /// Parameter name, as in campaign files and the engine (`eta`, `t_run`, …).
    pub name: &'static str,
    /// Unit in the reduced units m = a = T = 1 (empty for pure numbers).
    pub unit: &'static str,
    /// Lower end.
    pub lo: End,
    /// Upper end.
    pub hi: End,
}

impl Limit {
    /// Whether `x` is finite and inside the interval.
    pub fn contains(&self, x: f64) -> bool {
        let lo = match self.lo {
            End::Closed(a) => x >= a,
            End::Open(a) => x > a,
            End::Unbounded => true,
        };
        let hi = match self.hi {
            End::Closed(b) => x <= b,
            End::Open(b) => x < b,
            End::Unbounded => true,
        };
        x.is_finite() && lo && hi
    }

    /// The interval in words, e.g. `0 < eta < 0.74` or `t_eq ≥ 0`.
    pub fn range(&self) -> String {
        self.to_string()
    }

    /// `Ok(x)` when allowed, else the error `make(name, value, range)` builds.
    pub fn check<E>(
        &self,
        x: f64,
        make: impl FnOnce(&'static str, f64, String) -> E,
    ) -> Result<f64, E> {
        if self.contains(x) {
            Ok(x)
        } else {
            Err(make(self.name, x, self.range()))
        }
    }
}

impl fmt::Display for Limit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let n = self.name;
        // An end as (bound, relation read from left to right).
        let end = |e: End| match e {
            End::Closed(x) => Some((x, "≤")),
            End::Open(x) => Some((x, "<")),
            End::Unbounded => None,
        };
        match (end(self.lo), end(self.hi)) {
            (Some((a, la)), Some((b, lb))) => write!(f, "{a} {la} {n} {lb} {b}"),
            (Some((a, "≤")), None) => write!(f, "{n} ≥ {a}"),
            (Some((a, _)), None) => write!(f, "{n} > {a}"),
            (None, Some((b, lb))) => write!(f, "{n} {lb} {b}"),
            (None, None) => write!(f, "{n} finite"),
        }
    }
}

const fn limit(name: &'static str, unit: &'static str, lo: End, hi: End) -> Limit {
    Limit { name, unit, lo, hi }
}

use End::{Closed, Open, Unbounded};

/// Volume fraction η = Nπa³/(6V) of a simulation: below melting, [`ETA_MELTING`]. Runs start
/// from an FCC lattice that melts during the elastic equilibration; above melting the lattice
/// is the stable state and stays (η = 0.55 keeps Z ≈ 11.7, a crystal's), so no fluid can be
/// measured there. Between freezing and melting ([`ETA_FREEZING`] ≤ η < [`ETA_MELTING`], fluid–
/// crystal coexistence) a run is allowed but warned about ([`eta_warning`]).
pub const ETA: Limit = limit("eta", "", Open(0.0), Open(ETA_MELTING));
/// Volume fraction of the closed forms of the theory (Carnahan–Starling, Enskog, …): below
/// close packing π/√18 ≈ 0.7405, where they are defined (not where they are accurate: they
/// describe the fluid, η < [`ETA_FREEZING`]).
pub const ETA_THEORY: Limit = limit("eta", "", Open(0.0), Open(0.74));
/// Freezing volume fraction of hard spheres (Hoover and Ree): above it the equilibrium state
/// is fluid–crystal coexistence.
pub const ETA_FREEZING: f64 = 0.494;
/// Melting volume fraction of hard spheres (Hoover and Ree): above it the equilibrium state is
/// the crystal.
pub const ETA_MELTING: f64 = 0.545;

/// The warning for a simulation at `eta` between freezing and melting (None below freezing).
pub fn eta_warning(eta: f64) -> Option<String> {
    (eta >= ETA_FREEZING).then(|| {
        format!(
            "eta = {eta} is above freezing ({ETA_FREEZING}): the equilibrium state is fluid–crystal \
             coexistence, the lattice start may not melt and the run may crystallise; check Z \
             against Carnahan–Starling (granfluid theory) and the MSD. Set above_freezing = true \
             (campaign) or --above-freezing (simulate) to run without this warning"
        )
    })
}
/// Coefficient of normal restitution ε.
pub const EPS: Limit = limit("eps", "", Closed(0.0), Closed(1.0));
/// Relative hull width δ: dissipation at (1+δ)a.
pub const DELTA: Limit = limit("delta", "", Open(0.0), Open(0.1));
/// Smallest cell side of the cell list, when set by hand (the engine also needs at least
/// (1+δ)a and four cells per axis, `sim::cells::MIN_CELLS`).
pub const CELL_SIDE: Limit = limit("cell_side", "a", Closed(1.0), Closed(8.0));
/// TC time t_c of the TC model.
pub const TC_TIME: Limit = limit("tc_time", "a√(m/T)", Closed(0.0), Unbounded);
/// Interval between synchronisation points.
pub const SYNC_DT: Limit = limit("sync_dt", "a√(m/T)", Open(0.0), Unbounded);
/// Temperature T0 of a state point of the theory (the simulations hold T = 1).
pub const T0: Limit = limit("t0", "T", Open(0.0), Unbounded);
/// Kick rate per particle f_Dr.
pub const F_DR: Limit = limit("f_dr", "1/(a√(m/T))", Open(0.0), Unbounded);
/// Driving strength ξ0².
pub const XI0_SQ: Limit = limit("xi0_sq", "T/(m·a√(m/T))", Closed(0.0), Unbounded);
/// The longest phase, 10⁹ time units: at the slowest rate of the paper's states (≈ 0.8
/// collisions per particle per time unit at η = 0.05) that is ≈ 10⁹ collisions per particle, years
/// of CPU for any N; beyond it lag and origin counts no longer fit the integer types.
pub const MAX_DURATION: f64 = 1e9;
/// Duration of the elastic equilibration.
pub const T_EQ: Limit = limit("t_eq", "a√(m/T)", Closed(0.0), Closed(MAX_DURATION));
/// Duration of the relaxation at ε with driving.
pub const T_RELAX: Limit = limit("t_relax", "a√(m/T)", Closed(0.0), Closed(MAX_DURATION));
/// Duration of production.
pub const T_RUN: Limit = limit("t_run", "a√(m/T)", Open(0.0), Closed(MAX_DURATION));
/// A requested wave number |q| of the correlators. The first peak of S(q) lies at q ≈ 2π/a
/// (6.5–7); beyond q = 40, six times that, S(q) = 1 to better than 1 % and F(q,t) decays within
/// the free-flight time 1/q, so larger q carry no structure and only cost: their shells hold
/// ∝ (qL)² vectors to enumerate.
pub const Q: Limit = limit("q", "1/a", Open(0.0), Closed(40.0));
/// Number of spheres N (≈ 200 bytes of state each: 10⁸ spheres already need ≈ 20 GB).
pub const N: Limit = limit("n", "", Closed(2.0), Closed(100_000_000.0));
/// Independent runs per state point.
pub const RUNS: Limit = limit("runs", "", Closed(1.0), Closed(1_000_000.0));

/// The one range that depends on the driving: pairs need an even number of spheres.
pub const EVEN_N_WHEN_DRIVEN: &str = "an even n when pair driving is on";

/// Every limit of the table, for documentation and tests.
pub const ALL: [Limit; 15] = [
    ETA, ETA_THEORY, EPS, DELTA, CELL_SIDE, TC_TIME, SYNC_DT, T0, F_DR, XI0_SQ, T_EQ, T_RELAX,
    T_RUN, N, RUNS,
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_read_as_intervals() {
        assert_eq!(ETA.range(), "0 < eta < 0.545");
        assert_eq!(ETA_THEORY.range(), "0 < eta < 0.74");
        assert_eq!(EPS.range(), "0 ≤ eps ≤ 1");
        assert_eq!(T_EQ.range(), "0 ≤ t_eq ≤ 1000000000");
        assert_eq!(T_RUN.range(), "0 < t_run ≤ 1000000000");
        assert_eq!(N.range(), "2 ≤ n ≤ 100000000");
    }

    #[test]
    fn ends_are_respected_and_non_finite_values_refused() {
        assert!(EPS.contains(0.0) && EPS.contains(1.0) && !EPS.contains(1.0 + 1e-15));
        assert!(!ETA.contains(0.0) && ETA.contains(1e-9) && !ETA.contains(0.545));
        assert!(ETA.contains(0.5) && eta_warning(0.5).is_some() && eta_warning(0.49).is_none());
        assert!(!T_RUN.contains(0.0) && T_RUN.contains(MAX_DURATION) && !T_RUN.contains(1.01e9));
        for l in ALL {
            assert!(
                !l.contains(f64::NAN) && !l.contains(f64::INFINITY),
                "{}",
                l.name
            );
        }
    }
}
