//! Phase factors exp(i q·r_j) on the reciprocal lattice by recurrence, and the sums
//! ρ_q = Σ_j exp(i q·r_j) and j_q = Σ_j (q̂·v_j) exp(i q·r_j) over all particles.
//!
//! For q = (2π/L)(n_x, n_y, n_z), exp(i q·r) = X^{n_x} Y^{n_y} Z^{n_z} with
//! X = exp(2πi x/L) etc. Per particle the kernel takes three `sin_cos` (one per axis) and
//! builds the powers X^k, k = 0…n_max, by repeated complex multiplication (negative powers are
//! complex conjugates). Vectors are grouped by (n_x, n_y): the partial product X^{n_x} Y^{n_y}
//! is formed once per group and each member costs one more complex multiplication by Z^{n_z}.
//! Particles are processed in blocks of [`BLOCK`] in structure-of-arrays form so that the
//! per-vector work is a short fixed-length loop that the compiler vectorises. The recurrence
//! loses about k·2⁻⁵³ relative accuracy at power k (≈ 10⁻¹⁴ for k ≤ 100).
//!
//! The summation order is fixed (blocks in particle order, lanes summed in a fixed tree), so the
//! sums are bit-for-bit reproducible.

use std::f64::consts::PI;

/// Particles per block.
pub const BLOCK: usize = 16;
const LANES: usize = 4;

/// A complex number as (re, im).
pub type C64 = [f64; 2];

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
        // pw[(a*np + p)*BLOCK + lane] for axis a, power p.
        let mut pr = vec![0.0f64; 3 * np * BLOCK];
        let mut pi = vec![0.0f64; 3 * np * BLOCK];
        let mut vx = [[0.0f64; BLOCK]; 3];
        let mut xr = [0.0f64; BLOCK];
        let mut xi = [0.0f64; BLOCK];
        for start in (0..pos.len()).step_by(BLOCK) {
            let nb = BLOCK.min(pos.len() - start);
            for a in 0..3 {
                let b0 = a * np * BLOCK;
                for l in 0..BLOCK {
                    if l < nb {
                        let (s, c) = (k * pos[start + l][a]).sin_cos();
                        pr[b0 + l] = 1.0;
                        pi[b0 + l] = 0.0;
                        if np > 1 {
                            pr[b0 + BLOCK + l] = c;
                            pi[b0 + BLOCK + l] = s;
                        }
                    } else {
                        // Padding lanes contribute nothing.
                        pr[b0 + l] = 0.0;
                        pi[b0 + l] = 0.0;
                        if np > 1 {
                            pr[b0 + BLOCK + l] = 0.0;
                            pi[b0 + BLOCK + l] = 0.0;
                        }
                    }
                }
                for p in 2..np {
                    let (cur_o, prev_o, one_o) = (b0 + p * BLOCK, b0 + (p - 1) * BLOCK, b0 + BLOCK);
                    for l in 0..BLOCK {
                        let (ar, ai) = (pr[prev_o + l], pi[prev_o + l]);
                        let (br, bi) = (pr[one_o + l], pi[one_o + l]);
                        pr[cur_o + l] = ar * br - ai * bi;
                        pi[cur_o + l] = ar * bi + ai * br;
                    }
                }
            }
            if let Some(v) = vel {
                for l in 0..BLOCK {
                    for a in 0..3 {
                        vx[a][l] = if l < nb { v[start + l][a] } else { 0.0 };
                    }
                }
            }
            for (s, &(g0, g1, _)) in self.sets.iter().enumerate() {
                if !active[s] {
                    continue;
                }
                for g in &self.groups[g0..g1] {
                    let ox = g.nx * BLOCK;
                    let oy = (np + g.ny.unsigned_abs() as usize) * BLOCK;
                    let sy = if g.ny < 0 { -1.0 } else { 1.0 };
                    for l in 0..BLOCK {
                        let (ar, ai) = (pr[ox + l], pi[ox + l]);
                        let (br, bi) = (pr[oy + l], sy * pi[oy + l]);
                        xr[l] = ar * br - ai * bi;
                        xi[l] = ar * bi + ai * br;
                    }
                    for m in &self.members[g.start..g.end] {
                        let oz = (2 * np + m.nz.unsigned_abs() as usize) * BLOCK;
                        let sz = if m.nz < 0 { -1.0 } else { 1.0 };
                        let zr = &pr[oz..oz + BLOCK];
                        let zi = &pi[oz..oz + BLOCK];
                        let mut sr = [0.0f64; LANES];
                        let mut si = [0.0f64; LANES];
                        if vel.is_some() {
                            let mut jr = [0.0f64; LANES];
                            let mut ji = [0.0f64; LANES];
                            let q = m.qhat;
                            for c in 0..BLOCK / LANES {
                                for l in 0..LANES {
                                    let p = c * LANES + l;
                                    let (br, bi) = (zr[p], sz * zi[p]);
                                    let er = xr[p] * br - xi[p] * bi;
                                    let ei = xr[p] * bi + xi[p] * br;
                                    let w = q[0] * vx[0][p] + q[1] * vx[1][p] + q[2] * vx[2][p];
                                    sr[l] += er;
                                    si[l] += ei;
                                    jr[l] += w * er;
                                    ji[l] += w * ei;
                                }
                            }
                            let o = &mut cur[m.out];
                            o[0] += (jr[0] + jr[1]) + (jr[2] + jr[3]);
                            o[1] += (ji[0] + ji[1]) + (ji[2] + ji[3]);
                        } else {
                            for c in 0..BLOCK / LANES {
                                for l in 0..LANES {
                                    let p = c * LANES + l;
                                    let (br, bi) = (zr[p], sz * zi[p]);
                                    sr[l] += xr[p] * br - xi[p] * bi;
                                    si[l] += xr[p] * bi + xi[p] * br;
                                }
                            }
                        }
                        let o = &mut rho[m.out];
                        o[0] += (sr[0] + sr[1]) + (sr[2] + sr[3]);
                        o[1] += (si[0] + si[1]) + (si[2] + si[3]);
                    }
                }
            }
        }
    }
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
                    (f * 1.618).rem_euclid(l),
                    (f * 2.718).rem_euclid(l),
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
