//! Calibration of the error bars of `granfluid::analysis` on synthetic ensembles whose noise is
//! correlated along the abscissa, as in measured correlation functions.
//!
//! Each test draws 100 seeded ensembles, estimates the quantity with both error bars, and counts
//! how often the 1σ interval contains the true value. A calibrated error covers in 68.3 % of
//! trials; with 100 trials the binomial standard deviation of the observed fraction is
//! √(0.683·0.317/100) = 4.7 %, so the asserted band 68 ± 10 % is ≈ ±2.1σ (a calibrated error fails
//! it with probability ≈ 3 %; the trials are seeded, so the outcome is reproducible). With n runs
//! the jackknife σ has n − 1 degrees of freedom, which lowers the expected coverage slightly
//! (Student t: 67.0 % for n = 20, 67.4 % for n = 30).
//!
//! The naive covariance error (pointwise standard errors, points treated as independent) is
//! expected to under-cover for fits over many correlated points (D, D_T, ν_l); its coverage is
//! printed, and for those asserted to be below the jackknife's.
//! The mean pull (value − truth)/σ_jackknife is printed and asserted below 0.5 in magnitude.
//! Measured (1000 trials), jackknife / covariance coverage: D_T 0.67 / 0.46, ν_l 0.70 / 0.37,
//! D 0.67 / 0.22, τ 0.67 / 0.68, ω_max 0.67 / 0.97, c 0.69 / 0.40, D_T and ν_l from F(q,t) in the
//! time domain 0.68 / 0.31 and 0.70 / 0.56 (pulls −0.05 and −0.01); D with a mean pull of −0.24 (the automatic window starts where the remaining
//! curvature of the MSD is below the noise of the local slope, but the weighted line fit leans on
//! the precise early points of the window).
//! Print the statistics with
//! `cargo test --profile test-opt --test analysis_coverage -- --nocapture`.

use granfluid::analysis::{
    DiffusionOptions, Ensemble, Estimate, HydroFitOptions, PeakOptions, SoundSpeedOptions,
    diffusion_with_errors, hydro_fit_time_with_errors, hydro_fit_with_errors,
    omega_max_with_errors, sound_speed_with_errors, tau_with_errors,
};
use granfluid::theory::{HydroModel, TransportTheory};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

const TRIALS: usize = 100;
const BAND: (f64, f64) = (0.58, 0.78);

/// A stationary AR(1) sequence along the grid with unit variance and lag-one correlation ρ:
/// g_0 ~ N(0,1), g_{k+1} = ρ g_k + √(1−ρ²) z_k (a random smooth function of ω or ln t).
fn ar1(rng: &mut ChaCha8Rng, n: usize, rho: f64) -> Vec<f64> {
    let mut g = Vec::with_capacity(n);
    let mut x: f64 = StandardNormal.sample(rng);
    for _ in 0..n {
        g.push(x);
        let z: f64 = StandardNormal.sample(rng);
        x = rho * x + (1.0 - rho * rho).sqrt() * z;
    }
    g
}

#[derive(Default)]
struct Coverage {
    trials: usize,
    jackknife: usize,
    covariance: usize,
    ratio_sum: f64,
    pulls: Vec<f64>,
}

impl Coverage {
    fn add(&mut self, e: &Estimate, truth: f64) {
        self.trials += 1;
        let dev = (e.value - truth).abs();
        self.jackknife += usize::from(dev <= e.sigma_jackknife);
        self.covariance += usize::from(dev <= e.sigma_cov);
        self.ratio_sum += e.sigma_jackknife / e.sigma_cov;
        self.pulls.push((e.value - truth) / e.sigma_jackknife);
    }
    fn jk(&self) -> f64 {
        self.jackknife as f64 / self.trials as f64
    }
    fn cov(&self) -> f64 {
        self.covariance as f64 / self.trials as f64
    }
    fn report(&self, name: &str) {
        println!(
            "coverage of the 1σ interval for {name}: jackknife {:.2}, covariance {:.2} \
             ({} trials; mean σ_jackknife/σ_cov = {:.2})",
            self.jk(),
            self.cov(),
            self.trials,
            self.ratio_sum / self.trials as f64
        );
        let n = self.pulls.len() as f64;
        let mean = self.pulls.iter().sum::<f64>() / n;
        let rms = (self.pulls.iter().map(|p| (p - mean).powi(2)).sum::<f64>() / n).sqrt();
        println!("  pulls (value − truth)/σ_jackknife: mean {mean:.3}, sd {rms:.3}");
    }
    fn assert_calibrated(&self, name: &str, band: (f64, f64), expect_under_cover: bool) {
        assert!(
            self.jk() >= band.0 && self.jk() <= band.1,
            "{name}: jackknife coverage {} outside {band:?}",
            self.jk()
        );
        let n = self.pulls.len() as f64;
        let mean_pull = self.pulls.iter().sum::<f64>() / n;
        assert!(
            mean_pull.abs() < 0.5,
            "{name}: bias {mean_pull} σ_jackknife"
        );
        assert!(
            !expect_under_cover || self.cov() < self.jk(),
            "{name}: covariance coverage {} not below the jackknife's {}",
            self.cov(),
            self.jk()
        );
    }
}

/// The coverage study of one estimator over a number of trials.
type Study = fn(usize) -> Pair;

/// Every estimator with a jackknife error, by name.
const ESTIMATORS: [(&str, Study); 6] = [
    ("hydro fit", hydro_fit_coverage),
    ("hydro fit (time)", hydro_fit_time_coverage),
    ("diffusion", diffusion_coverage),
    ("tau", tau_coverage),
    ("omega_max", omega_max_coverage),
    ("sound speed", sound_speed_coverage),
];

/// The jackknife of every estimator is calibrated at TRIALS trials (each assertion names its
/// estimator and quantity).
#[test]
fn every_jackknife_is_calibrated() {
    for (_, coverage) in ESTIMATORS {
        coverage(TRIALS).assert_calibrated(BAND);
    }
}

/// The same with 1000 trials (binomial σ = 1.5 %, band 68 ± 5 % ≈ ±3.4σ); ≈ 1 s in test-opt.
/// Run with `-- --ignored --nocapture` for precise coverage statistics.
#[test]
#[ignore]
fn coverage_statistics_1000_trials() {
    for (name, coverage) in ESTIMATORS {
        println!("{name}:");
        coverage(1000).assert_calibrated((0.63, 0.73));
    }
}

/// Coverage of the hydrodynamic fit over `trials` seeded ensembles.
fn hydro_fit_coverage(trials: usize) -> Pair {
    // η = 0.1, ε = 0.9, q = 0.5 (D_T q² and 3Γ0/(2T0) comparable, as in the paper's data), the
    // "Dufty" transport coefficients as the truth. 30 runs per ensemble; each run is
    // S(q,ω)·(1 + 0.05 g(ω)) with g an AR(1) along the ω grid (ρ = 0.9 per point, correlation
    // length ≈ 10 grid points): 5 % relative per run, ≈ 0.9 % in the mean.
    let (eta, eps, q) = (0.1, 0.9, 0.5);
    let model = HydroModel::new(eta, eps, 1.0).unwrap();
    let truth = TransportTheory::Dufty.coefficients(eta, eps, 1.0);
    let omega: Vec<f64> = (0..50).map(|k| 0.05 * k as f64).collect();
    let exact: Vec<f64> = omega
        .iter()
        .map(|&w| model.s_closed(q, w, truth.d_t, truth.nu_l))
        .collect();
    let opts = HydroFitOptions::default(); // start from (1, 1) with the log-grid scan
    let (mut cov_dt, mut cov_nu) = (Coverage::default(), Coverage::default());
    let mut range = (0.0, 0.0);
    for trial in 0..trials {
        let mut rng = ChaCha8Rng::seed_from_u64(1000 + trial as u64);
        let runs: Vec<Vec<f64>> = (0..30)
            .map(|_| {
                let g = ar1(&mut rng, omega.len(), 0.9);
                exact
                    .iter()
                    .zip(&g)
                    .map(|(s, g)| s * (1.0 + 0.05 * g))
                    .collect()
            })
            .collect();
        let ens = Ensemble::new(omega.clone(), runs).unwrap();
        let (fit, d_t, nu_l) = hydro_fit_with_errors(&model, q, &ens, &opts).unwrap();
        range = fit.omega_range;
        cov_dt.add(&d_t, truth.d_t);
        cov_nu.add(&nu_l, truth.nu_l);
    }
    println!(
        "hydro fit: truth D_T = {:.4}, nu_l = {:.4}; omega range of the last trial {range:?}",
        truth.d_t, truth.nu_l
    );
    cov_dt.report("D_T");
    cov_nu.report("nu_l");
    Pair(vec![("D_T", cov_dt), ("nu_l", cov_nu)])
}

/// Coverage of the time-domain hydrodynamic fit of F(q,t) over `trials` seeded ensembles.
fn hydro_fit_time_coverage(trials: usize) -> Pair {
    // η = 0.2, ε = 1, q = 0.3 (the smallest shells of the paper's box), the "Dufty" coefficients
    // as the truth; lags every 1 up to 40. 20 runs per ensemble, each F(q,t) plus additive AR(1)
    // noise of 0.03 S(q) along the lags (ρ = 0.7 per lag): measured F(q,t) noise does not decay
    // with the signal.
    let (eta, eps, q) = (0.2, 1.0, 0.3);
    let model = HydroModel::new(eta, eps, 1.0).unwrap();
    let truth = TransportTheory::Dufty.coefficients(eta, eps, 1.0);
    let t: Vec<f64> = (0..=40).map(|k| k as f64).collect();
    let exact: Vec<f64> = t
        .iter()
        .map(|&x| model.f_time(q, x, truth.d_t, truth.nu_l))
        .collect();
    let opts = HydroFitOptions::default();
    let (mut cov_dt, mut cov_nu) = (Coverage::default(), Coverage::default());
    for trial in 0..trials {
        let mut rng = ChaCha8Rng::seed_from_u64(17000 + trial as u64);
        let runs: Vec<Vec<f64>> = (0..20)
            .map(|_| {
                let g = ar1(&mut rng, t.len(), 0.7);
                exact
                    .iter()
                    .zip(&g)
                    .map(|(f, g)| f + 0.03 * exact[0] * g)
                    .collect()
            })
            .collect();
        let ens = Ensemble::new(t.clone(), runs).unwrap();
        let (_, d_t, nu_l) = hydro_fit_time_with_errors(&model, q, &ens, &opts).unwrap();
        cov_dt.add(&d_t, truth.d_t);
        cov_nu.add(&nu_l, truth.nu_l);
    }
    println!(
        "hydro fit (time): truth D_T = {:.4}, nu_l = {:.4}",
        truth.d_t, truth.nu_l
    );
    cov_dt.report("D_T (time)");
    cov_nu.report("nu_l (time)");
    Pair(vec![("D_T (time)", cov_dt), ("nu_l (time)", cov_nu)])
}

/// Coverage of D from the MSD over `trials` seeded ensembles.
fn diffusion_coverage(trials: usize) -> Pair {
    // MSD ⟨Δr²⟩ = 6D[t − τ_v(1 − e^{−t/τ_v})] on a log grid (10 points per decade, t = 0.1…300),
    // 20 runs, each multiplied by (1 + 0.05 g) with g an AR(1) along the grid (ρ = 0.95): whole
    // stretches of a run's MSD lie high or low together, as for real trajectories.
    let (d, tau_v) = (0.3, 0.6);
    let t: Vec<f64> = (0..=35)
        .map(|k| 10f64.powf(-1.0 + 0.1 * k as f64))
        .collect();
    let exact: Vec<f64> = t
        .iter()
        .map(|&v| 6.0 * d * (v - tau_v * (1.0 - (-v / tau_v).exp())))
        .collect();
    let opts = DiffusionOptions::default();
    let mut cov = Coverage::default();
    let mut window = (0.0, 0.0);
    for trial in 0..trials {
        let mut rng = ChaCha8Rng::seed_from_u64(5000 + trial as u64);
        let runs: Vec<Vec<f64>> = (0..20)
            .map(|_| {
                let g = ar1(&mut rng, t.len(), 0.95);
                exact
                    .iter()
                    .zip(&g)
                    .map(|(m, g)| m * (1.0 + 0.05 * g))
                    .collect()
            })
            .collect();
        let ens = Ensemble::new(t.clone(), runs).unwrap();
        let (fit, est) = diffusion_with_errors(&ens, &opts).unwrap();
        window = fit.t_window;
        cov.add(&est, d);
    }
    println!("diffusion: truth D = {d}; fit window of the last trial {window:?}");
    cov.report("D");
    Pair(vec![("D", cov)])
}

/// Coverage of τ (F_incoh = 1/e) over `trials` seeded ensembles: F = e^{−t/τ0} on a log grid
/// (20 points per decade), 20 runs, each with additive noise 0.03 g, g an AR(1) along the grid
/// (ρ = 0.9).
fn tau_coverage(trials: usize) -> Pair {
    let tau0 = 1.7;
    let t: Vec<f64> = (0..=50)
        .map(|k| 10f64.powf(-1.0 + 0.05 * k as f64))
        .collect();
    let mut cov = Coverage::default();
    for trial in 0..trials {
        let mut rng = ChaCha8Rng::seed_from_u64(9000 + trial as u64);
        let runs: Vec<Vec<f64>> = (0..20)
            .map(|_| {
                let g = ar1(&mut rng, t.len(), 0.9);
                t.iter()
                    .zip(&g)
                    .map(|(v, g)| (-v / tau0).exp() + 0.03 * g)
                    .collect()
            })
            .collect();
        let ens = Ensemble::new(t.clone(), runs).unwrap();
        let (_, est) = tau_with_errors(&ens).unwrap();
        cov.add(&est, tau0);
    }
    println!("tau: truth {tau0}");
    cov.report("tau");
    Pair(vec![("tau", cov)])
}

/// Coverage of ω_max over `trials` seeded ensembles: C_l = damped-oscillator velocity spectrum
/// ω²Γ/((ω0² − ω²)² + ω²Γ²) (peak exactly at ω0 = 0.8, Γ = 0.5) on a grid of spacing Γ/10,
/// 20 runs, each multiplied by (1 + 0.05 g), g an AR(1) along ω (ρ = 0.9); cubic through 5
/// points. (A 5-point parabola is biased by ≈ 11 % of Δω here, several σ: its jackknife
/// coverage was 3 %.)
fn omega_max_coverage(trials: usize) -> Pair {
    let (w0, gamma) = (0.8, 0.5);
    let omega: Vec<f64> = (0..50).map(|k| 0.05 * k as f64).collect();
    let exact: Vec<f64> = omega
        .iter()
        .map(|&w| w * w * gamma / ((w0 * w0 - w * w).powi(2) + w * w * gamma * gamma))
        .collect();
    let opts = PeakOptions {
        points: 5,
        cubic: true,
        ..Default::default()
    };
    let mut cov = Coverage::default();
    for trial in 0..trials {
        let mut rng = ChaCha8Rng::seed_from_u64(13000 + trial as u64);
        let runs: Vec<Vec<f64>> = (0..20)
            .map(|_| {
                let g = ar1(&mut rng, omega.len(), 0.9);
                exact
                    .iter()
                    .zip(&g)
                    .map(|(c, g)| c * (1.0 + 0.05 * g))
                    .collect()
            })
            .collect();
        let ens = Ensemble::new(omega.clone(), runs).unwrap();
        let (_, est) = omega_max_with_errors(&ens, &opts).unwrap();
        cov.add(&est, w0);
    }
    println!("omega_max: truth {w0}");
    cov.report("omega_max");
    Pair(vec![("omega_max", cov)])
}

/// Coverage of c over `trials` seeded campaigns: C_l(q,ω) at q = 0.2, 0.4, …, 1.0 as
/// damped-oscillator spectra peaked exactly at ω0 = c q (Γ = 0.5 q; grid spacing 0.01 ≤ Γ/10),
/// 20 runs shared by all q, each run's spectrum multiplied by (1 + 0.05 g), g an AR(1) along ω
/// (ρ = 0.9), independent between q; ω_max by the cubic on the top of each peak
/// (C_l ≥ 0.9 × max, at least 5 points), c through the origin.
fn sound_speed_coverage(trials: usize) -> Pair {
    let c0 = 1.1;
    let q = [0.2, 0.4, 0.6, 0.8, 1.0];
    let omega: Vec<f64> = (0..400).map(|k| 0.005 * k as f64).collect();
    let peak = PeakOptions {
        points: 5,
        cubic: true,
        top_fraction: Some(0.9),
        ..Default::default()
    };
    let mut cov = Coverage::default();
    for trial in 0..trials {
        let mut rng = ChaCha8Rng::seed_from_u64(17000 + trial as u64);
        let ensembles: Vec<Ensemble> = q
            .iter()
            .map(|&qv| {
                let (w0, gamma) = (c0 * qv, 0.5 * qv);
                let runs = (0..20)
                    .map(|_| {
                        let g = ar1(&mut rng, omega.len(), 0.9);
                        omega
                            .iter()
                            .zip(&g)
                            .map(|(&w, g)| {
                                let c = w * w * gamma
                                    / ((w0 * w0 - w * w).powi(2) + w * w * gamma * gamma);
                                c * (1.0 + 0.05 * g)
                            })
                            .collect()
                    })
                    .collect();
                Ensemble::new(omega.clone(), runs).unwrap()
            })
            .collect();
        let r =
            sound_speed_with_errors(&q, &ensembles, &peak, &SoundSpeedOptions::default()).unwrap();
        cov.add(&r.c, c0);
    }
    println!("c: truth {c0}");
    cov.report("c");
    Pair(vec![("c", cov)])
}

/// Coverage counts of one or two quantities of a test.
struct Pair(Vec<(&'static str, Coverage)>);

/// Quantities whose naive covariance error is not expected to under-cover: τ is interpolated
/// between two neighbouring points, so correlations along t hardly matter (both ≈ 68 %); for
/// ω_max, noise that is smooth along ω mostly rescales the peak without moving it, so the naive
/// error is too large (it over-covers, ≈ 97 %). Printed, not asserted.
const NOT_UNDER_COVERED: [&str; 2] = ["tau", "omega_max"];

impl Pair {
    fn assert_calibrated(&self, band: (f64, f64)) {
        for (name, c) in &self.0 {
            c.assert_calibrated(name, band, !NOT_UNDER_COVERED.contains(name));
        }
    }
}
