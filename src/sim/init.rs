//! Initial state: FCC lattice with random vacancies, Maxwell velocities, the driving pairs.
//!
//! The lattice is the smallest FCC arrangement of m³ cubic cells (4m³ ≥ N sites) that fills the
//! box; N sites are chosen at random, the rest are vacancies. The lattice melts during the
//! elastic equilibration. Non-overlap needs the nearest-neighbour distance L/(m√2) ≥ a, which
//! holds for every η ≤ 0.5 at N ≥ 32 (and up to η ≈ 0.74·N/(4m³)).

use super::error::SimError;
use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// Number m of cubic FCC cells per axis (4m³ ≥ N sites) for N spheres in a box of side L, or an
/// error if their nearest-neighbour distance L/(m√2) would not exceed a.
pub fn fcc_cells(n: usize, l: f64) -> Result<usize, SimError> {
    let m = ((n as f64 / 4.0).cbrt().ceil() as usize).max(1);
    let m = if 4 * m * m * m < n { m + 1 } else { m };
    let nn = l / m as f64 / std::f64::consts::SQRT_2;
    if nn <= 1.0 + 1e-9 {
        return Err(SimError::Infeasible(format!(
            "cannot place n = {n} spheres without overlap on a {m}³-cell FCC lattice in a box of side {l:.4}: \
             nearest-neighbour distance {nn:.4} < a = 1 (lower eta or choose n = 4m³)"
        )));
    }
    Ok(m)
}

/// N positions in [0, L)³ on an FCC lattice with random vacancies.
pub fn fcc_positions(n: usize, l: f64, rng: &mut ChaCha8Rng) -> Result<Vec<[f64; 3]>, SimError> {
    let m = fcc_cells(n, l)?;
    let b = l / m as f64;
    const BASIS: [[f64; 3]; 4] = [
        [0.0, 0.0, 0.0],
        [0.5, 0.5, 0.0],
        [0.5, 0.0, 0.5],
        [0.0, 0.5, 0.5],
    ];
    let mut sites = Vec::with_capacity(4 * m * m * m);
    for z in 0..m {
        for y in 0..m {
            for x in 0..m {
                for o in BASIS {
                    // Offset by b/4 so that no centre sits on a box face.
                    sites.push([
                        (x as f64 + o[0] + 0.25) * b,
                        (y as f64 + o[1] + 0.25) * b,
                        (z as f64 + o[2] + 0.25) * b,
                    ]);
                }
            }
        }
    }
    // Partial Fisher–Yates: the first n entries are a uniform random subset in random order.
    for k in 0..n {
        let j = rng.random_range(k..sites.len());
        sites.swap(k, j);
    }
    sites.truncate(n);
    Ok(sites)
}

/// Maxwell velocities at temperature `temperature` (m = 1), total momentum removed, rescaled so
/// that Σ v²/(3N) equals `temperature` exactly.
pub fn maxwell_velocities(n: usize, temperature: f64, rng: &mut ChaCha8Rng) -> Vec<[f64; 3]> {
    let mut v: Vec<[f64; 3]> = (0..n)
        .map(|_| {
            std::array::from_fn(|_| {
                let z: f64 = StandardNormal.sample(rng);
                z
            })
        })
        .collect();
    let mut mean = [0.0; 3];
    for w in &v {
        for k in 0..3 {
            mean[k] += w[k];
        }
    }
    for m in &mut mean {
        *m /= n as f64;
    }
    let mut v2 = 0.0;
    for w in &mut v {
        for k in 0..3 {
            w[k] -= mean[k];
            v2 += w[k] * w[k];
        }
    }
    let scale = (3.0 * n as f64 * temperature / v2).sqrt();
    for w in &mut v {
        for x in w.iter_mut() {
            *x *= scale;
        }
    }
    v
}

/// Random fixed pairing (paper, Sec. II): a random permutation π, pairs (π_2k, π_2k+1).
/// An odd particle out (odd N) stays unpaired; driving requires even N.
pub fn random_pairs(n: usize, rng: &mut ChaCha8Rng) -> Vec<[u32; 2]> {
    let mut perm: Vec<u32> = (0..n as u32).collect();
    for k in (1..n).rev() {
        let j = rng.random_range(0..=k);
        perm.swap(k, j);
    }
    perm.chunks_exact(2).map(|c| [c[0], c[1]]).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn lattice_has_no_overlap_at_eta_half() {
        let n = 2000;
        let l = (n as f64 * std::f64::consts::PI / 3.0).cbrt();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let r = fcc_positions(n, l, &mut rng).unwrap();
        let mut dmin = f64::INFINITY;
        for i in 0..n {
            for j in 0..i {
                let mut d2 = 0.0;
                for k in 0..3 {
                    let mut x = r[i][k] - r[j][k];
                    x -= l * (x / l).round();
                    d2 += x * x;
                }
                dmin = dmin.min(d2.sqrt());
            }
        }
        assert!(dmin > 1.0, "min distance {dmin}");
        assert!(r.iter().all(|p| p.iter().all(|&x| (0.0..l).contains(&x))));
    }

    #[test]
    fn velocities_have_zero_momentum_and_unit_temperature() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let v = maxwell_velocities(1000, 1.0, &mut rng);
        let p: f64 = (0..3)
            .map(|k| v.iter().map(|w| w[k]).sum::<f64>().abs())
            .sum();
        let t: f64 = v
            .iter()
            .map(|w| w.iter().map(|x| x * x).sum::<f64>())
            .sum::<f64>()
            / 3000.0;
        assert!(p < 1e-12);
        assert!((t - 1.0).abs() < 1e-14);
    }

    #[test]
    fn pairing_is_a_perfect_matching() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let pairs = random_pairs(100, &mut rng);
        let mut seen = [false; 100];
        for [a, b] in pairs {
            assert!(!seen[a as usize] && !seen[b as usize]);
            seen[a as usize] = true;
            seen[b as usize] = true;
        }
        assert!(seen.iter().all(|&s| s));
    }
}
