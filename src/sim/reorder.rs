//! Spatial reordering of the particle records (issue 12, large N).
//!
//! The event loop reads the records of the candidates in the 27 cells around a particle. In
//! creation order (the FCC lattice) neighbours start out close in memory, but diffusion scatters
//! them, and once the records (64 bytes each) no longer fit in the caches every candidate is a
//! cache and TLB miss. At a synchronisation point, where every particle is at the same time and
//! the queue is rebuilt anyway, the engine renumbers its records in cell order (z, y, x), so the
//! 27 cells around a particle are nine runs of consecutive records.
//!
//! The renumbering is invisible: each record keeps its particle's identity (`ids`), and
//! everything a user sees — snapshots, positions, velocities, the driving pairs, the sums of
//! the scalars — is in identity order. Pair events order their two particles by identity, so
//! the arithmetic of every event is the same as without renumbering; only exact ties between
//! event times (of measure zero) could be broken differently. The test
//! `reordering_does_not_change_trajectories` checks bit-identical runs.

use super::engine::Engine;

/// Particles from which records are renumbered by default (below, the records of a run fit in
/// the 1–2 MiB of L2 cache of current processors and renumbering cannot help).
pub const AUTO_MIN_N: usize = 32_768;

/// Default interval between renumberings [a√(m/T)] when N ≥ [`AUTO_MIN_N`]: particles move
/// about one diameter per time unit at η = 0.2, so order decays over tens of time units.
pub const AUTO_INTERVAL: f64 = 10.0;

impl Engine {
    /// Renumber the particle records in cell order. Call only at a synchronisation point (all
    /// particles streamed to now), before the queue is rebuilt.
    pub(super) fn reorder(&mut self) {
        let n = self.n;
        let mut order: Vec<u32> = (0..n as u32).collect();
        order.sort_unstable_by_key(|&s| {
            (
                self.cells.index(self.particles[s as usize].cell),
                self.ids[s as usize],
            )
        });
        let mut new_of = vec![0u32; n];
        for (k, &o) in order.iter().enumerate() {
            new_of[o as usize] = k as u32;
        }
        self.particles = permute(&self.particles, &order);
        self.images = permute(&self.images, &order);
        self.ids = permute(&self.ids, &order);
        self.rules.last_collision = permute(&self.rules.last_collision, &order);
        self.rules.pending.renumber(&order, &new_of);
        let mut scheduled = permute(&self.scheduled, &order);
        for e in &mut scheduled {
            if e.partner != super::kernel::NONE {
                e.partner = new_of[e.partner as usize];
            }
        }
        self.scheduled = scheduled;
        for (k, &id) in self.ids.iter().enumerate() {
            self.slot_of[id as usize] = k as u32;
        }
        self.cells.clear();
        for k in 0..n {
            self.cells.insert(self.particles[k].cell, k as u32);
        }
        self.reorders += 1;
    }

    /// Whether the records are renumbered at this synchronisation point.
    pub(super) fn reorder_due(&mut self) -> bool {
        if self.reorder_every == 0 {
            return false;
        }
        self.syncs_since_reorder += 1;
        if self.syncs_since_reorder < self.reorder_every {
            return false;
        }
        self.syncs_since_reorder = 0;
        true
    }

    /// How often the records were renumbered since the engine was built.
    pub fn reorders(&self) -> u64 {
        self.reorders
    }

    /// The record index (slot) of particle `id`.
    #[inline(always)]
    pub(super) fn slot(&self, id: usize) -> usize {
        self.slot_of[id] as usize
    }
}

/// `v` in the new order: element k is `v[order[k]]`.
fn permute<T: Copy>(v: &[T], order: &[u32]) -> Vec<T> {
    order.iter().map(|&o| v[o as usize]).collect()
}
