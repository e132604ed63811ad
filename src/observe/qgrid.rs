//! Wave-vector shells on the reciprocal lattice of the periodic box.
//!
//! In a cubic box of side L only q = (2π/L)(n_x, n_y, n_z), n ∈ ℤ³, are compatible with the
//! periodic boundaries. A requested |q| = q_target selects the *shell* of lattice vectors with
//! q_target − Δq/2 ≤ |q| < q_target + Δq/2 (Δq defaults to 2π/L, the lattice spacing; the paper's
//! q values are such bins). Of each pair ±q only one member is kept (the one whose first non-zero
//! component is positive): ρ_−q = ρ_q* for real positions, so the other member carries no new
//! information. A shell with more than `cap` vectors keeps a deterministic, evenly spread subset:
//! the vectors are sorted by (|n|², n_x, n_y, n_z) and the k-th of `cap` kept vectors is entry
//! ⌊k·M/cap⌋ of the M in the shell, so the subset spans the whole radial width of the bin and
//! does not depend on anything but (L, q_target, Δq, cap).
//!
//! Every output records the shell's mean |q| (over the kept vectors) and the number of vectors,
//! `n_vectors`, alongside the requested `q_target`.

use super::error::ObserveError;
use crate::schema::ShellKey;
use std::f64::consts::PI;

/// One shell: the kept lattice vectors around one requested |q|.
#[derive(Debug, Clone, PartialEq)]
pub struct Shell {
    /// Requested |q|.
    pub q_target: f64,
    /// Mean |q| of the kept vectors.
    pub q_mean: f64,
    /// Kept vectors as integer lattice indices n (q = 2π n / L), one of each ±q pair.
    pub n: Vec<[i32; 3]>,
    /// Vectors in the bin before the cap (one of each ±q pair).
    pub n_available: usize,
}

impl Shell {
    /// The shell's columns in the correlation tables.
    pub fn key(&self) -> ShellKey {
        ShellKey {
            q_target: self.q_target,
            q: self.q_mean,
            n_vectors: self.n.len() as u64,
        }
    }

    /// Number of kept vectors.
    pub fn n_vectors(&self) -> usize {
        self.n.len()
    }

    /// |q| of every kept vector.
    pub fn q_norms(&self, box_l: f64) -> Vec<f64> {
        let k = 2.0 * PI / box_l;
        self.n
            .iter()
            .map(|n| k * ((n[0] * n[0] + n[1] * n[1] + n[2] * n[2]) as f64).sqrt())
            .collect()
    }
}

/// The shells of a list of requested |q|.
#[derive(Debug, Clone, PartialEq)]
pub struct QGrid {
    /// Box side L.
    pub box_l: f64,
    /// Bin width Δq.
    pub dq: f64,
    /// Vector cap per shell.
    pub cap: usize,
    /// The shells, in the order requested.
    pub shells: Vec<Shell>,
}

/// True for the canonical member of a ±n pair: the first non-zero component is positive.
fn canonical(n: [i32; 3]) -> bool {
    n[0] > 0 || (n[0] == 0 && (n[1] > 0 || (n[1] == 0 && n[2] > 0)))
}

impl QGrid {
    /// Build the shells. `dq = None` means 2π/L. Errors: q ≤ 0 or not finite, Δq ≤ 0, cap = 0,
    /// and a bin without any lattice vector.
    pub fn new(
        box_l: f64,
        q_targets: &[f64],
        dq: Option<f64>,
        cap: usize,
    ) -> Result<QGrid, ObserveError> {
        let k = 2.0 * PI / box_l;
        let dq = dq.unwrap_or(k);
        if !(dq > 0.0 && dq.is_finite()) {
            return Err(ObserveError::range("dq", dq, "dq > 0"));
        }
        if cap == 0 {
            return Err(ObserveError::range("q-cap", cap, "q-cap ≥ 1"));
        }
        if q_targets.is_empty() {
            return Err(ObserveError::range("q", "(empty)", "at least one q > 0"));
        }
        let mut shells = Vec::with_capacity(q_targets.len());
        for &q in q_targets {
            if !(q > 0.0 && q.is_finite()) {
                return Err(ObserveError::range("q", q, "finite q > 0"));
            }
            let lo = (q - 0.5 * dq).max(0.0);
            let hi = q + 0.5 * dq;
            let nmax = (hi / k).ceil() as i32;
            let (lo2, hi2) = ((lo / k).powi(2), (hi / k).powi(2));
            let mut v: Vec<[i32; 3]> = Vec::new();
            for nx in 0..=nmax {
                for ny in -nmax..=nmax {
                    for nz in -nmax..=nmax {
                        let n = [nx, ny, nz];
                        if !canonical(n) {
                            continue;
                        }
                        let r2 = (nx * nx + ny * ny + nz * nz) as f64;
                        if r2 >= lo2 && r2 < hi2 {
                            v.push(n);
                        }
                    }
                }
            }
            if v.is_empty() {
                return Err(ObserveError::EmptyShell {
                    q,
                    lo,
                    hi,
                    box_l,
                    q_min: k,
                });
            }
            v.sort_by_key(|n| (n[0] * n[0] + n[1] * n[1] + n[2] * n[2], n[0], n[1], n[2]));
            let m = v.len();
            let kept: Vec<[i32; 3]> = if m > cap {
                (0..cap).map(|j| v[j * m / cap]).collect()
            } else {
                v
            };
            let q_mean = kept
                .iter()
                .map(|n| k * ((n[0] * n[0] + n[1] * n[1] + n[2] * n[2]) as f64).sqrt())
                .sum::<f64>()
                / kept.len() as f64;
            shells.push(Shell {
                q_target: q,
                q_mean,
                n: kept,
                n_available: m,
            });
        }
        Ok(QGrid {
            box_l,
            dq,
            cap,
            shells,
        })
    }

    /// Largest |n_a| over all shells and axes (the highest power the phase recurrence needs).
    pub fn n_max(&self) -> usize {
        self.shells
            .iter()
            .flat_map(|s| s.n.iter())
            .flat_map(|n| n.iter())
            .map(|&c| c.unsigned_abs() as usize)
            .max()
            .unwrap_or(0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shells_count_and_symmetry() {
        let l = 10.0;
        let k = 2.0 * PI / l;
        // A bin [0.75k, 1.25k) holds the 6 vectors |n| = 1, 3 of them canonical.
        let g = QGrid::new(l, &[k], Some(0.5 * k), 1000).unwrap();
        assert_eq!(g.shells[0].n_vectors(), 3);
        assert!((g.shells[0].q_mean - k).abs() < 1e-12);
        // The default bin [0.914k, 1.914k) around √2 k holds |n|² = 1, 2, 3.
        let g = QGrid::new(l, &[1.414 * k], None, 1000).unwrap();
        // |n|² = 1 (6) + 2 (12) + 3 (8) = 26 vectors → 13 canonical.
        assert_eq!(g.shells[0].n_available, 13);
        for n in &g.shells[0].n {
            assert!(canonical(*n));
            assert!(!g.shells[0].n.contains(&[-n[0], -n[1], -n[2]]));
        }
        // Cap: deterministic and spread over the bin.
        let a = QGrid::new(l, &[3.0], None, 10).unwrap();
        let b = QGrid::new(l, &[3.0], None, 10).unwrap();
        assert_eq!(a, b);
        assert_eq!(a.shells[0].n_vectors(), 10);
        assert!(a.shells[0].n_available > 100);
        assert!((a.shells[0].q_mean - 3.0).abs() < 0.5 * k);
    }

    #[test]
    fn bad_input_is_refused() {
        assert!(QGrid::new(10.0, &[0.0], None, 10).is_err());
        assert!(QGrid::new(10.0, &[-1.0], None, 10).is_err());
        assert!(QGrid::new(10.0, &[1.0], Some(0.0), 10).is_err());
        assert!(QGrid::new(10.0, &[1.0], None, 0).is_err());
        // 0.1 < 2π/10 − Δq/2 with a narrow bin: empty.
        let e = QGrid::new(10.0, &[0.1], Some(0.05), 10).unwrap_err();
        assert!(e.to_string().contains("--q = 0.1"), "{e}");
    }
}
