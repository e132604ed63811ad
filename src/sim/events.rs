//! Event handlers: what the engine does when it pops a cell crossing, a pair event (core
//! collision or hull exit, if still valid) or a kick; the rules themselves are in
//! [`super::rules`] and [`super::drive`].

use super::cells::CellList;
use super::drive::Pairing;
use super::engine::Engine;
use super::particle::{PairKind, Scheduled, dot, sub};
use super::rules::{Contact, apply_normal_impulse};

impl Engine {
    /// Cell crossing of particle i.
    pub(super) fn cross(&mut self, i: usize, e: Scheduled) {
        let t = e.t_cross;
        self.t_now = t;
        self.stats.crossings += 1;
        let axis = (e.cross_dir & 3) as usize;
        let sign = if e.cross_dir & 4 != 0 { -1 } else { 1 };
        let old = self.particles[i].cell;
        let coord = CellList::coord(old, axis);
        let new = self.cells.step(old, axis, sign);
        if sign > 0 && coord == self.cells.m - 1 {
            self.particles[i].r[axis] -= self.geom.side;
            self.images[i][axis] += 1;
        } else if sign < 0 && coord == 0 {
            self.particles[i].r[axis] += self.geom.side;
            self.images[i][axis] -= 1;
        }
        self.cells.remove(old, i as u32);
        self.cells.insert(new, i as u32);
        self.particles[i].cell = new;
        // Only the newly adjacent layer can hold new partners.
        let ri = self.particles[i].position_at(t);
        let vi = self.particles[i].v;
        let ncand = self.cells.gather9(new, axis, sign, &mut self.candidates);
        self.prefetch_candidates(ncand);
        let mut scan = self.scan_candidates(i, ncand, ri, vi, t);
        // A newly adjacent particle inside a merged exit's window ([`super::merge`]).
        while scan.future && self.reopen_within_reach(ncand, ri, vi) {
            scan = self.scan_candidates(i, ncand, ri, vi, t);
        }
        let (dt, j) = (scan.dt, scan.partner);
        if t + dt < self.scheduled[i].t_pair {
            let ev = &mut self.scheduled[i];
            ev.t_pair = t + dt;
            ev.partner = j;
            ev.partner_counter = self.particles[j as usize].counter;
            ev.kind = PairKind::Core;
        }
        self.predict_cross(i);
        self.schedule(i);
    }

    /// A popped pair event of i: execute it if still valid, else re-predict i.
    pub(super) fn pair_event(&mut self, i: usize, e: Scheduled) {
        let t = e.t_pair;
        self.t_now = t;
        let j = e.partner as usize;
        if self.particles[j].counter != e.partner_counter {
            self.stats.invalid += 1;
            self.predict_pair(i);
            self.schedule(i);
            return;
        }
        if self.in_window(i) || self.in_window(j) {
            // Predicted against a merged exit's post-exit line inside its window: undo that
            // exit and predict again from the elastic lines ([`super::merge`]).
            // (Predictions see windows and reopen them first, so this is only a safeguard.)
            self.stats.invalid += 1;
            for x in [i, j] {
                if self.in_window(x) {
                    self.reopen_window(x);
                }
            }
            self.repredict_pair(i, j);
            return;
        }
        self.particles[i].stream_to(t);
        self.particles[j].stream_to(t);
        let (lo, hi) = if i < j { (i, j) } else { (j, i) };
        if e.kind == PairKind::Core {
            self.core_collision(lo, hi, t);
            if self.merge_exits && self.try_merge_exit(lo, hi, t) {
                return;
            }
        } else {
            self.hull_exit(lo, hi, t);
        }
        self.particles[lo].bump();
        self.particles[hi].bump();
        self.repredict_pair(lo, hi);
    }

    /// Re-predict both particles of a pair whose trajectories just changed (both counters
    /// bumped first, so that neither prediction records a stale counter of the other).
    fn repredict_pair(&mut self, a: usize, b: usize) {
        for k in [a, b] {
            self.predict_pair(k);
            self.predict_cross(k);
            self.schedule(k);
        }
    }

    /// The contact of (lo, hi), both streamed to the same time.
    #[inline(always)]
    pub(super) fn contact(&self, lo: usize, hi: usize) -> Contact {
        let (pl, ph) = (&self.particles[lo], &self.particles[hi]);
        Contact::new(self.geom.separation(pl.r, ph.r), pl, ph)
    }

    /// Core contact of (lo, hi), both streamed to t (paper Eqs. for v₁′, v₂′ with the
    /// restitution the rule chooses).
    fn core_collision(&mut self, lo: usize, hi: usize, t: f64) {
        self.stats.collisions += 1;
        let c = self.contact(lo, hi);
        self.stats.gn2_core += c.g_n * c.g_n;
        let e = self.rules.core_restitution(lo, hi, t, &mut self.stats);
        apply_normal_impulse(
            &mut self.particles,
            lo,
            hi,
            &c,
            0.5 * (1.0 + e) * c.g_n,
            &mut self.stats,
        );
        if e < 1.0 {
            self.books
                .lose(0.25 * (1.0 - e * e) * c.g_n * c.g_n, t, &mut self.stats);
        }
    }

    /// Hull exit of the pending pair (lo, hi): g_n → ε g_n on the receding normal velocity.
    fn hull_exit(&mut self, lo: usize, hi: usize, t: f64) {
        self.stats.hull_exits += 1;
        self.rules.pending.unmark(lo, hi);
        let c = self.contact(lo, hi);
        let eps = self.rules.eps;
        if c.g_n > 0.0 && eps < 1.0 {
            apply_normal_impulse(
                &mut self.particles,
                lo,
                hi,
                &c,
                0.5 * (1.0 - eps) * c.g_n,
                &mut self.stats,
            );
            self.books
                .lose(0.25 * (1.0 - eps * eps) * c.g_n * c.g_n, t, &mut self.stats);
        }
    }

    /// Local pairing: a uniformly drawn particle a and the particle b nearest to it at time t
    /// among those in the 3×3×3 block of cells around a (so |r_ab| < 2√3 s, s the cell side).
    /// This is a's nearest neighbour whenever |r_ab| ≤ s; beyond s a nearer particle may sit
    /// just outside the block, and the block's cube is not centred on a, so the pair vectors
    /// are slightly aligned with the cell grid. a is redrawn while its block holds no other
    /// particle; after N redraws in a row (an extremely dilute box) a's nearest neighbour is
    /// found over all particles instead, so the kick always happens.
    pub(super) fn local_pair(&mut self, t: f64) -> (usize, usize) {
        let mut found = None;
        for _ in 0..self.n {
            let a = self.driving.draw_index(self.n);
            let nc = self
                .cells
                .gather27(self.particles[a].cell, &mut self.candidates);
            // Positions inside merged exit windows are on post-exit lines: reopen them.
            self.reopen_among(nc);
            let block = self.candidates[..nc].iter().map(|&j| j as usize);
            if let Some(b) = self.nearest(a, t, block) {
                found = Some((a, b));
                break;
            }
            self.stats.kick_redraws += 1;
        }
        let (a, (d2, b)) = match found {
            Some(f) => f,
            None => {
                let a = self.driving.draw_index(self.n);
                // The search covers every particle: reopen every merge window first (O(N),
                // like the search itself).
                for x in 0..self.n {
                    if self.in_window(x) {
                        self.reopen_window(x);
                    }
                }
                let b = self.nearest(a, t, 0..self.n).expect("N ≥ 2");
                (a, b)
            }
        };
        self.stats.kick_d2_sum += d2;
        self.stats.kick_d_max = self.stats.kick_d_max.max(d2.sqrt());
        (a, b)
    }

    /// The particle among `others` (a excluded) nearest to a at time t: (d², index).
    fn nearest(
        &self,
        a: usize,
        t: f64,
        others: impl Iterator<Item = usize>,
    ) -> Option<(f64, usize)> {
        let ra = self.particles[a].position_at(t);
        others
            .filter(|&j| j != a)
            .map(|j| {
                let d = self.geom.separation(ra, self.particles[j].position_at(t));
                (dot(d, d), j)
            })
            .min_by(|x, y| x.0.total_cmp(&y.0))
    }

    /// One pair kick at time t: v_a += Δv, v_b −= Δv with Δv ~ N(0, v_Dr² I₃).
    pub(super) fn kick(&mut self, t: f64) {
        self.t_now = t;
        self.stats.kicks += 1;
        let (a, b) = match self.driving.pairing {
            Pairing::Global => self.driving.draw_global_pair(),
            Pairing::Local => self.local_pair(t),
        };
        let dv = self.driving.draw_dv();
        // A kicked particle inside a merged exit's window gets its elastic line back first.
        for x in [a, b] {
            if self.in_window(x) {
                self.reopen_window(x);
            }
        }
        self.particles[a].stream_to(t);
        self.particles[b].stream_to(t);
        let g = sub(self.particles[a].v, self.particles[b].v);
        let gain = dot(g, dv) + dot(dv, dv);
        for k in 0..3 {
            self.particles[a].v[k] += dv[k];
            self.particles[b].v[k] -= dv[k];
        }
        self.books.gain(gain, t, &mut self.stats);
        self.particles[a].bump();
        self.particles[b].bump();
        self.repredict_pair(a, b);
        self.driving.schedule(self.t_now);
    }
}
