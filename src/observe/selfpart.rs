//! Self part of the dynamics (paper, Sec. III): mean-square displacement, non-Gaussian parameter
//! and incoherent intermediate scattering function, on logarithmically spaced lags averaged over
//! many time origins.
//!
//! # Estimators
//! With Δr_i(t₀, τ) = r_i(t₀ + τ) − r_i(t₀) from the *unwrapped* positions, for each lag τ of the
//! ladder and over the n_origins(τ) origins t₀ whose partner t₀ + τ lies inside the run:
//!
//! - `msd`:    ⟨Δr²(τ)⟩ = mean over origins of (1/N) Σ_i |Δr_i|²  (Eq. msd)
//! - `r4`:     ⟨Δr⁴(τ)⟩ = mean over origins of (1/N) Σ_i |Δr_i|⁴
//! - `alpha2`: α₂(τ) = 3⟨Δr⁴⟩/(5⟨Δr²⟩²) − 1 (0 for a Gaussian displacement distribution)
//! - `fs`:     F_incoh(q,τ) = mean over origins and over the n_vectors lattice vectors q of the
//!   shell of (1/N) Σ_i exp(i q·Δr_i) (Eq. fqtdef); `value` is the real part, `im` the imaginary
//!   part (zero up to noise). The vectors are those of [`super::qgrid`] with their own cap
//!   (the self part averages over N particles, so a few vectors per shell suffice); the
//!   phases use the lattice recurrence of [`super::phase`] applied to Δr.
//! - `vacf`:   ψ(τ) = mean over origins of (1/3N) Σ_i v_i(t₀ + τ)·v_i(t₀), the velocity
//!   autocorrelation per Cartesian component, at τ = 0 (every origin) and on the lag ladder;
//!   ψ(0) = T/m, and D = ∫₀^∞ ψ(τ) dτ (Green–Kubo) equals lim ⟨Δr²⟩/6τ.
//!
//! # Sampling plan
//! All times are integer multiples ("ticks") of the quantum δ = `lag_min` (default 10⁻³), so
//! samples that several origins need coincide exactly and are taken once. Origins are placed every
//! `origin_dt` (rounded to ticks), starting at t = 0. Each origin has the same lag ladder
//! τ_j = round(lag_min·10^{j/lags_per_decade}/δ)·δ ≤ `lag_max` (duplicates removed; lags
//! ≥ origin_dt are rounded to multiples of origin_dt/4, so that the sample times of different
//! origins coincide and one snapshot of the engine serves several of them); an origin
//! is dropped once its ladder is complete, so the number of origins stored at once is at most
//! ⌊lag_max/origin_dt⌋ + 1. A sample costs O(N·(1 + n_vectors)) per (origin, lag) pair due.
//!
//! # Memory
//! 24·N bytes per stored origin (the unwrapped positions, f64; 48·N with the velocities of
//! `vacf`), i.e.
//!
//!   bytes ≈ 24·N·(⌊lag_max/origin_dt⌋ + 2) + 24·N (scratch) + small per-lag accumulators.
//!
//! N = 2·10⁵ with lag_max/origin_dt = 100 needs 24·2·10⁵·103 B ≈ 472 MiB. The constructor refuses
//! a configuration above `mem_limit_mib` (default 1536 MiB).

use super::error::ObserveError;
use super::phase::{C64, PhaseKernel};
use super::qgrid::QGrid;
use crate::schema::{CorrelationRows, MsdRow, VacfRow};
use crate::sim::observer::{decode_state, encode_state};
use crate::sim::{Needs, Observer, Snapshot};

/// Default smallest lag and tick quantum.
pub const DEFAULT_LAG_MIN: f64 = 1e-3;
/// Default lags per decade.
pub const DEFAULT_LAGS_PER_DECADE: usize = 10;
/// Default memory limit of the stored origins, MiB.
pub const DEFAULT_SELF_MEM_MIB: f64 = 1536.0;

/// Configuration of the self part.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SelfConfig {
    /// Smallest lag and time quantum δ (> 0).
    pub lag_min: f64,
    /// Largest lag (≥ lag_min).
    pub lag_max: f64,
    /// Lags per decade (≥ 1).
    pub lags_per_decade: usize,
    /// Interval between time origins (≥ lag_min).
    pub origin_dt: f64,
    /// Production duration: no origin is placed after it.
    pub t_run: f64,
    /// Memory limit of the stored origins, MiB.
    pub mem_limit_mib: f64,
}

impl SelfConfig {
    /// Defaults for a production of length `t_run`: lags up to t_run/2, origins every
    /// lag_max/10 (so at most 11 stored origins, ≈ 20 origins per run; each origin's ladder
    /// costs ≈ 45 evaluations of O(N·n_vectors), the dominant cost of `fs`).
    pub fn for_run(t_run: f64) -> SelfConfig {
        let lag_max = 0.5 * t_run;
        SelfConfig {
            lag_min: DEFAULT_LAG_MIN,
            lag_max,
            lags_per_decade: DEFAULT_LAGS_PER_DECADE,
            origin_dt: (lag_max / 10.0).max(DEFAULT_LAG_MIN),
            t_run,
            mem_limit_mib: DEFAULT_SELF_MEM_MIB,
        }
    }

    /// Check ranges.
    pub fn validate(&self) -> Result<(), ObserveError> {
        ObserveError::positive("self-lag-min", self.lag_min)?;
        ObserveError::at_least("self-max-lag", self.lag_max, "self-lag-min", self.lag_min)?;
        if !(1..=1000).contains(&self.lags_per_decade) {
            return Err(ObserveError::range(
                "lags-per-decade",
                self.lags_per_decade,
                "1 ≤ lags-per-decade ≤ 1000",
            ));
        }
        ObserveError::at_least("origin-dt", self.origin_dt, "self-lag-min", self.lag_min)?;
        ObserveError::positive("t-run", self.t_run)?;
        ObserveError::positive("self-mem-mib", self.mem_limit_mib)
    }

    /// Largest number of origins stored at once.
    pub fn max_origins(&self) -> usize {
        (self.lag_max / self.origin_dt).floor() as usize + 1
    }

    /// Bytes of the origin store and scratch for N particles: 24·N·(max_origins + 1).
    pub fn memory_bytes(&self, n: usize) -> usize {
        24 * n * (self.max_origins() + 1)
    }
}

#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
struct Origin {
    tick0: u64,
    next: usize,
    pos: Vec<[f64; 3]>,
    /// Velocities at the origin (empty without `vacf`).
    vel: Vec<[f64; 3]>,
}

/// The self-part correlator (an [`Observer`]).
#[derive(Debug)]
pub struct SelfCorrelator {
    cfg: SelfConfig,
    n: usize,
    box_l: f64,
    lag_ticks: Vec<u64>,
    origin_ticks: u64,
    next_origin: u64,
    last_origin: u64,
    origins: Vec<Origin>,
    pool: Vec<Vec<[f64; 3]>>,
    scratch: Vec<[f64; 3]>,
    fs: Option<(QGrid, PhaseKernel)>,
    fs_tmp: Vec<C64>,
    count: Vec<u64>,
    r2: Vec<f64>,
    r4: Vec<f64>,
    /// lag-major: k * n_shells + s.
    fs_acc: Vec<C64>,
    /// With `vacf`: Σ over origins of (1/3N) Σ_i v_i(t₀ + τ)·v_i(t₀) per lag, and at τ = 0.
    vacf: Option<Vacf>,
}

#[derive(Debug, Default)]
struct Vacf {
    acc: Vec<f64>,
    zero: f64,
    zero_count: u64,
    pool: Vec<Vec<[f64; 3]>>,
}

impl SelfCorrelator {
    /// A self correlator for `n` particles in a box of side `box_l`; `fs_grid` adds F_incoh for
    /// its shells (None: MSD and α₂ only).
    pub fn new(
        cfg: SelfConfig,
        n: usize,
        box_l: f64,
        fs_grid: Option<QGrid>,
    ) -> Result<SelfCorrelator, ObserveError> {
        Self::with_vacf(cfg, n, box_l, fs_grid, false)
    }

    /// As [`SelfCorrelator::new`]; `vacf` adds the velocity autocorrelation ψ(τ).
    pub fn with_vacf(
        cfg: SelfConfig,
        n: usize,
        box_l: f64,
        fs_grid: Option<QGrid>,
        vacf: bool,
    ) -> Result<SelfCorrelator, ObserveError> {
        cfg.validate()?;
        let need = cfg.memory_bytes(n) + if vacf { 24 * n * cfg.max_origins() } else { 0 };
        let limit = cfg.mem_limit_mib * 1024.0 * 1024.0;
        if need as f64 > limit {
            return Err(ObserveError::Memory {
                need_mib: need as f64 / 1048576.0,
                what: if vacf {
                    "positions and velocities"
                } else {
                    "positions"
                },
                bytes: if vacf { 48 } else { 24 },
                origins: cfg.max_origins(),
                n,
                limit_mib: cfg.mem_limit_mib,
            });
        }
        let d = cfg.lag_min;
        let max_tick = (cfg.lag_max / d).round() as u64;
        let origin_ticks = ((cfg.origin_dt / d).round() as u64).max(1);
        // Lags of at least one origin interval are rounded to a quarter of it, so that the sample
        // times of different origins coincide and one snapshot serves several of them.
        let coarse = (origin_ticks / 4).max(1);
        let mut lag_ticks: Vec<u64> = Vec::new();
        for j in 0.. {
            let tau = cfg.lag_min * 10f64.powf(j as f64 / cfg.lags_per_decade as f64);
            let mut k = (tau / d).round() as u64;
            // (The second test stops the loop where both counts saturate the integer type.)
            if k > max_tick || k == u64::MAX {
                break;
            }
            if k >= origin_ticks {
                k = ((k + coarse / 2) / coarse * coarse).min(max_tick);
            }
            if lag_ticks.last().is_none_or(|&last| k > last) {
                lag_ticks.push(k);
            }
        }
        let last_origin = (cfg.t_run / d).floor() as u64;
        let fs = fs_grid.map(|g| {
            let sets: Vec<Vec<[i32; 3]>> = g.shells.iter().map(|s| s.n.clone()).collect();
            let k = PhaseKernel::new(&sets);
            (g, k)
        });
        let n_shells = fs.as_ref().map_or(0, |f| f.0.shells.len());
        let n_vec = fs.as_ref().map_or(0, |f| f.1.n_vectors());
        let nl = lag_ticks.len();
        Ok(SelfCorrelator {
            cfg,
            n,
            box_l,
            lag_ticks,
            origin_ticks,
            next_origin: 0,
            last_origin,
            origins: Vec::new(),
            pool: Vec::new(),
            scratch: vec![[0.0; 3]; if n_vec > 0 { n } else { 0 }],
            fs,
            fs_tmp: vec![[0.0; 2]; n_vec],
            count: vec![0; nl],
            r2: vec![0.0; nl],
            r4: vec![0.0; nl],
            fs_acc: vec![[0.0; 2]; nl * n_shells],
            vacf: vacf.then(|| Vacf {
                acc: vec![0.0; nl],
                ..Vacf::default()
            }),
        })
    }

    /// Bytes of the stored origins and scratch ([`SelfConfig::memory_bytes`], plus 24·N per
    /// origin for the velocities of `vacf`).
    pub fn memory_bytes(&self) -> usize {
        let vel = if self.vacf.is_some() {
            24 * self.n * self.cfg.max_origins()
        } else {
            0
        };
        self.cfg.memory_bytes(self.n) + vel
    }

    /// The lag ladder in time units.
    pub fn lags(&self) -> Vec<f64> {
        self.lag_ticks
            .iter()
            .map(|&k| k as f64 * self.cfg.lag_min)
            .collect()
    }

    /// Origins evaluated per lag.
    pub fn counts(&self) -> &[u64] {
        &self.count
    }

    fn next_tick(&self) -> Option<u64> {
        let mut t = (self.next_origin <= self.last_origin).then_some(self.next_origin);
        for o in &self.origins {
            let k = o.tick0 + self.lag_ticks[o.next];
            t = Some(t.map_or(k, |t| t.min(k)));
        }
        t
    }

    fn evaluate(&mut self, oi: usize, unwrapped: &[[f64; 3]], vel: &[[f64; 3]]) {
        let o = &self.origins[oi];
        let lag = o.next;
        if let Some(v) = &mut self.vacf {
            v.acc[lag] += dot_mean(vel, &o.vel);
        }
        let (mut s2, mut s4) = (0.0, 0.0);
        let want_fs = self.fs.is_some();
        for (i, (r, r0)) in unwrapped.iter().zip(&o.pos).enumerate() {
            let d = [r[0] - r0[0], r[1] - r0[1], r[2] - r0[2]];
            let d2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
            s2 += d2;
            s4 += d2 * d2;
            if want_fs {
                self.scratch[i] = d;
            }
        }
        let nf = self.n as f64;
        self.count[lag] += 1;
        self.r2[lag] += s2 / nf;
        self.r4[lag] += s4 / nf;
        if let Some((g, k)) = &self.fs {
            self.fs_tmp.fill([0.0; 2]);
            let active = vec![true; g.shells.len()];
            k.accumulate(
                &self.scratch,
                None,
                self.box_l,
                &active,
                &mut self.fs_tmp,
                &mut [],
            );
            let ns = g.shells.len();
            let mut v0 = 0;
            for (s, sh) in g.shells.iter().enumerate() {
                let nv = sh.n.len();
                let (mut re, mut im) = (0.0, 0.0);
                for z in &self.fs_tmp[v0..v0 + nv] {
                    re += z[0];
                    im += z[1];
                }
                let w = 1.0 / (nf * nv as f64);
                let a = &mut self.fs_acc[lag * ns + s];
                a[0] += re * w;
                a[1] += im * w;
                v0 += nv;
            }
        }
    }

    /// MSD and ⟨Δr⁴⟩ per lag. Lags that no origin reached are left out.
    pub fn msd_rows(&self) -> Vec<MsdRow> {
        let lags = self.lags();
        (0..lags.len())
            .filter(|&k| self.count[k] > 0)
            .map(|k| {
                let c = self.count[k] as f64;
                MsdRow {
                    t: lags[k],
                    n_origins: self.count[k],
                    msd: self.r2[k] / c,
                    r4: self.r4[k] / c,
                }
            })
            .collect()
    }

    /// F_incoh per shell and lag ([`CorrelationRows`] without `stderr`). None without F_incoh.
    pub fn fs_rows(&self) -> Option<CorrelationRows> {
        let (g, _) = self.fs.as_ref()?;
        let lags = self.lags();
        let ns = g.shells.len();
        let mut rows = CorrelationRows::default();
        for (s, sh) in g.shells.iter().enumerate() {
            for k in 0..lags.len() {
                if self.count[k] == 0 {
                    continue;
                }
                let c = self.count[k] as f64;
                let acc = self.fs_acc[k * ns + s];
                rows.push(sh.key(), lags[k], self.count[k], acc[0] / c, acc[1] / c);
            }
        }
        Some(rows)
    }

    /// ψ(τ) at τ = 0 and on the lag ladder ([`VacfRow`]); lags no origin reached are left out.
    /// None without `vacf`.
    pub fn vacf_rows(&self) -> Option<Vec<VacfRow>> {
        let v = self.vacf.as_ref()?;
        let mut rows = Vec::new();
        if v.zero_count > 0 {
            rows.push(VacfRow {
                t: 0.0,
                n_origins: v.zero_count,
                value: v.zero / v.zero_count as f64,
            });
        }
        let lags = self.lags();
        for k in (0..lags.len()).filter(|&k| self.count[k] > 0) {
            rows.push(VacfRow {
                t: lags[k],
                n_origins: self.count[k],
                value: v.acc[k] / self.count[k] as f64,
            });
        }
        Some(rows)
    }

    /// The configuration.
    pub fn config(&self) -> &SelfConfig {
        &self.cfg
    }
}

/// (1/3N) Σ_i a_i·b_i.
fn dot_mean(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    let s: f64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| x[0] * y[0] + x[1] * y[1] + x[2] * y[2])
        .sum();
    s / (3 * a.len()) as f64
}

/// The accumulated part of a [`SelfCorrelator`] (its checkpoint): the origins still open, the
/// sums per lag and the VACF's.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
struct SelfState {
    next_origin: u64,
    origins: Vec<Origin>,
    count: Vec<u64>,
    r2: Vec<f64>,
    r4: Vec<f64>,
    fs_acc: Vec<C64>,
    /// (Σ ψ per lag, Σ ψ(0), origins of ψ(0)).
    vacf: Option<(Vec<f64>, f64, u64)>,
}

impl Observer for SelfCorrelator {
    fn save_state(&self) -> Option<Vec<u8>> {
        Some(encode_state(&SelfState {
            next_origin: self.next_origin,
            origins: self.origins.clone(),
            count: self.count.clone(),
            r2: self.r2.clone(),
            r4: self.r4.clone(),
            fs_acc: self.fs_acc.clone(),
            vacf: self
                .vacf
                .as_ref()
                .map(|v| (v.acc.clone(), v.zero, v.zero_count)),
        }))
    }

    fn restore_state(&mut self, bytes: &[u8]) -> Result<(), String> {
        let s: SelfState = decode_state(bytes)?;
        let fits = s.count.len() == self.count.len()
            && s.r2.len() == self.r2.len()
            && s.r4.len() == self.r4.len()
            && s.fs_acc.len() == self.fs_acc.len()
            && s.vacf.is_some() == self.vacf.is_some()
            && s.origins.iter().all(|o| {
                o.pos.len() == self.n
                    && o.next < self.lag_ticks.len()
                    && (o.vel.is_empty() || o.vel.len() == self.n)
            });
        if !fits {
            return Err("the saved self correlator has another lag ladder, N or q shells".into());
        }
        self.next_origin = s.next_origin;
        self.origins = s.origins;
        self.count = s.count;
        self.r2 = s.r2;
        self.r4 = s.r4;
        self.fs_acc = s.fs_acc;
        if let (Some(v), Some((acc, zero, zero_count))) = (self.vacf.as_mut(), s.vacf) {
            if acc.len() != v.acc.len() {
                return Err("the saved VACF has another lag ladder".into());
            }
            v.acc = acc;
            v.zero = zero;
            v.zero_count = zero_count;
        }
        Ok(())
    }

    fn next_sample_time(&self) -> Option<f64> {
        self.next_tick().map(|k| k as f64 * self.cfg.lag_min)
    }

    fn needs(&self) -> Needs {
        Needs {
            pos: false,
            unwrapped: true,
            vel: self.vacf.is_some(),
        }
    }

    fn observe(&mut self, snap: &Snapshot<'_>) {
        let Some(k) = self.next_tick() else { return };
        debug_assert_eq!(snap.t, k as f64 * self.cfg.lag_min);
        // The arrays of `needs` (an empty one would give zero displacements or VACF silently).
        assert_eq!(
            snap.unwrapped.len(),
            self.n,
            "self part: no unwrapped positions"
        );
        assert!(
            self.vacf.is_none() || snap.vel.len() == self.n,
            "self part: no velocities for the VACF"
        );
        if k == self.next_origin && k <= self.last_origin {
            let mut buf = self.pool.pop().unwrap_or_default();
            buf.clear();
            buf.extend_from_slice(snap.unwrapped);
            let mut vbuf = Vec::new();
            if let Some(v) = &mut self.vacf {
                vbuf = v.pool.pop().unwrap_or_default();
                vbuf.clear();
                vbuf.extend_from_slice(snap.vel);
                v.zero += dot_mean(snap.vel, snap.vel);
                v.zero_count += 1;
            }
            self.origins.push(Origin {
                tick0: k,
                next: 0,
                pos: buf,
                vel: vbuf,
            });
            self.next_origin += self.origin_ticks;
        }
        let mut oi = 0;
        while oi < self.origins.len() {
            let o = &self.origins[oi];
            if o.tick0 + self.lag_ticks[o.next] == k {
                self.evaluate(oi, snap.unwrapped, snap.vel);
                let o = &mut self.origins[oi];
                o.next += 1;
                if o.next == self.lag_ticks.len() {
                    let o = self.origins.remove(oi);
                    self.pool.push(o.pos);
                    if let Some(v) = &mut self.vacf {
                        v.pool.push(o.vel);
                    }
                    continue;
                }
            }
            oi += 1;
        }
    }
}
