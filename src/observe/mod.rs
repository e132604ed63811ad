//! Correlation functions computed on the fly during production (paper, Secs. III–IV), returned
//! as typed results ([`crate::schema::ObservableRows`]).
//!
//! Nothing is dumped: the correlators are [`Observer`]s fed by the engine
//! at exact sample times, and only the requested observables are computed.
//!
//! | name | file | what | module |
//! |---|---|---|---|
//! | `msd` | `msd.parquet` | ⟨Δr²(t)⟩, ⟨Δr⁴(t)⟩, α₂(t) | [`selfpart`] |
//! | `fs` | `fs.parquet` | F_incoh(q,t) (Eq. fqtdef) | [`selfpart`] |
//! | `fqt` | `fqt.parquet` | F(q,t) = ⟨ρ_q(t)ρ_−q(0)⟩/N | [`collective`] |
//! | `cl` | `cl.parquet` | C_l(q,t) = ⟨j_q(t)j_−q(0)⟩/N | [`collective`] |
//! | `sq` | `sq.parquet` | S(q) = F(q,0) | [`collective`] |
//! | `sqw` | `sqw.parquet` | S(q,ω) = ∫dt e^{iωt} F(q,t) | [`spectrum`] |
//! | `clw` | `clw.parquet` | C_l(q,ω) = ∫dt e^{iωt} C_l(q,t) | [`spectrum`] |
//! | `ct` | `ct.parquet` | C_T(q,t), transverse current per component | [`collective`] |
//! | `ctw` | `ctw.parquet` | C_T(q,ω) = ∫dt e^{iωt} C_T(q,t) | [`spectrum`] |
//! | `vacf` | `vacf.parquet` | ψ(t) = ⟨v_i(t)·v_i(0)⟩/3 | [`selfpart`] |
//!
//! Every table starts with the columns (eta, eps, n, seed, run) of [`RunMeta`]; the q tables then
//! carry (q_target, q, n_vectors): the requested |q|, the mean |q| of the shell's lattice vectors
//! and their number ([`qgrid`]). Units m = a = T = 1. The conventions are also written into each
//! file's Parquet key–value metadata ([`Correlators::results`]); [`crate::schema`] defines the
//! columns.
//!
//! Cost: only what is requested runs (msd alone is ≈ 1 % of the simulation; `fs` evaluates
//! O(N·n_vectors) per (origin, lag); `fqt`/`sq`/`sqw` need ρ_q, `cl`/`clw` add j_q, `ct`/`ctw`
//! add the two transverse currents; `vacf` stores the velocities of each origin). The
//! measured figures and the efficiency table behind the defaults are in [`phase`] and
//! [`collective`]; [`Timed`] measures the time spent in the observers (the engine's own cost
//! of streaming all particles to a sample time, ≈ 6 ns per particle per sample, is not
//! included).
//!
//! Layers: [`qgrid`] (shells), [`phase`] (ρ_q, j_q by the lattice recurrence), [`correlate`]
//! (FFT correlation over all origins), [`spectrum`] (mirrored real FFT, windows), [`selfpart`],
//! [`collective`], and [`Correlators`], which bundles what a run asks for into one observer.

pub mod collective;
pub mod correlate;
pub mod error;
pub mod phase;
pub mod qgrid;
pub mod selfpart;
pub mod settings;
pub mod spectrum;

pub use collective::{CollectiveConfig, CollectiveCorrelator, IntervalScaling, LagScaling};
pub use error::ObserveError;
pub use qgrid::{DEFAULT_PURE_Q_MAX, QGrid, Shell, ShellOptions};
pub use selfpart::{SelfConfig, SelfCorrelator};
pub use settings::ObserveSettings;
pub use spectrum::Window;

use crate::schema::ObservableRows;
use crate::sim::{Needs, Observer, Snapshot};
use serde::{Deserialize, Serialize};

/// Default cap on vectors per shell of the collective part.
pub const DEFAULT_Q_CAP: usize = 48;
/// Default cap on vectors per shell of the self part.
pub const DEFAULT_SELF_Q_CAP: usize = 12;

/// One observable a run can be asked for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Observable {
    /// Mean-square displacement, ⟨Δr⁴⟩ and α₂.
    Msd,
    /// Incoherent intermediate scattering function.
    Fs,
    /// Coherent intermediate scattering function.
    Fqt,
    /// Longitudinal current correlation.
    Cl,
    /// Static structure factor.
    Sq,
    /// Dynamic structure factor.
    Sqw,
    /// Longitudinal current spectrum.
    Clw,
    /// Transverse current correlation.
    Ct,
    /// Transverse current spectrum.
    Ctw,
    /// Velocity autocorrelation function.
    Vacf,
}

impl Observable {
    /// The allowed names, for messages.
    pub const ALLOWED: &'static str = "msd, fs, fqt, cl, sq, sqw, clw, ct, ctw, vacf, all";

    /// All observables.
    pub const ALL: [Observable; 10] = [
        Observable::Msd,
        Observable::Fs,
        Observable::Fqt,
        Observable::Cl,
        Observable::Sq,
        Observable::Sqw,
        Observable::Clw,
        Observable::Ct,
        Observable::Ctw,
        Observable::Vacf,
    ];

    /// File stem and name.
    pub fn name(self) -> &'static str {
        match self {
            Observable::Msd => "msd",
            Observable::Fs => "fs",
            Observable::Fqt => "fqt",
            Observable::Cl => "cl",
            Observable::Sq => "sq",
            Observable::Sqw => "sqw",
            Observable::Clw => "clw",
            Observable::Ct => "ct",
            Observable::Ctw => "ctw",
            Observable::Vacf => "vacf",
        }
    }

    /// The observable of file stem `name` (`msd`, `fs`, …), if any.
    pub fn from_name(name: &str) -> Option<Observable> {
        Observable::ALL.into_iter().find(|o| o.name() == name)
    }

    /// The value columns of its per-run table: what an ensemble averages (every other column
    /// is a key that agrees between runs of one configuration). The schema's one definition,
    /// used by the reducer and written into every file as `granfluid.value_columns`.
    pub fn value_columns(self) -> &'static [&'static str] {
        match self {
            Observable::Msd => &["msd", "r4", "alpha2"],
            Observable::Fs => &["value", "im"],
            Observable::Fqt | Observable::Cl | Observable::Ct => &["value", "im", "stderr"],
            Observable::Sq => &["value", "stderr"],
            Observable::Sqw | Observable::Clw | Observable::Ctw | Observable::Vacf => &["value"],
        }
    }

    /// Parse a comma-separated list (`all` = every observable); sorted, without duplicates.
    pub fn parse_list(s: &str) -> Result<Vec<Observable>, ObserveError> {
        let mut v = Vec::new();
        for name in s.split(',').map(str::trim).filter(|x| !x.is_empty()) {
            if name == "all" {
                v.extend(Observable::ALL);
                continue;
            }
            let o = Observable::from_name(name)
                .ok_or_else(|| ObserveError::UnknownObservable(name.to_string()))?;
            v.push(o);
        }
        v.sort();
        v.dedup();
        Ok(v)
    }
}

pub use crate::schema::{IDENTITY_COLUMNS, RunMeta};

/// Everything a run asks the observation layer for.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObserveConfig {
    /// Requested observables (sorted, unique).
    pub observables: Vec<Observable>,
    /// Requested |q| values.
    pub q: Vec<f64>,
    /// Shell width Δq; None = 2π/L.
    pub dq: Option<f64>,
    /// Requests with q ≤ `pure_q_max` select one pure lattice shell ([`qgrid`] docs).
    #[serde(default = "default_pure_q_max")]
    pub pure_q_max: f64,
    /// Vectors per shell, collective part.
    pub q_cap: usize,
    /// Vectors per shell, self part (F_incoh).
    pub self_q_cap: usize,
    /// Collective sampling.
    pub collective: CollectiveConfig,
    /// Self-part sampling.
    pub self_part: SelfConfig,
}

impl ObserveConfig {
    /// Defaults for the given observables, q values and production length.
    pub fn new(observables: Vec<Observable>, q: Vec<f64>, t_run: f64) -> ObserveConfig {
        ObserveConfig {
            observables,
            q,
            dq: None,
            pure_q_max: DEFAULT_PURE_Q_MAX,
            q_cap: DEFAULT_Q_CAP,
            self_q_cap: DEFAULT_SELF_Q_CAP,
            collective: CollectiveConfig::for_run(t_run),
            self_part: SelfConfig::for_run(t_run),
        }
    }

    fn wants(&self, o: Observable) -> bool {
        self.observables.contains(&o)
    }

    /// How the requested q select lattice vectors, with the vector cap `cap`.
    pub fn shell_options(&self, cap: usize) -> ShellOptions {
        ShellOptions {
            dq: self.dq,
            pure_q_max: self.pure_q_max,
            cap,
        }
    }
}

fn default_pure_q_max() -> f64 {
    DEFAULT_PURE_Q_MAX
}

/// The result of one observable of a run: its typed rows ([`crate::schema`] turns them into a
/// table) and the Parquet key–value metadata that documents them.
#[derive(Debug, Clone, PartialEq)]
pub struct ObservableResult {
    /// The observable.
    pub observable: Observable,
    /// The identity of the run.
    pub meta: RunMeta,
    /// Its rows.
    pub rows: ObservableRows,
    /// Key–value metadata: definition, units, value columns, configuration, run.
    pub metadata: Vec<(String, String)>,
}

/// The correlators of one run, bundled into one [`Observer`].
#[derive(Debug)]
pub struct Correlators {
    cfg: ObserveConfig,
    meta: RunMeta,
    /// Self part (msd, fs), if requested.
    pub self_part: Option<SelfCorrelator>,
    /// Collective part (fqt, cl, sq, sqw, clw, ct, ctw), if requested.
    pub collective: Option<CollectiveCorrelator>,
    /// Requests merged because they select the same vectors ([`QGrid::merge_notes`]).
    q_notes: Vec<String>,
    finished: bool,
}

impl Correlators {
    /// Build the requested correlators for a box of side `box_l` (validates everything).
    pub fn new(cfg: ObserveConfig, meta: RunMeta, box_l: f64) -> Result<Correlators, ObserveError> {
        use Observable::*;
        let needs_q = [Fs, Fqt, Cl, Sq, Sqw, Clw, Ct, Ctw]
            .iter()
            .any(|o| cfg.wants(*o));
        if needs_q && cfg.q.is_empty() {
            return Err(ObserveError::range(
                "q",
                "(none)",
                "at least one q > 0 for fs, fqt, cl, sq, sqw, clw, ct, ctw",
            ));
        }
        let mut q_notes = Vec::new();
        let self_part = if cfg.wants(Msd) || cfg.wants(Fs) || cfg.wants(Vacf) {
            let grid = if cfg.wants(Fs) {
                let g = QGrid::new(box_l, &cfg.q, &cfg.shell_options(cfg.self_q_cap))?;
                q_notes = g.merge_notes();
                Some(g)
            } else {
                None
            };
            Some(SelfCorrelator::with_vacf(
                cfg.self_part.clone(),
                meta.n,
                box_l,
                grid,
                cfg.wants(Vacf),
            )?)
        } else {
            None
        };
        let want_rho = cfg.wants(Fqt) || cfg.wants(Sq) || cfg.wants(Sqw);
        let want_cur = cfg.wants(Cl) || cfg.wants(Clw);
        let want_trn = cfg.wants(Ct) || cfg.wants(Ctw);
        let collective = if want_rho || want_cur || want_trn {
            let grid = QGrid::new(box_l, &cfg.q, &cfg.shell_options(cfg.q_cap))?;
            q_notes = grid.merge_notes();
            Some(CollectiveCorrelator::with_transverse(
                cfg.collective.clone(),
                meta.n,
                grid,
                want_rho,
                want_cur,
                want_trn,
            )?)
        } else {
            None
        };
        Ok(Correlators {
            cfg,
            meta,
            self_part,
            collective,
            q_notes,
            finished: false,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &ObserveConfig {
        &self.cfg
    }

    /// Process buffered samples (idempotent); [`Correlators::results`] calls it.
    pub fn finish(&mut self) {
        if !self.finished {
            if let Some(c) = &mut self.collective {
                c.finish();
            }
            self.finished = true;
        }
    }

    /// Bytes held by the correlators (self-part origins at their maximum, collective buffers).
    pub fn memory_bytes(&self) -> usize {
        self.self_part.as_ref().map_or(0, |s| s.memory_bytes())
            + self.collective.as_ref().map_or(0, |c| c.memory_bytes())
    }

    /// One result per requested observable, in the order of [`Observable::ALL`]. Each result's
    /// metadata names its value columns under `granfluid.value_columns`
    /// ([`Observable::value_columns`], comma-separated, for readers outside granfluid).
    pub fn results(&mut self) -> Vec<ObservableResult> {
        self.finish();
        let mut out = Vec::new();
        for o in self.cfg.observables.clone() {
            let (s, c) = (self.self_part.as_ref(), self.collective.as_ref());
            let rows = match o {
                Observable::Msd => s.map(|s| ObservableRows::Msd(s.msd_rows())),
                Observable::Fs => s.and_then(|s| s.fs_rows()).map(ObservableRows::Correlation),
                Observable::Fqt => c
                    .and_then(|c| c.fqt_rows())
                    .map(ObservableRows::Correlation),
                Observable::Cl => c.and_then(|c| c.cl_rows()).map(ObservableRows::Correlation),
                Observable::Sq => c.and_then(|c| c.sq_rows()).map(ObservableRows::Static),
                Observable::Sqw => c.and_then(|c| c.sqw_rows()).map(ObservableRows::Spectrum),
                Observable::Clw => c.and_then(|c| c.clw_rows()).map(ObservableRows::Spectrum),
                Observable::Ct => c.and_then(|c| c.ct_rows()).map(ObservableRows::Correlation),
                Observable::Ctw => c.and_then(|c| c.ctw_rows()).map(ObservableRows::Spectrum),
                Observable::Vacf => s.and_then(|s| s.vacf_rows()).map(ObservableRows::Vacf),
            };
            if let Some(rows) = rows {
                out.push(ObservableResult {
                    observable: o,
                    meta: self.meta,
                    rows,
                    metadata: self.metadata(o),
                });
            }
        }
        out
    }

    fn metadata(&self, o: Observable) -> Vec<(String, String)> {
        let def = match o {
            Observable::Msd => {
                "msd = <|r_i(t0+t)-r_i(t0)|^2>, r4 = <|dr|^4>, alpha2 = 3 r4/(5 msd^2) - 1; mean over particles and n_origins time origins (unwrapped positions)"
            }
            Observable::Fs => {
                "value + i im = <(1/N) sum_i exp(i q.(r_i(t0+t)-r_i(t0)))>, mean over n_vectors lattice vectors and n_origins origins"
            }
            Observable::Fqt => {
                "value + i im = <rho_q(t0+t) rho_q(t0)^*>/N, rho_q = sum_j exp(i q.r_j); mean over n_vectors vectors and all n_origins origins (FFT, unbiased per lag); stderr = sd over vectors/sqrt(n_vectors)"
            }
            Observable::Cl => {
                "value + i im = <j_q(t0+t) j_q(t0)^*>/N, j_q = sum_j (qhat.v_j) exp(i q.r_j); mean over vectors and origins; stderr as fqt"
            }
            Observable::Sq => {
                "value = F(q,0) = <|rho_q|^2>/N; stderr = sd over vectors/sqrt(n_vectors)"
            }
            Observable::Sqw => {
                "value = S(q,w) = int dt exp(i w t) F(q,t) (no 1/2pi; int dw/2pi S = F(q,0)), mirrored real FFT of Re F times dt, window applied to F before the transform"
            }
            Observable::Clw => {
                "value = C_l(q,w) = int dt exp(i w t) C_l(q,t) (no 1/2pi), mirrored real FFT of Re C_l times dt"
            }
            Observable::Ct => {
                "value + i im = (1/2) sum_k <jT_k(q,t0+t) jT_k(q,t0)^*>/N, jT_k = sum_j (e_k.v_j) exp(i q.r_j), e_1, e_2 orthonormal and perpendicular to q (per transverse component); mean over vectors and origins; stderr as fqt"
            }
            Observable::Ctw => {
                "value = C_T(q,w) = int dt exp(i w t) C_T(q,t) (no 1/2pi), mirrored real FFT of Re C_T times dt"
            }
            Observable::Vacf => {
                "value = psi(t) = <v_i(t0+t).v_i(t0)>/3, mean over particles and n_origins origins; t = 0 and the msd lag ladder; D = int_0^inf psi dt"
            }
        };
        let mut md = vec![
            ("observable".into(), o.name().into()),
            (
                "granfluid.value_columns".into(),
                o.value_columns().join(","),
            ),
            ("definition".into(), def.into()),
            (
                "observe_config".into(),
                serde_json::to_string(&self.cfg).unwrap_or_default(),
            ),
            (
                "run".into(),
                serde_json::to_string(&self.meta).unwrap_or_default(),
            ),
        ];
        if !self.q_notes.is_empty() {
            md.push(("granfluid.q_merged".into(), self.q_notes.join("; ")));
        }
        md
    }
}

impl Observer for Correlators {
    fn save_state(&self) -> Option<Vec<u8>> {
        let a = match &self.self_part {
            Some(s) => Some(serde_bytes::ByteBuf::from(s.save_state()?)),
            None => None,
        };
        let b = match &self.collective {
            Some(c) => Some(serde_bytes::ByteBuf::from(c.save_state()?)),
            None => None,
        };
        Some(crate::sim::observer::encode_state(&(a, b, self.finished)))
    }

    fn restore_state(&mut self, bytes: &[u8]) -> Result<(), String> {
        type Parts = (
            Option<serde_bytes::ByteBuf>,
            Option<serde_bytes::ByteBuf>,
            bool,
        );
        let (a, b, finished): Parts = crate::sim::observer::decode_state(bytes)?;
        match (&mut self.self_part, a) {
            (Some(s), Some(a)) => s.restore_state(&a)?,
            (None, None) => {}
            _ => return Err("the saved correlators measure other observables".into()),
        }
        match (&mut self.collective, b) {
            (Some(c), Some(b)) => c.restore_state(&b)?,
            (None, None) => {}
            _ => return Err("the saved correlators measure other observables".into()),
        }
        self.finished = finished;
        Ok(())
    }

    fn next_sample_time(&self) -> Option<f64> {
        let a = self.self_part.as_ref().and_then(|s| s.next_sample_time());
        let b = self.collective.as_ref().and_then(|c| c.next_sample_time());
        match (a, b) {
            (Some(x), Some(y)) => Some(x.min(y)),
            (x, None) => x,
            (None, y) => y,
        }
    }

    fn needs(&self) -> Needs {
        // The parts due at the next sample (those `observe` then calls).
        let t = self.next_sample_time();
        let a = self
            .self_part
            .as_ref()
            .filter(|s| s.next_sample_time() == t);
        let b = self
            .collective
            .as_ref()
            .filter(|c| c.next_sample_time() == t);
        a.map(|s| s.needs())
            .into_iter()
            .chain(b.map(|c| c.needs()))
            .fold(Needs::NONE, Needs::union)
    }

    fn observe(&mut self, snap: &Snapshot<'_>) {
        if let Some(s) = &mut self.self_part
            && s.next_sample_time() == Some(snap.t)
        {
            s.observe(snap);
        }
        if let Some(c) = &mut self.collective
            && c.next_sample_time() == Some(snap.t)
        {
            c.observe(snap);
        }
    }
}

/// Wraps an observer and measures the wall time spent in its `observe` calls and in building
/// the snapshots it is handed ([`Snapshot::build_s`]; for the overhead figures of `granfluid
/// simulate`; timings never enter the Parquet files).
#[derive(Debug)]
pub struct Timed<O> {
    /// The wrapped observer.
    pub inner: O,
    /// Seconds spent in `observe` and in building its snapshots.
    pub seconds: f64,
    /// Number of `observe` calls.
    pub calls: u64,
}

impl<O> Timed<O> {
    /// Wrap `inner`.
    pub fn new(inner: O) -> Self {
        Timed {
            inner,
            seconds: 0.0,
            calls: 0,
        }
    }
}

impl<O: Observer> Observer for Timed<O> {
    fn next_sample_time(&self) -> Option<f64> {
        self.inner.next_sample_time()
    }
    fn save_state(&self) -> Option<Vec<u8>> {
        self.inner.save_state()
    }
    fn restore_state(&mut self, bytes: &[u8]) -> Result<(), String> {
        self.inner.restore_state(bytes)
    }
    fn needs(&self) -> Needs {
        self.inner.needs()
    }
    fn observe(&mut self, snap: &Snapshot<'_>) {
        let t0 = std::time::Instant::now();
        self.inner.observe(snap);
        self.seconds += t0.elapsed().as_secs_f64() + snap.build_s;
        self.calls += 1;
    }
}
