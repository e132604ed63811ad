//! Weighted least-squares straight lines.

use super::{AnalysisError, check_shape, check_sigma};

/// y = slope·x + intercept fitted with weights 1/σ².
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineFit {
    /// Fitted slope.
    pub slope: f64,
    /// 0 for a fit through the origin.
    pub intercept: f64,
    /// Covariance (J^T W J)^{-1} of (slope, intercept); intercept entries 0 through the origin.
    pub covariance: [[f64; 2]; 2],
    /// χ² = Σ ((y − slope x − intercept)/σ)².
    pub chi2: f64,
    /// Degrees of freedom: n − 2 (n − 1 through the origin).
    pub dof: usize,
}

impl LineFit {
    /// Standard error of the slope, √cov₀₀.
    pub fn slope_err(&self) -> f64 {
        self.covariance[0][0].sqrt()
    }

    /// Standard error of the intercept, √cov₁₁ (0 through the origin).
    pub fn intercept_err(&self) -> f64 {
        self.covariance[1][1].sqrt()
    }

    /// χ²/dof (NaN without degrees of freedom).
    pub fn chi2_per_dof(&self) -> f64 {
        if self.dof > 0 {
            self.chi2 / self.dof as f64
        } else {
            f64::NAN
        }
    }
}

/// Weighted linear least squares of y = a x + b (or y = a x with `through_origin`), weights
/// w = 1/σ². The covariance is the unscaled (J^T W J)^{-1}: the σ are taken as known standard
/// errors. `quantity` names the result in errors.
pub fn fit_line(
    quantity: &'static str,
    x: &[f64],
    y: &[f64],
    sigma: &[f64],
    through_origin: bool,
) -> Result<LineFit, AnalysisError> {
    let min = if through_origin { 1 } else { 2 };
    check_shape(quantity, x, y, sigma, min)?;
    check_sigma(quantity, sigma, 0)?;
    let (mut sw, mut sx, mut sy, mut sxx, mut sxy) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for k in 0..x.len() {
        let w = 1.0 / (sigma[k] * sigma[k]);
        sw += w;
        sx += w * x[k];
        sy += w * y[k];
        sxx += w * x[k] * x[k];
        sxy += w * x[k] * y[k];
    }
    let (slope, intercept, covariance) = if through_origin {
        if sxx <= 0.0 {
            return Err(AnalysisError::WindowTooShort {
                quantity,
                reason: "all abscissae are zero".into(),
            });
        }
        (sxy / sxx, 0.0, [[1.0 / sxx, 0.0], [0.0, 0.0]])
    } else {
        // Centre x for a well-conditioned solve.
        let xm = sx / sw;
        let sxx_c = sxx - sx * xm;
        if sxx_c <= 0.0 {
            return Err(AnalysisError::WindowTooShort {
                quantity,
                reason: "abscissae do not vary".into(),
            });
        }
        let slope = (sxy - xm * sy) / sxx_c;
        let intercept = sy / sw - slope * xm;
        let var_a = 1.0 / sxx_c;
        let cov_ab = -xm / sxx_c;
        let var_b = 1.0 / sw + xm * xm / sxx_c;
        (slope, intercept, [[var_a, cov_ab], [cov_ab, var_b]])
    };
    let chi2 = (0..x.len())
        .map(|k| ((y[k] - slope * x[k] - intercept) / sigma[k]).powi(2))
        .sum();
    Ok(LineFit {
        slope,
        intercept,
        covariance,
        chi2,
        dof: x.len() - min,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_line_and_textbook_errors() {
        let x = [1.0, 2.0, 3.0, 4.0];
        let y: Vec<f64> = x.iter().map(|v| 2.0 * v + 0.5).collect();
        let s = [0.1; 4];
        let f = fit_line("test", &x, &y, &s, false).unwrap();
        assert!((f.slope - 2.0).abs() < 1e-13 && (f.intercept - 0.5).abs() < 1e-13);
        // Unweighted textbook: var(a) = σ²/Σ(x − x̄)² = 0.01/5.
        assert!((f.covariance[0][0] - 0.002).abs() < 1e-15);
        assert_eq!(f.dof, 2);
        let g = fit_line("test", &x, &y, &s, true).unwrap();
        assert!((g.covariance[0][0] - 0.01 / 30.0).abs() < 1e-16);
        assert!(fit_line("test", &x, &y[..3], &s, false).is_err());
    }
}
