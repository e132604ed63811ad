//! Collective part (paper, Sec. IV): density and longitudinal-current modes, their time
//! correlations over all time origins, the static structure factor and the spectra.
//!
//! # Quantities (per lattice vector q of a shell, N particles, m = 1)
//! - ρ_q(t) = Σ_j exp(i q·r_j(t)),   j_q(t) = Σ_j (q̂·v_j(t)) exp(i q·r_j(t))
//! - `fqt`: F(q,τ) = ⟨ρ_q(t+τ) ρ_q(t)*⟩/N = ⟨ρ_q(t+τ) ρ_−q(t)⟩/N, averaged over all origins t
//!   ([`super::correlate`], unbiased per lag) and over the n_vectors vectors of the shell.
//!   `value` = Re F, `im` = Im F (zero up to noise: F is real for a stationary, time-reversal
//!   symmetric state), `stderr` = standard deviation over the vectors of the per-vector Re F,
//!   divided by √n_vectors (vectors of one shell are nearly independent; NaN for one vector).
//! - `cl`: C_l(q,τ) = ⟨j_q(t+τ) j_q(t)*⟩/N = ⟨(1/N) Σ_ij (q̂·v_i)(q̂·v_j) e^{iq·(r_i(t+τ)−r_j(t))}⟩,
//!   the paper's definition (q·v)²/q² = (q̂·v)²; C_l(q,0) = T/m and C_l = −(1/q²) ∂²F/∂τ².
//! - `ct`: C_T(q,τ) = ½ Σ_{k=1,2} ⟨j_{T,k}(q,t+τ) j_{T,k}(q,t)*⟩/N with j_{T,k} = Σ_j (e_k·v_j)
//!   exp(i q·r_j) for the two unit vectors e₁, e₂ ⊥ q ([`super::phase::transverse_basis`]): the
//!   transverse current correlation per component (the trace of the transverse projector over
//!   two, so independent of the choice of e₁, e₂). C_T(q,0) = T/m in equilibrium, and
//!   C_l(q,0) + 2 C_T(q,0) = ⟨|Σ_j v_j e^{iq·r_j}|²⟩/N = 3T/m; C_T(q,t) decays like
//!   exp(−ν q² t) in the hydrodynamic limit (ν the kinematic shear viscosity). `stderr` is over
//!   the shell's vectors of the per-vector mean of the two components.
//! - `sq`: S(q) = F(q,0) (per particle; → 1 at large q), with `n_samples` and `stderr`.
//! - `sqw`, `clw`, `ctw`: S(q,ω) = ∫dt e^{iωt} F(q,t), C_l(q,ω) and C_T(q,ω) likewise
//!   ([`super::spectrum`], no 1/2π),
//!   from Re F and Re C_l, with the window in column `window`; the unwindowed spectrum is always
//!   written, the chosen window (if not `none`) in addition.
//!
//! # Sampling plan (per shell s at |q| = q_s; r_s = max(1, q_ref/q_s), q_ref = 3 default)
//! Samples are taken at t = k·`sample_dt`, k = 0, 1, …; shell s is sampled every
//! stride_s = ⌊r_s⌋ samples with `interval_scaling = inv-q` (a fixed number of samples per
//! sound period 2π/(c q) below q_ref), every sample with `fixed`. Its maximum lag is
//! T_s = min(`max_lag`·r_s², `max_lag_cap`) with `lag_scaling = inv-q2` (diffusive decay
//! ∝ 1/(D q²)), `max_lag` with `fixed`; in samples M_s = max(1, round(T_s/(stride_s·sample_dt))).
//! The plan of a shell depends only on its own q (not on the other requested q): q_s is the
//! exact |q| of a pure shell and the requested centre of a bin. A bin's mean |q| sits anywhere
//! within half a bin width of its centre, so a plan from the mean changed with N and η (the
//! paper's q = 1.5 = q_ref/2 had means 1.503 and 1.509 at N = 10⁴, η = 0.05 and 0.2, so stride
//! ⌊1.996⌋ = 1 instead of 2: twice the samples the rule asks for, with the same errors, see
//! "Efficiency"); a pure shell's q can lie further from the request (0.677 for 0.6 at N = 864,
//! η = 0.2) and its own q sets the plan. For shells
//! above q_ref choose sample-dt ≲ 0.3/q (F(q,t) decays in ≈ 1/(q v_th)).
//! A sample costs O(N·Σ_{due shells} n_vectors) ([`super::phase`]) plus O(log P) per vector for the
//! correlation.
//!
//! # Efficiency (how the defaults were chosen)
//! N = 10⁴, η = 0.1, ε = 0.9, ten q bins 0.2 … 3.0, `fqt,cl`, t_run = 50, max-lag 5 at q_ref,
//! inv-q / inv-q2 scalings; overhead = observation CPU / simulation CPU (0.75–1.1 s here);
//! error = stderr over vectors, averaged over lags and shells; FOM = 1/(error² · total CPU),
//! relative to the best:
//!
//! | cap | sample-dt | overhead % | err F | err C_l | FOM F | FOM C_l |
//! |---|---|---|---|---|---|---|
//! | 12 | 0.05 | 154 | 0.0199 | 0.0323 | 0.38 | 0.42 |
//! | 12 | 0.1 | 88 | 0.0199 | 0.0329 | 0.56 | 0.61 |
//! | 12 | 0.2 | 43 | 0.0198 | 0.0334 | 0.73 | 0.76 |
//! | 48 | 0.05 | 313 | 0.0129 | 0.0213 | 0.51 | 0.55 |
//! | 48 | 0.1 | 162 | 0.0129 | 0.0219 | 0.80 | 0.82 |
//! | 48 | 0.2 | 86 | 0.0128 | 0.0220 | 1.00 | 1.00 |
//! | 192 | 0.05 | 940 | 0.0101 | 0.0172 | 0.27 | 0.27 |
//! | 192 | 0.1 | 513 | 0.0100 | 0.0178 | 0.48 | 0.46 |
//! | 192 | 0.2 | 249 | 0.0099 | 0.0177 | 0.86 | 0.79 |
//!
//! The error hardly depends on the interval (origins closer than the correlation time are
//! redundant) and falls more slowly than 1/√cap (the small-q shells hold fewer vectors than the
//! cap). The best error per CPU second is cap 48 with dt 0.2; the default dt is 0.1 (FOM 0.8),
//! which keeps ≈ 15 samples per sound period at q = 3 for the spectra.
//!
//! The stride from the requested q instead of the bin's mean (issue 12): at the paper-collective
//! settings (N = 10⁴, η = 0.05, ε = 0.9, 13 shells 0.2 … 3, `fqt,cl,sqw,clw`, sample-dt 0.1,
//! max-lag 10, 40 time units) the q = 1.5 shell went from every sample to every other (its mean
//! is 1.503). Over 16 seeds, the same trajectories observed both ways: the run-to-run standard
//! deviation of F(1.5, t) and C_l(1.5, t) on the common lags was 0.0135 / 0.0142 with every
//! sample and 0.0134 / 0.0141 with every other (ratio 0.998 / 0.989, each ± 18 % for 15 degrees
//! of freedom), the two estimates of one run differed by 0.0001 / 0.0008 (a hundredth of that
//! spread), ω_max(1.5) of C_l(q,ω) was the same in every run, and observing took 8 % less time.
//!
//! # Memory
//! Per vector and per requested function (ρ for fqt/sq/sqw, j for cl/clw, twice for ct/ctw):
//! 16·(P_s + M_s + 1) bytes, P_s the power of two ≥ 2(M_s + 1) ([`super::correlate`]);
//! independent of N and of the run length.

use super::correlate::{BlockCorrelator, BlockState};
use super::error::ObserveError;
use super::phase::{C64, PhaseKernel};
use super::qgrid::QGrid;
use super::spectrum::{Window, spectrum};
use crate::schema::{CorrelationRows, SpectrumRows, StaticRow};
use crate::sim::observer::{decode_state, encode_state};
use crate::sim::{Needs, Observer, Snapshot};

/// Default base sample interval (at q ≥ q_ref); see the efficiency table in the module docs.
pub const DEFAULT_SAMPLE_DT: f64 = 0.1;
/// Default maximum lag at q ≥ q_ref.
pub const DEFAULT_MAX_LAG: f64 = 10.0;
/// Default reference |q| of the interval and lag scalings.
pub const DEFAULT_Q_REF: f64 = 3.0;

/// How the sample interval of a shell depends on its |q|.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize, clap::ValueEnum,
)]
#[serde(rename_all = "kebab-case")]
pub enum IntervalScaling {
    /// Every shell every `sample_dt`.
    Fixed,
    /// stride ⌊q_ref/q⌋: the interval grows like 1/q.
    #[value(name = "inv-q")]
    InvQ,
}

/// How the maximum lag of a shell depends on its |q|.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize, clap::ValueEnum,
)]
#[serde(rename_all = "kebab-case")]
pub enum LagScaling {
    /// Every shell up to `max_lag`.
    Fixed,
    /// max_lag·(q_ref/q)², capped: the lag grows like 1/q².
    #[value(name = "inv-q2")]
    InvQ2,
}

/// Configuration of the collective part.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CollectiveConfig {
    /// Base sample interval (> 0), used for shells with q ≥ q_ref.
    pub sample_dt: f64,
    /// Maximum lag for shells with q ≥ q_ref (≥ sample_dt).
    pub max_lag: f64,
    /// Reference |q| of the scalings (> 0).
    pub q_ref: f64,
    /// Upper bound of any shell's maximum lag.
    pub max_lag_cap: f64,
    /// Sample interval versus q.
    pub interval_scaling: IntervalScaling,
    /// Maximum lag versus q.
    pub lag_scaling: LagScaling,
    /// Production duration: no sample after it.
    pub t_run: f64,
    /// Window of the spectra (besides the unwindowed one).
    pub window: Window,
}

impl CollectiveConfig {
    /// Defaults for a production of length `t_run`: dt = 0.1 and lag min(10, t_run/4) at
    /// q ≥ q_ref = 3, the interval growing like 1/q and the lag like 1/q² below q_ref (lag capped
    /// at t_run/4), no window.
    pub fn for_run(t_run: f64) -> CollectiveConfig {
        let max_lag = DEFAULT_MAX_LAG.min(0.25 * t_run).max(DEFAULT_SAMPLE_DT);
        CollectiveConfig {
            sample_dt: DEFAULT_SAMPLE_DT,
            max_lag,
            q_ref: DEFAULT_Q_REF,
            max_lag_cap: (0.25 * t_run).max(max_lag),
            interval_scaling: IntervalScaling::InvQ,
            lag_scaling: LagScaling::InvQ2,
            t_run,
            window: Window::None,
        }
    }

    /// Check ranges.
    pub fn validate(&self) -> Result<(), ObserveError> {
        ObserveError::positive("sample-dt", self.sample_dt)?;
        ObserveError::at_least("max-lag", self.max_lag, "sample-dt", self.sample_dt)?;
        ObserveError::positive("q-ref", self.q_ref)?;
        ObserveError::at_least("max-lag-cap", self.max_lag_cap, "max-lag", self.max_lag)?;
        ObserveError::positive("t-run", self.t_run)
    }
}

/// One shell's correlation after the average over vectors.
#[derive(Debug)]
struct Reduced {
    t: Vec<f64>,
    n_origins: Vec<u64>,
    re: Vec<f64>,
    im: Vec<f64>,
    stderr: Vec<f64>,
}

#[derive(Debug)]
struct ShellPlan {
    stride: u64,
    v0: usize,
    nv: usize,
    rho: Option<BlockCorrelator>,
    cur: Option<BlockCorrelator>,
    /// Transverse currents: channels 2v, 2v + 1 are j_T1, j_T2 of vector v.
    trn: Option<BlockCorrelator>,
}

/// Which function of the phase sums a table is made of.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    /// ρ_q: F(q,t), S(q), S(q,ω).
    Density,
    /// j_q: C_l(q,t), C_l(q,ω).
    Longitudinal,
    /// j_T1, j_T2: C_T(q,t), C_T(q,ω).
    Transverse,
}

/// The collective correlator (an [`Observer`]).
#[derive(Debug)]
pub struct CollectiveCorrelator {
    cfg: CollectiveConfig,
    grid: QGrid,
    kernel: PhaseKernel,
    n: usize,
    plans: Vec<ShellPlan>,
    k: u64,
    k_last: u64,
    active: Vec<bool>,
    rho_tmp: Vec<C64>,
    cur_tmp: Vec<C64>,
    trn_tmp: Vec<C64>,
    want_rho: bool,
    want_cur: bool,
    want_trn: bool,
}

impl CollectiveCorrelator {
    /// A collective correlator on the shells of `grid`; `want_rho` enables F(q,t), S(q), S(q,ω),
    /// `want_cur` enables C_l(q,t), C_l(q,ω). Only what is enabled is computed.
    pub fn new(
        cfg: CollectiveConfig,
        n: usize,
        grid: QGrid,
        want_rho: bool,
        want_cur: bool,
    ) -> Result<CollectiveCorrelator, ObserveError> {
        Self::with_transverse(cfg, n, grid, want_rho, want_cur, false)
    }

    /// As [`CollectiveCorrelator::new`]; `want_trn` also enables C_T(q,t), C_T(q,ω).
    pub fn with_transverse(
        cfg: CollectiveConfig,
        n: usize,
        grid: QGrid,
        want_rho: bool,
        want_cur: bool,
        want_trn: bool,
    ) -> Result<CollectiveCorrelator, ObserveError> {
        cfg.validate()?;
        let sets: Vec<Vec<[i32; 3]>> = grid.shells.iter().map(|s| s.n.clone()).collect();
        let kernel = PhaseKernel::new(&sets);
        let mut plans = Vec::new();
        let mut v0 = 0;
        for sh in &grid.shells {
            // r_s = max(1, q_ref/q_s), q_s the centre of a bin or the exact |q| of a pure shell
            // (module docs): shells above q_ref keep the base plan.
            let q_s = if sh.pure_n2.is_some() {
                sh.q_mean
            } else {
                sh.q_target
            };
            let ratio = (cfg.q_ref / q_s).max(1.0);
            let stride = match cfg.interval_scaling {
                IntervalScaling::Fixed => 1,
                IntervalScaling::InvQ => ((ratio + 1e-9).floor() as u64).max(1),
            };
            let lag = match cfg.lag_scaling {
                LagScaling::Fixed => cfg.max_lag,
                LagScaling::InvQ2 => (cfg.max_lag * ratio * ratio).min(cfg.max_lag_cap),
            };
            let m = ((lag / (stride as f64 * cfg.sample_dt)).round() as usize).max(1);
            let nv = sh.n.len();
            plans.push(ShellPlan {
                stride,
                v0,
                nv,
                rho: want_rho.then(|| BlockCorrelator::new(nv, m)),
                cur: want_cur.then(|| BlockCorrelator::new(nv, m)),
                trn: want_trn.then(|| BlockCorrelator::new(2 * nv, m)),
            });
            v0 += nv;
        }
        let nvt = kernel.n_vectors();
        let k_last = (cfg.t_run / cfg.sample_dt).floor() as u64;
        Ok(CollectiveCorrelator {
            active: vec![false; plans.len()],
            cfg,
            grid,
            kernel,
            n,
            plans,
            k: 0,
            k_last,
            rho_tmp: vec![[0.0; 2]; nvt],
            cur_tmp: vec![[0.0; 2]; if want_cur || want_trn { nvt } else { 0 }],
            trn_tmp: vec![[0.0; 2]; if want_trn { 2 * nvt } else { 0 }],
            want_rho,
            want_cur,
            want_trn,
        })
    }

    /// Bytes held by the correlators (see the module docs).
    pub fn memory_bytes(&self) -> usize {
        self.plans
            .iter()
            .map(|p| {
                [&p.rho, &p.cur, &p.trn]
                    .iter()
                    .map(|c| c.as_ref().map_or(0, |c| c.memory_bytes()))
                    .sum::<usize>()
            })
            .sum()
    }

    /// The shells.
    pub fn grid(&self) -> &QGrid {
        &self.grid
    }

    /// Per shell: (stride in samples, maximum lag in samples).
    pub fn plan(&self) -> Vec<(u64, usize)> {
        self.plans
            .iter()
            .map(|p| {
                let c = p.rho.as_ref().or(p.cur.as_ref()).or(p.trn.as_ref());
                let m = c.map_or(0, |c| c.max_lag());
                (p.stride, m)
            })
            .collect()
    }

    /// Process what is buffered; call once after the run, before the tables.
    pub fn finish(&mut self) {
        for p in &mut self.plans {
            for c in [&mut p.rho, &mut p.cur, &mut p.trn].into_iter().flatten() {
                c.finish();
            }
        }
    }

    /// Per shell: lag times, n_origins, mean Re, mean Im, stderr of Re, normalised by 1/N (for
    /// the transverse currents, per vector the mean of its two components first).
    fn reduce(&self, kind: Kind) -> Vec<Reduced> {
        let nf = self.n as f64;
        self.plans
            .iter()
            .map(|p| {
                let c = match kind {
                    Kind::Density => p.rho.as_ref(),
                    Kind::Longitudinal => p.cur.as_ref(),
                    Kind::Transverse => p.trn.as_ref(),
                }
                .expect("reduce only requested functions");
                let dt = p.stride as f64 * self.cfg.sample_dt;
                let counts = c.counts();
                let lags = counts.iter().take_while(|&&n| n > 0).count();
                let mut s = vec![0.0; lags];
                let mut s2 = vec![0.0; lags];
                let mut si = vec![0.0; lags];
                for v in 0..p.nv {
                    let (re, im): (Vec<f64>, Vec<f64>) = if kind == Kind::Transverse {
                        let (a, b) = (c.channel(2 * v), c.channel(2 * v + 1));
                        (0..lags)
                            .map(|k| (0.5 * (a[k][0] + b[k][0]), 0.5 * (a[k][1] + b[k][1])))
                            .unzip()
                    } else {
                        let z = c.channel(v);
                        (0..lags).map(|k| (z[k][0], z[k][1])).unzip()
                    };
                    for k in 0..lags {
                        let r = re[k] / nf;
                        s[k] += r;
                        s2[k] += r * r;
                        si[k] += im[k] / nf;
                    }
                }
                let nv = p.nv as f64;
                let mean: Vec<f64> = s.iter().map(|v| v / nv).collect();
                let im: Vec<f64> = si.iter().map(|v| v / nv).collect();
                let se: Vec<f64> = (0..lags)
                    .map(|k| {
                        if p.nv < 2 {
                            f64::NAN
                        } else {
                            let var = (s2[k] - nv * mean[k] * mean[k]).max(0.0) / (nv - 1.0);
                            (var / nv).sqrt()
                        }
                    })
                    .collect();
                let t = (0..lags).map(|k| k as f64 * dt).collect();
                Reduced {
                    t,
                    n_origins: counts[..lags].to_vec(),
                    re: mean,
                    im,
                    stderr: se,
                }
            })
            .collect()
    }

    fn time_rows(&self, kind: Kind) -> CorrelationRows {
        let red = self.reduce(kind);
        let mut rows = CorrelationRows::default();
        for (sh, r) in self.grid.shells.iter().zip(&red) {
            for k in 0..r.t.len() {
                rows.push_with_error(
                    sh.key(),
                    r.t[k],
                    r.n_origins[k],
                    (r.re[k], r.im[k]),
                    r.stderr[k],
                );
            }
        }
        rows
    }

    fn spectrum_rows(&self, kind: Kind) -> SpectrumRows {
        let red = self.reduce(kind);
        let mut windows = vec![Window::None];
        if self.cfg.window != Window::None {
            windows.push(self.cfg.window);
        }
        let mut rows = SpectrumRows::default();
        for ((sh, r), p) in self.grid.shells.iter().zip(&red).zip(&self.plans) {
            let dt = p.stride as f64 * self.cfg.sample_dt;
            for win in &windows {
                let (omega, value) = spectrum(&r.re, dt, *win);
                rows.push_spectrum(sh.key(), &win.label(), &omega, &value);
            }
        }
        rows
    }

    /// F(q,t) per shell and lag, with the standard error over the shell's vectors.
    pub fn fqt_rows(&self) -> Option<CorrelationRows> {
        self.want_rho.then(|| self.time_rows(Kind::Density))
    }

    /// C_l(q,t), as [`CollectiveCorrelator::fqt_rows`].
    pub fn cl_rows(&self) -> Option<CorrelationRows> {
        self.want_cur.then(|| self.time_rows(Kind::Longitudinal))
    }

    /// C_T(q,t), as [`CollectiveCorrelator::fqt_rows`] (module docs).
    pub fn ct_rows(&self) -> Option<CorrelationRows> {
        self.want_trn.then(|| self.time_rows(Kind::Transverse))
    }

    /// S(q) = F(q,0) per shell (shells without a sample are left out).
    pub fn sq_rows(&self) -> Option<Vec<StaticRow>> {
        if !self.want_rho {
            return None;
        }
        let red = self.reduce(Kind::Density);
        let rows = self
            .grid
            .shells
            .iter()
            .zip(&red)
            .filter(|(_, r)| !r.t.is_empty());
        Some(
            rows.map(|(sh, r)| StaticRow {
                shell: sh.key(),
                n_samples: r.n_origins[0],
                value: r.re[0],
                stderr: r.stderr[0],
            })
            .collect(),
        )
    }

    /// S(q,ω) per shell, window and ω.
    pub fn sqw_rows(&self) -> Option<SpectrumRows> {
        self.want_rho.then(|| self.spectrum_rows(Kind::Density))
    }

    /// C_l(q,ω), as [`CollectiveCorrelator::sqw_rows`].
    pub fn clw_rows(&self) -> Option<SpectrumRows> {
        self.want_cur
            .then(|| self.spectrum_rows(Kind::Longitudinal))
    }

    /// C_T(q,ω), as [`CollectiveCorrelator::sqw_rows`].
    pub fn ctw_rows(&self) -> Option<SpectrumRows> {
        self.want_trn.then(|| self.spectrum_rows(Kind::Transverse))
    }

    /// The configuration.
    pub fn config(&self) -> &CollectiveConfig {
        &self.cfg
    }
}

/// The accumulated part of a [`CollectiveCorrelator`] (its checkpoint): the sample counter and,
/// per shell, its density, longitudinal and transverse correlators.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
struct CollectiveState {
    k: u64,
    shells: Vec<[Option<BlockState>; 3]>,
}

impl Observer for CollectiveCorrelator {
    fn needs(&self) -> Needs {
        Needs {
            pos: true,
            unwrapped: false,
            vel: self.want_cur || self.want_trn,
        }
    }

    fn save_state(&self) -> Option<Vec<u8>> {
        let shells = self
            .plans
            .iter()
            .map(|p| [&p.rho, &p.cur, &p.trn].map(|c| c.as_ref().map(|c| c.state())))
            .collect();
        Some(encode_state(&CollectiveState { k: self.k, shells }))
    }

    fn restore_state(&mut self, bytes: &[u8]) -> Result<(), String> {
        let s: CollectiveState = decode_state(bytes)?;
        if s.shells.len() != self.plans.len() {
            return Err(format!(
                "the saved collective correlator has {} shells, this one {}",
                s.shells.len(),
                self.plans.len()
            ));
        }
        for (p, saved) in self.plans.iter_mut().zip(&s.shells) {
            for (c, st) in [&mut p.rho, &mut p.cur, &mut p.trn].into_iter().zip(saved) {
                match (c, st) {
                    (Some(c), Some(st)) => c.set_state(st)?,
                    (None, None) => {}
                    _ => {
                        return Err(
                            "the saved collective correlator measures other functions".into()
                        );
                    }
                }
            }
        }
        self.k = s.k;
        Ok(())
    }

    fn next_sample_time(&self) -> Option<f64> {
        (self.k <= self.k_last).then_some(self.k as f64 * self.cfg.sample_dt)
    }

    fn observe(&mut self, snap: &Snapshot<'_>) {
        debug_assert_eq!(snap.t, self.k as f64 * self.cfg.sample_dt);
        let k = self.k;
        for (a, p) in self.active.iter_mut().zip(&self.plans) {
            *a = k.is_multiple_of(p.stride);
        }
        for (a, p) in self.active.iter().zip(&self.plans) {
            if *a {
                self.rho_tmp[p.v0..p.v0 + p.nv].fill([0.0; 2]);
                if !self.cur_tmp.is_empty() {
                    self.cur_tmp[p.v0..p.v0 + p.nv].fill([0.0; 2]);
                }
                if self.want_trn {
                    self.trn_tmp[2 * p.v0..2 * (p.v0 + p.nv)].fill([0.0; 2]);
                }
            }
        }
        if self.want_trn {
            self.kernel.accumulate_transverse(
                snap.pos,
                snap.vel,
                snap.box_l,
                &self.active,
                &mut self.rho_tmp,
                &mut self.cur_tmp,
                &mut self.trn_tmp,
            );
        } else {
            let vel = self.want_cur.then_some(snap.vel);
            self.kernel.accumulate(
                snap.pos,
                vel,
                snap.box_l,
                &self.active,
                &mut self.rho_tmp,
                &mut self.cur_tmp,
            );
        }
        for (a, p) in self.active.iter().zip(&mut self.plans) {
            if !*a {
                continue;
            }
            if let Some(c) = &mut p.rho {
                c.push(&self.rho_tmp[p.v0..p.v0 + p.nv]);
            }
            if let Some(c) = &mut p.cur {
                c.push(&self.cur_tmp[p.v0..p.v0 + p.nv]);
            }
            if let Some(c) = &mut p.trn {
                c.push(&self.trn_tmp[2 * p.v0..2 * (p.v0 + p.nv)]);
            }
        }
        // Next sample index at which some shell is due (bounded by the smallest stride).
        self.k += 1;
        while !self.plans.iter().any(|p| self.k.is_multiple_of(p.stride)) {
            self.k += 1;
        }
    }
}

#[cfg(test)]
mod plan_tests {
    use super::*;

    #[test]
    fn sampling_plan_scales_with_the_configured_q_ref() {
        // L = 2π: the lattice spacing is 1, so the shells sit at |q| = 1 and 2 exactly.
        let l = 2.0 * std::f64::consts::PI;
        let grid = QGrid::new(
            l,
            &[1.0, 2.0],
            &super::super::qgrid::ShellOptions::bins(Some(0.2), 48),
        )
        .unwrap();
        let cfg = CollectiveConfig {
            sample_dt: 0.1,
            max_lag: 1.0,
            max_lag_cap: 100.0,
            ..CollectiveConfig::for_run(400.0)
        };
        // q_ref = 3 (default): r = 3 and 1.5, strides ⌊r⌋ = 3 and 1, lags 1·r² = 9 and 2.25.
        let c = CollectiveCorrelator::new(cfg.clone(), 100, grid.clone(), true, false).unwrap();
        assert_eq!(c.plan(), vec![(3, 30), (1, 23)]);
        // Shells above q_ref keep the base plan (r = max(1, q_ref/q)).
        let low = CollectiveConfig { q_ref: 1.5, ..cfg };
        let c = CollectiveCorrelator::new(low, 100, grid, true, false).unwrap();
        assert_eq!(c.plan(), vec![(1, 23), (1, 10)]);
    }

    #[test]
    fn sampling_plan_follows_a_bins_centre_and_a_pure_shells_q() {
        // N = 10⁴ at η = 0.05 (L = 47.13): the bin requested at q = 1.5 = q_ref/2 has its mean
        // a hair above 1.5, so a plan from the mean would give stride ⌊1.996⌋ = 1.
        let l = crate::sim::geometry::PeriodicBox::side_for(10_000, 0.05);
        let grid = QGrid::new(
            l,
            &[1.5],
            &super::super::qgrid::ShellOptions::bins(None, 48),
        )
        .unwrap();
        assert!(grid.shells[0].q_mean > 1.5);
        let cfg = CollectiveConfig {
            sample_dt: 0.1,
            max_lag: 10.0,
            max_lag_cap: 10.0,
            ..CollectiveConfig::for_run(400.0)
        };
        let c = CollectiveCorrelator::new(cfg.clone(), 10_000, grid, true, false).unwrap();
        // Stride 2 samples; lag min(10·2², 10) = 10 time units = 50 strides.
        assert_eq!(c.plan(), vec![(2, 50)]);
        // A pure shell's own |q| sets its plan: requested at 0.6, it is |n|² = 2 at 0.677 for
        // N = 864, η = 0.2, stride ⌊3/0.677⌋ = 4 (from the request it would be 5).
        let l = crate::sim::geometry::PeriodicBox::side_for(864, 0.2);
        let pure = super::super::qgrid::ShellOptions {
            dq: None,
            pure_q_max: 1.0,
            cap: 48,
        };
        let grid = QGrid::new(l, &[0.6], &pure).unwrap();
        assert_eq!(grid.shells[0].pure_n2, Some(2));
        let c = CollectiveCorrelator::new(cfg, 864, grid, true, false).unwrap();
        assert_eq!(c.plan()[0].0, 4);
    }
}
