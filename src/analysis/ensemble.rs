//! Ensembles of independent runs, their mean and standard error, and the leave-one-out jackknife.

use super::{AnalysisError, bad};
use serde::Serialize;

/// Mean and standard error of the mean of independent values, s/√n with
/// s² = Σ(x − x̄)²/(n − 1); the error is NaN for fewer than two values. The one implementation
/// of the mean/SEM pair (ensemble reduction, tables, tests).
pub fn mean_sem(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    if x.len() < 2 {
        return (mean, f64::NAN);
    }
    let var = x.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (n - 1.0);
    (mean, (var / n).sqrt())
}

/// Per-run curves y_r(x_k) of one correlation function on a shared abscissa `x` (t or ω).
#[derive(Debug, Clone, PartialEq)]
pub struct Ensemble {
    /// Shared abscissa, one value per point.
    pub x: Vec<f64>,
    /// `runs[r][k]` = run r at `x[k]`; at least two runs, all of length `x.len()`.
    pub runs: Vec<Vec<f64>>,
}

/// A derived quantity with both of its uncertainties.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Estimate {
    /// Value from the ensemble mean.
    pub value: f64,
    /// Least-squares (covariance-matrix) error from the pointwise standard errors, treating the
    /// points as independent; too small when they are correlated.
    pub sigma_cov: f64,
    /// Jackknife error over runs, √((n−1)/n Σ_i (θ_i − θ̄)²).
    pub sigma_jackknife: f64,
}

impl Ensemble {
    /// Validates the shape: n_runs ≥ 2, every run as long as `x`, all values finite.
    pub fn new(x: Vec<f64>, runs: Vec<Vec<f64>>) -> Result<Self, AnalysisError> {
        if runs.len() < 2 {
            return Err(bad(
                "ensemble",
                format!("{} runs, need at least 2 for errors", runs.len()),
            ));
        }
        if let Some(r) = runs.iter().position(|run| run.len() != x.len()) {
            return Err(bad(
                "ensemble",
                format!("run {r} has {} points, abscissa {}", runs[r].len(), x.len()),
            ));
        }
        if x.iter()
            .chain(runs.iter().flatten())
            .any(|v| !v.is_finite())
        {
            return Err(bad("ensemble", "non-finite value"));
        }
        Ok(Ensemble { x, runs })
    }

    /// Number of runs.
    pub fn n_runs(&self) -> usize {
        self.runs.len()
    }

    /// Number of points of each run's curve.
    pub fn n_points(&self) -> usize {
        self.x.len()
    }

    /// Mean over runs at every point.
    pub fn mean(&self) -> Vec<f64> {
        let n = self.n_runs() as f64;
        (0..self.n_points())
            .map(|k| self.runs.iter().map(|r| r[k]).sum::<f64>() / n)
            .collect()
    }

    /// Standard error of the mean at every point, s/√n with s² = Σ(y_r − ȳ)²/(n − 1).
    pub fn sem(&self) -> Vec<f64> {
        (0..self.n_points())
            .map(|k| mean_sem(&self.runs.iter().map(|r| r[k]).collect::<Vec<_>>()).1)
            .collect()
    }

    /// Mean of all runs except run `left_out`.
    pub fn leave_one_out_mean(&self, left_out: usize) -> Vec<f64> {
        let n = self.n_runs() as f64;
        let mean = self.mean();
        (0..self.n_points())
            .map(|k| (n * mean[k] - self.runs[left_out][k]) / (n - 1.0))
            .collect()
    }
}

/// Result of [`jackknife`]: the estimator on the full mean, its jackknife standard errors, and
/// the leave-one-out values.
#[derive(Debug, Clone, PartialEq)]
pub struct Jackknife {
    /// θ on the full-ensemble means.
    pub estimate: Vec<f64>,
    /// √((n−1)/n Σ_i (θ_i − θ̄)²) per component.
    pub sigma: Vec<f64>,
    /// θ_i, the estimator with run i left out.
    pub resamples: Vec<Vec<f64>>,
}

/// The mean curve of an ensemble (or of a leave-one-out subset) with its standard errors.
#[derive(Debug, Clone, PartialEq)]
pub struct Curve {
    /// Mean over the runs at every point.
    pub mean: Vec<f64>,
    /// s/√n of the runs it averages.
    pub sem: Vec<f64>,
}

impl Ensemble {
    /// Mean and standard error of all runs.
    pub fn curve(&self) -> Curve {
        Curve {
            mean: self.mean(),
            sem: self.sem(),
        }
    }

    /// Mean and standard error of all runs except `left_out` (n − 1 runs).
    pub fn leave_one_out(&self, left_out: usize) -> Curve {
        let m = (self.n_runs() - 1) as f64;
        let kept = || {
            self.runs
                .iter()
                .enumerate()
                .filter(move |(r, _)| *r != left_out)
                .map(|(_, run)| run)
        };
        let mean: Vec<f64> = (0..self.n_points())
            .map(|k| kept().map(|r| r[k]).sum::<f64>() / m)
            .collect();
        let sem = (0..self.n_points())
            .map(|k| {
                let ss: f64 = kept().map(|r| (r[k] - mean[k]).powi(2)).sum();
                if m > 1.0 {
                    (ss / (m - 1.0) / m).sqrt()
                } else {
                    0.0
                }
            })
            .collect();
        Curve { mean, sem }
    }
}

/// Leave-one-out jackknife over runs.
///
/// `ensembles` are curves measured on the same runs (e.g. C_l(q,ω) at several q); run i is left
/// out of all of them at once. `estimator` receives one [`Curve`] (mean and standard error) per
/// ensemble and returns a vector θ of derived quantities. It is called first on the full
/// ensembles and then on each of the n leave-one-out subsets, whose standard errors are those of
/// the n − 1 runs (so data-dependent weights are resampled too);
/// σ_k = √((n−1)/n Σ_i (θ_ik − θ̄_k)²).
pub fn jackknife<F>(ensembles: &[&Ensemble], mut estimator: F) -> Result<Jackknife, AnalysisError>
where
    F: FnMut(&[Curve]) -> Result<Vec<f64>, AnalysisError>,
{
    let Some(first) = ensembles.first() else {
        return Err(bad("jackknife", "no ensembles"));
    };
    let n = first.n_runs();
    if ensembles.iter().any(|e| e.n_runs() != n) {
        return Err(bad(
            "jackknife",
            "ensembles have different numbers of runs (they must share the runs)",
        ));
    }
    let full: Vec<Curve> = ensembles.iter().map(|e| e.curve()).collect();
    let estimate = estimator(&full)?;
    let mut resamples = Vec::with_capacity(n);
    for i in 0..n {
        let loo: Vec<Curve> = ensembles.iter().map(|e| e.leave_one_out(i)).collect();
        let theta = estimator(&loo).map_err(|e| AnalysisError::Resample {
            resample: i,
            cause: Box::new(e),
        })?;
        if theta.len() != estimate.len() {
            return Err(bad(
                "jackknife",
                "estimator returned a different number of values",
            ));
        }
        resamples.push(theta);
    }
    let nf = n as f64;
    let sigma = (0..estimate.len())
        .map(|k| {
            let bar = resamples.iter().map(|t| t[k]).sum::<f64>() / nf;
            let ss: f64 = resamples.iter().map(|t| (t[k] - bar).powi(2)).sum();
            ((nf - 1.0) / nf * ss).sqrt()
        })
        .collect();
    Ok(Jackknife {
        estimate,
        sigma,
        resamples,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_sem_and_leave_one_out() {
        let e = Ensemble::new(
            vec![0.0, 1.0],
            vec![vec![1.0, 2.0], vec![3.0, 2.0], vec![5.0, 2.0]],
        )
        .unwrap();
        assert_eq!(e.mean(), vec![3.0, 2.0]);
        let sem = e.sem();
        assert!((sem[0] - (4.0f64 / 3.0).sqrt()).abs() < 1e-15);
        assert_eq!(sem[1], 0.0);
        assert_eq!(e.leave_one_out_mean(0), vec![4.0, 2.0]);
        let loo = e.leave_one_out(0);
        assert_eq!(loo.mean, vec![4.0, 2.0]);
        assert!((loo.sem[0] - 1.0).abs() < 1e-15);
        assert!(Ensemble::new(vec![0.0], vec![vec![1.0]]).is_err());
        assert!(Ensemble::new(vec![0.0], vec![vec![1.0], vec![1.0, 2.0]]).is_err());
    }

    #[test]
    fn jackknife_of_the_mean_is_the_standard_error() {
        // For a linear estimator (the mean at one point) the jackknife error is exactly s/√n.
        let runs: Vec<Vec<f64>> = [0.3, -1.2, 2.5, 0.7, 1.1, -0.4]
            .iter()
            .map(|&v| vec![v])
            .collect();
        let e = Ensemble::new(vec![1.0], runs).unwrap();
        let jk = jackknife(&[&e], |c| Ok(vec![c[0].mean[0]])).unwrap();
        assert!((jk.sigma[0] - e.sem()[0]).abs() < 1e-14);
        assert_eq!(jk.resamples.len(), 6);
        assert!((jk.estimate[0] - e.mean()[0]).abs() < 1e-15);
    }

    #[test]
    fn failing_resample_is_reported() {
        let e = Ensemble::new(vec![0.0], vec![vec![1.0], vec![2.0], vec![-3.0]]).unwrap();
        let err = jackknife(&[&e], |c| {
            if c[0].mean[0] > 1.0 {
                Err(super::super::bad("test", "too large"))
            } else {
                Ok(vec![c[0].mean[0]])
            }
        })
        .unwrap_err();
        // Leaving out run 2 (−3) gives mean 1.5 > 1.
        assert!(
            matches!(err, AnalysisError::Resample { resample: 2, .. }),
            "{err}"
        );
    }
}
