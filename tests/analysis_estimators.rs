//! Estimators of `granfluid::analysis` on synthetic data with known answers.

use granfluid::analysis::{
    AnalysisError, DiffusionOptions, Ensemble, PeakOptions, SoundSpeedOptions, diffusion_from_msd,
    diffusion_with_errors, omega_max, sound_speed, sound_speed_with_errors, tau_one_over_e,
    tau_with_errors,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// n points per decade from 10^lo to 10^hi.
/// `n_runs` synthetic runs y_r(x) = f(x, z) over the grid `x`, with z a standard normal draw
/// per point and run (in run-major order from `rng`).
fn noisy_runs(
    x: &[f64],
    n_runs: usize,
    rng: &mut ChaCha8Rng,
    f: impl Fn(f64, f64) -> f64,
) -> Vec<Vec<f64>> {
    (0..n_runs)
        .map(|_| {
            x.iter()
                .map(|&v| {
                    let z: f64 = StandardNormal.sample(rng);
                    f(v, z)
                })
                .collect()
        })
        .collect()
}

fn log_grid(lo: f64, hi: f64, per_decade: usize) -> Vec<f64> {
    let n = ((hi - lo) * per_decade as f64).round() as usize;
    (0..=n)
        .map(|k| 10f64.powf(lo + (hi - lo) * k as f64 / n as f64))
        .collect()
}

/// MSD of a particle whose velocity autocorrelation decays as e^{−t/τ_v}:
/// ⟨Δr²⟩ = 6D[t − τ_v(1 − e^{−t/τ_v})] (ballistic 3T t² at t ≪ τ_v, diffusive at t ≫ τ_v).
fn msd_exact(t: f64, d: f64, tau_v: f64) -> f64 {
    6.0 * d * (t - tau_v * (1.0 - (-t / tau_v).exp()))
}

#[test]
fn diffusion_from_linear_plus_ballistic_msd() {
    let (d, tau_v) = (0.37, 0.8);
    let t = log_grid(-2.0, 3.0, 20);
    let msd: Vec<f64> = t.iter().map(|&v| msd_exact(v, d, tau_v)).collect();
    // Standard errors growing like the MSD itself (relative 1e-4), as for a real ensemble.
    let sigma: Vec<f64> = msd.iter().map(|m| 1e-4 * m).collect();
    let fit = diffusion_from_msd(&t, &msd, &sigma, &DiffusionOptions::default()).unwrap();
    println!("D fit: {fit:?}");
    assert!((fit.d / d - 1.0).abs() < 1e-3, "D = {} vs {d}", fit.d);
    // The window starts after the crossover: local slope within 1 % ⇒ e^{−t/τ_v} ≤ 0.01.
    assert!(fit.t_window.0 > 3.0 * tau_v, "window {:?}", fit.t_window);
    assert_eq!(fit.t_window.1, t[t.len() - 1]);
    // The intercept is the ballistic offset −6Dτ_v.
    // (2 %: the residual e^{−t/τ_v} at the start of the window biases the intercept slightly).
    assert!((fit.intercept / (-6.0 * d * tau_v) - 1.0).abs() < 2e-2);
}

#[test]
fn diffusion_ensemble_errors_are_consistent() {
    // Independent per-point noise: the jackknife and covariance errors must then agree.
    let (d, tau_v) = (0.2, 0.5);
    let t = log_grid(-1.0, 2.0, 10);
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let runs = noisy_runs(&t, 40, &mut rng, |v, z| {
        msd_exact(v, d, tau_v) * (1.0 + 0.02 * z)
    });
    let ens = Ensemble::new(t, runs).unwrap();
    let (fit, est) = diffusion_with_errors(&ens, &DiffusionOptions::default()).unwrap();
    println!("D ensemble: {fit:?} {est:?}");
    assert!((est.value - d).abs() < 4.0 * est.sigma_jackknife);
    let ratio = est.sigma_jackknife / est.sigma_cov;
    assert!(ratio > 0.6 && ratio < 1.6, "jackknife/cov = {ratio}");
}

#[test]
fn tau_from_exponential() {
    // 50 points per decade: interpolation error in ln τ ≤ h²/8 = 2.7e-4.
    let tau0 = 2.3;
    let t = log_grid(-2.0, 2.0, 50);
    let f: Vec<f64> = t.iter().map(|v| (-v / tau0).exp()).collect();
    let sigma = vec![1e-3; t.len()];
    let fit = tau_one_over_e(&t, &f, &sigma).unwrap();
    println!("tau fit: {fit:?}");
    assert!((fit.tau / tau0 - 1.0).abs() < 1e-3, "tau = {}", fit.tau);
    // σ_τ = τ e σ_F / |d ln F/d ln t| and d ln F/d ln t = −1 at t = τ.
    let expected = tau0 * std::f64::consts::E * 1e-3;
    assert!((fit.tau_err / expected - 1.0).abs() < 0.05);
}

#[test]
fn tau_ensemble_and_errors() {
    let tau0 = 1.2;
    let t = log_grid(-1.0, 1.5, 20);
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let runs = noisy_runs(&t, 30, &mut rng, |v, z| (-v / tau0).exp() + 0.01 * z);
    let ens = Ensemble::new(t.clone(), runs).unwrap();
    let (_, est) = tau_with_errors(&ens).unwrap();
    println!("tau ensemble: {est:?}");
    assert!((est.value - tau0).abs() < 4.0 * est.sigma_jackknife);
    // No crossing on a too short time window.
    let e = tau_one_over_e(&t[..5], &[0.9; 5], &[0.01; 5]).unwrap_err();
    assert!(matches!(e, AnalysisError::NoCrossing { .. }));
}

/// Velocity spectrum of a damped harmonic oscillator: exactly peaked at ω = ω0.
fn oscillator(w: f64, w0: f64, gamma: f64) -> f64 {
    w * w * gamma / ((w0 * w0 - w * w).powi(2) + w * w * gamma * gamma)
}

#[test]
fn omega_max_of_damped_oscillator() {
    // Peak at ω0 = 1.3 with width Γ = 0.6, on grids shifted by tenths of a spacing relative to
    // the peak. The bias of the 3-point parabola is O(Δω²) (the peak is asymmetric), so
    // |error|/Δω grows ∝ Δω: observed ≈ 2.6 % of Δω at Δω = Γ/10 and ≈ 0.65 % at Δω = Γ/40.
    // Asserted: < 3 % of Δω at Γ/10 and < 1 % of Δω at Γ/40. The cubic through 5 points has no
    // systematic shift (its error changes sign with the grid offset, mean ≈ 1 % of Δω at Γ/10)
    // but a worst case of ≈ 7 % of Δω at Γ/10 and 0.46 % at Γ/40; asserted < 1 % at Γ/40.
    let (w0, gamma) = (1.3, 0.6);
    let cubic = PeakOptions {
        points: 5,
        cubic: true,
        ..Default::default()
    };
    for (per_width, tol, opts) in [
        (10.0, 0.03, PeakOptions::default()),
        (40.0, 0.01, PeakOptions::default()),
        (40.0, 0.01, cubic),
    ] {
        let dw = gamma / per_width;
        let mut worst: f64 = 0.0;
        for shift in 0..10 {
            let offset = dw * shift as f64 / 10.0;
            let n = (3.0 * w0 / dw) as usize;
            let omega: Vec<f64> = (0..n).map(|k| offset + dw * k as f64).collect();
            let c: Vec<f64> = omega.iter().map(|&w| oscillator(w, w0, gamma)).collect();
            let sigma = vec![1e-3; omega.len()];
            let fit = omega_max(&omega, &c, &sigma, &opts).unwrap();
            worst = worst.max((fit.omega_max - w0).abs() / dw);
        }
        println!(
            "omega_max, grid spacing Γ/{per_width}, cubic {}: worst |error| / spacing = {worst:.2e}",
            opts.cubic
        );
        assert!(worst < tol);
    }
    // A peak beyond the grid is reported, not guessed.
    let omega: Vec<f64> = (0..10).map(|k| 0.1 * k as f64).collect();
    let c: Vec<f64> = omega.iter().map(|&w| oscillator(w, w0, gamma)).collect();
    let e = omega_max(&omega, &c, &[1e-3; 10], &PeakOptions::default()).unwrap_err();
    assert!(
        e.to_string().starts_with("omega_max: peak not resolved"),
        "{e}"
    );
}

#[test]
fn sound_speed_exact_and_noisy() {
    let c0 = 1.37;
    let q: Vec<f64> = (1..=8).map(|k| 0.15 * k as f64).collect();
    let w: Vec<f64> = q.iter().map(|v| c0 * v).collect();
    let sigma = vec![0.01; q.len()];
    let fit = sound_speed(&q, &w, &sigma, &SoundSpeedOptions::default()).unwrap();
    assert!((fit.c - c0).abs() < 1e-12);
    // Default range q ≤ 1: 6 of the 8 wave numbers.
    assert_eq!(fit.n_q, 6);
    assert_eq!(fit.q_range, (q[0], q[5]));
    let with_b = SoundSpeedOptions {
        intercept: true,
        ..Default::default()
    };
    let fit_b = sound_speed(&q, &w, &sigma, &with_b).unwrap();
    assert!((fit_b.c - c0).abs() < 1e-12 && fit_b.intercept.unwrap().0.abs() < 1e-12);
    // With independent Gaussian noise of the stated σ: within 3σ, χ²/dof of order 1.
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let noisy: Vec<f64> = w
        .iter()
        .map(|v| {
            let z: f64 = StandardNormal.sample(&mut rng);
            v + 0.01 * z
        })
        .collect();
    let fit = sound_speed(&q, &noisy, &sigma, &SoundSpeedOptions::default()).unwrap();
    println!("c noisy: {fit:?}");
    assert!((fit.c - c0).abs() < 3.0 * fit.c_err);
    assert!(fit.chi2_per_dof < 4.0);
}

#[test]
fn sound_speed_from_current_spectra() {
    // C_l(q,ω) ensembles: damped-oscillator peaks at ω0 = c q (width Γ = 0.5 q, so the grid
    // spacing 0.01 is ≤ Γ/10), each run with 5 % independent noise; 20 runs shared by all q.
    // c must come out within 4 jackknife σ (the parabola bias, ≤ 3 % of Δω, is far below σ).
    let c0 = 1.1;
    let q = [0.2, 0.4, 0.6, 0.8, 1.0];
    let omega: Vec<f64> = (0..250).map(|k| 0.01 * k as f64).collect();
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let n_runs = 20;
    let mut ensembles = Vec::new();
    for &qv in &q {
        let runs = noisy_runs(&omega, n_runs, &mut rng, |w, z| {
            oscillator(w, c0 * qv, 0.5 * qv) * (1.0 + 0.05 * z) + 1e-3 * z
        });
        ensembles.push(Ensemble::new(omega.clone(), runs).unwrap());
    }
    let result = sound_speed_with_errors(
        &q,
        &ensembles,
        &PeakOptions::default(),
        &SoundSpeedOptions::default(),
    )
    .unwrap();
    let (fit, c, peaks) = (result.fit, result.c, result.peaks);
    println!("c from spectra: {fit:?} {c:?}");
    for (p, e) in &peaks {
        println!(
            "  omega_max = {} ± {} (cov) ± {} (jk)",
            p.omega_max, e.sigma_cov, e.sigma_jackknife
        );
    }
    assert_eq!(peaks.len(), q.len());
    assert!((c.value - c0).abs() < 4.0 * c.sigma_jackknife, "{c:?}");
    assert!(c.sigma_jackknife > 0.0 && c.sigma_cov > 0.0);
}
