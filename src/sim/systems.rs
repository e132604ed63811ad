//! System events (DynamO's `systems/`): synchronisation points, observer samples and the
//! energy books, plus the O(N) diagnostics. None of them changes a trajectory.
//!
//! * A synchronisation point every `sync_dt` streams every particle to now, samples the scalars
//!   (T, a2, total momentum, the energy books) and rebases every time to 0, so precision does
//!   not decay in long runs.
//! * A sample (DynamO's `SysTicker`) computes every position by free flight and hands the
//!   observers a [`Snapshot`] at exactly the time they asked for.

use super::cells::unpack;
use super::engine::Engine;
use super::observer::{Needs, Observer, Snapshot};
use super::particle::dot;
use super::stats::PhaseStats;

/// Kinetic-energy bookkeeping between synchronisation points: the running E_kin (updated by
/// every kick and dissipative event) and its time integral, flushed lazily.
#[derive(Debug, Clone, Copy, Default)]
pub struct EnergyBooks {
    /// Running kinetic energy Σ v²/2 [T] (m = 1), exact at synchronisation points.
    pub ekin: f64,
    /// Time up to which ∫ E_kin dt has been added to the phase statistics [a√(m/T)].
    pub t_flushed: f64,
    /// Exact kinetic energy at the start of the phase [T], the books' reference.
    pub ekin_phase_start: f64,
}

impl EnergyBooks {
    /// Add ∫ E_kin dt from the last flush up to `t`.
    #[inline(always)]
    pub fn flush(&mut self, t: f64, stats: &mut PhaseStats) {
        stats.e_integral += self.ekin * (t - self.t_flushed);
        self.t_flushed = t;
    }

    /// A dissipative event at `t` that lost `de`.
    #[inline(always)]
    pub fn lose(&mut self, de: f64, t: f64, stats: &mut PhaseStats) {
        self.flush(t, stats);
        self.ekin -= de;
        stats.e_lost += de;
    }

    /// A kick at `t` that gained `de` (may be negative).
    #[inline(always)]
    pub fn gain(&mut self, de: f64, t: f64, stats: &mut PhaseStats) {
        self.flush(t, stats);
        self.ekin += de;
        stats.e_kick += de;
    }
}

/// The buffers a [`Snapshot`] lends to the observers (allocated at the first sample).
#[derive(Debug, Clone, Default)]
pub struct SnapshotBuffers {
    /// Positions folded into [0, L)³ [a].
    pub pos: Vec<[f64; 3]>,
    /// Unwrapped positions [a].
    pub unwrapped: Vec<[f64; 3]>,
    /// Velocities [√(T/m)].
    pub vel: Vec<[f64; 3]>,
}

impl Engine {
    /// Synchronisation point: stream everyone to t, sample the scalars, rebase all times to 0.
    pub(super) fn sync(&mut self, t: f64) {
        self.t_now = t;
        self.stats.syncs += 1;
        self.books.flush(t, &mut self.stats);
        let (mut v2, mut v4, mut mom) = (0.0, 0.0, [0.0; 3]);
        for q in self.particles.iter_mut() {
            q.stream_to(t);
            let v = q.v;
            let s = dot(v, v);
            v2 += s;
            v4 += s * s;
            for k in 0..3 {
                mom[k] += v[k];
            }
        }
        let nf = self.n as f64;
        let exact = 0.5 * v2;
        // Books: kinetic energy change since the phase start against kicks minus losses.
        let e0 = self.books.ekin_phase_start;
        let books = ((exact - e0) - (self.stats.e_kick - self.stats.e_lost)).abs() / e0;
        self.stats.books_max_rel = self.stats.books_max_rel.max(books);
        self.books.ekin = exact;
        let temp = v2 / (3.0 * nf);
        let a2 = 0.6 * (v4 / nf) / (v2 / nf).powi(2) - 1.0;
        self.stats.t_sum += temp;
        self.stats.t2_sum += temp * temp;
        self.stats.a2_sum += a2;
        if let Some(tl) = self.timeline.as_mut() {
            let s = &self.stats;
            let mark = super::engine::SyncMark {
                t: t - self.t_origin,
                collisions: s.collisions,
                virial: s.virial,
                e_integral: s.e_integral,
            };
            let last = self.last_sync;
            // The interval as a phase of its own: Z and ω by the phase's formulas.
            let interval = PhaseStats {
                duration: mark.t - last.t,
                collisions: mark.collisions - last.collisions,
                virial: mark.virial - last.virial,
                e_integral: mark.e_integral - last.e_integral,
                ..PhaseStats::default()
            };
            tl.push(super::engine::SyncSample {
                t: mark.t,
                temperature: temp,
                a2,
                z_pressure: interval.z_pressure(self.n),
                collision_rate: interval.collision_rate(self.n),
            });
            self.last_sync = mark;
        }
        self.stats.scalar_samples += 1;
        self.note_momentum(mom);
        // Rebase.
        for i in 0..self.n {
            self.particles[i].t = 0.0;
            let e = &mut self.scheduled[i];
            e.t_pair -= t;
            e.t_cross -= t;
            self.rules.last_collision[i] -= t;
        }
        self.driving.next_kick -= t;
        self.t_origin -= t;
        self.t_end -= t;
        self.next_sample -= t;
        self.books.t_flushed = 0.0;
        self.t_now = 0.0;
        self.next_sync = self.sync_dt;
        self.rebuild_queue();
    }

    /// Keep the largest |component| of the total momentum seen.
    pub(super) fn note_momentum(&mut self, mom: [f64; 3]) {
        let m = mom.iter().fold(0.0f64, |a, &x| a.max(x.abs()));
        self.stats.momentum_max_abs = self.stats.momentum_max_abs.max(m);
    }

    /// Feed the observers that asked for a sample now.
    pub(super) fn take_sample(&mut self, observers: &mut [&mut dyn Observer]) {
        let t = self.next_sample;
        self.t_now = t;
        self.stats.samples += 1;
        let t0 = std::time::Instant::now();
        let s = self.next_sample_phase;
        // Only the arrays the observers due now read.
        let need = observers
            .iter()
            .filter(|o| o.next_sample_time() == Some(s))
            .fold(Needs::NONE, |a, o| a.union(o.needs()));
        let snap = &mut self.snapshot;
        if snap.pos.len() != self.n {
            snap.pos = vec![[0.0; 3]; self.n];
            snap.unwrapped = vec![[0.0; 3]; self.n];
            snap.vel = vec![[0.0; 3]; self.n];
        }
        let mut mom = [0.0; 3];
        for i in 0..self.n {
            let r = self.particles[i].position_at(t);
            let v = self.particles[i].v;
            for k in 0..3 {
                if need.unwrapped {
                    snap.unwrapped[i][k] = self.geom.unwrap(r[k], self.images[i][k]);
                }
                if need.pos {
                    snap.pos[i][k] = self.geom.fold(r[k]);
                }
                mom[k] += v[k];
            }
            if need.vel {
                snap.vel[i] = v;
            }
        }
        self.note_momentum(mom);
        fn part(on: bool, a: &[[f64; 3]]) -> &[[f64; 3]] {
            if on { a } else { &[] }
        }
        let view = Snapshot {
            t: s,
            box_l: self.geom.side,
            pos: part(need.pos, &self.snapshot.pos),
            unwrapped: part(need.unwrapped, &self.snapshot.unwrapped),
            vel: part(need.vel, &self.snapshot.vel),
            build_s: t0.elapsed().as_secs_f64(),
        };
        for o in observers.iter_mut() {
            if o.next_sample_time() == Some(s) {
                o.observe(&view);
            }
        }
        self.refresh_sample_time(observers);
    }

    /// Smallest pair distance over all neighbouring pairs now, O(N) (diagnostic).
    pub fn min_pair_distance(&mut self) -> f64 {
        self.closest_pair().map_or(f64::INFINITY, |p| p.2)
    }

    /// The closest pair (i < j) and its distance at the current time, O(N) with the cells;
    /// `None` for fewer than two spheres.
    pub fn closest_pair(&mut self) -> Option<(usize, usize, f64)> {
        let t = self.t_now;
        let mut best: Option<(usize, usize, f64)> = None;
        let mut buf = vec![0u32; self.cells.buffer_len()];
        for i in 0..self.n {
            let ri = self.particles[i].position_at(t);
            let nc = self.cells.gather27(self.particles[i].cell, &mut buf);
            for &j in &buf[..nc] {
                if (j as usize) <= i {
                    continue;
                }
                let d = self
                    .geom
                    .separation(ri, self.particles[j as usize].position_at(t));
                let d = dot(d, d).sqrt();
                if best.is_none_or(|b| d < b.2) {
                    best = Some((i, j as usize, d));
                }
            }
        }
        best
    }

    /// Check that every particle sits in its logical cell (up to round-off), O(N) (diagnostic).
    pub fn cells_consistent(&self) -> bool {
        let side = self.cells.side;
        (0..self.n).all(|i| {
            let r = self.particles[i].position_at(self.t_now);
            let (cx, cy, cz) = unpack(self.particles[i].cell);
            [cx, cy, cz].iter().zip(r.iter()).all(|(&c, &x)| {
                let lo = c as f64 * side;
                x >= lo - 1e-9 && x <= lo + side + 1e-9
            }) && self
                .cells
                .occupants(self.particles[i].cell)
                .contains(&(i as u32))
        })
    }
}
