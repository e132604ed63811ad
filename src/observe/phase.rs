//! Phase factors exp(i q·r_j) on the reciprocal lattice by recurrence, and the sums
//! ρ_q = Σ_j exp(i q·r_j) and j_q = Σ_j (q̂·v_j) exp(i q·r_j) over all particles.
//!
//! For q = (2π/L)(n_x, n_y, n_z), exp(i q·r) = X^{n_x} Y^{n_y} Z^{n_z} with X = exp(2πi x/L)
//! etc. Per block of [`BLOCK`] particles the kernel evaluates X, Y, Z by a polynomial sine and
//! cosine ([`sincos_turns`]) and builds the powers X^p, p = 0…n_max, by repeated complex
//! multiplication (negative powers are complex conjugates, taken in the product's formula).
//! The vectors of all shells are merged and grouped by (n_x, n_y): T = X^{n_x} Y^{n_y} and the
//! partial projection n_x v_x + n_y v_y are formed once per group, and each member then costs
//! one complex product T·Z^{n_z} from the two tables Re Z^{|n_z|} and ±Im Z^{|n_z|} ([`zmul`]:
//! two multiplications and two fused multiply–adds), two additions for ρ, and three fused
//! multiply–adds for n·v and j. The members n_z = ±m of a group (mirror pairs, adjacent in
//! the kernel's order) share Re Z^m, Im Z^m (the −m member's −Im enters as a fused multiply–
//! subtract instead of an add) and the two products with Re Z^m, so a pair loads two tables
//! where two members alone load four; the AVX2 path uses that (the loads, not the arithmetic,
//! limit its member loop), and every path gives the same bits whether or not it does. j_q is
//! accumulated with the unnormalised n·v and scaled by 1/|n| once per sample.
//!
//! **Precision.** The phase factors and the sums within [`FLUSH`] blocks are single precision
//! (f32); positions are reduced to the unit cell in double precision first, and the partial sums
//! are added in double precision. Each phase factor is then accurate to ≈ (Σ|n_a| + 4)·2⁻²⁴
//! relative, so |Δρ_q| ≈ 10⁻⁶·√N against the double-precision reference ([`direct_sums`];
//! `granfluid bench-observe` prints it): relative to |ρ_q| ≈ √(N S(q)) that is ≤ 10⁻⁵, and
//! the relative error of F(q,t) = ⟨ρ_q(t)ρ*_q(0)⟩/N is ≤ 2·10⁻⁵, three orders below the
//! statistical error of any run (1/√(vectors × independent origins) ≳ 10⁻²). Tested in
//! `phase_sums_match_double_precision_on_paper_shells`.
//!
//! **Speed and portability.** The loops are plain arrays with `mul_add`, compiled for each
//! instruction set and chosen at run time ([`SimdPath`]: AVX-512, AVX2 + FMA, portable); the
//! AVX-512 member loop is written with 512-bit intrinsics (module `avx512`), because the compiler's
//! auto-vectoriser keeps to 256-bit vectors on processors tuned that way. All paths perform the
//! same IEEE-754 operations in the same order (a fused multiply–add is exactly rounded
//! everywhere; the portable build calls the correctly rounded library `fma` where the processor
//! has none), so the sums are bit-for-bit the same on every path and machine and do not depend
//! on `target-cpu` (tested: `every_instruction_set_gives_the_same_bits`). Measured with
//! `granfluid bench-observe` (N = 10⁴, 297 vectors at q = 0.2…3, 2-vCPU Intel Xeon with
//! AVX-512 at 2.6 GHz): see the README's speed table.
//!
//! The summation order is fixed (blocks in particle order, lanes summed in a fixed tree), so the
//! sums are bit-for-bit reproducible.

use std::f64::consts::PI;

/// Lanes of the partial sums (one AVX-512 vector of f32).
pub const W: usize = 16;
/// Vectors of [`W`] lanes per block.
const CH: usize = 4;
/// Particles per block.
pub const BLOCK: usize = CH * W;

/// A complex number as (re, im).
pub type C64 = [f64; 2];

/// The instruction set the phase sums run on, chosen at run time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SimdPath {
    /// AVX-512F (x86_64).
    Avx512,
    /// AVX2 with FMA (x86_64).
    Avx2,
    /// Portable code (any processor; slow where the processor has no fused multiply–add).
    Portable,
}

impl SimdPath {
    /// The fastest path this processor supports.
    pub fn detect() -> SimdPath {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f") {
                return SimdPath::Avx512;
            }
            if std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
            {
                return SimdPath::Avx2;
            }
        }
        SimdPath::Portable
    }

    /// Every path this processor can run, fastest first (for tests and benchmarks).
    pub fn available() -> Vec<SimdPath> {
        let best = SimdPath::detect();
        [SimdPath::Avx512, SimdPath::Avx2, SimdPath::Portable]
            .into_iter()
            .skip_while(|p| *p != best)
            .collect()
    }

    /// Its name, for benchmark output.
    pub fn name(self) -> &'static str {
        match self {
            SimdPath::Avx512 => "avx512",
            SimdPath::Avx2 => "avx2+fma",
            SimdPath::Portable => "portable",
        }
    }
}

/// The kernel's vectors merged over all sets: one group per distinct (n_x, n_y).
#[derive(Debug, Clone, Copy)]
struct Group {
    nx: usize,
    ny: i32,
}

#[derive(Debug, Clone, Copy)]
struct Member {
    /// Index of its (n_x, n_y) group.
    group: usize,
    /// |n_z|.
    nz_abs: usize,
    /// n_z as a float (for n·v).
    nz: f32,
    /// Set (shell) the vector belongs to.
    set: usize,
    /// Output index of the vector.
    out: usize,
    /// 1/|n| (0 for n = 0), scales n·v to q̂·v.
    inv_norm: f64,
    /// Transverse weights ([`transverse_basis`]): e₂·v = `tb`·u + s·v_z with the group's u, s.
    tb: f32,
    /// 1/|e₁| and 1/|e₂| of the unnormalised transverse basis.
    inv_t: [f64; 2],
}

/// The phase-sum kernel for a list of vector sets (one set per shell).
#[derive(Debug, Clone)]
pub struct PhaseKernel {
    /// Distinct (n_x, n_y) over all sets, sorted.
    groups: Vec<Group>,
    /// All vectors, sorted by (group, |n_z|, set, n_z): the mirror pairs n_z = −m, +m of a set
    /// are adjacent.
    members: Vec<Member>,
    /// Largest |n| component per set (recurrence depth).
    set_nmax: Vec<usize>,
    n_out: usize,
    path: SimdPath,
}

impl PhaseKernel {
    /// A kernel over `sets` of lattice indices. The output index of vector v of set s is the
    /// running count over the sets (set 0 first, in the given order). Every n must have
    /// n_x ≥ 0 (the canonical member of a ±q pair, see [`super::qgrid`]).
    pub fn new(sets: &[Vec<[i32; 3]>]) -> PhaseKernel {
        let mut all = Vec::new();
        let mut set_nmax = Vec::new();
        let mut out = 0;
        for (s, set) in sets.iter().enumerate() {
            let mut nmax = 0usize;
            for (i, &n) in set.iter().enumerate() {
                assert!(n[0] >= 0, "phase kernel needs n_x ≥ 0, got {n:?}");
                for c in n {
                    nmax = nmax.max(c.unsigned_abs() as usize);
                }
                all.push((n, s, out + i));
            }
            out += set.len();
            set_nmax.push(nmax);
        }
        all.sort_by_key(|&(n, s, o)| (n[0], n[1], n[2].abs(), s, n[2], o));
        let mut groups: Vec<Group> = Vec::new();
        let mut members = Vec::with_capacity(all.len());
        for (n, set, out) in all {
            if groups
                .last()
                .is_none_or(|g| (g.nx, g.ny) != (n[0] as usize, n[1]))
            {
                groups.push(Group {
                    nx: n[0] as usize,
                    ny: n[1],
                });
            }
            let norm = ((n[0] * n[0] + n[1] * n[1] + n[2] * n[2]) as f64).sqrt();
            let (tb, inv_t) = transverse_basis(n);
            members.push(Member {
                group: groups.len() - 1,
                nz_abs: n[2].unsigned_abs() as usize,
                nz: n[2] as f32,
                set,
                out,
                inv_norm: if norm > 0.0 { 1.0 / norm } else { 0.0 },
                tb,
                inv_t,
            });
        }
        PhaseKernel {
            groups,
            members,
            set_nmax,
            n_out: out,
            path: SimdPath::detect(),
        }
    }

    /// The same kernel on another instruction-set path (tests and benchmarks; the results do
    /// not depend on it). Panics if this processor cannot run `path`.
    pub fn with_path(mut self, path: SimdPath) -> PhaseKernel {
        assert!(
            SimdPath::available().contains(&path),
            "this processor cannot run the {} phase sums",
            path.name()
        );
        self.path = path;
        self
    }

    /// The instruction-set path in use.
    pub fn path(&self) -> SimdPath {
        self.path
    }

    /// Total number of vectors (length of the output slices).
    pub fn n_vectors(&self) -> usize {
        self.n_out
    }

    /// Number of vector sets.
    pub fn n_sets(&self) -> usize {
        self.set_nmax.len()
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
        self.accumulate_all(pos, vel, box_l, active, rho, cur, None);
    }

    /// As [`PhaseKernel::accumulate`] with velocities, and in addition the two transverse
    /// currents j_{T,k}(q) = Σ_j (e_k·v_j) exp(i q·r_j), k = 1, 2, into `trans[2v + k − 1]`, for
    /// the orthonormal basis (q̂, e₁, e₂) of [`transverse_basis`]. ρ_q and j_q are bit-for-bit
    /// those of [`PhaseKernel::accumulate`]; |j_q|² + |j_T1|² + |j_T2|² = |Σ_j v_j e^{iq·r_j}|².
    #[allow(clippy::too_many_arguments)]
    pub fn accumulate_transverse(
        &self,
        pos: &[[f64; 3]],
        vel: &[[f64; 3]],
        box_l: f64,
        active: &[bool],
        rho: &mut [C64],
        cur: &mut [C64],
        trans: &mut [C64],
    ) {
        self.accumulate_all(pos, Some(vel), box_l, active, rho, cur, Some(trans));
    }

    #[allow(clippy::too_many_arguments)]
    fn accumulate_all(
        &self,
        pos: &[[f64; 3]],
        vel: Option<&[[f64; 3]]>,
        box_l: f64,
        active: &[bool],
        rho: &mut [C64],
        cur: &mut [C64],
        trans: Option<&mut [C64]>,
    ) {
        assert_eq!(active.len(), self.n_sets());
        assert!(rho.len() >= self.n_out);
        if let Some(v) = vel {
            assert!(cur.len() >= self.n_out);
            assert_eq!(v.len(), pos.len());
        }
        if let Some(t) = &trans {
            assert!(vel.is_some() && t.len() >= 2 * self.n_out);
        }
        let on: Vec<usize> = (0..self.members.len())
            .filter(|&m| active[self.members[m].set])
            .collect();
        let Some(nmax) = (0..self.n_sets())
            .filter(|&s| active[s])
            .map(|s| self.set_nmax[s])
            .max()
        else {
            return;
        };
        // Runs of `on` that share a group (members are sorted by group).
        let mut runs: Vec<(usize, usize, usize)> = Vec::new();
        for (i, &m) in on.iter().enumerate() {
            let g = self.members[m].group;
            match runs.last_mut() {
                Some(r) if r.0 == g => r.2 = i + 1,
                _ => runs.push((g, i, i + 1)),
            }
        }
        let job = Job {
            k: self,
            pos,
            vel,
            inv_l: 1.0 / box_l,
            on: &on,
            runs: &runs,
            np: nmax + 1,
            trans: trans.is_some(),
        };
        let (acc, acc_t) = match self.path {
            // SAFETY: `with_path` and `detect` only select a path this processor supports.
            #[cfg(target_arch = "x86_64")]
            SimdPath::Avx512 => unsafe { job.run_avx512() },
            #[cfg(target_arch = "x86_64")]
            SimdPath::Avx2 => unsafe { job.run_avx2() },
            _ => job.run(),
        };
        for (a, &mi) in acc.iter().zip(&on) {
            let m = &self.members[mi];
            let o = &mut rho[m.out];
            o[0] += lane_sum(&a[0]);
            o[1] += lane_sum(&a[1]);
            if vel.is_some() {
                let o = &mut cur[m.out];
                o[0] += lane_sum(&a[2]) * m.inv_norm;
                o[1] += lane_sum(&a[3]) * m.inv_norm;
            }
        }
        if let Some(tr) = trans {
            for (a, &mi) in acc_t.iter().zip(&on) {
                let m = &self.members[mi];
                for k in 0..2 {
                    let o = &mut tr[2 * m.out + k];
                    o[0] += lane_sum(&a[2 * k]) * m.inv_t[k];
                    o[1] += lane_sum(&a[2 * k + 1]) * m.inv_t[k];
                }
            }
        }
    }
}

/// The transverse basis of the lattice vector n (n_x ≥ 0), unnormalised: for n_⊥ = (n_x, n_y) ≠ 0,
/// e₁ = (−n_y, n_x, 0) and e₂ = n × e₁ = (−n_x n_z, −n_y n_z, n_x² + n_y²), so that
/// e₁·v = −n_y v_x + n_x v_y (shared by the vectors of one (n_x, n_y) group) and
/// e₂·v = −n_z (n_x v_x + n_y v_y) + (n_x² + n_y²) v_z (from the group's partial projection);
/// for n along z, e₁ = x̂ and e₂ = ŷ. Returns the member's factor `tb` of e₂·v = tb·u + s·v_z
/// (u = n_x v_x + n_y v_y and s = n_x² + n_y², or u = v_y and s = 0 along z) and 1/|e₁|, 1/|e₂|.
pub fn transverse_basis(n: [i32; 3]) -> (f32, [f64; 2]) {
    let s = (n[0] * n[0] + n[1] * n[1]) as f64;
    if s == 0.0 {
        return (1.0, [1.0, 1.0]);
    }
    let norm = (s + (n[2] * n[2]) as f64).sqrt();
    (-(n[2] as f32), [1.0 / s.sqrt(), 1.0 / (s.sqrt() * norm)])
}

/// One value per particle of a block, single precision.
type L32 = Aligned<[f32; BLOCK]>;
const ZERO32: L32 = Aligned([0.0; BLOCK]);

/// A value aligned to a cache line, so that every 64-byte vector load of a block's lanes reads
/// one line (an unaligned array of f32 would split most of them across two).
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C, align(64))]
pub struct Aligned<T>(pub T);

impl<T> std::ops::Deref for Aligned<T> {
    type Target = T;
    fn deref(&self) -> &T {
        &self.0
    }
}

impl<T> std::ops::DerefMut for Aligned<T> {
    fn deref_mut(&mut self) -> &mut T {
        &mut self.0
    }
}
/// Lane-wise partial sums of one vector within a flush interval: Re ρ, Im ρ, Re Σ(n·v)e,
/// Im Σ(n·v)e.
type Acc32 = Aligned<[[f32; W]; 4]>;
/// The same in double precision, over the whole sample.
type Acc = [[f64; W]; 4];

/// Blocks summed in single precision before the partial sums are added to the double-precision
/// ones (each f32 lane then holds ≤ CH·FLUSH unit-modulus terms).
pub const FLUSH: usize = 32;

/// `Job::sums` on the portable loops.
const PORTABLE: u8 = 0;
/// `Job::sums` with the member loop in 256-bit intrinsics ([`avx2`]).
const AVX2: u8 = 1;
/// `Job::sums` with the powers and the member loop in 512-bit intrinsics ([`avx512`]).
const AVX512: u8 = 2;

/// One call of [`PhaseKernel::accumulate`], compiled once per [`SimdPath`].
struct Job<'a> {
    k: &'a PhaseKernel,
    pos: &'a [[f64; 3]],
    vel: Option<&'a [[f64; 3]]>,
    inv_l: f64,
    /// Members of the active sets.
    on: &'a [usize],
    /// (group, start, end): the members `on[start..end]` share the group.
    runs: &'a [(usize, usize, usize)],
    /// Powers 0..np of each axis.
    np: usize,
    /// Also the transverse currents ([`block_transverse`]).
    trans: bool,
}

/// Per block: the powers of each axis and the group products, single precision, all in one
/// buffer (so that a precomputed offset names any table, [`avx2::Plan`]).
struct Tables {
    /// The tables, one after the other at the offsets below.
    buf: Vec<L32>,
    /// Offset of Re X^p (a = 0), Y^p (1), Z^p (2), at pr + a * np + p.
    pr: usize,
    /// Offset of Im X^p, at pi + p.
    pi: usize,
    /// Offset of the sums for the three-multiplication products ([`gauss`]) of the group
    /// products, at sum + a * np + p: Re X^p + Im X^p (a = 0) and −(Re + Im) Y^p (a = 1); and
    /// Im Z^p (a = 2), for the members' products ([`zmul`]).
    sum: usize,
    /// Offset of Im − Re of Y^p (a = 1) and of −Im Z^p (a = 2), at diff + (a − 1) * np + p.
    diff: usize,
    /// Offset of p·v_x per particle, p < np (with `CUR`), at vxp + p.
    vxp: usize,
    /// Velocities per particle (with `CUR`).
    v: [L32; 3],
}

impl Tables {
    fn new(np: usize) -> Tables {
        Tables {
            buf: vec![ZERO32; 10 * np],
            pr: 0,
            pi: 3 * np,
            sum: 4 * np,
            diff: 7 * np,
            vxp: 9 * np,
            v: [ZERO32; 3],
        }
    }

    /// The indices in `buf` of the factors of a product A·B^n by [`gauss`] for axis `a` = 1 (Y,
    /// the group products) and the signed power `n`: Re B^{|n|} and the two tables that make it
    /// A·B^{|n|} (n ≥ 0) or A·conj(B^{|n|}).
    #[inline(always)]
    fn factor_index(&self, np: usize, a: usize, n_abs: usize, negative: bool) -> [usize; 3] {
        let r = self.pr + a * np + n_abs;
        let (s, d) = (self.sum + a * np + n_abs, self.diff + (a - 1) * np + n_abs);
        if negative { [r, d, s] } else { [r, s, d] }
    }

    /// The indices in `buf` of Re Z^{|n|} and of Im Z^{|n|} (n ≥ 0) or −Im Z^{|n|} (n < 0): the
    /// factors of T·Z^n by [`zmul`].
    #[inline(always)]
    fn z_index(&self, np: usize, n_abs: usize, negative: bool) -> [usize; 2] {
        let r = self.pr + 2 * np + n_abs;
        if negative {
            [r, self.diff + np + n_abs]
        } else {
            [r, self.sum + 2 * np + n_abs]
        }
    }

    /// The factors of [`Tables::factor_index`] themselves.
    #[inline(always)]
    fn factors(&self, np: usize, a: usize, n_abs: usize, negative: bool) -> (&L32, &L32, &L32) {
        let [r, f, g] = self.factor_index(np, a, n_abs, negative);
        (&self.buf[r], &self.buf[f], &self.buf[g])
    }

    /// Re, Im and Re + Im of X^{n_x}.
    #[inline(always)]
    fn x_factors(&self, nx: usize) -> (&L32, &L32, &L32) {
        let b = &self.buf;
        (&b[self.pr + nx], &b[self.pi + nx], &b[self.sum + nx])
    }
}

impl Job<'_> {
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f")]
    fn run_avx512(&self) -> (Vec<Acc>, Vec<Acc>) {
        match (self.vel.is_some(), self.trans) {
            (true, true) => self.sums::<true, true, AVX512>(),
            (true, false) => self.sums::<true, false, AVX512>(),
            _ => self.sums::<false, false, AVX512>(),
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn run_avx2(&self) -> (Vec<Acc>, Vec<Acc>) {
        match (self.vel.is_some(), self.trans) {
            (true, true) => self.sums::<true, true, AVX2>(),
            (true, false) => self.sums::<true, false, AVX2>(),
            _ => self.sums::<false, false, AVX2>(),
        }
    }

    /// The double-precision partial sums per active member (portable loops): ρ and j, and
    /// the transverse currents (empty unless requested).
    #[inline(always)]
    fn run(&self) -> (Vec<Acc>, Vec<Acc>) {
        match (self.vel.is_some(), self.trans) {
            (true, true) => self.sums::<true, true, PORTABLE>(),
            (true, false) => self.sums::<true, false, PORTABLE>(),
            _ => self.sums::<false, false, PORTABLE>(),
        }
    }

    /// With `ISA` = [`AVX512`] the block's powers and members use the 512-bit forms
    /// ([`avx512`]), only instantiated by [`Job::run_avx512`]; with [`AVX2`] the members use the
    /// 256-bit forms ([`avx2`]), only instantiated by [`Job::run_avx2`]. With `TR` (which needs `CUR`) also the transverse
    /// currents, by the same portable loops on every path ([`block_transverse`]).
    #[inline(always)]
    fn sums<const CUR: bool, const TR: bool, const ISA: u8>(&self) -> (Vec<Acc>, Vec<Acc>) {
        let np = self.np;
        let mut t = Tables::new(np);
        let mut acc: Vec<Acc> = vec![[[0.0; W]; 4]; self.on.len()];
        let mut acc32: Vec<Acc32> = vec![Aligned([[0.0; W]; 4]); self.on.len()];
        let nt = if TR { self.on.len() } else { 0 };
        let mut acc_t: Vec<Acc> = vec![[[0.0; W]; 4]; nt];
        let mut acc32_t: Vec<Acc32> = vec![Aligned([[0.0; W]; 4]); nt];
        #[cfg(target_arch = "x86_64")]
        let plans = match (ISA, TR) {
            (AVX2, false) => avx2::plan(self, &t),
            (AVX2, true) => avx2::plan_single(self, &t),
            _ => Vec::new(),
        };
        let n = self.pos.len();
        let blocks = n.div_ceil(BLOCK);
        for b in 0..blocks {
            let start = b * BLOCK;
            let nb = BLOCK.min(n - start);
            self.powers::<ISA>(&mut t, start, nb);
            if CUR {
                let vel = self.vel.expect("CUR implies velocities");
                for (a, va) in t.v.iter_mut().enumerate() {
                    *va = ZERO32;
                    for l in 0..nb {
                        va[l] = vel[start + l][a] as f32;
                    }
                }
                let o = t.vxp;
                for (p, vp) in t.buf[o..o + np].iter_mut().enumerate() {
                    for l in 0..BLOCK {
                        vp[l] = p as f32 * t.v[0][l];
                    }
                }
            }
            #[cfg(target_arch = "x86_64")]
            if ISA == AVX2 && TR {
                // SAFETY: AVX2 is only instantiated by run_avx2, i.e. with AVX2 and FMA.
                unsafe { avx2::block_members_transverse(&plans, &t, &mut acc32, &mut acc32_t) }
            } else if ISA == AVX512 {
                // SAFETY: AVX512 is only instantiated by run_avx512, i.e. with AVX-512F.
                unsafe { avx512::block_members::<CUR>(self, &t, &mut acc32) }
            } else if ISA == AVX2 {
                // SAFETY: AVX2 is only instantiated by run_avx2, i.e. with AVX2 and FMA; the
                // plans are this call's, for these tables and members.
                unsafe { avx2::block_members::<CUR>(&plans, &t, &mut acc32) }
            } else {
                block_members::<CUR>(self, &t, &mut acc32)
            }
            #[cfg(not(target_arch = "x86_64"))]
            block_members::<CUR>(self, &t, &mut acc32);
            if TR && ISA != AVX2 {
                block_transverse(self, &t, &mut acc32_t);
            }
            if (b + 1) % FLUSH == 0 || b + 1 == blocks {
                for (a, a32) in acc
                    .iter_mut()
                    .zip(acc32.iter_mut())
                    .chain(acc_t.iter_mut().zip(acc32_t.iter_mut()))
                {
                    let narrow = a32.0.as_flattened_mut();
                    for (x, y) in a.as_flattened_mut().iter_mut().zip(narrow.iter_mut()) {
                        *x += *y as f64;
                        *y = 0.0;
                    }
                }
            }
        }
        (acc, acc_t)
    }

    /// X, Y, Z of the block's particles and their powers (padding lanes are 0).
    #[inline(always)]
    fn powers<const ISA: u8>(&self, t: &mut Tables, start: usize, nb: usize) {
        for a in 0..3 {
            let mut u = Aligned([0.0f64; BLOCK]);
            for l in 0..nb {
                u[l] = self.pos[start + l][a] * self.inv_l;
            }
            #[cfg(target_arch = "x86_64")]
            if ISA == AVX512 {
                // SAFETY: AVX512 is only instantiated by run_avx512, i.e. with AVX-512F.
                unsafe { avx512::axis_powers(t, self.np, a, &u, nb) }
            } else if ISA == AVX2 {
                // SAFETY: AVX2 is only instantiated by run_avx2, i.e. with AVX2 and FMA.
                unsafe { avx2::axis_powers(t, self.np, a, &u, nb) }
            } else {
                axis_powers(t, self.np, a, &u, nb)
            }
            #[cfg(not(target_arch = "x86_64"))]
            axis_powers(t, self.np, a, &u, nb);
        }
    }
}

/// The powers of axis `a` (X, Y or Z) of one block, from the positions `u` in turns (only the
/// first `nb` lanes are particles; the others get X = 0 and X^0 = 0, so they contribute nothing):
/// `pr`, and `pi` and `sum` for X, `sum` and `diff` for Y and Z ([`Tables`]).
#[inline(always)]
fn axis_powers(t: &mut Tables, np: usize, a: usize, u: &[f64; BLOCK], nb: usize) {
    let (mut c, mut s) = sincos_turns(u);
    let mut one = ZERO32;
    for l in 0..BLOCK {
        let pad = l >= nb;
        one[l] = if pad { 0.0 } else { 1.0 };
        c[l] = if pad { 0.0 } else { c[l] };
        s[l] = if pad { 0.0 } else { s[l] };
    }
    let b0 = a * np;
    let (mut ar, mut ai) = (one, ZERO32);
    for p in 0..np {
        if p == 1 {
            (ar, ai) = (c, s);
        } else if p > 1 {
            (ar, ai) = cmul(&ar, &ai, &c, &s);
        }
        t.buf[t.pr + b0 + p] = ar;
        if a == 0 {
            t.buf[t.pi + p] = ai;
            let sum = &mut t.buf[t.sum + p];
            for l in 0..BLOCK {
                sum[l] = ar[l] + ai[l];
            }
        } else {
            // `diff` lies after `sum` in the buffer.
            let (head, tail) = t.buf.split_at_mut(t.diff);
            let (sum, diff) = (&mut head[t.sum + b0 + p], &mut tail[b0 - np + p]);
            for l in 0..BLOCK {
                if a == 1 {
                    sum[l] = -(ar[l] + ai[l]);
                    diff[l] = ai[l] - ar[l];
                } else {
                    sum[l] = ai[l];
                    diff[l] = -ai[l];
                }
            }
        }
    }
}

/// One block's contribution to the single-precision partial sums of the active members: for
/// each run of members sharing a group, the group product once, then each member
/// (the portable form; [`avx512::block_members`] performs the same operations).
#[inline(always)]
fn block_members<const CUR: bool>(job: &Job, t: &Tables, acc32: &mut [Acc32]) {
    let (k, np, on) = (job.k, job.np, job.on);
    for &(gi, m0, m1) in job.runs {
        let g = k.groups[gi];
        let (tr, ti, wxy) = group_product::<CUR>(t, np, g);
        for (a, &mi) in acc32[m0..m1].iter_mut().zip(&on[m0..m1]) {
            let m = &k.members[mi];
            let (zr, zi) = t.z_factors(np, m);
            let (er, ei) = zmul(&tr, &ti, zr, zi);
            add_member::<CUR>(a, &er, &ei, &wxy, m.nz, &t.v[2]);
        }
    }
}

/// One block's contribution to the transverse partial sums (Re, Im of Σ(e₁·v)e and Σ(e₂·v)e,
/// unnormalised, [`transverse_basis`]) of the active members. The same loops on every
/// instruction-set path (the group product and the member's phase factor are recomputed, by
/// the same operations as [`block_members`]).
#[inline(always)]
fn block_transverse(job: &Job, t: &Tables, acc32: &mut [Acc32]) {
    let (k, np, on) = (job.k, job.np, job.on);
    let (vx, vy, vz) = (&t.v[0], &t.v[1], &t.v[2]);
    for &(gi, m0, m1) in job.runs {
        let g = k.groups[gi];
        let (tr, ti, wxy) = group_product::<true>(t, np, g);
        // e₁·v, u and s·v_z of the group ([`transverse_basis`]).
        let (mut w1, mut svz) = (ZERO32, ZERO32);
        let u = if g.nx == 0 && g.ny == 0 {
            w1 = *vx;
            *vy
        } else {
            let (nx, ny) = (g.nx as f32, g.ny as f32);
            let s = nx * nx + ny * ny;
            for l in 0..BLOCK {
                w1[l] = nx.mul_add(vy[l], -(ny * vx[l]));
                svz[l] = s * vz[l];
            }
            wxy
        };
        for (a, &mi) in acc32[m0..m1].iter_mut().zip(&on[m0..m1]) {
            let m = &k.members[mi];
            let (zr, zi) = t.z_factors(np, m);
            let (er, ei) = zmul(&tr, &ti, zr, zi);
            for l in 0..W {
                let (mut ar, mut ai, mut br, mut bi) = (a[0][l], a[1][l], a[2][l], a[3][l]);
                for c in 0..CH {
                    let i = l + c * W;
                    let w2 = m.tb.mul_add(u[i], svz[i]);
                    ar = w1[i].mul_add(er[i], ar);
                    ai = w1[i].mul_add(ei[i], ai);
                    br = w2.mul_add(er[i], br);
                    bi = w2.mul_add(ei[i], bi);
                }
                (a[0][l], a[1][l], a[2][l], a[3][l]) = (ar, ai, br, bi);
            }
        }
    }
}

impl Tables {
    /// The factors of member `m`'s product T·Z^{n_z} by [`zmul`].
    #[inline(always)]
    fn z_factors(&self, np: usize, m: &Member) -> (&L32, &L32) {
        let [r, i] = self.z_index(np, m.nz_abs, m.nz < 0.0);
        (&self.buf[r], &self.buf[i])
    }
}

/// [`block_members`] in explicit 512-bit vectors (two per block), lane for lane the same
/// IEEE-754 operations, so the results are bit-identical. Written with intrinsics because the
/// compiler's auto-vectoriser keeps to 256-bit vectors on processors tuned that way.
#[cfg(target_arch = "x86_64")]
mod avx512 {
    use super::{Acc32, BLOCK, CH, Group, Job, L32, Member, PhaseKernel, Tables, W};
    use std::arch::x86_64::*;

    const _: () = assert!(BLOCK == CH * W && W == 16);

    #[target_feature(enable = "avx512f")]
    #[inline]
    fn ld(x: &L32, c: usize) -> __m512 {
        // SAFETY: `x` holds CH·W f32 and c < CH: 16 of them, read unaligned.
        unsafe { _mm512_loadu_ps(x.as_ptr().add(c * W)) }
    }

    #[target_feature(enable = "avx512f")]
    #[inline]
    fn ld1(x: &[f32; W]) -> __m512 {
        // SAFETY: `x` holds W = 16 f32.
        unsafe { _mm512_loadu_ps(x.as_ptr()) }
    }

    #[target_feature(enable = "avx512f")]
    #[inline]
    fn st1(x: &mut [f32; W], v: __m512) {
        // SAFETY: `x` holds W = 16 f32.
        unsafe { _mm512_storeu_ps(x.as_mut_ptr(), v) }
    }

    /// See [`super::axis_powers`] and [`super::sincos_turns`]: the same operations, sixteen
    /// lanes at a time.
    ///
    /// # Safety
    /// The processor must support AVX-512F.
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn axis_powers(
        t: &mut Tables,
        np: usize,
        a: usize,
        u: &[f64; BLOCK],
        nb: usize,
    ) {
        let b0 = a * np;
        let sign = _mm512_set1_epi32(i32::MIN);
        let neg = |x: __m512| _mm512_castsi512_ps(_mm512_xor_si512(_mm512_castps_si512(x), sign));
        for c in 0..CH {
            // SAFETY: `u` holds CH·W f64; lanes c·W .. c·W + 16 are read as two vectors of 8.
            let (u0, u1) = unsafe {
                (
                    _mm512_loadu_pd(u.as_ptr().add(c * W)),
                    _mm512_loadu_pd(u.as_ptr().add(c * W + 8)),
                )
            };
            let half = |u: __m512d| {
                let j = _mm512_roundscale_pd::<0x08>(_mm512_mul_pd(_mm512_set1_pd(4.0), u));
                let r = _mm512_fnmadd_pd(_mm512_set1_pd(0.25), j, u);
                let fl = _mm512_roundscale_pd::<0x09>(_mm512_mul_pd(_mm512_set1_pd(0.25), j));
                let q = _mm512_fnmadd_pd(_mm512_set1_pd(4.0), fl, j);
                let t = _mm512_cvtpd_ps(_mm512_mul_pd(r, _mm512_set1_pd(2.0 * super::PI)));
                let eq = |v: f64| _mm512_cmp_pd_mask::<_CMP_EQ_OQ>(q, _mm512_set1_pd(v));
                let swap = eq(1.0) | eq(3.0);
                let negc = eq(1.0) | eq(2.0);
                let negs = _mm512_cmp_pd_mask::<_CMP_GE_OQ>(q, _mm512_set1_pd(2.0));
                (t, swap, negc, negs)
            };
            let (t0, sw0, nc0, ns0) = half(u0);
            let (t1, sw1, nc1, ns1) = half(u1);
            let th = _mm512_castpd_ps(_mm512_insertf64x4::<1>(
                _mm512_castpd256_pd512(_mm256_castps_pd(t0)),
                _mm256_castps_pd(t1),
            ));
            let m16 = |m0: __mmask8, m1: __mmask8| (m0 as u16) | ((m1 as u16) << 8);
            let (swap, negc, negs) = (m16(sw0, sw1), m16(nc0, nc1), m16(ns0, ns1));
            let z = _mm512_mul_ps(th, th);
            let mut ps = _mm512_set1_ps(super::SIN[4]);
            for &k in super::SIN[..4].iter().rev() {
                ps = _mm512_fmadd_ps(ps, z, _mm512_set1_ps(k));
            }
            let sn = _mm512_fmadd_ps(_mm512_mul_ps(th, z), ps, th);
            let mut pc = _mm512_set1_ps(super::COS[5]);
            for &k in super::COS[..5].iter().rev() {
                pc = _mm512_fmadd_ps(pc, z, _mm512_set1_ps(k));
            }
            let cs = _mm512_fmadd_ps(z, pc, _mm512_set1_ps(1.0));
            let av = _mm512_mask_blend_ps(swap, cs, sn);
            let bv = _mm512_mask_blend_ps(swap, sn, cs);
            let cv = _mm512_mask_blend_ps(negc, av, neg(av));
            let sv = _mm512_mask_blend_ps(negs, bv, neg(bv));
            // Lanes at or beyond nb are padding.
            let lane0 = c * W;
            let valid: __mmask16 = if nb >= lane0 + W {
                0xffff
            } else if nb <= lane0 {
                0
            } else {
                (1u16 << (nb - lane0)) - 1
            };
            let cv = _mm512_maskz_mov_ps(valid, cv);
            let sv = _mm512_maskz_mov_ps(valid, sv);
            let one = _mm512_maskz_mov_ps(valid, _mm512_set1_ps(1.0));
            let (mut ar, mut ai) = (one, _mm512_setzero_ps());
            for p in 0..np {
                if p == 1 {
                    (ar, ai) = (cv, sv);
                } else if p > 1 {
                    let nr = _mm512_fmsub_ps(ar, cv, _mm512_mul_ps(ai, sv));
                    let ni = _mm512_fmadd_ps(ar, sv, _mm512_mul_ps(ai, cv));
                    (ar, ai) = (nr, ni);
                }
                st(&mut t.buf[t.pr + b0 + p], c, ar);
                if a == 0 {
                    st(&mut t.buf[t.pi + p], c, ai);
                    st(&mut t.buf[t.sum + p], c, _mm512_add_ps(ar, ai));
                } else if a == 1 {
                    st(&mut t.buf[t.sum + b0 + p], c, neg(_mm512_add_ps(ar, ai)));
                    st(&mut t.buf[t.diff + b0 - np + p], c, _mm512_sub_ps(ai, ar));
                } else {
                    st(&mut t.buf[t.sum + b0 + p], c, ai);
                    st(&mut t.buf[t.diff + b0 - np + p], c, neg(ai));
                }
            }
        }
    }

    #[target_feature(enable = "avx512f")]
    #[inline]
    fn st(x: &mut L32, c: usize, v: __m512) {
        // SAFETY: `x` holds CH·W f32 and c < CH: 16 of them, written unaligned.
        unsafe { _mm512_storeu_ps(x.as_mut_ptr().add(c * W), v) }
    }

    /// See [`super::block_members`]: the members of a group in batches of up to four, whose
    /// partial sums stay in registers while the block's chunks stream past.
    ///
    /// # Safety
    /// The processor must support AVX-512F.
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn block_members<const CUR: bool>(
        job: &Job,
        t: &Tables,
        acc32: &mut [Acc32],
    ) {
        let (k, np, on) = (job.k, job.np, job.on);
        for &(gi, m0, m1) in job.runs {
            let g = k.groups[gi];
            let mut m = m0;
            while m < m1 {
                let nb = (m1 - m).min(4);
                let (on, acc) = (&on[m..m + nb], &mut acc32[m..m + nb]);
                match nb {
                    1 => batch::<CUR, 1>(k, t, np, g, on, acc),
                    2 => batch::<CUR, 2>(k, t, np, g, on, acc),
                    3 => batch::<CUR, 3>(k, t, np, g, on, acc),
                    _ => batch::<CUR, 4>(k, t, np, g, on, acc),
                }
                m += nb;
            }
        }
    }

    /// M members of group `g` over one block.
    #[target_feature(enable = "avx512f")]
    #[inline]
    fn batch<const CUR: bool, const M: usize>(
        k: &PhaseKernel,
        t: &Tables,
        np: usize,
        g: Group,
        on: &[usize],
        acc: &mut [Acc32],
    ) {
        let mem: [&Member; M] = std::array::from_fn(|i| &k.members[on[i]]);
        let fac: [(&L32, &L32); M] = std::array::from_fn(|i| t.z_factors(np, mem[i]));
        let zero = _mm512_setzero_ps();
        let (mut nz, mut r, mut im, mut jr, mut ji) =
            ([zero; M], [zero; M], [zero; M], [zero; M], [zero; M]);
        for i in 0..M {
            nz[i] = _mm512_set1_ps(mem[i].nz);
            r[i] = ld1(&acc[i][0]);
            im[i] = ld1(&acc[i][1]);
            if CUR {
                jr[i] = ld1(&acc[i][2]);
                ji[i] = ld1(&acc[i][3]);
            }
        }
        let (xr, xi, xs) = t.x_factors(g.nx);
        let (yr, ya, yb) = t.factors(np, 1, g.ny.unsigned_abs() as usize, g.ny < 0);
        let vxp = &t.buf[t.vxp + g.nx];
        let ny = _mm512_set1_ps(g.ny as f32);
        for c in 0..CH {
            // T = X^{n_x} Y^{n_y} of this chunk, as super::group_product.
            let k0 = _mm512_mul_ps(ld(yr, c), ld(xs, c));
            let tr = _mm512_fmadd_ps(ld(xi, c), ld(ya, c), k0);
            let ti = _mm512_fmadd_ps(ld(xr, c), ld(yb, c), k0);
            let (wxy, vz) = if CUR {
                (
                    _mm512_fmadd_ps(ny, ld(&t.v[1], c), ld(vxp, c)),
                    ld(&t.v[2], c),
                )
            } else {
                (_mm512_setzero_ps(), _mm512_setzero_ps())
            };
            for i in 0..M {
                // As super::zmul and super::add_member.
                let (zr, zi) = fac[i];
                let (zr, zi) = (ld(zr, c), ld(zi, c));
                let er = _mm512_fnmadd_ps(ti, zi, _mm512_mul_ps(tr, zr));
                let ei = _mm512_fmadd_ps(tr, zi, _mm512_mul_ps(ti, zr));
                r[i] = _mm512_add_ps(r[i], er);
                im[i] = _mm512_add_ps(im[i], ei);
                if CUR {
                    let w = _mm512_fmadd_ps(nz[i], vz, wxy);
                    jr[i] = _mm512_fmadd_ps(w, er, jr[i]);
                    ji[i] = _mm512_fmadd_ps(w, ei, ji[i]);
                }
            }
        }
        for i in 0..M {
            st1(&mut acc[i][0], r[i]);
            st1(&mut acc[i][1], im[i]);
            if CUR {
                st1(&mut acc[i][2], jr[i]);
                st1(&mut acc[i][3], ji[i]);
            }
        }
    }
}

/// [`block_members`] in explicit 256-bit vectors (eight lanes, so a block of [`BLOCK`] is eight
/// of them and each of the [`W`] = 16 accumulator lanes is two halves), lane for lane the same
/// IEEE-754 operations in the same order, so the results are bit-identical. Written with
/// intrinsics for the same reason as [`avx512`]: the portable loops write each member's phase
/// factors to memory and read them back, while here up to [`avx2::BATCH`] members of a group
/// keep their partial sums in registers while the group product streams past.
#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::{Acc32, BLOCK, CH, Job, L32, Tables, W};
    use std::arch::x86_64::*;

    /// Lanes per 256-bit vector of f32.
    const H: usize = 8;
    /// Members of one group summed together (their 4·2·`BATCH` partial sums stay in registers).
    pub(super) const BATCH: usize = 2;

    const _: () = assert!(BLOCK == CH * W && W == 2 * H);

    #[target_feature(enable = "avx2,fma")]
    #[inline]
    fn ld(x: &L32, i: usize) -> __m256 {
        // SAFETY: `x` holds BLOCK f32 and i + 8 ≤ BLOCK (i = 16 c + 8 h, c < CH, h < 2).
        unsafe { _mm256_loadu_ps(x.as_ptr().add(i)) }
    }

    #[target_feature(enable = "avx2,fma")]
    #[inline]
    fn ld_half(x: &[f32; W], h: usize) -> __m256 {
        // SAFETY: `x` holds W = 16 f32 and h < 2.
        unsafe { _mm256_loadu_ps(x.as_ptr().add(h * H)) }
    }

    #[target_feature(enable = "avx2,fma")]
    #[inline]
    fn st_half(x: &mut [f32; W], h: usize, v: __m256) {
        // SAFETY: `x` holds W = 16 f32 and h < 2.
        unsafe { _mm256_storeu_ps(x.as_mut_ptr().add(h * H), v) }
    }

    /// One batch of the member loop: up to [`BATCH`] members of one group, with every table
    /// they read resolved to an offset (in f32) into [`Tables::buf`] once per call of the
    /// kernel, not once per block (the lookups, bounds checks and sign branches of the members
    /// and their group cost as much as the arithmetic when done per block).
    #[derive(Debug, Clone, Copy)]
    pub(super) struct Plan {
        /// Members in the batch (1 … [`BATCH`]).
        len: usize,
        /// Index of the batch's first member in the active members (and their partial sums).
        first: usize,
        /// Re X^{n_x}, Im X^{n_x}, Re + Im X^{n_x}, then Re Y^{|n_y|} and the two factors of
        /// [`super::gauss`] for Y^{n_y}, then n_x·v_x.
        g: [usize; 7],
        /// n_x and n_y.
        nx: f32,
        ny: f32,
        /// The first member's transverse weight `tb` ([`super::transverse_basis`]).
        tb: f32,
        /// Per member: Re Z^{|n_z|} and ±Im Z^{|n_z|} ([`super::zmul`]).
        z: [[usize; 2]; BATCH],
        /// Per member: n_z.
        nz: [f32; BATCH],
        /// A mirror pair n_z = −m, +m (m > 0), in this order: one load each of Re Z^m and
        /// Im Z^m and one product with Re Z^m for both ([`batch`]).
        mirror: bool,
        /// Where the group product comes from ([`batch`]): [`FORM`] (a group of one batch),
        /// [`FORM_KEEP`] (the first batch of a larger group: formed and kept for the block) or
        /// [`KEPT`] (its later batches).
        t_src: u8,
    }

    /// [`Plan::t_src`]: form T = X^{n_x} Y^{n_y} (and n_x v_x + n_y v_y) from the tables.
    const FORM: u8 = 0;
    /// Form it and keep it for the group's later batches in the block.
    const FORM_KEEP: u8 = 1;
    /// Load the kept one (three loads instead of nine; the same values, so the same bits).
    const KEPT: u8 = 2;

    /// The batches of [`block_members`] for `job` on tables laid out as `t`: the runs of
    /// members that share a group, split into batches of up to [`BATCH`] in order.
    pub(super) fn plan(job: &Job, t: &Tables) -> Vec<Plan> {
        plan_batches(job, t, BATCH)
    }

    /// The batches of [`block_members_transverse`]: one member each.
    pub(super) fn plan_single(job: &Job, t: &Tables) -> Vec<Plan> {
        plan_batches(job, t, 1)
    }

    /// Batches of up to `size` ≤ [`BATCH`] members of one group, in the order of the runs.
    fn plan_batches(job: &Job, t: &Tables, size: usize) -> Vec<Plan> {
        let (k, np, on) = (job.k, job.np, job.on);
        let mut plans = Vec::with_capacity(on.len());
        for &(gi, m0, m1) in job.runs {
            let g = k.groups[gi];
            let y = t.factor_index(np, 1, g.ny.unsigned_abs() as usize, g.ny < 0);
            let x = [t.pr + g.nx, t.pi + g.nx, t.sum + g.nx];
            let gx = [x[0], x[1], x[2], y[0], y[1], y[2], t.vxp + g.nx].map(|i| i * BLOCK);
            let mut m = m0;
            while m < m1 {
                let len = (m1 - m).min(size);
                let mut p = Plan {
                    len,
                    first: m,
                    g: gx,
                    nx: g.nx as f32,
                    ny: g.ny as f32,
                    tb: k.members[on[m]].tb,
                    z: [[0; 2]; BATCH],
                    nz: [0.0; BATCH],
                    mirror: false,
                    // (Single-member plans feed the transverse loop, which always forms T.)
                    t_src: if size == 1 || m1 - m0 <= size {
                        FORM
                    } else if m == m0 {
                        FORM_KEEP
                    } else {
                        KEPT
                    },
                };
                for i in 0..len {
                    let mem = &k.members[on[m + i]];
                    let z = t.z_index(np, mem.nz_abs, mem.nz < 0.0);
                    p.z[i] = z.map(|i| i * BLOCK);
                    p.nz[i] = mem.nz;
                }
                p.mirror =
                    len == 2 && p.z[0][0] == p.z[1][0] && p.nz[0] < 0.0 && p.nz[1] == -p.nz[0];
                // Every load of `batch` reads BLOCK f32 from an offset: all inside the buffer.
                let end = t.buf.len() * BLOCK;
                let fits = |&o: &usize| o + BLOCK <= end;
                assert!(p.g.iter().chain(p.z.iter().flatten()).all(fits));
                plans.push(p);
                m += len;
            }
        }
        plans
    }

    /// See [`super::block_members`]: the members of each group in the batches of [`plan`].
    ///
    /// # Safety
    /// The processor must support AVX2 and FMA, and `plans` must come from [`plan`] for tables
    /// of `t`'s size and for `acc32`'s active members.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn block_members<const CUR: bool>(
        plans: &[Plan],
        t: &Tables,
        acc32: &mut [Acc32],
    ) {
        let mut kept = [super::ZERO32; 3];
        for p in plans {
            let acc = &mut acc32[p.first..p.first + p.len];
            // SAFETY: the caller's guarantees; `plan` checked every offset.
            unsafe {
                match (p.len, p.mirror) {
                    (1, _) => with_source::<CUR, 1, false>(p, t, acc, &mut kept),
                    (_, true) => with_source::<CUR, BATCH, true>(p, t, acc, &mut kept),
                    _ => with_source::<CUR, BATCH, false>(p, t, acc, &mut kept),
                }
            }
        }
    }

    /// [`batch`] for the group-product source of `p`.
    ///
    /// # Safety
    /// As [`batch`].
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    unsafe fn with_source<const CUR: bool, const M: usize, const MIRROR: bool>(
        p: &Plan,
        t: &Tables,
        acc: &mut [Acc32],
        kept: &mut [L32; 3],
    ) {
        // SAFETY: the caller's guarantees.
        unsafe {
            match p.t_src {
                FORM => batch::<CUR, M, MIRROR, FORM>(p, t, acc, kept),
                FORM_KEEP => batch::<CUR, M, MIRROR, FORM_KEEP>(p, t, acc, kept),
                _ => batch::<CUR, M, MIRROR, KEPT>(p, t, acc, kept),
            }
        }
    }

    #[target_feature(enable = "avx2,fma")]
    #[inline]
    fn st8(x: &mut L32, i: usize, v: __m256) {
        let lanes: &mut [f32; H] = (&mut x[i..i + H]).try_into().expect("8 lanes");
        // SAFETY: `lanes` holds 8 f32.
        unsafe { _mm256_storeu_ps(lanes.as_mut_ptr(), v) }
    }

    /// [`block_members`] with velocities and [`super::block_transverse`] in one pass: each
    /// member's phase factor is formed once and feeds ρ, j and both transverse currents (the
    /// portable path forms it twice). One member at a time (its 16 partial sums per half fill
    /// the registers), from the batches of one member each of [`plan_single`]; the same
    /// operations in the same order as the two portable loops.
    ///
    /// # Safety
    /// The processor must support AVX2 and FMA, and `plans` must come from [`plan_single`] for
    /// tables of `t`'s size and for the active members of `acc32` and `acc32_t`.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn block_members_transverse(
        plans: &[Plan],
        t: &Tables,
        acc32: &mut [Acc32],
        acc32_t: &mut [Acc32],
    ) {
        let zero = _mm256_setzero_ps();
        let sign = _mm256_set1_ps(-0.0);
        for p in plans {
            let (a, at) = (&mut acc32[p.first], &mut acc32_t[p.first]);
            let [xr, xi, xs, yr, ya, yb, vxp] = p.g;
            let [zr, zi] = p.z[0];
            let ny = _mm256_set1_ps(p.ny);
            let along_z = p.nx == 0.0 && p.ny == 0.0;
            let (nxv, nyv) = (_mm256_set1_ps(p.nx), ny);
            let sv = _mm256_set1_ps(p.nx * p.nx + p.ny * p.ny);
            let (nz, tb) = (_mm256_set1_ps(p.nz[0]), _mm256_set1_ps(p.tb));
            for h in 0..2 {
                let [mut r, mut im, mut jr, mut ji] = std::array::from_fn(|q| ld_half(&a[q], h));
                let [mut ar, mut ai, mut br, mut bi] = std::array::from_fn(|q| ld_half(&at[q], h));
                for c in 0..CH {
                    let o = c * W + h * H;
                    // SAFETY (all `ldt`): o + 8 ≤ BLOCK, and `plan_single` checked offset + BLOCK.
                    // As super::group_product.
                    let (tr, ti, vxp) = unsafe {
                        let (tr, ti) = group(t, [xr, xi, xs, yr, ya, yb], o);
                        (tr, ti, ldt(t, vxp + o))
                    };
                    let (vx, vy, vz) = (ld(&t.v[0], o), ld(&t.v[1], o), ld(&t.v[2], o));
                    let wxy = _mm256_fmadd_ps(ny, vy, vxp);
                    // e₁·v, u and s·v_z as super::block_transverse.
                    let (w1, u, svz) = if along_z {
                        (vx, vy, zero)
                    } else {
                        let p = _mm256_xor_ps(_mm256_mul_ps(nyv, vx), sign);
                        (_mm256_fmadd_ps(nxv, vy, p), wxy, _mm256_mul_ps(sv, vz))
                    };
                    // As super::zmul, super::add_member and super::block_transverse.
                    // SAFETY: as above.
                    let (er, ei) = unsafe { zmul(tr, ti, ldt(t, zr + o), ldt(t, zi + o)) };
                    r = _mm256_add_ps(r, er);
                    im = _mm256_add_ps(im, ei);
                    let w = _mm256_fmadd_ps(nz, vz, wxy);
                    jr = _mm256_fmadd_ps(w, er, jr);
                    ji = _mm256_fmadd_ps(w, ei, ji);
                    let w2 = _mm256_fmadd_ps(tb, u, svz);
                    ar = _mm256_fmadd_ps(w1, er, ar);
                    ai = _mm256_fmadd_ps(w1, ei, ai);
                    br = _mm256_fmadd_ps(w2, er, br);
                    bi = _mm256_fmadd_ps(w2, ei, bi);
                }
                for (q, v) in [r, im, jr, ji].into_iter().enumerate() {
                    st_half(&mut a[q], h, v);
                }
                for (q, v) in [ar, ai, br, bi].into_iter().enumerate() {
                    st_half(&mut at[q], h, v);
                }
            }
        }
    }

    /// [`super::axis_powers`] in 256-bit vectors, lane for lane the same IEEE-754 operations
    /// (the sine and cosine of [`super::sincos_turns`], then the powers by the recurrence of
    /// [`super::cmul`]), so the tables are bit-identical; eight lanes at a time, with their
    /// powers in registers (the portable loops copy every power through memory).
    ///
    /// # Safety
    /// The processor must support AVX2 and FMA.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn axis_powers(
        t: &mut Tables,
        np: usize,
        a: usize,
        u: &[f64; BLOCK],
        nb: usize,
    ) {
        let b0 = a * np;
        let sign = _mm256_set1_ps(-0.0);
        let neg = |x: __m256| _mm256_xor_ps(x, sign);
        let eq = |q: __m256, v: f32| _mm256_cmp_ps::<_CMP_EQ_OQ>(q, _mm256_set1_ps(v));
        // X, and X^0 = 1, per chunk of 8 lanes.
        let mut cs8 = [_mm256_setzero_ps(); BLOCK / H];
        let (mut sn8, mut one8) = (cs8, cs8);
        for k in 0..BLOCK / H {
            // Turns u = x/L → angle t = 2π r, r = u − j/4 with j = round(4u), quadrant q = j mod 4.
            let half = |i: usize| {
                // SAFETY: `u` holds BLOCK f64 and i + 4 ≤ BLOCK.
                let u = unsafe { _mm256_loadu_pd(u.as_ptr().add(i)) };
                let j = _mm256_round_pd::<0x08>(_mm256_mul_pd(_mm256_set1_pd(4.0), u));
                let r = _mm256_fnmadd_pd(_mm256_set1_pd(0.25), j, u);
                let fl = _mm256_round_pd::<0x09>(_mm256_mul_pd(_mm256_set1_pd(0.25), j));
                let q = _mm256_fnmadd_pd(_mm256_set1_pd(4.0), fl, j);
                let t = _mm256_cvtpd_ps(_mm256_mul_pd(r, _mm256_set1_pd(2.0 * super::PI)));
                (t, _mm256_cvtpd_ps(q))
            };
            let ((t0, q0), (t1, q1)) = (half(k * H), half(k * H + 4));
            let th = _mm256_set_m128(t1, t0);
            let q = _mm256_set_m128(q1, q0);
            let z = _mm256_mul_ps(th, th);
            let mut ps = _mm256_set1_ps(super::SIN[4]);
            for &c in super::SIN[..4].iter().rev() {
                ps = _mm256_fmadd_ps(ps, z, _mm256_set1_ps(c));
            }
            let sn = _mm256_fmadd_ps(_mm256_mul_ps(th, z), ps, th);
            let mut pc = _mm256_set1_ps(super::COS[5]);
            for &c in super::COS[..5].iter().rev() {
                pc = _mm256_fmadd_ps(pc, z, _mm256_set1_ps(c));
            }
            let cs = _mm256_fmadd_ps(z, pc, _mm256_set1_ps(1.0));
            let swap = _mm256_or_ps(eq(q, 1.0), eq(q, 3.0));
            let negc = _mm256_or_ps(eq(q, 1.0), eq(q, 2.0));
            let negs = _mm256_cmp_ps::<_CMP_GE_OQ>(q, _mm256_set1_ps(2.0));
            let av = _mm256_blendv_ps(cs, sn, swap);
            let bv = _mm256_blendv_ps(sn, cs, swap);
            let cv = _mm256_blendv_ps(av, neg(av), negc);
            let sv = _mm256_blendv_ps(bv, neg(bv), negs);
            // Lanes at or beyond nb are padding: X = 0 and X^0 = 0.
            let lane: [f32; H] = std::array::from_fn(|l| (k * H + l) as f32);
            // SAFETY: `lane` holds H = 8 f32.
            let lane = unsafe { _mm256_loadu_ps(lane.as_ptr()) };
            let valid = _mm256_cmp_ps::<_CMP_LT_OQ>(lane, _mm256_set1_ps(nb as f32));
            cs8[k] = _mm256_and_ps(valid, cv);
            sn8[k] = _mm256_and_ps(valid, sv);
            one8[k] = _mm256_and_ps(valid, _mm256_set1_ps(1.0));
        }
        // The recurrence is a chain of dependent products per chunk: four chunks side by side,
        // each power stored with its sum and difference tables as it is made.
        let (tp, ts, td) = if a == 0 {
            (t.pi, t.sum, 0)
        } else {
            (0, t.sum + b0, t.diff + b0 - np)
        };
        let at = [t.pr + b0, tp, ts, td];
        let buf = t.buf.as_mut_slice();
        const G: usize = 4;
        for k in (0..BLOCK / H).step_by(G) {
            let zero = _mm256_setzero_ps();
            for g in 0..G {
                store_power(buf, at, a, 0, (k + g) * H, one8[k + g], zero);
            }
            if np < 2 {
                continue;
            }
            let (mut r, mut i): ([__m256; G], [__m256; G]) = (
                std::array::from_fn(|g| cs8[k + g]),
                std::array::from_fn(|g| sn8[k + g]),
            );
            for g in 0..G {
                store_power(buf, at, a, 1, (k + g) * H, r[g], i[g]);
            }
            for p in 2..np {
                for g in 0..G {
                    let (c, s) = (cs8[k + g], sn8[k + g]);
                    let nr = _mm256_fmsub_ps(r[g], c, _mm256_mul_ps(i[g], s));
                    let ni = _mm256_fmadd_ps(r[g], s, _mm256_mul_ps(i[g], c));
                    (r[g], i[g]) = (nr, ni);
                }
                for g in 0..G {
                    store_power(buf, at, a, p, (k + g) * H, r[g], i[g]);
                }
            }
        }
    }

    /// Stores the power p of lanes o … o + 7 (Re `ar`, Im `ai`) of axis `a` whose tables start
    /// at `at` = [Re, Im, sum, difference] in `buf`: Re, Im and Re + Im for X, Re, −(Re + Im)
    /// and Im − Re for Y, Re, Im and −Im for Z ([`Tables`]).
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    #[allow(clippy::too_many_arguments)]
    fn store_power(
        buf: &mut [L32],
        at: [usize; 4],
        a: usize,
        p: usize,
        o: usize,
        ar: __m256,
        ai: __m256,
    ) {
        let mut st = |i: usize, v: __m256| {
            let lanes: &mut [f32; BLOCK] = &mut buf[i];
            let lanes: &mut [f32; H] = (&mut lanes[o..o + H]).try_into().expect("8 lanes");
            // SAFETY: `lanes` holds 8 f32.
            unsafe { _mm256_storeu_ps(lanes.as_mut_ptr(), v) }
        };
        st(at[0] + p, ar);
        let sign = _mm256_set1_ps(-0.0);
        if a == 0 {
            st(at[1] + p, ai);
            st(at[2] + p, _mm256_add_ps(ar, ai));
        } else if a == 1 {
            st(at[2] + p, _mm256_xor_ps(_mm256_add_ps(ar, ai), sign));
            st(at[3] + p, _mm256_sub_ps(ai, ar));
        } else {
            st(at[2] + p, ai);
            st(at[3] + p, _mm256_xor_ps(ai, sign));
        }
    }

    /// The 8 f32 at offset `o` of the tables.
    ///
    /// # Safety
    /// `o + 8` ≤ the length of `t.buf` in f32 (checked by [`plan`] for the offsets it makes).
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    unsafe fn ldt(t: &Tables, o: usize) -> __m256 {
        // SAFETY: the caller's guarantee.
        unsafe { _mm256_loadu_ps((t.buf.as_ptr() as *const f32).add(o)) }
    }

    /// T = X^{n_x} Y^{n_y} of lanes o … o + 7 from the group's tables `g` (Re, Im, Re + Im of
    /// X^{n_x}, Re Y^{|n_y|} and the two factors of [`super::gauss`]), as super::group_product.
    ///
    /// # Safety
    /// Every offset of `g` plus o + 8 lies within `t.buf` (as [`ldt`]).
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    unsafe fn group(t: &Tables, g: [usize; 6], o: usize) -> (__m256, __m256) {
        let [xr, xi, xs, yr, ya, yb] = g;
        // SAFETY: the caller's guarantee.
        unsafe {
            let k0 = _mm256_mul_ps(ldt(t, yr + o), ldt(t, xs + o));
            let tr = _mm256_fmadd_ps(ldt(t, xi + o), ldt(t, ya + o), k0);
            let ti = _mm256_fmadd_ps(ldt(t, xr + o), ldt(t, yb + o), k0);
            (tr, ti)
        }
    }

    /// T·Z from Re Z and ±Im Z, as [`super::zmul`].
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    fn zmul(tr: __m256, ti: __m256, zr: __m256, zi: __m256) -> (__m256, __m256) {
        let er = _mm256_fnmadd_ps(ti, zi, _mm256_mul_ps(tr, zr));
        let ei = _mm256_fmadd_ps(tr, zi, _mm256_mul_ps(ti, zr));
        (er, ei)
    }

    /// The M members of batch `p` over one block: for each half h of the accumulator lanes,
    /// the block's chunks 16 c + 8 h, c = 0 … CH − 1, in order (as the portable loop adds them).
    /// With `MIRROR` (a mirror pair, M = 2) Re Z^m and Im Z^m are loaded and the products of T
    /// with Re Z^m formed once for both members (the same values, so the same bits). `SRC`
    /// ([`Plan::t_src`]) says whether T and n_x v_x + n_y v_y are formed, formed and kept in
    /// `kept`, or read from `kept`.
    ///
    /// # Safety
    /// The processor must support AVX2 and FMA; `p` from [`plan`] for tables of `t`'s size,
    /// and with `SRC` = [`KEPT`] `kept` holds its group's products of this block.
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    unsafe fn batch<const CUR: bool, const M: usize, const MIRROR: bool, const SRC: u8>(
        p: &Plan,
        t: &Tables,
        acc: &mut [Acc32],
        kept: &mut [L32; 3],
    ) {
        let nz: [__m256; M] = std::array::from_fn(|i| _mm256_set1_ps(p.nz[i]));
        let ny = _mm256_set1_ps(p.ny);
        let [xr, xi, xs, yr, ya, yb, vxp] = p.g;
        let zero = _mm256_setzero_ps();
        for h in 0..2 {
            let (mut r, mut im, mut jr, mut ji) = ([zero; M], [zero; M], [zero; M], [zero; M]);
            for i in 0..M {
                r[i] = ld_half(&acc[i][0], h);
                im[i] = ld_half(&acc[i][1], h);
                if CUR {
                    jr[i] = ld_half(&acc[i][2], h);
                    ji[i] = ld_half(&acc[i][3], h);
                }
            }
            for c in 0..CH {
                let o = c * W + h * H;
                // SAFETY (all `ldt`): o + 8 ≤ BLOCK, and `plan` checked offset + BLOCK.
                // T = X^{n_x} Y^{n_y} of this chunk, as super::group_product, and the partial
                // projection n_x v_x + n_y v_y (with CUR).
                let (tr, ti, wxy) = if SRC == KEPT {
                    (ld(&kept[0], o), ld(&kept[1], o), ld(&kept[2], o))
                } else {
                    let (tr, ti) = unsafe { group(t, [xr, xi, xs, yr, ya, yb], o) };
                    let wxy = if CUR {
                        // SAFETY: as above.
                        let vx = unsafe { ldt(t, vxp + o) };
                        _mm256_fmadd_ps(ny, ld(&t.v[1], o), vx)
                    } else {
                        zero
                    };
                    if SRC == FORM_KEEP {
                        st8(&mut kept[0], o, tr);
                        st8(&mut kept[1], o, ti);
                        st8(&mut kept[2], o, wxy);
                    }
                    (tr, ti, wxy)
                };
                let vz = if CUR { ld(&t.v[2], o) } else { zero };
                // A mirror pair (n_z = −m, +m) shares Re Z^m, Im Z^m and the products with Re Z^m:
                // T·Z^{∓m} = (tr zr ± ti zi, ti zr ∓ tr zi) with one rounding each, as zmul with
                // the ∓Im table.
                // SAFETY: as above.
                let shared = MIRROR.then(|| unsafe {
                    let zr = ldt(t, p.z[0][0] + o);
                    let zi = ldt(t, p.z[1][1] + o);
                    (_mm256_mul_ps(tr, zr), _mm256_mul_ps(ti, zr), zi)
                });
                for i in 0..M {
                    // As super::zmul and super::add_member.
                    let [zr, zi] = p.z[i];
                    // SAFETY: as above.
                    let (er, ei) = match shared {
                        Some((pr, qr, zi)) if i == 0 => {
                            (_mm256_fmadd_ps(ti, zi, pr), _mm256_fnmadd_ps(tr, zi, qr))
                        }
                        Some((pr, qr, zi)) => {
                            (_mm256_fnmadd_ps(ti, zi, pr), _mm256_fmadd_ps(tr, zi, qr))
                        }
                        None => unsafe { zmul(tr, ti, ldt(t, zr + o), ldt(t, zi + o)) },
                    };
                    r[i] = _mm256_add_ps(r[i], er);
                    im[i] = _mm256_add_ps(im[i], ei);
                    if CUR {
                        let w = _mm256_fmadd_ps(nz[i], vz, wxy);
                        jr[i] = _mm256_fmadd_ps(w, er, jr[i]);
                        ji[i] = _mm256_fmadd_ps(w, ei, ji[i]);
                    }
                }
            }
            for i in 0..M {
                st_half(&mut acc[i][0], h, r[i]);
                st_half(&mut acc[i][1], h, im[i]);
                if CUR {
                    st_half(&mut acc[i][2], h, jr[i]);
                    st_half(&mut acc[i][3], h, ji[i]);
                }
            }
        }
    }
}

/// T = X^{n_x} Y^{n_y} of group `g` as (Re, Im), and with `CUR` the partial projection
/// n_x v_x + n_y v_y.
#[inline(always)]
fn group_product<const CUR: bool>(t: &Tables, np: usize, g: Group) -> (L32, L32, L32) {
    let (xr, xi, xs) = t.x_factors(g.nx);
    let (yr, fa, fb) = t.factors(np, 1, g.ny.unsigned_abs() as usize, g.ny < 0);
    let (tr, ti) = gauss(xr, xi, xs, yr, fa, fb);
    let mut w = ZERO32;
    if CUR {
        let ny = g.ny as f32;
        let vxp = &t.buf[t.vxp + g.nx];
        for l in 0..BLOCK {
            w[l] = ny.mul_add(t.v[1][l], vxp[l]);
        }
    }
    (tr, ti, w)
}

/// (a_r + i a_i)(b_r + i b_i), lane-wise.
#[inline(always)]
fn cmul(ar: &L32, ai: &L32, br: &L32, bi: &L32) -> (L32, L32) {
    let (mut cr, mut ci) = (ZERO32, ZERO32);
    for l in 0..BLOCK {
        cr[l] = ar[l].mul_add(br[l], -(ai[l] * bi[l]));
        ci[l] = ar[l].mul_add(bi[l], ai[l] * br[l]);
    }
    (cr, ci)
}

/// T·Y by three multiplications (the group products): with k₁ = Re Y (Re T + Im T),
/// Re = k₁ − Im T (Re Y + Im Y) and Im = k₁ + Re T (Im Y − Re Y), i.e. `fa` = −(Re Y + Im Y),
/// `fb` = Im Y − Re Y; T·conj(Y) swaps them (`fa` = Im Y − Re Y, `fb` = −(Re Y + Im Y))
/// ([`Tables::factors`]).
#[inline(always)]
fn gauss(tr: &L32, ti: &L32, ts: &L32, zr: &L32, fa: &L32, fb: &L32) -> (L32, L32) {
    let (mut er, mut ei) = (ZERO32, ZERO32);
    for l in 0..BLOCK {
        let k1 = zr[l] * ts[l];
        er[l] = ti[l].mul_add(fa[l], k1);
        ei[l] = tr[l].mul_add(fb[l], k1);
    }
    (er, ei)
}

/// T·Z of a member, from `zr` = Re Z and `zi` = Im Z (or −Im Z for T·conj(Z), [`Tables::z_index`]):
/// Re = Re T Re Z − Im T zi, Im = Im T Re Z + Re T zi, each one product and one fused
/// multiply–add. The products with Re Z are the same for the mirror pair n_z = ±m.
#[inline(always)]
fn zmul(tr: &L32, ti: &L32, zr: &L32, zi: &L32) -> (L32, L32) {
    let (mut er, mut ei) = (ZERO32, ZERO32);
    for l in 0..BLOCK {
        er[l] = (-ti[l]).mul_add(zi[l], tr[l] * zr[l]);
        ei[l] = tr[l].mul_add(zi[l], ti[l] * zr[l]);
    }
    (er, ei)
}

/// Adds one block's phase factors e = `er` + i `ei` of a vector to its partial sums, and with
/// `CUR` the products (n·v) e, where n·v = `nz` v_z + `wxy`.
#[inline(always)]
fn add_member<const CUR: bool>(acc: &mut Acc32, er: &L32, ei: &L32, wxy: &L32, nz: f32, vz: &L32) {
    // The block's CH chunks are added one after the other.
    for l in 0..W {
        let (mut r, mut i) = (acc[0][l], acc[1][l]);
        for c in 0..CH {
            r += er[l + c * W];
            i += ei[l + c * W];
        }
        acc[0][l] = r;
        acc[1][l] = i;
    }
    if CUR {
        for l in 0..W {
            let (mut jr, mut ji) = (acc[2][l], acc[3][l]);
            for c in 0..CH {
                let i = l + c * W;
                let w = nz.mul_add(vz[i], wxy[i]);
                jr = w.mul_add(er[i], jr);
                ji = w.mul_add(ei[i], ji);
            }
            acc[2][l] = jr;
            acc[3][l] = ji;
        }
    }
}

/// Σ of the lanes in a fixed tree.
#[inline(always)]
fn lane_sum(e: &[f64; W]) -> f64 {
    let mut h = *e;
    let mut w = W;
    while w > 1 {
        w /= 2;
        for l in 0..w {
            h[l] = h[2 * l] + h[2 * l + 1];
        }
    }
    h[0]
}

/// Taylor coefficients (−1)^k/(2k+1)! of sin θ/θ in θ², k = 1…5 (truncation < 10⁻¹⁰ for
/// |θ| ≤ π/4, far below single precision).
const SIN: [f32; 5] = [
    -1.0 / 6.0,
    1.0 / 120.0,
    -1.0 / 5040.0,
    1.0 / 362880.0,
    -1.0 / 39916800.0,
];
/// Taylor coefficients (−1)^k/(2k)! of cos θ in θ², k = 1…6.
const COS: [f32; 6] = [
    -1.0 / 2.0,
    1.0 / 24.0,
    -1.0 / 720.0,
    1.0 / 40320.0,
    -1.0 / 3628800.0,
    1.0 / 479001600.0,
];

/// (cos 2πu, sin 2πu) lane-wise for u in turns, in single precision: u is reduced in double
/// precision to r = u − j/4 ∈ [−1/8, 1/8] (j = round(4u), so any |u| keeps its accuracy),
/// θ = 2πr is evaluated by its Taylor polynomials and rotated by j quarter turns. Branch-free,
/// so it vectorises; error ≈ 1 single-precision ulp (≈ 6·10⁻⁸).
#[inline(always)]
pub fn sincos_turns(u: &[f64; BLOCK]) -> (L32, L32) {
    let (mut c, mut s) = (ZERO32, ZERO32);
    for l in 0..BLOCK {
        let j = (4.0 * u[l]).round_ties_even();
        let r = (-0.25f64).mul_add(j, u[l]);
        // Quadrant q = j mod 4, exactly.
        let q = (-4.0f64).mul_add((0.25 * j).floor(), j);
        let t = (r * (2.0 * PI)) as f32;
        let z = t * t;
        let mut ps = SIN[4];
        for &a in SIN[..4].iter().rev() {
            ps = ps.mul_add(z, a);
        }
        let sn = (t * z).mul_add(ps, t);
        let mut pc = COS[5];
        for &a in COS[..5].iter().rev() {
            pc = pc.mul_add(z, a);
        }
        let cs = z.mul_add(pc, 1.0);
        let swap = q == 1.0 || q == 3.0;
        let (a, b) = if swap { (sn, cs) } else { (cs, sn) };
        c[l] = if q == 1.0 || q == 2.0 { -a } else { a };
        s[l] = if q >= 2.0 { -b } else { b };
    }
    (c, s)
}

/// Reference: the transverse currents j_{T1}, j_{T2} ([`transverse_basis`], normalised) by one
/// `sin_cos` per particle per vector, in double precision (for tests), as `trans[2v + k − 1]`.
pub fn direct_transverse(
    n: &[[i32; 3]],
    pos: &[[f64; 3]],
    vel: &[[f64; 3]],
    box_l: f64,
) -> Vec<C64> {
    let k = 2.0 * PI / box_l;
    let mut out = vec![[0.0; 2]; 2 * n.len()];
    for (v, nv) in n.iter().enumerate() {
        let [a, b, c] = nv.map(|x| x as f64);
        let (e1, e2) = if a == 0.0 && b == 0.0 {
            ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
        } else {
            let (s, norm) = ((a * a + b * b).sqrt(), (a * a + b * b + c * c).sqrt());
            (
                [-b / s, a / s, 0.0],
                [-a * c / (s * norm), -b * c / (s * norm), s / norm],
            )
        };
        for (r, u) in pos.iter().zip(vel) {
            let (sn, cs) = (k * (a * r[0] + b * r[1] + c * r[2])).sin_cos();
            for (kk, e) in [e1, e2].iter().enumerate() {
                let w = e[0] * u[0] + e[1] * u[1] + e[2] * u[2];
                out[2 * v + kk][0] += w * cs;
                out[2 * v + kk][1] += w * sn;
            }
        }
    }
    out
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

    /// Largest deviation of [`sincos_turns`] from the library's sin_cos(2πu) over `blocks`
    /// blocks of arguments u(k), k = 0, 1, ….
    fn sincos_worst(blocks: usize, u_of: impl Fn(usize) -> f64) -> f64 {
        let mut worst: f64 = 0.0;
        for i in 0..blocks {
            let u: [f64; BLOCK] = std::array::from_fn(|l| u_of(i * BLOCK + l));
            let (c, s) = sincos_turns(&u);
            for l in 0..BLOCK {
                let (s0, c0) = (2.0 * PI * u[l]).sin_cos();
                worst = worst
                    .max((c[l] as f64 - c0).abs())
                    .max((s[l] as f64 - s0).abs());
            }
        }
        worst
    }

    /// Single precision: the rounding of θ and of the result, ≈ 2 ulp of 2⁻²⁴, over twelve
    /// turns either side of 0 (the reduction is in double precision) and finely over one turn.
    #[test]
    fn polynomial_sincos_matches_the_library() {
        let wide = sincos_worst(200_000, |k| k as f64 * 7.3e-6 - 12.0);
        assert!(wide < 1.2e-7, "worst {wide:e}");
        let n = (BLOCK * 100_000) as f64;
        let fine = sincos_worst(100_000, |k| k as f64 / n - 0.5);
        assert!(fine < 1.2e-7, "worst {fine:e}");
    }

    fn state(n_p: usize, l: f64) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
        let pos = (0..n_p)
            .map(|i| {
                let f = i as f64;
                [
                    (f * 1.6).rem_euclid(l),
                    (f * 2.7).rem_euclid(l),
                    (f * 0.577).rem_euclid(l),
                ]
            })
            .collect();
        let vel = (0..n_p)
            .map(|i| {
                let f = i as f64;
                [(f * 0.3).sin(), (f * 0.7).cos(), (f * 1.1).sin()]
            })
            .collect();
        (pos, vel)
    }

    #[test]
    fn recurrence_matches_direct_sin_cos() {
        let l = 7.3;
        let (pos, vel) = state(37, l); // not a multiple of the block
        let set_a = vec![
            [1, 0, 0],
            [0, 1, -1],
            [2, -3, 1],
            [2, -3, 4],
            [0, 0, 5],
            [3, 2, -2],
        ];
        let set_b = vec![[7, 2, -6], [1, 1, 1], [0, -4, 0]];
        let kern = PhaseKernel::new(&[set_a.clone(), set_b.clone()]);
        let mut rho = vec![[0.0; 2]; kern.n_vectors()];
        let mut cur = vec![[0.0; 2]; kern.n_vectors()];
        kern.accumulate(&pos, Some(&vel), l, &[true, true], &mut rho, &mut cur);
        let all: Vec<[i32; 3]> = set_a.iter().chain(&set_b).copied().collect();
        let (r0, c0) = direct_sums(&all, &pos, &vel, l);
        for (v, n) in all.iter().enumerate() {
            // Worst case of single precision: each of the ≤ Σ|n_a| + 4 roundings of a phase
            // factor costs ≤ 2⁻²⁴ relative, summed over the particles without cancellation
            // (|v_a| ≤ 1 here, so |q̂·v| ≤ √3).
            let roundings = (n.iter().map(|c| c.unsigned_abs()).sum::<u32>() + 4) as f64;
            let tol = pos.len() as f64 * roundings * 2f64.powi(-24);
            for c in 0..2 {
                assert!((rho[v][c] - r0[v][c]).abs() < tol, "rho {v} {c}");
                assert!(
                    (cur[v][c] - c0[v][c]).abs() < 3f64.sqrt() * tol,
                    "cur {v} {c}"
                );
            }
        }
        // Inactive sets are left alone; density-only mode gives the same ρ.
        let mut rho2 = vec![[0.0; 2]; kern.n_vectors()];
        kern.accumulate(&pos, None, l, &[false, true], &mut rho2, &mut []);
        assert!(rho2[..6].iter().all(|z| *z == [0.0, 0.0]));
        assert_eq!(&rho2[6..], &rho[6..]);
    }

    /// The single-precision sums against the double-precision reference on the shells of the
    /// paper-collective campaign (q = 0.2…3, 48 vectors each) for N = 4000 particles at
    /// η = 0.1 (n_max = 14). Tolerance: each phase factor is accurate to (Σ|n_a| + 4)·2⁻²⁴ ≤
    /// 1.2·10⁻⁶ relative; the errors of N terms add like a random walk, so |Δρ_q| ≈ 1.2·10⁻⁶·√N,
    /// and the test allows 10⁻⁵·√N (8σ). That bounds the relative error of F(q,t) by
    /// 2·10⁻⁵/√S(q), far below its statistical error in any run (≳ 10⁻²).
    #[test]
    fn phase_sums_match_double_precision_on_paper_shells() {
        let n = 4000;
        let l = (n as f64 * PI / 0.6).cbrt();
        let q = [0.2, 0.3, 0.5, 0.7, 1.0, 1.5, 2.0, 2.5, 3.0];
        let grid = crate::observe::QGrid::new(l, &q, &crate::observe::ShellOptions::bins(None, 48))
            .unwrap();
        let sets: Vec<Vec<[i32; 3]>> = grid.shells.iter().map(|s| s.n.clone()).collect();
        let mut x: u64 = 0x2545F4914F6CDD1D;
        let mut u = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 11) as f64 / (1u64 << 53) as f64
        };
        let pos: Vec<[f64; 3]> = (0..n).map(|_| [u() * l, u() * l, u() * l]).collect();
        let vel: Vec<[f64; 3]> = (0..n).map(|_| [u() - 0.5, u() - 0.5, u() - 0.5]).collect();
        let k = PhaseKernel::new(&sets);
        let mut rho = vec![[0.0; 2]; k.n_vectors()];
        let mut cur = vec![[0.0; 2]; k.n_vectors()];
        k.accumulate(
            &pos,
            Some(&vel),
            l,
            &vec![true; sets.len()],
            &mut rho,
            &mut cur,
        );
        let (r0, c0) = direct_sums(&sets.concat(), &pos, &vel, l);
        let dev = |a: &[C64], b: &[C64]| {
            a.iter()
                .zip(b)
                .map(|(p, q)| (p[0] - q[0]).hypot(p[1] - q[1]))
                .fold(0.0, f64::max)
        };
        let tol = 1e-5 * (n as f64).sqrt();
        let (dr, dc) = (dev(&rho, &r0), dev(&cur, &c0));
        assert!(
            dr < tol && dc < tol,
            "|Δρ| = {dr:e}, |Δj| = {dc:e}, tolerance {tol:e}"
        );
    }

    /// The transverse currents against the double-precision reference, and the completeness of
    /// the basis: |j_l|² + |j_T1|² + |j_T2|² = |Σ_j v_j e^{iq·r_j}|² (a basis that is not
    /// orthonormal fails it by O(1)); ρ and j are unchanged by the transverse mode.
    #[test]
    fn transverse_currents_match_the_direct_sums() {
        let l = 7.3;
        let (pos, vel) = state(333, l);
        let set = vec![
            [0, 0, 1],
            [0, 0, -3],
            [1, 0, 0],
            [0, 1, -1],
            [2, -3, 1],
            [2, -3, 4],
            [3, 2, -2],
            [0, -4, 2],
        ];
        let kern = PhaseKernel::new(std::slice::from_ref(&set));
        let nv = kern.n_vectors();
        let (mut rho, mut cur, mut tr) = (
            vec![[0.0; 2]; nv],
            vec![[0.0; 2]; nv],
            vec![[0.0; 2]; 2 * nv],
        );
        kern.accumulate_transverse(&pos, &vel, l, &[true], &mut rho, &mut cur, &mut tr);
        let (mut rho1, mut cur1) = (vec![[0.0; 2]; nv], vec![[0.0; 2]; nv]);
        kern.accumulate(&pos, Some(&vel), l, &[true], &mut rho1, &mut cur1);
        assert!(rho == rho1 && cur == cur1);
        let t0 = direct_transverse(&set, &pos, &vel, l);
        let (_, c0) = direct_sums(&set, &pos, &vel, l);
        let k = 2.0 * PI / l;
        for (v, n) in set.iter().enumerate() {
            let roundings = (n.iter().map(|c| c.unsigned_abs()).sum::<u32>() + 6) as f64;
            let tol = pos.len() as f64 * roundings * 2f64.powi(-24) * 3f64.sqrt();
            for c in 0..2 {
                for kk in 0..2 {
                    let (a, b) = (tr[2 * v + kk][c], t0[2 * v + kk][c]);
                    assert!((a - b).abs() < tol, "n = {n:?} T{} {c}: {a} vs {b}", kk + 1);
                }
            }
            // |J|² from the Cartesian sums.
            let mut j2 = 0.0;
            for a in 0..3 {
                let (mut re, mut im) = (0.0, 0.0);
                for (r, u) in pos.iter().zip(&vel) {
                    let ph = k * (n[0] as f64 * r[0] + n[1] as f64 * r[1] + n[2] as f64 * r[2]);
                    re += u[a] * ph.cos();
                    im += u[a] * ph.sin();
                }
                j2 += re * re + im * im;
            }
            let abs2 = |z: C64| z[0] * z[0] + z[1] * z[1];
            let parts = abs2(c0[v]) + abs2(t0[2 * v]) + abs2(t0[2 * v + 1]);
            assert!((parts - j2).abs() < 1e-9 * j2, "n = {n:?}: {parts} vs {j2}");
        }
    }

    #[test]
    fn every_instruction_set_gives_the_same_bits() {
        let l = 11.0;
        let (pos, vel) = state(1000, l);
        // 40 vectors of distinct (n_x, n_y), and more members for 13 of these groups: groups of
        // one, two, three, four, five and more members (batches of every length on every path,
        // an odd number of single batches), with the mirror n_z → −n_z of 8 of them (mirror
        // pairs, with and without other members in their group, and one split by a member
        // before it).
        let base = |i: i32| [i % 5, (i * 7) % 9 - 4, (i * 3) % 11 - 5];
        let set: Vec<[i32; 3]> = (0..40)
            .map(base)
            .chain((0..13).map(|i| {
                let [x, y, z] = base(i);
                [x, y, z + 11]
            }))
            .chain((0..4).map(|i| {
                let [x, y, z] = base(i);
                [x, y, z - 11]
            }))
            .chain(
                [
                    (0, 22),
                    (1, 22),
                    (2, 22),
                    (0, -22),
                    (1, -22),
                    (0, 33),
                    (0, -33),
                ]
                .map(|(i, dz)| {
                    let [x, y, z] = base(i);
                    [x, y, z + dz]
                }),
            )
            .chain((0..8).map(|i| {
                let [x, y, z] = base(i);
                [x, y, -z]
            }))
            // n_z = 1 before the mirror pair ∓5 of its group: the pair splits across batches.
            .chain(std::iter::once([0, -4, 1]))
            .collect();
        let mut groups: Vec<[i32; 2]> = set.iter().map(|n| [n[0], n[1]]).collect();
        groups.sort();
        groups.dedup();
        assert_eq!((set.len(), groups.len()), (73, 40));
        let paths = SimdPath::available();
        let sums = |p: SimdPath| {
            let k = PhaseKernel::new(std::slice::from_ref(&set)).with_path(p);
            let mut rho = vec![[0.0; 2]; k.n_vectors()];
            let mut cur = vec![[0.0; 2]; k.n_vectors()];
            let mut tr = vec![[0.0; 2]; 2 * k.n_vectors()];
            k.accumulate(&pos, Some(&vel), l, &[true], &mut rho, &mut cur);
            let (mut rho2, mut cur2) =
                (vec![[0.0; 2]; k.n_vectors()], vec![[0.0; 2]; k.n_vectors()]);
            k.accumulate_transverse(&pos, &vel, l, &[true], &mut rho2, &mut cur2, &mut tr);
            assert!(
                rho2 == rho && cur2 == cur,
                "{}: transverse mode moved ρ or j",
                p.name()
            );
            let mut rho_only = vec![[0.0; 2]; k.n_vectors()];
            k.accumulate(&pos, None, l, &[true], &mut rho_only, &mut cur2);
            (rho, cur, tr, rho_only)
        };
        let first = sums(paths[0]);
        for &p in &paths[1..] {
            assert!(
                sums(p) == first,
                "{} differs from {}",
                p.name(),
                paths[0].name()
            );
        }
        eprintln!(
            "phase sums compared on {:?}",
            paths.iter().map(|p| p.name()).collect::<Vec<_>>()
        );
    }
}
