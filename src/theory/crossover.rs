//! Crossover wave number q_c between the inelastic and the elastic-like (diffusive) regime of the
//! temperature fluctuations (paper Eq. eq:qc, docs/theory.md §1).

use super::basics::chi;
use std::f64::consts::PI;

/// Crossover wave number q_c (a = 1), paper Eq. (eq:qc):
/// q_c² a² = 6(1−ε²)(1+ε)(49−33ε) χ² 36 η² / (75π).
///
/// It is the solution of D_T q_c² = 3Γ0/(2T0) with the Enskog ω_E and the "Brilliantov" D_T
/// ([`crate::theory::transport::brilliantov`]); it does not depend on the temperature.
pub fn q_c(eta: f64, eps: f64) -> f64 {
    let c = chi(eta);
    (6.0 * (1.0 - eps * eps) * (1.0 + eps) * (49.0 - 33.0 * eps) * c * c * 36.0 * eta * eta
        / (75.0 * PI))
        .sqrt()
}

/// The paper's Table qcvalues as printed: (η, ε, q_c a), two decimals.
pub const TABLE_QCVALUES: [(f64, f64, f64); 6] = [
    (0.05, 0.8, 0.21),
    (0.05, 0.9, 0.14),
    (0.1, 0.8, 0.48),
    (0.1, 0.9, 0.33),
    (0.2, 0.8, 1.29),
    (0.2, 0.9, 0.89),
];

#[cfg(test)]
mod tests {
    use super::*;
    use crate::theory::basics::temperature_relaxation_rate;
    use crate::theory::transport::brilliantov;

    #[test]
    fn table_qcvalues_of_the_paper() {
        // Table qcvalues, printed to two decimals: the value must round to the printed one.
        for (eta, eps, printed) in TABLE_QCVALUES {
            let q = q_c(eta, eps);
            assert_eq!(
                format!("{q:.2}"),
                format!("{printed:.2}"),
                "eta={eta} eps={eps} q_c={q}"
            );
        }
    }

    #[test]
    fn q_c_is_where_heat_diffusion_equals_relaxation() {
        // D_T(Brilliantov) q_c² = 3Γ0/(2T0), an identity (rounding only).
        for (eta, eps) in [(0.05, 0.8), (0.1, 0.9), (0.3, 0.5)] {
            let d_t = brilliantov(eta, eps, 1.0).d_t;
            let lhs = d_t * q_c(eta, eps).powi(2);
            let rhs = temperature_relaxation_rate(eta, eps, 1.0);
            assert!((lhs - rhs).abs() <= 1e-12 * rhs);
        }
        assert_eq!(q_c(0.2, 1.0), 0.0);
    }
}
