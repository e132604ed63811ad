//! Merged hull exits (issue 12, goal 3): a pending pair's hull exit executed at its core
//! contact, so that each particle is predicted once per contact episode instead of twice.
//!
//! With virtual hulls (paper, Sec. II; methods.md §1(a)) a core contact at t is elastic and the
//! pair dissipates when it leaves the hull at t_x = t + Δt, Δt ≈ δa/|g_n| (≈ 10⁻⁴ at the default
//! δ). Between the two events the pair flies on straight *elastic* lines. When
//!
//! 1. the pair is pending only with each other,
//! 2. no synchronisation point, observer sample or end of run falls before t_x (they stream
//!    every particle to their time),
//! 3. neither particle crosses a cell wall before t_x, and
//! 4. no candidate partner of either particle (the 27 cells around it, the list its prediction
//!    from t_x scans anyway) comes within a of its elastic segment on [t, t_x] on its present
//!    line (closest approach of two straight segments, [`Engine::window_clear`]; a candidate
//!    inside a window of its own refuses the merge),
//!
//! the exit is executed at once: both particles are streamed along their elastic lines to t_x,
//! get the exit impulse there, and are predicted once from t_x. Their local clocks then lie in
//! the future (t_i = t_x > t_now): the *window* of the merge is open until the clock passes
//! t_x. An [`ExitWindow`] per particle keeps what undoes it.
//!
//! Whatever would touch a particle inside an open window reopens it first
//! ([`Engine::reopen_window`]): the exit impulse is taken back, the pair is pending again on its
//! elastic lines streamed to now, and the exit is predicted as an ordinary event. This happens
//! at a kick of either particle (drawn at its time, as without merging), when a local-pairing
//! kick searches its block (or, in a box too dilute for blocks, every particle), and when a
//! prediction scan finds a window particle among its candidates (the kernels flag a candidate
//! whose clock is after the probe's time, [`super::kernel::Scan::future`]) that it might reach
//! before the exit ([`Engine::reopen_within_reach`]). So no event is ever computed against a
//! post-exit line before its exit, and the trajectories are those of the unmerged dynamics up
//! to round-off (tested to 10⁻¹¹ a after 10⁴ collisions at ε = 0, `tests/engine_merge.rs`);
//! they differ from them at round-off because predictions are made at other times and events
//! pop in another order. `merge_exits = false` ([`super::SimParams`]) keeps every exit an event
//! of its own.

use super::engine::Engine;
use super::kernel::NONE;
use super::params::Dissipation;
use super::particle::{PairKind, Particle, dot, sub};
use super::rules::hull_exit_time;

/// What undoes a merged hull exit, kept for both particles of the pair while its window is
/// open (the particle's local clock is after the current time).
#[derive(Debug, Clone, Copy)]
pub struct ExitWindow {
    /// The other particle of the pair.
    pub partner: u32,
    /// Normal impulse s of the exit: v_lo −= s n, v_hi += s n, n = (r_lo − r_hi)/|r_lo − r_hi|
    /// at the exit.
    pub impulse: f64,
    /// Kinetic energy the exit took out (booked at t_x).
    pub loss: f64,
}

impl Default for ExitWindow {
    fn default() -> Self {
        ExitWindow {
            partner: NONE,
            impulse: 0.0,
            loss: 0.0,
        }
    }
}

impl Engine {
    /// Earliest time at which every particle is streamed (synchronisation point, observer sample,
    /// end of the run): no merge window may extend past it.
    #[inline(always)]
    fn next_barrier(&self) -> f64 {
        self.next_sync.min(self.next_sample).min(self.t_end)
    }

    /// Right after the elastic core contact of (lo, hi) at t (both streamed to t, the pair just
    /// marked or kept pending): execute the pair's hull exit now if the module's conditions
    /// hold, predict and schedule both particles, and return true; else change nothing and
    /// return false (the caller predicts both as usual). Both counters are bumped when true.
    pub(super) fn try_merge_exit(&mut self, lo: usize, hi: usize, t: f64) -> bool {
        if self.rules.dissipation != Dissipation::Hull || self.rules.eps >= 1.0 {
            return false;
        }
        let (plo, phi) = (self.rules.pending.of(lo), self.rules.pending.of(hi));
        if plo.len() != 1 || phi.len() != 1 || plo[0] as usize != hi {
            return false;
        }
        let before = (self.particles[lo], self.particles[hi]);
        let r = self.geom.separation(before.0.r, before.1.r);
        let t_x = t + hull_exit_time(r, sub(before.0.v, before.1.v), self.rules.hull2);
        if t_x >= self.next_barrier()
            || self.next_crossing(lo).0 <= t_x
            || self.next_crossing(hi).0 <= t_x
        {
            return false;
        }
        // The exit at t_x on the elastic lines (as `Engine::hull_exit` would execute it).
        self.particles[lo].stream_to(t_x);
        self.particles[hi].stream_to(t_x);
        let c = self.contact(lo, hi);
        let eps = self.rules.eps;
        let s = if c.g_n > 0.0 {
            0.5 * (1.0 - eps) * c.g_n
        } else {
            0.0
        };
        for k in 0..3 {
            self.particles[lo].v[k] -= s * c.normal[k];
            self.particles[hi].v[k] += s * c.normal[k];
        }
        self.particles[lo].bump();
        self.particles[hi].bump();
        self.rules.pending.unmark(lo, hi);
        let dt = t_x - t;
        for (x, w, elastic) in [(lo, hi, &before.0), (hi, lo, &before.1)] {
            let (ncand, _) = self.predict_pair_at(x, t_x);
            if !self.window_clear(x, w, ncand, elastic.v, t_x, dt) {
                self.particles[lo] = before.0;
                self.particles[hi] = before.1;
                self.rules.pending.mark(lo, hi);
                self.stats.merge_refused += 1;
                return false;
            }
        }
        self.stats.hull_exits += 1;
        self.stats.merged_exits += 1;
        if s > 0.0 {
            self.stats.virial -= s * c.dist;
            let loss = 0.25 * (1.0 - eps * eps) * c.g_n * c.g_n;
            self.books.lose(loss, t_x, &mut self.stats);
            self.windows[lo] = ExitWindow {
                partner: hi as u32,
                impulse: s,
                loss,
            };
        } else {
            self.windows[lo] = ExitWindow {
                partner: hi as u32,
                ..ExitWindow::default()
            };
        }
        self.windows[hi] = ExitWindow {
            partner: lo as u32,
            ..self.windows[lo]
        };
        for x in [lo, hi] {
            self.predict_cross(x);
            self.schedule(x);
        }
        true
    }

    /// Whether no candidate k of x's last gather (the first `ncand`, other than x and its pair
    /// partner w) comes within a of x's elastic segment: x at r_x(t_x) with velocity `v_el`
    /// over the `dt` before t_x, k on its present line. Exact closest approach of the relative
    /// segment r − g s, s ∈ [0, dt].
    fn window_clear(
        &self,
        x: usize,
        w: usize,
        ncand: usize,
        v_el: [f64; 3],
        t_x: f64,
        dt: f64,
    ) -> bool {
        let rx = self.particles[x].r;
        for &k in &self.candidates[..ncand] {
            let k = k as usize;
            if k == x || k == w {
                continue;
            }
            let pk = &self.particles[k];
            if pk.t > self.t_now {
                // k is inside a window of its own: its present line is not its path now.
                return false;
            }
            let r = self.geom.separation(rx, pk.position_at(t_x));
            let g = sub(v_el, pk.v);
            let g2 = dot(g, g);
            let d2 = dot(r, r);
            // Far enough whatever the direction: |r| − |g|dt > a follows from
            // |r|² − a² > (|g|² + 1)dt + |g|²dt² since 2|g| ≤ |g|² + 1 (no division).
            if d2 - 1.0 > (g2 + 1.0) * dt + g2 * dt * dt {
                continue;
            }
            let s = if g2 > 0.0 {
                (dot(r, g) / g2).clamp(0.0, dt)
            } else {
                0.0
            };
            let d = [r[0] - g[0] * s, r[1] - g[1] * s, r[2] - g[2] * s];
            if dot(d, d) <= 1.0 {
                return false;
            }
        }
        true
    }

    /// Whether x's merge window is open (its clock is after the current time).
    #[inline(always)]
    pub(super) fn in_window(&self, x: usize) -> bool {
        self.particles[x].t > self.t_now
    }

    /// Reopen the window of every particle among the first `ncand` candidates that is inside
    /// one ([`Engine::reopen_window`]).
    pub(super) fn reopen_among(&mut self, ncand: usize) {
        for s in 0..ncand {
            let c = self.candidates[s] as usize;
            if self.in_window(c) {
                self.reopen_window(c);
            }
        }
    }

    /// After a scan of the probe (at `ri` with velocity `vi` now) that saw candidates inside
    /// merge windows: reopen those the probe might touch before their exit, and return whether
    /// any was reopened (then the scan must be repeated). A window particle c, whose record is
    /// its post-exit line and whose elastic line differs from it by |Δv| = s (the exit impulse)
    /// per unit time before the exit t_x, is out of reach when |r| − (|g| + s)(t_x − now) > a,
    /// r and g the probe's separation from and velocity relative to the record now: then the
    /// probe meets neither line before t_x, and the scan's answer for c (a contact after t_x on
    /// the post-exit line, or none) is exact.
    pub(super) fn reopen_within_reach(&mut self, ncand: usize, ri: [f64; 3], vi: [f64; 3]) -> bool {
        let now = self.t_now;
        let mut any = false;
        for s in 0..ncand {
            let c = self.candidates[s] as usize;
            let pc = &self.particles[c];
            if pc.t <= now {
                continue;
            }
            let r = self.geom.separation(ri, pc.position_at(now));
            let g = sub(vi, pc.v);
            let reach = 1.0 + (dot(g, g).sqrt() + self.windows[c].impulse) * (pc.t - now);
            if dot(r, r) <= reach * reach {
                self.reopen_window(c);
                any = true;
            }
        }
        any
    }

    /// Undo the merged exit of x's pair (x in an open window): the exit impulse, its energy and
    /// virial are taken back, both particles are put on their elastic lines at the current
    /// time with bumped counters, and the pair is pending again. Both get their next crossing
    /// and a stale pair event due now, so that the queue predicts their pair events as soon as
    /// it goes on (no scan here: the caller's candidate list stays intact). Returns x's partner.
    pub(super) fn reopen_window(&mut self, x: usize) -> usize {
        let rec = self.windows[x];
        let w = rec.partner as usize;
        let (lo, hi) = if x < w { (x, w) } else { (w, x) };
        let t_x = self.particles[lo].t;
        let c = self.contact(lo, hi);
        let s = rec.impulse;
        for k in 0..3 {
            self.particles[lo].v[k] += s * c.normal[k];
            self.particles[hi].v[k] -= s * c.normal[k];
        }
        if s > 0.0 {
            self.stats.virial += s * c.dist;
            self.books.lose(-rec.loss, t_x, &mut self.stats);
        }
        self.stats.hull_exits -= 1;
        self.stats.merged_exits -= 1;
        self.stats.windows_reopened += 1;
        self.rules.pending.mark(lo, hi);
        let now = self.t_now;
        for q in [lo, hi] {
            let p: &mut Particle = &mut self.particles[q];
            p.stream_to(now);
            p.bump();
            let stale = p.counter.wrapping_sub(1);
            self.predict_cross(q);
            let e = &mut self.scheduled[q];
            e.t_pair = now;
            e.partner = q as u32;
            e.partner_counter = stale;
            e.kind = PairKind::Core;
            self.schedule(q);
        }
        w
    }
}
