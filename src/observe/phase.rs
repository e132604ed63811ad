//! Phase factors exp(i q·r_j) on the reciprocal lattice by recurrence, and the sums
//! ρ_q = Σ_j exp(i q·r_j) and j_q = Σ_j (q̂·v_j) exp(i q·r_j) over all particles.
//!
//! For q = (2π/L)(n_x, n_y, n_z), exp(i q·r) = X^{n_x} Y^{n_y} Z^{n_z} with
//! X = exp(2πi x/L) etc. Per particle the kernel takes three `sin_cos` (one per axis) and
//! builds the powers X^k, k = 0…n_max, by repeated complex multiplication (negative powers are
//! complex conjugates). Vectors are grouped by (n_x, n_y): the partial product X^{n_x} Y^{n_y}
//! is formed once per group and each member costs one more complex multiplication by Z^{n_z}.
//! Particles are processed in blocks of [`BLOCK`] in structure-of-arrays form, as explicit SIMD
//! vectors of four f64 (`wide::f64x4`, no fused multiply–add, so results do not depend on the
//! instruction set). The recurrence loses about k·2⁻⁵³ relative accuracy at power k
//! (≈ 10⁻¹⁴ for k ≤ 100).
//!
//! Cost (`granfluid bench-observe`, N = 10⁴, 297 vectors, this 2-core machine under load):
//! ≈ 0.8 ns per particle per vector per sample for ρ_q and j_q together, ≈ 0.6 ns for ρ_q alone,
//! plus three `sin_cos` per particle per sample; one `sin_cos` per particle per vector costs
//! ≈ 23 ns.
//!
//! The summation order is fixed (blocks in particle order, lanes summed in a fixed tree), so the
//! sums are bit-for-bit reproducible.

use std::f64::consts::PI;
use wide::f64x4;

/// Particles per block.
pub const BLOCK: usize = 16;
const LANES: usize = 4;

/// A complex number as (re, im).
pub type C64 = [f64; 2];

/// Four particles of a block.
type V = f64x4;
/// One value per particle of a block, as SIMD vectors of four.
type Lane = [V; CHUNKS];
const CHUNKS: usize = BLOCK / LANES;
const ZERO: Lane = [V::ZERO; CHUNKS];

#[derive(Debug, Clone)]
struct Group {
    nx: usize,
    ny: i32,
    /// Range into `members`.
    start: usize,
    end: usize,
}

#[derive(Debug, Clone, Copy)]
struct Member {
    nz: i32,
    /// Output index of the vector.
    out: usize,
    /// q̂ of the vector.
    qhat: [f64; 3],
}

/// The phase-sum kernel for a list of vector sets (one set per shell).
#[derive(Debug, Clone)]
pub struct PhaseKernel {
    groups: Vec<Group>,
    members: Vec<Member>,
    /// Per set: range of groups, and the largest |n| component (recurrence depth).
    sets: Vec<(usize, usize, usize)>,
    n_out: usize,
}

impl PhaseKernel {
    /// A kernel over `sets` of lattice indices. The output index of vector v of set s is the
    /// running count over the sets (set 0 first, in the given order). Every n must have
    /// n_x ≥ 0 (the canonical member of a ±q pair, see [`super::qgrid`]).
    pub fn new(sets: &[Vec<[i32; 3]>]) -> PhaseKernel {
        let mut groups = Vec::new();
        let mut members = Vec::new();
        let mut out_sets = Vec::new();
        let mut out = 0;
        for set in sets {
            let g0 = groups.len();
            let mut idx: Vec<usize> = (0..set.len()).collect();
            idx.sort_by_key(|&i| (set[i][0], set[i][1], set[i][2]));
            let mut nmax = 0usize;
            let mut last: Option<(i32, i32)> = None;
            for &i in &idx {
                let n = set[i];
                assert!(n[0] >= 0, "phase kernel needs n_x ≥ 0, got {n:?}");
                for c in n {
                    nmax = nmax.max(c.unsigned_abs() as usize);
                }
                if last != Some((n[0], n[1])) {
                    groups.push(Group {
                        nx: n[0] as usize,
                        ny: n[1],
                        start: members.len(),
                        end: members.len(),
                    });
                    last = Some((n[0], n[1]));
                }
                let norm = ((n[0] * n[0] + n[1] * n[1] + n[2] * n[2]) as f64).sqrt();
                let qhat = if norm > 0.0 {
                    [n[0] as f64 / norm, n[1] as f64 / norm, n[2] as f64 / norm]
                } else {
                    [0.0; 3]
                };
                members.push(Member {
                    nz: n[2],
                    out: out + i,
                    qhat,
                });
                groups.last_mut().expect("just pushed").end = members.len();
            }
            out += set.len();
            out_sets.push((g0, groups.len(), nmax));
        }
        PhaseKernel {
            groups,
            members,
            sets: out_sets,
            n_out: out,
        }
    }

    /// Total number of vectors (length of the output slices).
    pub fn n_vectors(&self) -> usize {
        self.n_out
    }

    /// Number of vector sets.
    pub fn n_sets(&self) -> usize {
        self.sets.len()
    }

    /// Add ρ_q = Σ_j exp(i q·r_j) to `rho[v]` and, if `vel` is given, j_q = Σ_j (q̂·v_j)
    /// exp(i q·r_j) to `cur[v]`, for every vector v of the sets with `active[s]`.
    /// `pos` may be any real coordinates (folded positions, or displacements for the self part);
    /// q = 2π n / `box_l`.
    pub fn accumulate(
        &self,
        pos: &[[f64; 3]],
        vel: Option<&[[f64; 3]]>,
        box_l: f64,
        active: &[bool],
        rho: &mut [C64],
        cur: &mut [C64],
    ) {
        assert_eq!(active.len(), self.sets.len());
        assert!(rho.len() >= self.n_out);
        if vel.is_some() {
            assert!(cur.len() >= self.n_out);
            assert_eq!(vel.map(<[_]>::len), Some(pos.len()));
        }
        let nmax = self
            .sets
            .iter()
            .zip(active)
            .filter(|(_, a)| **a)
            .map(|(s, _)| s.2)
            .max();
        let Some(nmax) = nmax else { return };
        let np = nmax + 1;
        let k = 2.0 * PI / box_l;
        // Powers X^p of axis a for the BLOCK particles of a block: pr/pi[a * np + p].
        let mut pr: Vec<Lane> = vec![ZERO; 3 * np];
        let mut pi: Vec<Lane> = vec![ZERO; 3 * np];
        let mut vx: [Lane; 3] = [ZERO; 3];
        let mut xr: Lane = ZERO;
        let mut xi: Lane = ZERO;
        for start in (0..pos.len()).step_by(BLOCK) {
            let nb = BLOCK.min(pos.len() - start);
            for a in 0..3 {
                let b0 = a * np;
                let (mut one, mut c1, mut s1) = ([0.0; BLOCK], [0.0; BLOCK], [0.0; BLOCK]);
                for l in 0..nb {
                    // Padding lanes keep X^0 = 0, so they contribute nothing.
                    let (s, c) = (k * pos[start + l][a]).sin_cos();
                    one[l] = 1.0;
                    c1[l] = c;
                    s1[l] = s;
                }
                for ch in 0..CHUNKS {
                    let r = ch * LANES..(ch + 1) * LANES;
                    pr[b0][ch] = V::from(<[f64; LANES]>::try_from(&one[r.clone()]).unwrap());
                    pi[b0][ch] = V::ZERO;
                    if np > 1 {
                        pr[b0 + 1][ch] = V::from(<[f64; LANES]>::try_from(&c1[r.clone()]).unwrap());
                        pi[b0 + 1][ch] = V::from(<[f64; LANES]>::try_from(&s1[r]).unwrap());
                    }
                }
                for p in 2..np {
                    let (br, bi) = (pr[b0 + 1], pi[b0 + 1]);
                    let (ar, ai) = (pr[b0 + p - 1], pi[b0 + p - 1]);
                    for ch in 0..CHUNKS {
                        pr[b0 + p][ch] = ar[ch] * br[ch] - ai[ch] * bi[ch];
                        pi[b0 + p][ch] = ar[ch] * bi[ch] + ai[ch] * br[ch];
                    }
                }
            }
            if let Some(v) = vel {
                for a in 0..3 {
                    let mut t = [0.0; BLOCK];
                    for l in 0..nb {
                        t[l] = v[start + l][a];
                    }
                    for ch in 0..CHUNKS {
                        vx[a][ch] = V::from(
                            <[f64; LANES]>::try_from(&t[ch * LANES..(ch + 1) * LANES]).unwrap(),
                        );
                    }
                }
            }
            for (s, &(g0, g1, _)) in self.sets.iter().enumerate() {
                if !active[s] {
                    continue;
                }
                for g in &self.groups[g0..g1] {
                    let (ar, ai) = (pr[g.nx], pi[g.nx]);
                    let oy = np + g.ny.unsigned_abs() as usize;
                    let (br, bi0) = (pr[oy], pi[oy]);
                    let sy = V::splat(if g.ny < 0 { -1.0 } else { 1.0 });
                    for ch in 0..CHUNKS {
                        let bi = sy * bi0[ch];
                        xr[ch] = ar[ch] * br[ch] - ai[ch] * bi;
                        xi[ch] = ar[ch] * bi + ai[ch] * br[ch];
                    }
                    for m in &self.members[g.start..g.end] {
                        let oz = 2 * np + m.nz.unsigned_abs() as usize;
                        let sz = V::splat(if m.nz < 0 { -1.0 } else { 1.0 });
                        let (zr, zi) = (&pr[oz], &pi[oz]);
                        let mut er: Lane = ZERO;
                        let mut ei: Lane = ZERO;
                        for ch in 0..CHUNKS {
                            let (br, bi) = (zr[ch], sz * zi[ch]);
                            er[ch] = xr[ch] * br - xi[ch] * bi;
                            ei[ch] = xr[ch] * bi + xi[ch] * br;
                        }
                        if vel.is_some() {
                            let q = m.qhat;
                            let (q0, q1, q2) = (V::splat(q[0]), V::splat(q[1]), V::splat(q[2]));
                            let mut jr: Lane = ZERO;
                            let mut ji: Lane = ZERO;
                            for ch in 0..CHUNKS {
                                let w = q0 * vx[0][ch] + q1 * vx[1][ch] + q2 * vx[2][ch];
                                jr[ch] = w * er[ch];
                                ji[ch] = w * ei[ch];
                            }
                            let o = &mut cur[m.out];
                            o[0] += lane_sum(&jr);
                            o[1] += lane_sum(&ji);
                        }
                        let o = &mut rho[m.out];
                        o[0] += lane_sum(&er);
                        o[1] += lane_sum(&ei);
                    }
                }
            }
        }
    }
}

/// Σ over the BLOCK particles in a fixed order: the four chunks in order (lane-wise), then
/// the four lanes as (l0 + l1) + (l2 + l3).
#[inline(always)]
fn lane_sum(e: &Lane) -> f64 {
    let mut s = e[0];
    for c in &e[1..] {
        s += *c;
    }
    let a = s.to_array();
    (a[0] + a[1]) + (a[2] + a[3])
}

/// Reference: ρ_q and j_q by one `sin_cos` per particle per vector (for tests and the benchmark).
pub fn direct_sums(
    n: &[[i32; 3]],
    pos: &[[f64; 3]],
    vel: &[[f64; 3]],
    box_l: f64,
) -> (Vec<C64>, Vec<C64>) {
    let k = 2.0 * PI / box_l;
    let mut rho = vec![[0.0; 2]; n.len()];
    let mut cur = vec![[0.0; 2]; n.len()];
    for (v, nv) in n.iter().enumerate() {
        let q = [k * nv[0] as f64, k * nv[1] as f64, k * nv[2] as f64];
        let qn = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2]).sqrt();
        for (r, u) in pos.iter().zip(vel) {
            let (s, c) = (q[0] * r[0] + q[1] * r[1] + q[2] * r[2]).sin_cos();
            let w = (q[0] * u[0] + q[1] * u[1] + q[2] * u[2]) / qn;
            rho[v][0] += c;
            rho[v][1] += s;
            cur[v][0] += w * c;
            cur[v][1] += w * s;
        }
    }
    (rho, cur)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recurrence_matches_direct_sin_cos() {
        let l = 7.3;
        let n_p = 37; // not a multiple of the block
        let pos: Vec<[f64; 3]> = (0..n_p)
            .map(|i| {
                let f = i as f64;
                [
                    (f * 1.6).rem_euclid(l),
                    (f * 2.7).rem_euclid(l),
                    (f * 0.577).rem_euclid(l),
                ]
            })
            .collect();
        let vel: Vec<[f64; 3]> = (0..n_p)
            .map(|i| {
                let f = i as f64;
                [(f * 0.3).sin(), (f * 0.7).cos(), (f * 1.1).sin()]
            })
            .collect();
        let set_a = vec![[1, 0, 0], [0, 1, -1], [2, -3, 1], [2, -3, 4], [0, 0, 5]];
        let set_b = vec![[7, 2, -6], [1, 1, 1]];
        let kern = PhaseKernel::new(&[set_a.clone(), set_b.clone()]);
        let mut rho = vec![[0.0; 2]; kern.n_vectors()];
        let mut cur = vec![[0.0; 2]; kern.n_vectors()];
        kern.accumulate(&pos, Some(&vel), l, &[true, true], &mut rho, &mut cur);
        let all: Vec<[i32; 3]> = set_a.iter().chain(&set_b).copied().collect();
        let (r0, c0) = direct_sums(&all, &pos, &vel, l);
        for v in 0..all.len() {
            for c in 0..2 {
                assert!((rho[v][c] - r0[v][c]).abs() < 1e-12, "rho {v} {c}");
                assert!((cur[v][c] - c0[v][c]).abs() < 1e-12, "cur {v} {c}");
            }
        }
        // Inactive sets are left alone; density-only mode gives the same ρ.
        let mut rho2 = vec![[0.0; 2]; kern.n_vectors()];
        kern.accumulate(&pos, None, l, &[false, true], &mut rho2, &mut []);
        assert!(rho2[..5].iter().all(|z| *z == [0.0, 0.0]));
        assert_eq!(&rho2[5..], &rho[5..]);
    }
}
