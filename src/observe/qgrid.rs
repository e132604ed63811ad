//! Wave-vector shells on the reciprocal lattice of the periodic box.
//!
//! In a cubic box of side L only q = (2π/L)(n_x, n_y, n_z), n ∈ ℤ³, are compatible with the
//! periodic boundaries. A requested |q| = q_target selects lattice vectors in one of two ways
//! ([`ShellOptions`]):
//!
//! - **Pure shell** (q_target ≤ `pure_q_max`, default [`DEFAULT_PURE_Q_MAX`] = 1.0): exactly one
//!   lattice shell |n|² = m, the one whose |q| = (2π/L)√m lies nearest to q_target (the smaller m
//!   on a tie), provided it lies within the bin below; otherwise the request is an error. At small
//!   q neighbouring shells lie far apart (|n|² = 1 and 2 differ by 41 % in q), and a bin that
//!   mixes them averages two different sound peaks; a pure shell has one exact q.
//! - **Bin** (q_target > `pure_q_max`): all vectors with q_target − Δq/2 ≤ |q| < q_target + Δq/2
//!   (Δq defaults to 2π/L, the lattice spacing; the paper's q values are such bins). At large q
//!   many shells lie within a few per cent of each other and the bin gathers their statistics.
//!
//! Of each pair ±q only one member is kept (the one whose first non-zero component is positive):
//! ρ_−q = ρ_q* for real positions, so the other member carries no new information; the
//! multiplicity reported (`n_vectors`) counts these canonical members (half the vectors of the
//! shell). A shell with more than `cap` vectors keeps a deterministic, evenly spread subset of
//! whole runs of equal (n_x, n_y): the M vectors sorted by (n_x, n_y, n_z) fall into R runs (a
//! ±n_z mirror pair, or all the n_z of one (n_x, n_y) in a bin), and the subset is K runs evenly
//! spaced, runs s + ⌊k·R/K⌋ (mod R), for the smallest K that holds `cap` vectors, the last run cut
//! to leave exactly `cap`, at the offset s whose mean |n| is nearest the whole bin's (so the
//! subset's mean |q| is the bin's, within 0.4 % of a bin width where tested). It spreads over the directions of the shell and, through the n_z within each run,
//! over the radial width of a bin, and it depends on nothing but (L, q_target, options). The
//! vectors of one run share the phase-sum kernel's factor X^{n_x} Y^{n_y} ([`super::phase`]), so
//! each costs about half of a vector alone in its run; distinct vectors of a shell are
//! uncorrelated at equal times whether or not they share (n_x, n_y) (⟨ρ_q ρ_q'*⟩ = 0 for
//! q ≠ q' in a homogeneous fluid), so the subset's statistics are those of any other.
//!
//! Requests that select exactly the same vectors (`--q 1,1`, or two q nearest to the same pure
//! shell) are merged: the first is kept and the others are listed in [`QGrid::merged`], which the
//! outputs record and the command line reports.
//!
//! Every output records the shell's mean |q| (over the kept vectors; the exact q of a pure shell)
//! and the number of vectors, `n_vectors`, alongside the requested `q_target`.

use super::error::ObserveError;
use crate::schema::ShellKey;
use std::f64::consts::PI;

/// Default largest requested |q| that selects a pure lattice shell (module docs): a·q ≤ 1, the
/// range of the sound-speed fit, where the bins of width 2π/L would mix shells ≥ 7 % apart at the
/// paper's boxes.
pub const DEFAULT_PURE_Q_MAX: f64 = 1.0;

/// How requested |q| select lattice vectors (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShellOptions {
    /// Bin width Δq; None = 2π/L. Also the acceptance of a pure shell (within ±Δq/2).
    pub dq: Option<f64>,
    /// Requests with q ≤ `pure_q_max` select one pure shell |n|² = const (0: bins everywhere).
    pub pure_q_max: f64,
    /// Vector cap per shell.
    pub cap: usize,
}

impl ShellOptions {
    /// Bins of width `dq` (None = 2π/L) at every q, at most `cap` vectors each.
    pub fn bins(dq: Option<f64>, cap: usize) -> ShellOptions {
        ShellOptions {
            dq,
            pure_q_max: 0.0,
            cap,
        }
    }

    /// The defaults: pure shells up to [`DEFAULT_PURE_Q_MAX`], bins of 2π/L above.
    pub fn with_cap(cap: usize) -> ShellOptions {
        ShellOptions {
            dq: None,
            pure_q_max: DEFAULT_PURE_Q_MAX,
            cap,
        }
    }
}

/// One shell: the kept lattice vectors around one requested |q|.
#[derive(Debug, Clone, PartialEq)]
pub struct Shell {
    /// Requested |q|.
    pub q_target: f64,
    /// Mean |q| of the kept vectors (the exact |q| of a pure shell).
    pub q_mean: f64,
    /// Kept vectors as integer lattice indices n (q = 2π n / L), one of each ±q pair.
    pub n: Vec<[i32; 3]>,
    /// Vectors in the shell or bin before the cap (one of each ±q pair).
    pub n_available: usize,
    /// |n|² of a pure shell; None for a bin.
    pub pure_n2: Option<u32>,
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
        self.n.iter().map(|n| k * lattice_norm(n)).collect()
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
    /// Largest requested |q| that selects a pure shell.
    pub pure_q_max: f64,
    /// The shells, in the order requested (merged requests left out).
    pub shells: Vec<Shell>,
    /// Requests merged into an earlier one that selects the same vectors: (dropped q_target,
    /// kept q_target).
    pub merged: Vec<(f64, f64)>,
}

/// True for the canonical member of a ±n pair: the first non-zero component is positive.
fn canonical(n: [i32; 3]) -> bool {
    n[0] > 0 || (n[0] == 0 && (n[1] > 0 || (n[1] == 0 && n[2] > 0)))
}

/// Canonical lattice vectors with lo2 ≤ |n|² < hi2, sorted by (|n|², n_x, n_y, n_z). Only the
/// shell is visited: for each (n_x, n_y) the range of n_z follows from the two radii, so the
/// cost grows like the shell's area, not the cube's volume.
fn lattice_vectors(lo2: f64, hi2: f64) -> Vec<[i32; 3]> {
    let nmax = hi2.sqrt().ceil() as i32;
    let mut v: Vec<[i32; 3]> = Vec::new();
    let inside = |r2: i64| (r2 as f64) >= lo2 && (r2 as f64) < hi2;
    for nx in 0..=nmax {
        for ny in -nmax..=nmax {
            let rxy = i64::from(nx * nx + ny * ny);
            if rxy as f64 >= hi2 {
                continue;
            }
            // |n_z| from ⌈√(lo2 − rxy)⌉ − 1 (a margin for rounding) to ⌊√(hi2 − rxy)⌋ + 1.
            let zlo = ((lo2 - rxy as f64).max(0.0).sqrt().ceil() as i32 - 1).max(0);
            let zhi = (hi2 - rxy as f64).sqrt().floor() as i32 + 1;
            for az in zlo..=zhi {
                let r2 = rxy + i64::from(az * az);
                if !inside(r2) {
                    continue;
                }
                for nz in if az == 0 { vec![0] } else { vec![-az, az] } {
                    let n = [nx, ny, nz];
                    if canonical(n) {
                        v.push(n);
                    }
                }
            }
        }
    }
    v.sort_by_key(|n| (n[0] * n[0] + n[1] * n[1] + n[2] * n[2], n[0], n[1], n[2]));
    v
}

/// True when m is a sum of three squares, i.e. not of the form 4^a (8b + 7) (Legendre).
fn is_sum_of_three_squares(mut m: u32) -> bool {
    if m == 0 {
        return true;
    }
    while m.is_multiple_of(4) {
        m /= 4;
    }
    m % 8 != 7
}

/// The non-empty shell |n|² = m ≥ 1 whose |q| = k√m is nearest to q (the smaller m on a tie).
fn nearest_pure_shell(q: f64, k: f64) -> u32 {
    let x = q / k;
    let below = (x * x).floor().max(1.0) as u32;
    let lower = (1..=below).rev().find(|&m| is_sum_of_three_squares(m));
    let upper = (below + 1..).find(|&m| is_sum_of_three_squares(m));
    match (lower, upper) {
        (Some(a), Some(b)) => {
            if (k * (b as f64).sqrt() - q).abs() < (q - k * (a as f64).sqrt()).abs() {
                b
            } else {
                a
            }
        }
        (None, Some(b)) => b,
        (Some(a), None) => a,
        (None, None) => 1,
    }
}

/// |n| of a lattice index.
fn lattice_norm(n: &[i32; 3]) -> f64 {
    ((n[0] * n[0] + n[1] * n[1] + n[2] * n[2]) as f64).sqrt()
}

/// The `cap` < M kept vectors of a shell's M (module docs): the vectors sorted by
/// (n_x, n_y, n_z) and cut into their R runs of equal (n_x, n_y) (the ±n_z mirrors and the
/// other n_z of a bin); of these, K runs evenly spaced, runs s + ⌊k·R/K⌋ (mod R), k < K, for
/// the smallest K ≥ ⌊cap·R/M⌋ at which the offset s = 0 holds at least `cap` vectors; the last
/// run cut so that exactly `cap` remain; and of the offsets s < R whose runs hold `cap`, the one
/// whose mean |n| lies nearest to the mean |n| of all M (the first on a tie), so that the subset's
/// mean |q| stays at the bin's.
fn grouped_subset(mut v: Vec<[i32; 3]>, cap: usize) -> Vec<[i32; 3]> {
    let m = v.len();
    v.sort_unstable_by_key(|n| (n[0], n[1], n[2]));
    let mut starts: Vec<usize> = (0..m)
        .filter(|&i| i == 0 || v[i][..2] != v[i - 1][..2])
        .collect();
    let r = starts.len();
    starts.push(m);
    let runs = |k: usize, s: usize| (0..k).map(move |j| (s + j * r / k) % r);
    let size = |j: usize| starts[j + 1] - starts[j];
    let k = ((cap * r / m).max(1)..=r)
        .find(|&k| runs(k, 0).map(size).sum::<usize>() >= cap)
        .expect("all R runs hold M > cap vectors");
    let subset = |s: usize| -> Vec<[i32; 3]> {
        let mut kept: Vec<[i32; 3]> = runs(k, s)
            .flat_map(|j| v[starts[j]..starts[j + 1]].iter().copied())
            .take(cap)
            .collect();
        kept.sort_unstable_by_key(|n| (n[0], n[1], n[2]));
        kept
    };
    let target = v.iter().map(lattice_norm).sum::<f64>() / m as f64;
    let mut best = (f64::INFINITY, 0);
    for s in 0..r {
        if runs(k, s).map(size).sum::<usize>() < cap {
            continue;
        }
        let kept = subset(s);
        let dev = (kept.iter().map(lattice_norm).sum::<f64>() / cap as f64 - target).abs();
        if dev < best.0 {
            best = (dev, s);
        }
    }
    subset(best.1)
}

impl QGrid {
    /// Build the shells (module docs). Errors: q ≤ 0 or not finite, Δq ≤ 0, pure_q_max < 0,
    /// cap = 0, and a bin without any lattice vector (for a pure shell: no shell within the bin).
    pub fn new(box_l: f64, q_targets: &[f64], opts: &ShellOptions) -> Result<QGrid, ObserveError> {
        let k = 2.0 * PI / box_l;
        let dq = opts.dq.unwrap_or(k);
        let cap = opts.cap;
        if !(dq > 0.0 && dq.is_finite()) {
            return Err(ObserveError::range("dq", dq, "dq > 0"));
        }
        if opts.pure_q_max.is_nan() || opts.pure_q_max < 0.0 {
            return Err(ObserveError::range(
                "pure-q-max",
                opts.pure_q_max,
                "pure-q-max ≥ 0 (0: bins at every q)",
            ));
        }
        if cap == 0 {
            return Err(ObserveError::range("q-cap", cap, "q-cap ≥ 1"));
        }
        if q_targets.is_empty() {
            return Err(ObserveError::range("q", "(empty)", "at least one q > 0"));
        }
        let mut shells: Vec<Shell> = Vec::with_capacity(q_targets.len());
        let mut merged = Vec::new();
        for &q in q_targets {
            if !crate::limits::Q.contains(q) {
                return Err(ObserveError::range("q", q, crate::limits::Q.range()));
            }
            let lo = (q - 0.5 * dq).max(0.0);
            let hi = q + 0.5 * dq;
            let empty = ObserveError::EmptyShell {
                q,
                lo,
                hi,
                box_l,
                q_min: k,
            };
            let (v, pure_n2) = if q <= opts.pure_q_max {
                let m = nearest_pure_shell(q, k);
                let qm = k * (m as f64).sqrt();
                if qm < lo || qm >= hi {
                    return Err(empty);
                }
                (lattice_vectors(m as f64, m as f64 + 0.5), Some(m))
            } else {
                (lattice_vectors((lo / k).powi(2), (hi / k).powi(2)), None)
            };
            if v.is_empty() {
                return Err(empty);
            }
            let m = v.len();
            let kept: Vec<[i32; 3]> = if m > cap { grouped_subset(v, cap) } else { v };
            if let Some(first) = shells.iter().find(|s| s.n == kept) {
                merged.push((q, first.q_target));
                continue;
            }
            let q_mean = kept.iter().map(|n| k * lattice_norm(n)).sum::<f64>() / kept.len() as f64;
            shells.push(Shell {
                q_target: q,
                q_mean,
                n: kept,
                n_available: m,
                pure_n2,
            });
        }
        Ok(QGrid {
            box_l,
            dq,
            cap,
            pure_q_max: opts.pure_q_max,
            shells,
            merged,
        })
    }

    /// One line per merged request ("q = 1 selects the same vectors as q = 1; merged"), empty
    /// when none was merged.
    pub fn merge_notes(&self) -> Vec<String> {
        self.merged
            .iter()
            .map(|(d, k)| {
                format!("q = {d} selects the same lattice vectors as q = {k}; merged into it")
            })
            .collect()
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

    /// The shell-only enumeration gives the same vectors, in the same order, as a scan of the
    /// whole cube, for bins with integer (exact) and fractional edges.
    #[test]
    fn shell_enumeration_equals_the_cube_scan() {
        let cube = |lo2: f64, hi2: f64| {
            let nmax = hi2.sqrt().ceil() as i32;
            let mut v = Vec::new();
            for nx in 0..=nmax {
                for ny in -nmax..=nmax {
                    for nz in -nmax..=nmax {
                        let r2 = f64::from(nx * nx + ny * ny + nz * nz);
                        if canonical([nx, ny, nz]) && r2 >= lo2 && r2 < hi2 {
                            v.push([nx, ny, nz]);
                        }
                    }
                }
            }
            v.sort_by_key(|n| (n[0] * n[0] + n[1] * n[1] + n[2] * n[2], n[0], n[1], n[2]));
            v
        };
        for (lo2, hi2) in [
            (0.0, 1.0),
            (1.0, 1.5),
            (1.0, 4.0),
            (2.0, 2.5),
            (24.9, 36.0),
            (25.0, 36.0001),
            (99.5, 121.0),
            (0.3, 300.7),
        ] {
            assert_eq!(lattice_vectors(lo2, hi2), cube(lo2, hi2), "[{lo2}, {hi2})");
        }
    }

    /// q beyond the documented maximum is refused with the range, before any enumeration.
    #[test]
    fn q_above_the_maximum_is_refused() {
        let e = QGrid::new(30.0, &[1000.0], &ShellOptions::with_cap(100)).unwrap_err();
        assert_eq!(
            e.to_string(),
            "invalid --q = 1000: allowed range is 0 < q ≤ 40"
        );
        assert!(QGrid::new(30.0, &[40.0], &ShellOptions::with_cap(100)).is_ok());
    }

    #[test]
    fn shells_count_and_symmetry() {
        let l = 10.0;
        let k = 2.0 * PI / l;
        // A bin [0.75k, 1.25k) holds the 6 vectors |n| = 1, 3 of them canonical.
        let g = QGrid::new(l, &[k], &ShellOptions::bins(Some(0.5 * k), 1000)).unwrap();
        assert_eq!(g.shells[0].n_vectors(), 3);
        assert!((g.shells[0].q_mean - k).abs() < 1e-12);
        // The default bin [0.914k, 1.914k) around √2 k holds |n|² = 1, 2, 3.
        let g = QGrid::new(l, &[1.414 * k], &ShellOptions::bins(None, 1000)).unwrap();
        // |n|² = 1 (6) + 2 (12) + 3 (8) = 26 vectors → 13 canonical.
        assert_eq!(g.shells[0].n_available, 13);
        for n in &g.shells[0].n {
            assert!(canonical(*n));
            assert!(!g.shells[0].n.contains(&[-n[0], -n[1], -n[2]]));
        }
        // Cap: deterministic and spread over the bin.
        let a = QGrid::new(l, &[3.0], &ShellOptions::bins(None, 10)).unwrap();
        let b = QGrid::new(l, &[3.0], &ShellOptions::bins(None, 10)).unwrap();
        assert_eq!(a, b);
        assert_eq!(a.shells[0].n_vectors(), 10);
        assert!(a.shells[0].n_available > 100);
        assert!((a.shells[0].q_mean - 3.0).abs() < 0.5 * k);
    }

    /// The capped subset (module docs): exactly `cap` distinct canonical vectors of the bin, in
    /// few runs of equal (n_x, n_y) (the kernel's shared factor), spread over the directions,
    /// and with the bin's mean |q|.
    #[test]
    fn capped_subset_is_grouped_spread_and_keeps_the_mean_q() {
        let mut worst = 0.0f64;
        for (l, q, cap) in [
            (47.1, 1.2, 48),
            (47.1, 3.0, 48),
            (47.1, 2.0, 12),
            (47.1, 6.8, 12),
            (74.3, 4.0, 12),
            (18.7, 2.5, 48),
            (37.4, 1.5, 7),
        ] {
            let k = 2.0 * PI / l;
            let full = QGrid::new(l, &[q], &ShellOptions::bins(None, usize::MAX)).unwrap();
            let g = QGrid::new(l, &[q], &ShellOptions::bins(None, cap)).unwrap();
            let (all, kept) = (&full.shells[0], &g.shells[0]);
            assert!(
                all.n_vectors() > cap,
                "L = {l}, q = {q}: the bin must exceed the cap"
            );
            assert_eq!(kept.n_vectors(), cap);
            assert_eq!(kept.n_available, all.n_vectors());
            let mut uniq = kept.n.clone();
            uniq.sort();
            uniq.dedup();
            assert_eq!(uniq.len(), cap);
            assert!(kept.n.iter().all(|n| all.n.contains(n) && canonical(*n)));
            // Runs of equal (n_x, n_y): at most ⌈cap/2⌉ + 1 (mirror pairs ±n_z, the last run
            // possibly cut), so that most vectors share their factor with another.
            let mut xy: Vec<[i32; 2]> = kept.n.iter().map(|n| [n[0], n[1]]).collect();
            xy.dedup();
            assert!(
                xy.len() <= cap.div_ceil(2) + 1,
                "L = {l}, q = {q}: {} runs",
                xy.len()
            );
            // Directions: the first components take both signs of n_y and span n_x.
            let nx: Vec<i32> = kept.n.iter().map(|n| n[0]).collect();
            let span = nx.iter().max().unwrap() - nx.iter().min().unwrap();
            assert!(
                cap < 12 || span as f64 >= 0.5 * q / k,
                "L = {l}, q = {q}: n_x spans only {span}"
            );
            // (A cap of a few vectors takes one or two whole runs: then only their n_z vary.)
            assert!(
                cap < 12 || kept.n.iter().any(|n| n[1] > 0) && kept.n.iter().any(|n| n[1] < 0),
                "L = {l}, q = {q}: n_y of one sign: {:?}",
                kept.n
            );
            // The mean |q| of the subset against the bin's, in units of the bin width k.
            let dev = (kept.q_mean - all.q_mean).abs() / k;
            worst = worst.max(dev);
            assert!(
                dev < 0.02,
                "L = {l}, q = {q}: mean |q| off by {dev} bin widths"
            );
        }
        eprintln!("largest mean-|q| deviation: {worst:.2e} bin widths");
    }

    #[test]
    fn bad_input_is_refused() {
        assert!(QGrid::new(10.0, &[0.0], &ShellOptions::with_cap(10)).is_err());
        assert!(QGrid::new(10.0, &[-1.0], &ShellOptions::with_cap(10)).is_err());
        assert!(QGrid::new(10.0, &[1.0], &ShellOptions::bins(Some(0.0), 10)).is_err());
        assert!(QGrid::new(10.0, &[1.0], &ShellOptions::with_cap(0)).is_err());
        // 0.1 < 2π/10 − Δq/2 with a narrow bin: empty.
        let e = QGrid::new(10.0, &[0.1], &ShellOptions::bins(Some(0.05), 10)).unwrap_err();
        assert!(e.to_string().contains("--q = 0.1"), "{e}");
    }

    #[test]
    fn small_q_selects_one_pure_shell() {
        // N = 500 at η = 0.1: L = 13.78, 2π/L = 0.456. The bin around q = 0.5 holds |n|² = 1
        // (q = 0.456, 3 canonical vectors) and |n|² = 2 (0.645, 6); the pure shell is |n|² = 1.
        let l = (500.0 * PI / 0.6_f64).cbrt();
        let k = 2.0 * PI / l;
        let bins = QGrid::new(l, &[0.5], &ShellOptions::bins(None, 48)).unwrap();
        assert_eq!(bins.shells[0].n_vectors(), 9);
        let g = QGrid::new(l, &[0.5, 0.6, 2.0], &ShellOptions::with_cap(48)).unwrap();
        let s = &g.shells[0];
        assert_eq!((s.n_vectors(), s.pure_n2), (3, Some(1)));
        assert!((s.q_mean - k).abs() < 1e-12);
        // 0.6 is nearest to √2 k = 0.645: the 6 vectors of |n|² = 2, every one at that q.
        let s = &g.shells[1];
        assert_eq!((s.n_vectors(), s.pure_n2), (6, Some(2)));
        assert!(
            s.q_norms(l)
                .iter()
                .all(|&q| (q - 2f64.sqrt() * k).abs() < 1e-12)
        );
        // Above pure_q_max: a bin, several |n|² in it.
        assert_eq!(g.shells[2].pure_n2, None);
        let n2: std::collections::BTreeSet<i32> = g.shells[2]
            .n
            .iter()
            .map(|n| n[0] * n[0] + n[1] * n[1] + n[2] * n[2])
            .collect();
        assert!(n2.len() > 1);
        // |n|² = 7 has no vectors (Legendre): a request at √7 k goes to 6 or 8.
        let all_pure = ShellOptions {
            pure_q_max: 10.0,
            ..ShellOptions::with_cap(48)
        };
        let g = QGrid::new(l, &[7f64.sqrt() * k], &all_pure).unwrap();
        assert!(matches!(g.shells[0].pure_n2, Some(6) | Some(8)));
        // No pure shell within the bin: refused (q = 0.2 < k − k/2).
        assert!(QGrid::new(l, &[0.2], &ShellOptions::with_cap(48)).is_err());
        let bad = ShellOptions {
            pure_q_max: -1.0,
            ..ShellOptions::with_cap(48)
        };
        let e = QGrid::new(l, &[0.5], &bad).unwrap_err();
        assert!(e.to_string().contains("pure-q-max"), "{e}");
    }

    #[test]
    fn legendre_three_squares() {
        for m in 1..200u32 {
            let brute = (0..15).any(|a: u32| {
                (0..15).any(|b: u32| (0..15).any(|c: u32| a * a + b * b + c * c == m))
            });
            assert_eq!(is_sum_of_three_squares(m), brute, "m = {m}");
        }
    }

    #[test]
    fn requests_of_the_same_vectors_are_merged() {
        let l = (500.0 * PI / 0.6_f64).cbrt();
        // Bins: q = 1, 1 twice.
        let g = QGrid::new(l, &[1.0, 1.0, 2.0], &ShellOptions::bins(None, 48)).unwrap();
        assert_eq!(g.shells.len(), 2);
        assert_eq!(g.merged, vec![(1.0, 1.0)]);
        // Pure shells: 0.45 and 0.5 both select |n|² = 1.
        let g = QGrid::new(l, &[0.45, 0.5], &ShellOptions::with_cap(48)).unwrap();
        assert_eq!(g.shells.len(), 1);
        assert_eq!(g.merged, vec![(0.5, 0.45)]);
        assert!(g.merge_notes()[0].contains("q = 0.5"));
    }
}
