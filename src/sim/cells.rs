//! Cell list with fixed-capacity cells.
//!
//! The box of side L is cut into M³ cubic cells of side s = L/M ≥ s_min ≥ (1+δ)a
//! ([`SimParams::cell_side_value`]), so that every pair closer than the hull diameter sits in
//! neighbouring cells, with M ≥ 4 per axis ([`MIN_CELLS`]). Each cell stores its particles in
//! `cap` slots (a multiple of 8, fixed for the run), so gathering a cell of up to 8 spheres is
//! one fixed-size copy. The capacity is 8 whenever s < 2a/√3, because such a
//! cube cannot hold more than 8 centres at mutual distance ≥ a; larger cells (a larger
//! `cell_side`, or tiny boxes) get a packing bound instead.
//!
//! Two ways of gathering, chosen once from the mean occupancy and giving the same list in the
//! same order (so the same trajectories):
//! * *sparse* (fewer than [`SPARSE_OCCUPANCY`] spheres per cell): a bitmap with one bit per
//!   cell marks the occupied ones. It is 256 times smaller than the slot array and 8 times
//!   smaller than the counts (14 KB at N = 10976, η = 0.05, where 90 % of the cells are empty),
//!   so it stays in L1, and only the occupied cells' counts and slots are read;
//! * *dense*: every cell is read without a branch, an empty one from a shared block of unused
//!   slots (most cells are occupied, and the variable trip count of the sparse loop would cost
//!   more branch misses than it saves).
//!
//! Cell coordinates are packed into one `u32` (10 bits per axis), so M ≤ 1023.

use super::error::SimError;
use super::params::SimParams;

/// Slots per cell are a multiple of this (two cells of 8 slots share a cache line).
pub const CHUNK: usize = 8;

/// Slots copied per cell without a branch in a gather (one 16-byte copy).
const FIRST_COPY: usize = 4;

/// Mean number of spheres per cell below which gathers skip empty cells by the bitmap (the
/// *sparse* mode). Measured (`granfluid bench --driven-eps 1`, N = 10976, elastic, AMD EPYC
/// Zen 2, 2026-12-18, sparse against dense): +3 % at η = 0.05 (0.10 per cell), +2.5 % at
/// η = 0.1 (0.20), equal at η = 0.2 (0.41), −6 % at η = 0.3 (0.62), −9 % at η = 0.4 (0.81).
pub const SPARSE_OCCUPANCY: f64 = 0.3;

/// Fewest cells per axis. With three, a neighbour in an adjacent cell can lie up to 2s away
/// along an axis, more than L/2 = 1.5s, so its nearest image is the one through the other side
/// of the box: the pair prediction made when the cells became adjacent follows that image, and
/// when the separation later crosses L/2 (no cell crossing marks the moment) the approaching
/// image is never predicted and the spheres overlap (found by `tests/engine_property.rs`: most
/// seeds of N = 11–20 at η = 0.19 overlapped within 10⁴ events). With four or more, adjacent
/// cells are always nearer than L/2, so the nearest image is the one that can collide.
pub const MIN_CELLS: u32 = 4;

/// Pack cell coordinates into one word.
#[inline(always)]
pub fn pack(x: u32, y: u32, z: u32) -> u32 {
    x | (y << 10) | (z << 20)
}

/// Unpack cell coordinates.
#[inline(always)]
pub fn unpack(c: u32) -> (u32, u32, u32) {
    (c & 1023, (c >> 10) & 1023, c >> 20)
}

/// The cell list.
#[derive(Debug, Clone)]
pub struct CellList {
    /// Cells per axis, M ≥ [`MIN_CELLS`].
    pub m: u32,
    /// Cell side s = L/M.
    pub side: f64,
    /// Slots per cell (multiple of [`CHUNK`]).
    pub cap: usize,
    /// `cap` slots per cell ([`u32::MAX`] where unused), then one block of `cap` slots that
    /// stays unused: the dense mode gathers empty cells from it.
    slots: Vec<u32>,
    count: Vec<u8>,
    /// Bit `ci` of the bitmap (word ci/64, bit ci mod 64) is set iff cell `ci` is occupied.
    occupied: Vec<u64>,
    /// Start of the always-empty block in `slots`.
    empty: usize,
    /// Gather in the sparse mode (see the module documentation).
    sparse: bool,
    /// `wrap[k + 1] = k mod M` for k ∈ [−1, M].
    wrap: Vec<u32>,
}

impl CellList {
    /// The cell list for a simulation's box (cells of side ≥ (1+δ)a), or an error that says
    /// how to fix the input.
    pub fn for_params(params: &SimParams) -> Result<CellList, SimError> {
        let l = params.box_side();
        let hull = 1.0 + params.delta;
        let side = params.cell_side_value();
        // A requested side that leaves fewer than MIN_CELLS cells falls back to the largest that
        // fits.
        let m_min = MIN_CELLS as f64;
        let side = if l / side >= m_min {
            side
        } else {
            (l / m_min).max(hull)
        };
        let mut cells = CellList::new(l, side).ok_or_else(|| {
            SimError::Infeasible(format!(
                "box side L = {l:.4} (n = {}, eta = {}) must hold between {MIN_CELLS} and 1023 cells of side (1+delta)a = {hull}: \
                 use n ≥ {} at this eta",
                params.n,
                params.eta,
                (params.eta * 6.0 / std::f64::consts::PI * (m_min * hull).powi(3)).ceil() as u64
            ))
        })?;
        let occupancy = params.n as f64 / cells.count.len() as f64;
        cells.set_sparse(occupancy < SPARSE_OCCUPANCY);
        Ok(cells)
    }

    /// Choose the sparse (bitmap) or the dense gathering; the gathered lists are the same.
    pub fn set_sparse(&mut self, sparse: bool) {
        self.sparse = sparse;
    }

    /// A list for a box of side `l` with minimum cell side `min_side`; `None` if fewer than
    /// [`MIN_CELLS`] cells fit per axis or more than 1023 would.
    pub fn new(l: f64, min_side: f64) -> Option<CellList> {
        let m = (l / min_side).floor();
        if !(MIN_CELLS as f64..=1023.0).contains(&m) {
            return None;
        }
        let m = m as u32;
        let side = l / m as f64;
        // Spheres of unit diameter centred in a cube of side s fit in a cube of side s + 1, so at
        // most 0.7405 (s+1)³/(π/6) of them; 8 suffice below s = 2/√3.
        let cap_needed = if side < 2.0 / 3f64.sqrt() {
            8
        } else {
            (0.7405 * (side + 1.0).powi(3) / (std::f64::consts::PI / 6.0)).floor() as usize + 1
        };
        let cap = cap_needed.div_ceil(CHUNK) * CHUNK;
        let ncell = (m as usize).pow(3);
        let wrap = (0..m + 2).map(|k| (k + m - 1) % m).collect();
        Some(CellList {
            m,
            side,
            cap,
            slots: super::memory::filled((ncell + 1) * cap, u32::MAX),
            count: super::memory::filled(ncell, 0),
            occupied: vec![0; ncell.div_ceil(64)],
            empty: ncell * cap,
            sparse: true,
            wrap,
        })
    }

    /// The slots and per-cell counts (for a checkpoint, [`super::checkpoint`]).
    pub fn contents(&self) -> (&[u32], &[u8]) {
        (&self.slots, &self.count)
    }

    /// Replace the slots and counts by saved ones of the same grid; false (and nothing
    /// changed) if their lengths differ from this list's or a count exceeds the capacity.
    pub fn set_contents(&mut self, slots: &[u32], count: &[u8]) -> bool {
        if slots.len() != self.slots.len()
            || count.len() != self.count.len()
            || count.iter().any(|&c| c as usize > self.cap)
            || slots[self.empty..].iter().any(|&x| x != u32::MAX)
        {
            return false;
        }
        self.slots.copy_from_slice(slots);
        self.count.copy_from_slice(count);
        self.occupied.iter_mut().for_each(|w| *w = 0);
        for (ci, &k) in self.count.iter().enumerate() {
            if k > 0 {
                self.occupied[ci / 64] |= 1 << (ci % 64);
            }
        }
        true
    }

    /// Linear index of packed coordinates.
    #[inline(always)]
    pub fn index(&self, c: u32) -> usize {
        let (x, y, z) = unpack(c);
        ((z * self.m + y) * self.m + x) as usize
    }

    /// Cell (packed) containing position `r` (coordinates in [0, L), clamped at the edges).
    pub fn cell_of(&self, r: &[f64; 3]) -> u32 {
        let k = |x: f64| ((x / self.side).floor() as i64).clamp(0, self.m as i64 - 1) as u32;
        pack(k(r[0]), k(r[1]), k(r[2]))
    }

    /// Put particle `i` into cell `c`. Panics if the cell is full (impossible for hard spheres
    /// without overlap, by the capacity bound).
    #[inline]
    pub fn insert(&mut self, c: u32, i: u32) {
        let ci = self.index(c);
        let k = self.count[ci] as usize;
        assert!(
            k < self.cap,
            "cell overflow: more than {} spheres in one cell",
            self.cap
        );
        self.slots[ci * self.cap + k] = i;
        self.count[ci] += 1;
        self.occupied[ci / 64] |= 1 << (ci % 64);
    }

    /// Remove particle `i` from cell `c` (the last slot moves into the gap).
    #[inline]
    pub fn remove(&mut self, c: u32, i: u32) {
        let ci = self.index(c);
        let base = ci * self.cap;
        let k = self.count[ci] as usize;
        let pos = self.slots[base..base + k]
            .iter()
            .position(|&s| s == i)
            .expect("particle not in its cell");
        self.slots[base + pos] = self.slots[base + k - 1];
        self.slots[base + k - 1] = u32::MAX;
        self.count[ci] -= 1;
        if k == 1 {
            self.occupied[ci / 64] &= !(1 << (ci % 64));
        }
    }

    /// Neighbour coordinate `k + d` (d ∈ {−1, 0, 1, 2}) with periodic wrap.
    #[inline(always)]
    fn nb(&self, k: u32, d: i32) -> u32 {
        // wrap has entries for k+d ∈ [−1, M]; d = 2 only occurs from k + 1 ≤ M − 1 + 1.
        self.wrap[(k as i32 + d + 1) as usize]
    }

    /// Whether cell `ci` (linear index) is occupied, from the bitmap.
    #[inline(always)]
    fn is_occupied(&self, ci: usize) -> bool {
        (self.occupied[ci / 64] >> (ci % 64)) & 1 != 0
    }

    /// The bit mask of the occupied cells among `cells` (bit k for `cells[k]`).
    #[inline(always)]
    fn occupied_mask<const K: usize>(&self, cells: &[usize; K]) -> u32 {
        let mut mask = 0;
        for (k, &ci) in cells.iter().enumerate() {
            mask |= (self.is_occupied(ci) as u32) << k;
        }
        mask
    }

    /// Append the occupants of one cell (linear index) to `buf` at `cur`; returns the new
    /// cursor. `buf` must have `cap` free entries after `cur`.
    ///
    /// The first [`FIRST_COPY`] slots are always copied (an empty cell's from the always-empty
    /// block, without a branch), the rest only for a fuller cell, which is rare in cells of
    /// side ≈ a.
    #[inline(always)]
    fn gather_cell(&self, ci: usize, buf: &mut [u32], cur: usize) -> usize {
        let k = self.count[ci] as usize;
        let base = std::hint::select_unpredictable(k == 0, self.empty, ci * self.cap);
        buf[cur..cur + FIRST_COPY].copy_from_slice(&self.slots[base..base + FIRST_COPY]);
        if k > FIRST_COPY {
            let end = k.div_ceil(FIRST_COPY) * FIRST_COPY;
            buf[cur + FIRST_COPY..cur + end]
                .copy_from_slice(&self.slots[base + FIRST_COPY..base + end]);
        }
        cur + k
    }

    /// Ask for the slot lines of `cells` (only the occupied ones in the sparse mode) at once,
    /// before a gather; returns the occupied mask in the sparse mode (0 otherwise). In large
    /// boxes the slots are far out of cache and each cell's slots are read only after its
    /// count, so the misses then overlap (no effect on results).
    #[inline(always)]
    fn prefetch_slots<const K: usize>(&self, cells: &[usize; K]) -> u32 {
        if self.sparse {
            let mask = self.occupied_mask(cells);
            let mut m = mask;
            while m != 0 {
                prefetch(&self.slots[cells[m.trailing_zeros() as usize] * self.cap]);
                m &= m - 1;
            }
            mask
        } else {
            for &ci in cells {
                prefetch(&self.slots[ci * self.cap]);
            }
            0
        }
    }

    /// Gather the occupants of `cells` in their order; returns the number gathered. In the
    /// sparse mode only the cells in `mask` (from [`CellList::occupied_mask`]) are read.
    #[inline(always)]
    fn gather_cells<const K: usize>(
        &self,
        cells: &[usize; K],
        mut mask: u32,
        buf: &mut [u32],
    ) -> usize {
        let mut cur = 0;
        if !self.sparse {
            for &ci in cells {
                cur = self.gather_cell(ci, buf, cur);
            }
            return cur;
        }
        while mask != 0 {
            let k = mask.trailing_zeros() as usize;
            cur = self.gather_cell(cells[k], buf, cur);
            mask &= mask - 1;
        }
        cur
    }

    /// Gather the occupants of the 27 cells around `c` (itself included) into `buf`; returns
    /// the number gathered. `buf` needs 27·cap + cap entries.
    #[inline]
    pub fn gather27(&self, c: u32, buf: &mut [u32]) -> usize {
        let (x, y, z) = unpack(c);
        let m = self.m as usize;
        let xs = [self.nb(x, -1) as usize, x as usize, self.nb(x, 1) as usize];
        let mut cells = [0usize; 27];
        let mut k = 0;
        for dz in -1..=1 {
            let zz = self.nb(z, dz) as usize;
            for dy in -1..=1 {
                let row = (zz * m + self.nb(y, dy) as usize) * m;
                for &xx in &xs {
                    cells[k] = row + xx;
                    k += 1;
                }
            }
        }
        let mask = self.prefetch_slots(&cells);
        self.gather_cells(&cells, mask, buf)
    }

    /// Gather the occupants of the 9 cells that became adjacent when a particle moved into cell
    /// `c` along `axis` in direction `sign` (±1): the layer at offset `sign` beyond `c`, in
    /// the order of the two other axes (the higher one outer).
    #[inline]
    pub fn gather9(&self, c: u32, axis: usize, sign: i32, buf: &mut [u32]) -> usize {
        let (x, y, z) = unpack(c);
        let m = self.m as usize;
        // (coordinate along the axis, the lower other axis, the higher one) and their strides;
        // no array indexed by `axis`, so nothing goes through memory.
        let (along, lo, hi, s_along, s_lo, s_hi) = match axis {
            0 => (x, y, z, 1, m, m * m),
            1 => (y, x, z, m, 1, m * m),
            _ => (z, x, y, m * m, 1, m),
        };
        let base = self.nb(along, sign) as usize * s_along;
        let row = |k: u32, s: usize| {
            [
                self.nb(k, -1) as usize * s,
                k as usize * s,
                self.nb(k, 1) as usize * s,
            ]
        };
        let (los, his) = (row(lo, s_lo), row(hi, s_hi));
        let mut cells = [0usize; 9];
        for (j, &h) in his.iter().enumerate() {
            for (i, &l) in los.iter().enumerate() {
                cells[3 * j + i] = base + h + l;
            }
        }
        let mask = self.prefetch_slots(&cells);
        self.gather_cells(&cells, mask, buf)
    }

    /// Neighbour cell of `c` one step along `axis` in direction `sign`, with periodic wrap.
    #[inline]
    pub fn step(&self, c: u32, axis: usize, sign: i32) -> u32 {
        let (x, y, z) = unpack(c);
        match axis {
            0 => pack(self.nb(x, sign), y, z),
            1 => pack(x, self.nb(y, sign), z),
            _ => pack(x, y, self.nb(z, sign)),
        }
    }

    /// Coordinate of cell `c` along `axis`.
    #[inline(always)]
    pub fn coord(c: u32, axis: usize) -> u32 {
        (c >> (10 * axis)) & 1023
    }

    /// All occupants of cell `c` (for diagnostics).
    pub fn occupants(&self, c: u32) -> &[u32] {
        let ci = self.index(c);
        &self.slots[ci * self.cap..ci * self.cap + self.count[ci] as usize]
    }

    /// Size of the candidate buffer needed by [`CellList::gather27`].
    pub fn buffer_len(&self) -> usize {
        28 * self.cap
    }
}

/// Hint that the cache line holding `x` will be read soon (no effect on results).
#[inline(always)]
pub(super) fn prefetch<T>(x: &T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a prefetch never faults and has no architectural effect.
    unsafe {
        std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(
            x as *const T as *const i8,
        );
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = x;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gather_finds_all_neighbours_with_wrap() {
        let mut cl = CellList::new(5.0, 1.0).unwrap();
        assert_eq!(cl.m, 5);
        // One particle per cell, index = linear cell index.
        for z in 0..5 {
            for y in 0..5 {
                for x in 0..5 {
                    let c = pack(x, y, z);
                    let i = cl.index(c) as u32;
                    cl.insert(c, i);
                }
            }
        }
        let mut buf = vec![0; cl.buffer_len()];
        let n = cl.gather27(pack(0, 0, 4), &mut buf);
        assert_eq!(n, 27);
        let mut got: Vec<u32> = buf[..n].to_vec();
        got.sort();
        got.dedup();
        assert_eq!(got.len(), 27);
        // The layer beyond cell (4,0,0) along +x wraps to x = 0.
        let n9 = cl.gather9(pack(4, 0, 0), 0, 1, &mut buf);
        assert_eq!(n9, 9);
        for &i in &buf[..9] {
            assert_eq!(unpack_linear(i, 5).0, 0);
        }
        cl.remove(pack(0, 0, 0), 0);
        assert!(cl.occupants(pack(0, 0, 0)).is_empty());
    }

    /// The sparse (bitmap) and dense gathers give the same lists in the same order, through
    /// inserts and removals that empty and refill cells.
    #[test]
    fn sparse_and_dense_gathers_agree() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut cl = CellList::new(9.0, 1.0).unwrap();
        let m = cl.m;
        let cell = |rng: &mut rand_chacha::ChaCha8Rng| {
            pack(
                rng.random_range(0..m),
                rng.random_range(0..m),
                rng.random_range(0..m),
            )
        };
        let mut place: Vec<u32> = Vec::new();
        for i in 0..300u32 {
            let c = cell(&mut rng);
            if cl.count[cl.index(c)] < 8 {
                cl.insert(c, i);
                place.push(c);
            } else {
                place.push(u32::MAX);
            }
        }
        let (mut a, mut b) = (vec![0; cl.buffer_len()], vec![0; cl.buffer_len()]);
        for round in 0..200 {
            // Move a few particles, emptying some cells and filling others.
            for _ in 0..5 {
                let i = rng.random_range(0..place.len());
                let c = cell(&mut rng);
                if place[i] != u32::MAX && cl.count[cl.index(c)] < 8 {
                    cl.remove(place[i], i as u32);
                    cl.insert(c, i as u32);
                    place[i] = c;
                }
            }
            let c = cell(&mut rng);
            cl.set_sparse(true);
            let na = cl.gather27(c, &mut a);
            cl.set_sparse(false);
            let nb = cl.gather27(c, &mut b);
            assert_eq!(a[..na], b[..nb], "gather27, round {round}");
            for axis in 0..3 {
                for sign in [-1, 1] {
                    cl.set_sparse(true);
                    let na = cl.gather9(c, axis, sign, &mut a);
                    cl.set_sparse(false);
                    let nb = cl.gather9(c, axis, sign, &mut b);
                    assert_eq!(a[..na], b[..nb], "gather9 {axis} {sign}, round {round}");
                }
            }
        }
        for ci in 0..cl.count.len() {
            assert_eq!(cl.is_occupied(ci), cl.count[ci] > 0, "bitmap of cell {ci}");
        }
        // A full cell (more than the first copy of 4 slots) is gathered whole in both modes.
        let mut full = CellList::new(9.0, 1.0).unwrap();
        let c = pack(4, 4, 4);
        for i in 0..8 {
            full.insert(c, 1000 + i);
        }
        full.insert(pack(5, 4, 4), 7);
        for sparse in [true, false] {
            full.set_sparse(sparse);
            let n = full.gather27(pack(4, 4, 5), &mut a);
            assert_eq!(a[..n], [1000, 1001, 1002, 1003, 1004, 1005, 1006, 1007, 7]);
            let n = full.gather9(pack(3, 4, 4), 0, 1, &mut a);
            assert_eq!(a[..n], [1000, 1001, 1002, 1003, 1004, 1005, 1006, 1007]);
        }
    }

    fn unpack_linear(i: u32, m: u32) -> (u32, u32, u32) {
        (i % m, (i / m) % m, i / (m * m))
    }

    #[test]
    fn tiny_boxes_are_refused_and_small_boxes_get_room() {
        assert!(CellList::new(2.5, 1.0001).is_none());
        // Three cells per axis are refused (MIN_CELLS), four of side 1.2 get more slots.
        assert!(CellList::new(3.6, 1.0001).is_none());
        let cl = CellList::new(4.8, 1.0001).unwrap();
        assert_eq!(cl.m, 4);
        assert!(cl.cap > 8);
        let cl = CellList::new(20.0, 1.0001).unwrap();
        assert_eq!(cl.cap, 8);
    }
}
