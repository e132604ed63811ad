//! Pair-prediction kernels: the earliest core collision of one particle with a list of
//! candidates (methods.md §1(c); speed.md "Prediction kernel").
//!
//! For each candidate j, with both particles streamed to the current time t, the separation
//! r = r_i − r_j (minimum image), relative velocity g = v_i − v_j, b = r·g, c = r² − a² and
//! disc = b² − g² c give the contact time
//! Δt = max(c, 0) / (√disc − b) when b < 0 and disc > 0 (approaching and hitting), else +∞.
//! This is the cancellation-free root, and max(c, 0) is the stable event detection of
//! Bannerman et al. (an overlapping, approaching pair collides now; never a negative time).
//!
//! Both kernels perform the same IEEE-754 operations in the same order (no fused multiply–add)
//! and break ties towards the smaller particle index, so they return bit-identical results: the
//! choice of kernel never changes a trajectory.

use super::error::SimError;
use super::geometry::{PeriodicBox, round_even};
use super::params::KernelKind;
use super::particle::Particle;

/// The particle a prediction is made for, streamed to the current time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Probe {
    /// Its index (never its own partner).
    pub i: u32,
    /// Position at time `t` [a].
    pub r: [f64; 3],
    /// Velocity [a·√(T/m)/a].
    pub v: [f64; 3],
    /// The current time [a√(m/T)].
    pub t: f64,
}

/// What a scan found: the earliest core contact of the probe among the candidates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scan {
    /// Time from the probe's time to the contact [a√(m/T)] (+∞ if none).
    pub dt: f64,
    /// The partner ([`NONE`] if none).
    pub partner: u32,
    /// Whether some candidate other than the probe has a local clock after the probe's time (a
    /// particle inside a merged hull exit's window, [`super::merge`]: its record is its
    /// post-exit line).
    pub future: bool,
}

/// Set (to anything) to make the AVX-512 tests fail instead of skipping on a processor without
/// AVX-512; see [`Kernel::avx512_testable`].
pub const REQUIRE_AVX512_ENV: &str = "GRANFLUID_REQUIRE_AVX512";

/// Candidate lists shorter than this go through the scalar loop in the AVX2 kernel (measured:
/// the transposes do not pay for one or two candidates).
pub const AVX2_MIN_LEN: usize = 3;

/// "No partner".
pub const NONE: u32 = u32::MAX;

/// The kernel in use.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kernel {
    /// Portable branch-free scalar loop.
    Scalar,
    /// AVX2 (4 candidates per step, records loaded whole and transposed).
    #[cfg(target_arch = "x86_64")]
    Avx2,
    /// AVX-512 (8 candidates per step, masked gathers from the particle records).
    #[cfg(target_arch = "x86_64")]
    Avx512,
}

impl Kernel {
    /// The kernel for a requested kind: `auto` takes AVX-512 where available, else AVX2, else
    /// the scalar loop.
    pub fn select(kind: KernelKind, n: usize) -> Result<Kernel, SimError> {
        #[cfg(target_arch = "x86_64")]
        {
            let fits = n < (1 << 28);
            match kind {
                KernelKind::Scalar => Ok(Kernel::Scalar),
                KernelKind::Auto if Kernel::avx512_available() && fits => Ok(Kernel::Avx512),
                KernelKind::Auto if Kernel::avx2_available() => Ok(Kernel::Avx2),
                KernelKind::Auto => Ok(Kernel::Scalar),
                KernelKind::Avx2 if Kernel::avx2_available() => Ok(Kernel::Avx2),
                KernelKind::Avx2 => Err(SimError::Infeasible(
                    "kernel = avx2 needs a processor with AVX2; use kernel = auto or scalar".into(),
                )),
                KernelKind::Avx512 if Kernel::avx512_available() && fits => Ok(Kernel::Avx512),
                KernelKind::Avx512 => Err(SimError::Infeasible(
                    "kernel = avx512 needs a processor with AVX-512F/VL and n < 2^28; use kernel = auto or scalar".into(),
                )),
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            let _ = n;
            match kind {
                KernelKind::Avx512 | KernelKind::Avx2 => Err(SimError::Infeasible(
                    "kernels avx512 and avx2 are only available on x86_64".into(),
                )),
                _ => Ok(Kernel::Scalar),
            }
        }
    }

    /// For tests of the AVX-512 kernel: whether it can run here. Where it cannot, this prints
    /// that the test is skipped, or panics if the environment variable
    /// [`REQUIRE_AVX512_ENV`] is set (CI sets it on machines that have AVX-512), so that a test
    /// of the fast kernel can never pass silently without running.
    pub fn avx512_testable(test: &str) -> bool {
        if Kernel::avx512_available() {
            return true;
        }
        assert!(
            std::env::var_os(REQUIRE_AVX512_ENV).is_none(),
            "{test}: {REQUIRE_AVX512_ENV} is set but this processor has no AVX-512F/VL"
        );
        eprintln!(
            "{test}: no AVX-512 on this processor, skipped (only the scalar kernel runs here)"
        );
        false
    }

    /// For tests of the vector kernels: the kinds this processor can run (AVX2, and AVX-512
    /// under the rule of [`Kernel::avx512_testable`]); a missing AVX2 is printed as skipped.
    pub fn vector_kinds_testable(test: &str) -> Vec<KernelKind> {
        let mut kinds = Vec::new();
        if Kernel::avx2_available() {
            kinds.push(KernelKind::Avx2);
        } else {
            eprintln!("{test}: no AVX2 on this processor, its kernel is not tested here");
        }
        if Kernel::avx512_testable(test) {
            kinds.push(KernelKind::Avx512);
        }
        kinds
    }

    /// Whether this processor can run the AVX2 kernel.
    pub fn avx2_available() -> bool {
        #[cfg(target_arch = "x86_64")]
        {
            std::arch::is_x86_feature_detected!("avx2")
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            false
        }
    }

    /// Whether this processor can run the AVX-512 kernel.
    pub fn avx512_available() -> bool {
        #[cfg(target_arch = "x86_64")]
        {
            std::arch::is_x86_feature_detected!("avx512f")
                && std::arch::is_x86_feature_detected!("avx512vl")
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            false
        }
    }

    /// Earliest core collision of the probe with the candidates `cand` (indices into `p`) in
    /// the box `geom`: (time from now, partner) or (+∞, [`NONE`]).
    #[inline(always)]
    pub fn scan(self, p: &[Particle], cand: &[u32], probe: Probe, geom: PeriodicBox) -> Scan {
        match self {
            Kernel::Scalar => scan_scalar(p, cand, probe, geom),
            // Lists shorter than a vector (dilute systems) are cheaper in the scalar loop; the
            // bits are the same either way.
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx2 if cand.len() < AVX2_MIN_LEN => scan_scalar(p, cand, probe, geom),
            // SAFETY: this variant is only constructed after `avx2_available()` returned true.
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx2 => unsafe { scan_avx2(p, cand, probe, geom) },
            // SAFETY: this variant is only constructed after `avx512_available()` returned true.
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx512 => unsafe { scan_avx512(p, cand, probe, geom) },
        }
    }
}

/// The scalar kernel.
#[inline]
pub fn scan_scalar(p: &[Particle], cand: &[u32], probe: Probe, geom: PeriodicBox) -> Scan {
    let Probe { i, r: ri, v: vi, t } = probe;
    let (l, inv_l) = (geom.side, geom.inv_side);
    let mut best = f64::INFINITY;
    let mut bj = NONE;
    let mut future = false;
    for &j in cand {
        let q = &p[j as usize];
        future |= (q.t > t) & (j != i);
        let dtj = t - q.t;
        let mut dx = ri[0] - (q.r[0] + q.v[0] * dtj);
        let mut dy = ri[1] - (q.r[1] + q.v[1] * dtj);
        let mut dz = ri[2] - (q.r[2] + q.v[2] * dtj);
        dx -= l * round_even(dx * inv_l);
        dy -= l * round_even(dy * inv_l);
        dz -= l * round_even(dz * inv_l);
        let gx = vi[0] - q.v[0];
        let gy = vi[1] - q.v[1];
        let gz = vi[2] - q.v[2];
        let b = dx * gx + dy * gy + dz * gz;
        let g2 = gx * gx + gy * gy + gz * gz;
        let c = (dx * dx + dy * dy + dz * dz) - 1.0;
        let disc = b * b - g2 * c;
        let tc = c.max(0.0) / (disc.max(0.0).sqrt() - b);
        let ok = (b < 0.0) & (disc > 0.0) & (j != i);
        let tc = if ok { tc } else { f64::INFINITY };
        let better = (tc < best) | ((tc == best) & (j < bj) & ok);
        best = if better { tc } else { best };
        bj = if better { j } else { bj };
    }
    Scan {
        dt: best,
        partner: bj,
        future,
    }
}

/// The AVX2 kernel: 4 candidates per step. Each candidate's 64-byte record is loaded as two
/// 256-bit halves, (r, t) and (v, ·), and the four records are transposed in registers (no
/// gathers). The tail is padded with the probe itself, which the self-test excludes. Same
/// operations in the same order as [`scan_scalar`], so the results are bit-identical.
///
/// # Safety
/// The processor must support AVX2; every candidate index must be < p.len().
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
pub unsafe fn scan_avx2(p: &[Particle], cand: &[u32], probe: Probe, geom: PeriodicBox) -> Scan {
    use std::arch::x86_64::*;
    let Probe { i, r: ri, v: vi, t } = probe;
    let (l, inv_l) = (geom.side, geom.inv_side);
    let inf = _mm256_set1_pd(f64::INFINITY);
    let zero = _mm256_setzero_pd();
    let one = _mm256_set1_pd(1.0);
    let vt = _mm256_set1_pd(t);
    let vl = _mm256_set1_pd(l);
    let vinv = _mm256_set1_pd(inv_l);
    let r = [
        _mm256_set1_pd(ri[0]),
        _mm256_set1_pd(ri[1]),
        _mm256_set1_pd(ri[2]),
    ];
    let v = [
        _mm256_set1_pd(vi[0]),
        _mm256_set1_pd(vi[1]),
        _mm256_set1_pd(vi[2]),
    ];
    let self_idx = _mm256_set1_epi64x(i as i64);
    let mut best = inf;
    let mut bj = _mm256_set1_epi64x(NONE as i64);
    let mut future = _mm256_setzero_pd();
    let mut k = 0;
    while k < cand.len() {
        // Pad the last group with the probe's own index (never a partner).
        let idx: [u32; 4] = std::array::from_fn(|m| cand.get(k + m).copied().unwrap_or(i));
        // SAFETY: every index is < p.len() (the caller's contract, and i itself); each record
        // is 64 bytes, read as two unaligned 32-byte halves.
        let (lo, hi) = unsafe {
            let rec = |m: usize| p.as_ptr().add(idx[m] as usize) as *const f64;
            (
                [0, 1, 2, 3].map(|m| _mm256_loadu_pd(rec(m))),
                [0, 1, 2, 3].map(|m| _mm256_loadu_pd(rec(m).add(4))),
            )
        };
        // 4×4 transposes: lo → (rx, ry, rz, t), hi → (vx, vy, vz, ·).
        let tr = |a: [__m256d; 4]| {
            let t0 = _mm256_unpacklo_pd(a[0], a[1]);
            let t1 = _mm256_unpackhi_pd(a[0], a[1]);
            let t2 = _mm256_unpacklo_pd(a[2], a[3]);
            let t3 = _mm256_unpackhi_pd(a[2], a[3]);
            [
                _mm256_permute2f128_pd::<0x20>(t0, t2),
                _mm256_permute2f128_pd::<0x20>(t1, t3),
                _mm256_permute2f128_pd::<0x31>(t0, t2),
                _mm256_permute2f128_pd::<0x31>(t1, t3),
            ]
        };
        let [qx, qy, qz, qt] = tr(lo);
        let [wx, wy, wz, _] = tr(hi);
        let q = [qx, qy, qz];
        let w = [wx, wy, wz];
        let dtj = _mm256_sub_pd(vt, qt);
        let mut d = [zero; 3];
        let mut gv = [zero; 3];
        for a in 0..3 {
            let x = _mm256_sub_pd(r[a], _mm256_add_pd(q[a], _mm256_mul_pd(w[a], dtj)));
            let rnd = _mm256_round_pd::<{ _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC }>(
                _mm256_mul_pd(x, vinv),
            );
            d[a] = _mm256_sub_pd(x, _mm256_mul_pd(vl, rnd));
            gv[a] = _mm256_sub_pd(v[a], w[a]);
        }
        let b = _mm256_add_pd(
            _mm256_add_pd(_mm256_mul_pd(d[0], gv[0]), _mm256_mul_pd(d[1], gv[1])),
            _mm256_mul_pd(d[2], gv[2]),
        );
        let g2 = _mm256_add_pd(
            _mm256_add_pd(_mm256_mul_pd(gv[0], gv[0]), _mm256_mul_pd(gv[1], gv[1])),
            _mm256_mul_pd(gv[2], gv[2]),
        );
        let r2 = _mm256_add_pd(
            _mm256_add_pd(_mm256_mul_pd(d[0], d[0]), _mm256_mul_pd(d[1], d[1])),
            _mm256_mul_pd(d[2], d[2]),
        );
        let c = _mm256_sub_pd(r2, one);
        let disc = _mm256_sub_pd(_mm256_mul_pd(b, b), _mm256_mul_pd(g2, c));
        let tc = _mm256_div_pd(
            _mm256_max_pd(c, zero),
            _mm256_sub_pd(_mm256_sqrt_pd(_mm256_max_pd(disc, zero)), b),
        );
        let ok = _mm256_and_pd(
            _mm256_cmp_pd::<_CMP_LT_OQ>(b, zero),
            _mm256_cmp_pd::<_CMP_GT_OQ>(disc, zero),
        );
        // ok also requires a partner other than the probe (the padding is the probe itself).
        let idxv = _mm256_cvtepu32_epi64(_mm_set_epi32(
            idx[3] as i32,
            idx[2] as i32,
            idx[1] as i32,
            idx[0] as i32,
        ));
        let not_self = _mm256_castsi256_pd(_mm256_xor_si256(
            _mm256_cmpeq_epi64(idxv, self_idx),
            _mm256_set1_epi64x(-1),
        ));
        let ok = _mm256_and_pd(ok, not_self);
        future = _mm256_or_pd(
            future,
            _mm256_and_pd(_mm256_cmp_pd::<_CMP_GT_OQ>(qt, vt), not_self),
        );
        let tc = _mm256_blendv_pd(inf, tc, ok);
        // The scalar loop's running minimum, lane by lane, with its tie rule (the smaller index
        // wins); indices are below 2³² so signed 64-bit comparisons order them.
        let smaller = _mm256_castsi256_pd(_mm256_cmpgt_epi64(bj, idxv));
        let better = _mm256_or_pd(
            _mm256_cmp_pd::<_CMP_LT_OQ>(tc, best),
            _mm256_and_pd(
                _mm256_cmp_pd::<_CMP_EQ_OQ>(tc, best),
                _mm256_and_pd(smaller, ok),
            ),
        );
        best = _mm256_blendv_pd(best, tc, better);
        bj = _mm256_castpd_si256(_mm256_blendv_pd(
            _mm256_castsi256_pd(bj),
            _mm256_castsi256_pd(idxv),
            better,
        ));
        k += 4;
    }
    let mut bt = [0.0f64; 4];
    let mut bi = [0i64; 4];
    // SAFETY: plain unaligned stores into local arrays of the right size.
    unsafe {
        _mm256_storeu_pd(bt.as_mut_ptr(), best);
        _mm256_storeu_si256(bi.as_mut_ptr() as *mut __m256i, bj);
    }
    let (mut tbest, mut jbest) = (f64::INFINITY, NONE);
    for lane in 0..4 {
        let j = bi[lane] as u32;
        if bt[lane] < tbest || (bt[lane] == tbest && j < jbest) {
            tbest = bt[lane];
            jbest = j;
        }
    }
    Scan {
        dt: tbest,
        partner: jbest,
        future: _mm256_movemask_pd(future) != 0,
    }
}

/// The AVX-512 kernel: 8 candidates per step; the fields of each candidate's 64-byte record
/// (r, t, v) are gathered with masked gathers, so the tail needs no scalar loop.
///
/// # Safety
/// The processor must support AVX-512F and AVX-512VL; every candidate index must be < p.len()
/// and p.len() < 2²⁸ (gather offsets are 32-bit multiples of 8).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl")]
pub unsafe fn scan_avx512(p: &[Particle], cand: &[u32], probe: Probe, geom: PeriodicBox) -> Scan {
    use std::arch::x86_64::*;
    let Probe { i, r: ri, v: vi, t } = probe;
    let (l, inv_l) = (geom.side, geom.inv_side);
    const _: () = assert!(std::mem::size_of::<Particle>() == 64);
    let base = p.as_ptr() as *const f64;
    let inf = _mm512_set1_pd(f64::INFINITY);
    let zero = _mm512_setzero_pd();
    let one = _mm512_set1_pd(1.0);
    let vt = _mm512_set1_pd(t);
    let vl = _mm512_set1_pd(l);
    let vinv = _mm512_set1_pd(inv_l);
    let r = [
        _mm512_set1_pd(ri[0]),
        _mm512_set1_pd(ri[1]),
        _mm512_set1_pd(ri[2]),
    ];
    let v = [
        _mm512_set1_pd(vi[0]),
        _mm512_set1_pd(vi[1]),
        _mm512_set1_pd(vi[2]),
    ];
    let self_idx = _mm256_set1_epi32(i as i32);
    let mut best = inf;
    let mut bj = _mm256_set1_epi32(NONE as i32);
    let mut future: __mmask8 = 0;
    let mut k = 0;
    while k < cand.len() {
        let rem = cand.len() - k;
        let m: __mmask8 = if rem >= 8 { 0xff } else { (1u8 << rem) - 1 };
        // SAFETY: the masked load reads only the `rem` valid entries of `cand`.
        let idx = unsafe { _mm256_maskz_loadu_epi32(m, cand.as_ptr().add(k) as *const i32) };
        let off = _mm256_slli_epi32::<3>(idx);
        // SAFETY: masked-off lanes are not read; valid lanes index records inside `p`.
        let g =
            |field: usize| unsafe { _mm512_mask_i32gather_pd::<8>(zero, m, off, base.add(field)) };
        let qt = g(3);
        let dtj = _mm512_sub_pd(vt, qt);
        let mut d = [zero; 3];
        let mut gv = [zero; 3];
        for a in 0..3 {
            let va = g(4 + a);
            let x = _mm512_sub_pd(r[a], _mm512_add_pd(g(a), _mm512_mul_pd(va, dtj)));
            let rnd = _mm512_roundscale_pd::<0x08>(_mm512_mul_pd(x, vinv));
            d[a] = _mm512_sub_pd(x, _mm512_mul_pd(vl, rnd));
            gv[a] = _mm512_sub_pd(v[a], va);
        }
        let b = _mm512_add_pd(
            _mm512_add_pd(_mm512_mul_pd(d[0], gv[0]), _mm512_mul_pd(d[1], gv[1])),
            _mm512_mul_pd(d[2], gv[2]),
        );
        let g2 = _mm512_add_pd(
            _mm512_add_pd(_mm512_mul_pd(gv[0], gv[0]), _mm512_mul_pd(gv[1], gv[1])),
            _mm512_mul_pd(gv[2], gv[2]),
        );
        let r2 = _mm512_add_pd(
            _mm512_add_pd(_mm512_mul_pd(d[0], d[0]), _mm512_mul_pd(d[1], d[1])),
            _mm512_mul_pd(d[2], d[2]),
        );
        let c = _mm512_sub_pd(r2, one);
        let disc = _mm512_sub_pd(_mm512_mul_pd(b, b), _mm512_mul_pd(g2, c));
        let tc = _mm512_div_pd(
            _mm512_max_pd(c, zero),
            _mm512_sub_pd(_mm512_sqrt_pd(_mm512_max_pd(disc, zero)), b),
        );
        let ok = _mm512_mask_cmp_pd_mask::<_CMP_LT_OQ>(m, b, zero)
            & _mm512_cmp_pd_mask::<_CMP_GT_OQ>(disc, zero)
            & _mm256_mask_cmpneq_epi32_mask(m, idx, self_idx);
        future |= _mm512_mask_cmp_pd_mask::<_CMP_GT_OQ>(m, qt, vt)
            & _mm256_mask_cmpneq_epi32_mask(m, idx, self_idx);
        let tc = _mm512_mask_blend_pd(ok, inf, tc);
        let better = _mm512_cmp_pd_mask::<_CMP_LT_OQ>(tc, best)
            | (_mm512_cmp_pd_mask::<_CMP_EQ_OQ>(tc, best) & _mm256_cmplt_epu32_mask(idx, bj) & ok);
        best = _mm512_mask_blend_pd(better, best, tc);
        bj = _mm256_mask_blend_epi32(better, bj, idx);
        k += 8;
    }
    let mut bt = [0.0f64; 8];
    let mut bi = [0u32; 8];
    // SAFETY: plain unaligned stores into local arrays of the right size.
    unsafe {
        _mm512_storeu_pd(bt.as_mut_ptr(), best);
        _mm256_storeu_si256(bi.as_mut_ptr() as *mut __m256i, bj);
    }
    let (mut tbest, mut jbest) = (f64::INFINITY, NONE);
    for lane in 0..8 {
        if bt[lane] < tbest || (bt[lane] == tbest && bi[lane] < jbest) {
            tbest = bt[lane];
            jbest = bi[lane];
        }
    }
    Scan {
        dt: tbest,
        partner: jbest,
        future: future != 0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// The vector kernels agree bit for bit with the scalar one on random candidate sets,
    /// including overlapping pairs, exact ties, the particle itself and every tail length.
    #[test]
    fn kernels_agree_bit_for_bit() {
        let kernels: Vec<Kernel> = Kernel::vector_kinds_testable("kernels_agree_bit_for_bit")
            .into_iter()
            .map(|k| Kernel::select(k, 200).unwrap())
            .collect();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let l = 6.0;
        let mut p: Vec<Particle> = (0..200)
            .map(|_| Particle {
                r: std::array::from_fn(|_| rng.random::<f64>() * l),
                t: -rng.random::<f64>() * 0.1,
                v: std::array::from_fn(|_| rng.random::<f64>() * 4.0 - 2.0),
                counter: 0,
                cell: 0,
            })
            .collect();
        // An exact duplicate of particle 5 makes an exact tie; every tenth particle from 7 on
        // has a clock after the probe's (merge windows), the probe itself now and then.
        p[6] = p[5];
        for k in (7..200).step_by(10) {
            p[k].t = 0.05 + 0.2 * rng.random::<f64>();
        }
        for trial in 0..2000 {
            let len = trial % 40;
            let cand: Vec<u32> = (0..len).map(|_| rng.random_range(0..200u32)).collect();
            let i = rng.random_range(0..200u32);
            let qi = p[i as usize];
            let t = 0.05;
            let dt = t - qi.t;
            let mut ri = [0.0; 3];
            for k in 0..3 {
                ri[k] = qi.r[k] + qi.v[k] * dt;
            }
            let (probe, geom) = (
                Probe {
                    i,
                    r: ri,
                    v: qi.v,
                    t,
                },
                PeriodicBox::new(l),
            );
            let a = scan_scalar(&p, &cand, probe, geom);
            assert_eq!(
                a.future,
                cand.iter().any(|&j| j != i && p[j as usize].t > t)
            );
            for &k in &kernels {
                let b = k.scan(&p, &cand, probe, geom);
                assert_eq!(
                    (a.dt.to_bits() & !(1 << 63), a.partner, a.future),
                    (b.dt.to_bits() & !(1 << 63), b.partner, b.future),
                    "{k:?}, trial {trial}"
                );
            }
        }
    }
}
