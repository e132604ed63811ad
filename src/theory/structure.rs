//! Percus–Yevick static structure factor of elastic hard spheres (Wertheim 1963, Thiele 1963;
//! docs/theory.md §6). Accurate to about 1 % at η ≤ 0.2; underestimates the first peak by a few % at
//! η = 0.4. Used by the structure test of the engine.

/// ∫₀¹ r^m j0(x r) dr for m = 2, 3, 5: power series for |x| < 2 (the closed forms cancel
/// badly at small x), closed forms F2, F3, F5 of docs/theory.md §6 otherwise.
fn moment(m: u32, x: f64) -> f64 {
    if x.abs() < 2.0 {
        moment_series(m, x)
    } else {
        moment_closed(m, x)
    }
}

/// Σ_k (−1)^k x^{2k} / ((2k+1)! (m + 2k + 1)); 20 terms reach 2^40/41! ≈ 3e-38 at |x| = 2.
fn moment_series(m: u32, x: f64) -> f64 {
    let x2 = x * x;
    let mut term = 1.0; // (−1)^k x^{2k}/(2k+1)!
    let mut sum = 0.0;
    for k in 0..20u32 {
        sum += term / f64::from(m + 2 * k + 1);
        term *= -x2 / f64::from((2 * k + 2) * (2 * k + 3));
    }
    sum
}

/// F2 = (sin x − x cos x)/x³, F3 = (2x sin x − (x²−2) cos x − 2)/x⁴,
/// F5 = ((4x³ − 24x) sin x − (x⁴ − 12x² + 24) cos x + 24)/x⁶.
fn moment_closed(m: u32, x: f64) -> f64 {
    let (s, c) = x.sin_cos();
    match m {
        2 => (s - x * c) / x.powi(3),
        3 => (2.0 * x * s - (x * x - 2.0) * c - 2.0) / x.powi(4),
        5 => {
            ((4.0 * x.powi(3) - 24.0 * x) * s - (x.powi(4) - 12.0 * x * x + 24.0) * c + 24.0)
                / x.powi(6)
        }
        _ => unreachable!("only the moments 2, 3, 5 enter the PY direct correlation function"),
    }
}

/// n ĉ(q) of the Percus–Yevick direct correlation function, x = q a:
/// n ĉ = −24η [λ1 F2 + 6ηλ2 F3 + (ηλ1/2) F5], λ1 = (1+2η)²/(1−η)⁴, λ2 = −(1+η/2)²/(1−η)⁴.
pub fn n_c_hat_percus_yevick(q: f64, eta: f64) -> f64 {
    let l1 = (1.0 + 2.0 * eta).powi(2) / (1.0 - eta).powi(4);
    let l2 = -(1.0 + 0.5 * eta).powi(2) / (1.0 - eta).powi(4);
    -24.0
        * eta
        * (l1 * moment(2, q) + 6.0 * eta * l2 * moment(3, q) + 0.5 * eta * l1 * moment(5, q))
}

/// Percus–Yevick static structure factor S(q) = 1/(1 − n ĉ(q)) (a = 1).
pub fn s_percus_yevick(q: f64, eta: f64) -> f64 {
    1.0 / (1.0 - n_c_hat_percus_yevick(q, eta))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closed_forms_match_series_at_the_switch() {
        // The two branches agree where `moment` switches (|x| = 2) and beyond; the closed form
        // loses ≈ 3 digits to cancellation in F5 there, so 1e-12 absolute.
        for m in [2, 3, 5] {
            for x in [2.0, 2.5, 3.0] {
                let (a, b) = (moment_series(m, x), moment_closed(m, x));
                assert!((a - b).abs() < 1e-12, "m = {m}, x = {x}: {a} {b}");
            }
        }
        // x → 0: ∫₀¹ r^m dr = 1/(m+1).
        assert!((moment(5, 0.0) - 1.0 / 6.0).abs() < 1e-16);
    }

    #[test]
    fn compressibility_limit() {
        // S(q → 0) = (1−η)⁴/(1+2η)², the PY compressibility route; q = 1e-4 differs from q = 0
        // by O(q²) ≈ 1e-8 relative.
        for eta in [0.05_f64, 0.1, 0.2, 0.4] {
            let exact = (1.0 - eta).powi(4) / (1.0 + 2.0 * eta).powi(2);
            assert!((s_percus_yevick(0.0, eta) - exact).abs() < 1e-14 * exact);
            assert!((s_percus_yevick(1e-4, eta) - exact).abs() < 1e-7 * exact);
        }
    }

    #[test]
    fn large_q_and_peak() {
        for eta in [0.1, 0.2, 0.4] {
            // |n ĉ| ≲ 24η λ1 (1 + η/2)/q² at large q: < 2e-3 at q = 200 for η ≤ 0.4.
            assert!((s_percus_yevick(200.0, eta) - 1.0).abs() < 2e-3);
        }
        // First peak near q a ≈ 2π·1.1 at η = 0.4, with S_max ≈ 2.0 (PY).
        let (q_peak, s_max) = (500..1000)
            .map(|k| f64::from(k) * 0.01)
            .map(|q| (q, s_percus_yevick(q, 0.4)))
            .fold((0.0, 0.0), |a, b| if b.1 > a.1 { b } else { a });
        assert!((6.5..7.5).contains(&q_peak), "q_peak = {q_peak}");
        assert!((1.8..2.3).contains(&s_max), "s_max = {s_max}");
    }
}
