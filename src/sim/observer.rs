//! The sampling hook: observers are called at exact times with the full state.
//!
//! Sampling in EDMD is an event (DynamO's `SysTicker`): at a sample time the engine computes every
//! particle's position by free flight from its last event, r_i(t) = r_i(t_i) + v_i (t − t_i),
//! without disturbing the dynamics, and hands the observers a [`Snapshot`]. Each observer says
//! when it next wants a sample, so different correlators can sample on their own grids
//! (linear, logarithmic, per-q intervals); an observer that is not attached costs nothing.

/// The state of all particles at one instant.
#[derive(Debug, Clone, Copy)]
pub struct Snapshot<'a> {
    /// Time since the start of the phase being observed.
    pub t: f64,
    /// Box side L.
    pub box_l: f64,
    /// Positions folded into [0, L)³.
    pub pos: &'a [[f64; 3]],
    /// Unwrapped positions r + L·(image counters): continuous in time, for displacements.
    pub unwrapped: &'a [[f64; 3]],
    /// Velocities.
    pub vel: &'a [[f64; 3]],
    /// Wall seconds the engine spent building this snapshot (streaming every particle to t):
    /// observation cost, which [`crate::observe::Timed`] counts with the observers' own.
    pub build_s: f64,
}

/// Which arrays of a [`Snapshot`] an observer reads; the engine fills only those asked for by
/// the observers due at a sample and hands empty slices for the others (building a snapshot
/// streams every particle: at N = 2·10⁵ it costs as much as a tenth of the self part).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Needs {
    /// Folded positions [`Snapshot::pos`].
    pub pos: bool,
    /// Unwrapped positions [`Snapshot::unwrapped`].
    pub unwrapped: bool,
    /// Velocities [`Snapshot::vel`].
    pub vel: bool,
}

impl Needs {
    /// Every array.
    pub const ALL: Needs = Needs {
        pos: true,
        unwrapped: true,
        vel: true,
    };
    /// No array.
    pub const NONE: Needs = Needs {
        pos: false,
        unwrapped: false,
        vel: false,
    };

    /// What either needs.
    pub fn union(self, o: Needs) -> Needs {
        Needs {
            pos: self.pos || o.pos,
            unwrapped: self.unwrapped || o.unwrapped,
            vel: self.vel || o.vel,
        }
    }
}

/// A measurement fed at exact sample times.
pub trait Observer {
    /// Phase time of the next sample this observer wants, `None` when it wants no more.
    /// Must not decrease between calls, and must not be earlier than the last sample time.
    fn next_sample_time(&self) -> Option<f64>;
    /// Take the sample at `snap.t` (equal to the time last returned by `next_sample_time`).
    fn observe(&mut self, snap: &Snapshot<'_>);
    /// The arrays its next sample reads (the default: all); the others are empty in the
    /// snapshot it is handed.
    fn needs(&self) -> Needs {
        Needs::ALL
    }
    /// Everything the observer has accumulated, as bytes for a checkpoint
    /// ([`crate::sim::run::RunCheckpoint`]); `None` (the default): it cannot be checkpointed.
    fn save_state(&self) -> Option<Vec<u8>> {
        None
    }
    /// Continue from the bytes of [`Observer::save_state`] of an observer built with the same
    /// configuration; an error says why they do not fit.
    fn restore_state(&mut self, _bytes: &[u8]) -> Result<(), String> {
        Err("this observer keeps no checkpoint".into())
    }
}

/// MessagePack bytes of an observer's state (the encoding of [`Observer::save_state`]).
pub fn encode_state<T: serde::Serialize>(state: &T) -> Vec<u8> {
    rmp_serde::to_vec_named(state).expect("observer states serialise")
}

/// The state of [`encode_state`] back.
pub fn decode_state<T: serde::de::DeserializeOwned>(bytes: &[u8]) -> Result<T, String> {
    rmp_serde::from_slice(bytes).map_err(|e| format!("observer state: {e}"))
}

/// An observer that records the times it was called at, and the state of a few particles
/// (for tests of the hook).
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Recorder {
    /// Sample interval.
    pub dt: f64,
    /// Number of samples wanted.
    pub count: usize,
    /// Recorded (t, unwrapped position of particle 0, velocity of particle 0).
    pub samples: Vec<(f64, [f64; 3], [f64; 3])>,
    /// Total momentum at each sample.
    pub momentum: Vec<[f64; 3]>,
}

impl Recorder {
    /// Sample every `dt`, `count` times, starting at t = 0.
    pub fn new(dt: f64, count: usize) -> Self {
        Recorder {
            dt,
            count,
            samples: Vec::new(),
            momentum: Vec::new(),
        }
    }
}

impl Observer for Recorder {
    fn next_sample_time(&self) -> Option<f64> {
        (self.samples.len() < self.count).then_some(self.samples.len() as f64 * self.dt)
    }
    fn needs(&self) -> Needs {
        Needs {
            pos: false,
            ..Needs::ALL
        }
    }
    fn observe(&mut self, snap: &Snapshot<'_>) {
        self.samples.push((snap.t, snap.unwrapped[0], snap.vel[0]));
        let mut p = [0.0; 3];
        for v in snap.vel {
            for k in 0..3 {
                p[k] += v[k];
            }
        }
        self.momentum.push(p);
    }
    fn save_state(&self) -> Option<Vec<u8>> {
        Some(encode_state(self))
    }
    fn restore_state(&mut self, bytes: &[u8]) -> Result<(), String> {
        *self = decode_state(bytes)?;
        Ok(())
    }
}
