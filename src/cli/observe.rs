//! Observation options of `granfluid simulate` and `granfluid bench-observe`.

use anyhow::{Context, Result, bail};
use clap::Args;
use granfluid::observe::phase::{PhaseKernel, SimdPath, direct_sums};
use granfluid::observe::selfpart::{
    DEFAULT_LAG_MIN, DEFAULT_LAGS_PER_DECADE, DEFAULT_SELF_MEM_MIB,
};
use granfluid::observe::{
    DEFAULT_Q_CAP, DEFAULT_SELF_Q_CAP, IntervalScaling, LagScaling, Observable, ObserveConfig,
    ObserveSettings, QGrid, ShellOptions,
};
use std::time::Instant;

/// Correlation functions computed during production (`--observe`), written with `--out`.
#[derive(Debug, Args)]
pub struct ObserveArgs {
    /// Observables to compute, comma-separated: msd (⟨Δr²⟩, ⟨Δr⁴⟩, α2), fs (F_incoh(q,t)),
    /// fqt (F(q,t)), cl (C_l(q,t)), sq (S(q) = F(q,0)), sqw (S(q,ω)), clw (C_l(q,ω)), or all.
    /// One Parquet file per observable is written into --out, then run.json.
    #[arg(long)]
    pub observe: Option<String>,
    /// Requested |q| values (comma-separated, > 0). Up to --pure-q-max each selects the one
    /// lattice shell q = 2π/L·(nx,ny,nz), |n|² = const, nearest to it (within ±dq/2); above, all
    /// vectors with |q| within ±dq/2. Requests that select the same vectors are merged.
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    pub q: Vec<f64>,
    /// Shell width Δq (default 2π/L, the lattice spacing).
    #[arg(long)]
    pub dq: Option<f64>,
    /// Largest requested |q| that selects a single pure shell |n|² = const instead of a bin of
    /// width dq (0: bins at every q).
    #[arg(long = "pure-q-max", default_value_t = granfluid::observe::DEFAULT_PURE_Q_MAX, allow_negative_numbers = true)]
    pub pure_q_max: f64,
    /// Vectors per shell kept for the collective functions (deterministic, evenly spread subset).
    #[arg(long = "q-cap", default_value_t = DEFAULT_Q_CAP)]
    pub q_cap: usize,
    /// Vectors per shell kept for F_incoh.
    #[arg(long = "self-q-cap", default_value_t = DEFAULT_SELF_Q_CAP)]
    pub self_q_cap: usize,
    /// Base sample interval of the collective functions [time units], used at q ≥ q-ref
    /// (default 0.1; for q > 3 choose ≲ 0.3/q).
    #[arg(long = "sample-dt", allow_negative_numbers = true)]
    pub sample_dt: Option<f64>,
    /// Maximum lag of F(q,t), C_l(q,t) at q ≥ q-ref [time units] (default min(10, t_run/4)).
    #[arg(long = "max-lag", allow_negative_numbers = true)]
    pub max_lag: Option<f64>,
    /// Reference |q| of the interval and lag scalings: below it the interval grows like q-ref/q
    /// and the lag like (q-ref/q)².
    #[arg(long = "q-ref", default_value_t = granfluid::observe::collective::DEFAULT_Q_REF)]
    pub q_ref: f64,
    /// Upper bound of any shell's maximum lag when it grows like 1/q² (default t_run/4).
    #[arg(long = "max-lag-cap", allow_negative_numbers = true)]
    pub max_lag_cap: Option<f64>,
    /// Sample interval per shell: `inv-q` (⌊q-ref/q⌋·sample-dt below q-ref, q a bin's requested
    /// centre or a pure shell's |q|, a fixed number of samples per sound period) or `fixed` (every
    /// shell every sample-dt).
    #[arg(long = "interval-scaling", value_enum, default_value_t = IntervalScaling::InvQ)]
    pub interval_scaling: IntervalScaling,
    /// Maximum lag per shell: `inv-q2` (max-lag·(q-ref/q)² below q-ref, capped by max-lag-cap)
    /// or `fixed`.
    #[arg(long = "lag-scaling", value_enum, default_value_t = LagScaling::InvQ2)]
    pub lag_scaling: LagScaling,
    /// Truncation window of the spectra, applied to F and C_l before the transform, written in
    /// addition to the unwindowed spectrum: none, hann, or gaussian:SIGMA (SIGMA in time units).
    #[arg(long, default_value = "none")]
    pub window: String,
    /// Largest lag of the self part (msd, fs) [time units] (default t_run/2).
    #[arg(long = "self-max-lag", allow_negative_numbers = true)]
    pub self_max_lag: Option<f64>,
    /// Smallest lag and time quantum of the self part [time units].
    #[arg(long = "self-lag-min", default_value_t = DEFAULT_LAG_MIN)]
    pub self_lag_min: f64,
    /// Lags per decade of the self part's logarithmic ladder.
    #[arg(long = "lags-per-decade", default_value_t = DEFAULT_LAGS_PER_DECADE)]
    pub lags_per_decade: usize,
    /// Interval between time origins of the self part [time units] (default self-max-lag/10).
    /// Memory: 24·N bytes per stored origin, ⌊self-max-lag/origin-dt⌋ + 2 of them.
    #[arg(long = "origin-dt", allow_negative_numbers = true)]
    pub origin_dt: Option<f64>,
    /// Memory limit of the self part's stored origins [MiB].
    #[arg(long = "self-mem-mib", default_value_t = DEFAULT_SELF_MEM_MIB)]
    pub self_mem_mib: f64,
    /// Output folder for the Parquet files and run.json (created if missing).
    #[arg(long)]
    pub out: Option<std::path::PathBuf>,
    /// Run index written into every table (for ensembles).
    #[arg(long, default_value_t = 0)]
    pub run: u64,
}

impl ObserveArgs {
    /// The observation configuration for a production of length `t_run` (None without
    /// --observe).
    pub fn config(&self, t_run: f64) -> Result<Option<ObserveConfig>> {
        let Some(list) = &self.observe else {
            if self.out.is_some() {
                bail!("--out is given but --observe is not: name the observables to write");
            }
            return Ok(None);
        };
        let obs = Observable::parse_list(list)?;
        if obs.is_empty() {
            bail!(
                "invalid --observe = {list:?}: allowed values are {}",
                Observable::ALLOWED
            );
        }
        if self.out.is_none() {
            bail!("--observe needs --out DIR, the folder the Parquet files are written to");
        }
        let settings = ObserveSettings {
            observables: obs.iter().map(|o| o.name().to_string()).collect(),
            q: self.q.clone(),
            dq: self.dq,
            pure_q_max: Some(self.pure_q_max),
            q_cap: Some(self.q_cap),
            self_q_cap: Some(self.self_q_cap),
            sample_dt: self.sample_dt,
            max_lag: self.max_lag,
            q_ref: Some(self.q_ref),
            max_lag_cap: self.max_lag_cap,
            interval_scaling: Some(self.interval_scaling),
            lag_scaling: Some(self.lag_scaling),
            window: Some(self.window.clone()),
            self_max_lag: self.self_max_lag,
            self_lag_min: Some(self.self_lag_min),
            lags_per_decade: Some(self.lags_per_decade),
            origin_dt: self.origin_dt,
            self_mem_mib: Some(self.self_mem_mib),
        };
        let c = settings.to_config(t_run)?;
        Ok(Some(c))
    }
}

/// Options of `granfluid bench-observe`.
#[derive(Debug, Args)]
pub struct BenchObserveArgs {
    /// Number of particles (uniform random positions and Maxwell-like velocities).
    #[arg(long, default_value_t = 10000)]
    pub n: usize,
    /// Volume fraction (sets the box side L).
    #[arg(long, default_value_t = 0.1)]
    pub eta: f64,
    /// Requested |q| values.
    #[arg(long, value_delimiter = ',', default_value = "0.2,0.5,1,1.5,2,2.5,3")]
    pub q: Vec<f64>,
    /// Vectors per shell.
    #[arg(long = "q-cap", default_value_t = DEFAULT_Q_CAP)]
    pub q_cap: usize,
    /// Samples (repetitions of the full phase sum) per timing.
    #[arg(long, default_value_t = 20)]
    pub samples: usize,
    /// Timings per figure; the median is reported (and the fastest).
    #[arg(long, default_value_t = 7)]
    pub repeats: usize,
    /// Instruction-set path of the phase sums (default: the fastest this processor runs).
    #[arg(long, value_enum)]
    pub path: Option<SimdPath>,
    /// Also measure the observation overhead of whole runs at the paper-collective settings
    /// (N = --n, ε = 0.9, η = 0.2 and 0.05, 40 time units of production; --repeats runs each,
    /// at most 3).
    #[arg(long)]
    pub overhead: bool,
}

/// The paper-collective shells (`campaigns/paper-collective.toml`).
const PAPER_SHELLS: [f64; 13] = [
    0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 1.0, 1.2, 1.5, 2.0, 2.5, 3.0,
];

/// Issue 12's goals for the observation overhead (observation / simulation time) of a run at
/// the paper-collective settings: (η, goal).
const GOAL_OVERHEAD: [(f64, f64); 2] = [(0.2, 0.25), (0.05, 0.6)];

/// Observation / simulation time of one run: N particles at η, ε = 0.9, production of 40 time
/// units observing fqt, cl, sqw, clw on the paper-collective shells with `--sample-dt 0.1
/// --max-lag 10 --max-lag-cap 10` (the command). Returns (fraction, simulation s,
/// observation s).
fn overhead_run(n: usize, eta: f64, seed: u64) -> Result<(f64, f64, f64)> {
    use granfluid::campaign::plan::Task;
    use granfluid::campaign::runner::{RunSpec, execute_run};
    use granfluid::sim::{Phases, SimParams};
    let t_run = 40.0;
    let params = SimParams::new(n, eta, 0.9, seed);
    let obs = vec![
        Observable::Fqt,
        Observable::Cl,
        Observable::Sqw,
        Observable::Clw,
    ];
    let mut cfg = ObserveConfig::new(obs, PAPER_SHELLS.to_vec(), t_run);
    cfg.collective.sample_dt = 0.1;
    cfg.collective.max_lag = 10.0;
    cfg.collective.max_lag_cap = 10.0;
    let task = Task {
        eta,
        eps: 0.9,
        run: 0,
        seed,
        id: 0,
    };
    let spec = RunSpec {
        task,
        params,
        phases: Phases::new(5.0, 10.0, t_run),
        observe: Some(cfg),
        provenance: Vec::new(),
        start: None,
        dump: None,
    };
    let out = execute_run(&spec, &mut |_, _, _| true, None).context("overhead run")?;
    let observe_s = out.observe_s + out.finish_s;
    let sim_s = (out.summary.wall_s - out.observe_s).max(1e-9);
    Ok((observe_s / sim_s, sim_s, observe_s))
}

/// The goal of issue 12 for ρ_q + j_l: ≥ 4× faster than the double-precision kernel it replaced
/// (commit 3d4a7f3, `target-cpu=native`), on the same machine. That kernel's time in ns per
/// particle·vector·sample (median of 7) on the two machines it was measured on: (name, ns).
const REFERENCE_RHO_J_NS: [(&str, f64); 2] = [
    (super::MACHINE_XEON, 1.23),
    (super::MACHINE_EPYC_ZEN2, 1.44),
];

/// Time the phase kernel: ns per particle per vector per sample, ρ only and ρ + j, against one
/// sin_cos per particle per vector, and its largest deviation from that reference.
pub fn bench(a: &BenchObserveArgs) -> Result<()> {
    if a.n == 0 || a.samples == 0 || a.repeats == 0 {
        bail!("invalid --n/--samples/--repeats: all must be ≥ 1");
    }
    granfluid::limits::ETA.check(a.eta, |name, v, range| {
        anyhow::anyhow!("invalid --{name} = {v}: allowed range is {range}")
    })?;
    let l = granfluid::sim::geometry::PeriodicBox::side_for(a.n, a.eta);
    let grid = QGrid::new(l, &a.q, &ShellOptions::bins(None, a.q_cap)).context("q shells")?;
    let sets: Vec<Vec<[i32; 3]>> = grid.shells.iter().map(|s| s.n.clone()).collect();
    let mut kern = PhaseKernel::new(&sets);
    if let Some(path) = a.path {
        if !SimdPath::available().contains(&path) {
            bail!(
                "invalid --path = {}: this processor runs {}",
                path.name(),
                SimdPath::available()
                    .iter()
                    .map(|p| p.name())
                    .collect::<Vec<_>>()
                    .join(", ")
            );
        }
        kern = kern.with_path(path);
    }
    let nv = kern.n_vectors();
    // Deterministic pseudo-random state (a simple LCG; the figures do not depend on it).
    let mut x: u64 = 0x9E3779B97F4A7C15;
    let mut u = || {
        x = x
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (x >> 11) as f64 / (1u64 << 53) as f64
    };
    let pos: Vec<[f64; 3]> = (0..a.n).map(|_| [u() * l, u() * l, u() * l]).collect();
    let vel: Vec<[f64; 3]> = (0..a.n)
        .map(|_| [u() - 0.5, u() - 0.5, u() - 0.5])
        .collect();
    let active = vec![true; kern.n_sets()];
    let mut rho = vec![[0.0; 2]; nv];
    let mut cur = vec![[0.0; 2]; nv];
    let per = |secs: f64, samples: usize| secs * 1e9 / (a.n as f64 * nv as f64 * samples as f64);
    // Accuracy against the direct double-precision sums, once.
    kern.accumulate(&pos, Some(&vel), l, &active, &mut rho, &mut cur);
    let all: Vec<[i32; 3]> = sets.concat();
    let t0 = Instant::now();
    let (r0, c0) = direct_sums(&all, &pos, &vel, l);
    let direct = per(t0.elapsed().as_secs_f64(), 1);
    let dev = |x: &[[f64; 2]], y: &[[f64; 2]]| {
        x.iter()
            .zip(y)
            .map(|(p, q)| (p[0] - q[0]).hypot(p[1] - q[1]))
            .fold(0.0, f64::max)
    };
    let (dev_rho, dev_cur) = (dev(&rho, &r0), dev(&cur, &c0));
    let time = |with_j: bool, rho: &mut [[f64; 2]], cur: &mut [[f64; 2]]| {
        let mut v: Vec<f64> = (0..a.repeats)
            .map(|_| {
                let t0 = Instant::now();
                for _ in 0..a.samples {
                    let vel = with_j.then_some(vel.as_slice());
                    kern.accumulate(&pos, vel, l, &active, rho, cur);
                }
                per(t0.elapsed().as_secs_f64(), a.samples)
            })
            .collect();
        v.sort_by(f64::total_cmp);
        (v[v.len() / 2], v[0])
    };
    let (both, both_min) = time(true, &mut rho, &mut cur);
    let (dens, dens_min) = time(false, &mut rho, &mut cur);
    let mut trans = vec![[0.0; 2]; 2 * nv];
    let mut v: Vec<f64> = (0..a.repeats)
        .map(|_| {
            let t0 = Instant::now();
            for _ in 0..a.samples {
                kern.accumulate_transverse(&pos, &vel, l, &active, &mut rho, &mut cur, &mut trans);
            }
            per(t0.elapsed().as_secs_f64(), a.samples)
        })
        .collect();
    v.sort_by(f64::total_cmp);
    let (all3, all3_min) = (v[v.len() / 2], v[0]);
    println!(
        "N = {}, L = {l:.4}, {} shells, {nv} vectors (cap {}), {} samples × {} repeats, path {}",
        a.n,
        grid.shells.len(),
        a.q_cap,
        a.samples,
        a.repeats,
        kern.path().name()
    );
    println!(
        "phase sums, rho + j_l : {both:.3} ns per particle·vector·sample (median; fastest {both_min:.3}); goal: 4× the f64 kernel of commit 3d4a7f3 on the same machine, {}",
        REFERENCE_RHO_J_NS
            .map(|(m, ns)| format!("≤ {:.3} on the {m}", ns / 4.0))
            .join(", ")
    );
    println!(
        "phase sums, rho only  : {dens:.3} ns per particle·vector·sample (median; fastest {dens_min:.3})"
    );
    println!(
        "phase sums, rho + j_l + j_T1 + j_T2 : {all3:.3} ns per particle·vector·sample (median; fastest {all3_min:.3})"
    );
    println!("direct sin_cos, rho+j : {direct:.3} ns per particle·vector·sample (one timing)");
    println!(
        "largest |Δρ_q| = {dev_rho:.2e}, |Δj_q| = {dev_cur:.2e} against the direct sums (|ρ_q| ~ √N = {:.0})",
        (a.n as f64).sqrt()
    );
    if a.overhead {
        for (eta, goal) in GOAL_OVERHEAD {
            let mut runs = (0..a.repeats.min(3))
                .map(|r| overhead_run(a.n, eta, 12 + r as u64))
                .collect::<Result<Vec<_>>>()?;
            runs.sort_by(|x, y| x.0.total_cmp(&y.0));
            let (f, sim, obs) = runs[runs.len() / 2];
            println!(
                "observation overhead, eta = {eta}: {f:.3} of the simulation (median of {}; {obs:.2} s observing, {sim:.2} s simulating, N = {}, paper-collective shells); goal ≤ {goal}",
                runs.len(),
                a.n
            );
        }
    }
    Ok(())
}
