//! Event queues over particles: each particle has exactly one key (the time of its next event),
//! and the queue yields the particle with the smallest key, ties broken by the smaller index, so
//! every implementation pops the same sequence and trajectories are bit-identical.

const NIL: u32 = u32::MAX;

/// Complete binary tournament tree (Marín, Risso & Cordero 1993): leaf i holds particle i, each
/// internal node the winner (earliest key) of its children. O(log N) per update, no allocation.
#[derive(Debug, Clone)]
pub struct TreeQueue {
    leaves: usize,
    keys: Vec<f64>,
    tree: Vec<u32>,
}

impl TreeQueue {
    /// A queue for `n` particles, all keys +∞.
    pub fn new(n: usize) -> Self {
        let leaves = n.next_power_of_two().max(2);
        let mut q = TreeQueue {
            leaves,
            keys: vec![f64::INFINITY; leaves],
            tree: vec![0; 2 * leaves],
        };
        for i in 0..leaves {
            q.tree[leaves + i] = i as u32;
        }
        q.rebuild_all();
        q
    }

    #[inline(always)]
    fn winner(&self, a: u32, b: u32) -> u32 {
        let (ka, kb) = (self.keys[a as usize], self.keys[b as usize]);
        if kb < ka || (kb == ka && b < a) { b } else { a }
    }

    fn rebuild_all(&mut self) {
        for node in (1..self.leaves).rev() {
            self.tree[node] = self.winner(self.tree[2 * node], self.tree[2 * node + 1]);
        }
    }

    /// Set the key of particle `i`.
    #[inline]
    pub fn update(&mut self, i: usize, key: f64) {
        self.keys[i] = key;
        let mut node = (self.leaves + i) >> 1;
        while node >= 1 {
            self.tree[node] = self.winner(self.tree[2 * node], self.tree[2 * node + 1]);
            node >>= 1;
        }
    }

    /// Replace all keys at once (O(N)).
    pub fn rebuild(&mut self, keys: impl Iterator<Item = f64>) {
        for (k, v) in self.keys.iter_mut().zip(keys) {
            *k = v;
        }
        self.rebuild_all();
    }

    /// The earliest (key, particle).
    #[inline]
    pub fn min(&mut self) -> (f64, usize) {
        let i = self.tree[1] as usize;
        (self.keys[i], i)
    }
}

/// Calendar queue after Paul (J. Comput. Phys. 221, 615 (2007)): time is cut into buckets
/// ("days") of width w; the buckets of the current "year" hold intrusive doubly linked lists,
/// later events wait in an overflow list that is re-bucketed once per year. The current day's
/// bucket is scanned linearly for its earliest entry. O(1) amortised per update.
///
/// Each particle's key and links share one 16-byte [`Entry`], so an update or a scan step
/// touches one cache line per particle instead of one per array.
#[derive(Debug, Clone)]
pub struct CalendarQueue {
    entries: Vec<Entry>,
    head: Vec<u32>,
    nbuckets: usize,
    mask: u64,
    inv_width: f64,
    /// Current day (absolute bucket number).
    cur: u64,
    /// First day after the current year.
    year_end: u64,
}

/// One particle's place in the calendar: its key and its neighbours in its bucket's list.
#[derive(Debug, Clone, Copy)]
#[repr(C, align(16))]
struct Entry {
    key: f64,
    next: u32,
    /// The previous particle in the list, or [`HEAD`] | bucket for the first one.
    prev: u32,
}

/// Marks a `prev` link that names the bucket whose list the entry heads (low bits).
const HEAD: u32 = 1 << 31;

impl CalendarQueue {
    /// A queue for `n` particles, all keys +∞, with bucket width `width`.
    pub fn new(n: usize, width: f64) -> Self {
        let nbuckets = n.next_power_of_two().max(2);
        assert!(
            nbuckets < HEAD as usize,
            "calendar queue: too many particles"
        );
        let mut q = CalendarQueue {
            entries: vec![
                Entry {
                    key: f64::INFINITY,
                    next: NIL,
                    prev: HEAD,
                };
                n
            ],
            head: vec![NIL; nbuckets + 1],
            nbuckets,
            mask: nbuckets as u64 - 1,
            inv_width: 1.0 / width,
            cur: 0,
            year_end: nbuckets as u64,
        };
        q.rebuild_with_width(std::iter::repeat_n(f64::INFINITY, n), width);
        q
    }

    #[inline(always)]
    fn day(&self, t: f64) -> u64 {
        // Saturating float→int conversion: +∞ and huge times land on u64::MAX (overflow list).
        (t * self.inv_width) as u64
    }

    #[inline(always)]
    fn link(&mut self, i: usize) {
        // A key before the current day (possible right after a rebuild, whose current day is
        // that of the earliest key, not of the present) joins the current bucket, which is
        // scanned for its true minimum anyway.
        let d = self.day(self.entries[i].key).max(self.cur);
        let b = if d < self.year_end {
            (d & self.mask) as usize
        } else {
            self.nbuckets
        };
        let h = self.head[b];
        self.entries[i].next = h;
        self.entries[i].prev = HEAD | b as u32;
        if h != NIL {
            self.entries[h as usize].prev = i as u32;
        }
        self.head[b] = i as u32;
    }

    #[inline(always)]
    fn unlink(&mut self, i: usize) {
        let Entry {
            next: nx, prev: p, ..
        } = self.entries[i];
        if p & HEAD == 0 {
            self.entries[p as usize].next = nx;
        } else {
            self.head[(p & !HEAD) as usize] = nx;
        }
        if nx != NIL {
            self.entries[nx as usize].prev = p;
        }
    }

    /// Set the key of particle `i`. Keys earlier than the current day are filed in the current
    /// bucket, so any key not earlier than the last one returned by [`CalendarQueue::min`] is
    /// found in order.
    #[inline]
    pub fn update(&mut self, i: usize, key: f64) {
        self.unlink(i);
        self.entries[i].key = key;
        self.link(i);
    }

    /// Replace all keys and choose a new bucket width (O(N)).
    pub fn rebuild_with_width(&mut self, keys: impl Iterator<Item = f64>, width: f64) {
        self.inv_width = 1.0 / width;
        for (e, v) in self.entries.iter_mut().zip(keys) {
            e.key = v;
        }
        let tmin = self.min_key();
        self.cur = if tmin.is_finite() {
            self.day(tmin.max(0.0))
        } else {
            0
        };
        self.year_end = (self.cur & !self.mask) + self.nbuckets as u64;
        self.head.iter_mut().for_each(|h| *h = NIL);
        // Link in reverse so each list is in index order (irrelevant for correctness).
        for i in (0..self.entries.len()).rev() {
            self.link(i);
        }
    }

    /// The smallest key of all (O(N)).
    fn min_key(&self) -> f64 {
        self.entries
            .iter()
            .map(|e| e.key)
            .fold(f64::INFINITY, f64::min)
    }

    /// A particle whose event probably comes right after that of `best` (the key just returned
    /// by [`CalendarQueue::min`]): another entry of the current bucket, else the head of the
    /// next one. Only a hint for prefetching; `None` if both are empty.
    #[inline(always)]
    pub fn likely_next(&self, best: usize) -> Option<usize> {
        let b = (self.cur & self.mask) as usize;
        let h = self.head[b];
        let j = if h as usize != best {
            h
        } else {
            self.entries[best].next
        };
        let j = if j == NIL {
            self.head[((self.cur + 1) & self.mask) as usize]
        } else {
            j
        };
        (j != NIL).then_some(j as usize)
    }

    /// Move overflow entries that fall into the (new) current year into their buckets.
    fn rebucket_overflow(&mut self) {
        let mut i = self.head[self.nbuckets];
        while i != NIL {
            let nx = self.entries[i as usize].next;
            if self.day(self.entries[i as usize].key) < self.year_end {
                self.unlink(i as usize);
                self.link(i as usize);
            }
            i = nx;
        }
    }

    /// The earliest (key, particle).
    #[inline]
    pub fn min(&mut self) -> (f64, usize) {
        loop {
            let b = (self.cur & self.mask) as usize;
            let mut i = self.head[b];
            if i != NIL {
                let mut best = i as usize;
                let mut kb = self.entries[best].key;
                i = self.entries[best].next;
                while i != NIL {
                    let j = i as usize;
                    let kj = self.entries[j].key;
                    if kj < kb || (kj == kb && j < best) {
                        best = j;
                        kb = kj;
                    }
                    i = self.entries[j].next;
                }
                return (kb, best);
            }
            self.cur += 1;
            if self.cur == self.year_end {
                self.year_end += self.nbuckets as u64;
                if self.head[self.nbuckets] == NIL {
                    // Nothing anywhere: every key is +∞ (cannot happen in a running simulation).
                    if self.entries.iter().all(|e| !e.key.is_finite()) {
                        return (f64::INFINITY, 0);
                    }
                }
                self.rebucket_overflow();
                // Skip empty years quickly: jump to the earliest overflow day.
                if self.head.iter().take(self.nbuckets).all(|&h| h == NIL) {
                    let tmin = self.min_key();
                    if !tmin.is_finite() {
                        return (f64::INFINITY, 0);
                    }
                    self.cur = self.day(tmin);
                    self.year_end = (self.cur & !self.mask) + self.nbuckets as u64;
                    self.rebucket_overflow();
                }
            }
        }
    }
}

/// The queue the engine uses, chosen at run time.
#[derive(Debug, Clone)]
pub enum Queue {
    /// Tournament tree.
    Tree(TreeQueue),
    /// Calendar queue.
    Calendar(CalendarQueue),
}

impl Queue {
    /// Set the key of particle `i`.
    #[inline(always)]
    pub fn update(&mut self, i: usize, key: f64) {
        match self {
            Queue::Tree(q) => q.update(i, key),
            Queue::Calendar(q) => q.update(i, key),
        }
    }

    /// A particle whose event probably follows that of `best` (calendar queue only; a hint for
    /// prefetching, [`CalendarQueue::likely_next`]).
    #[inline(always)]
    pub fn likely_next(&self, best: usize) -> Option<usize> {
        match self {
            Queue::Tree(_) => None,
            Queue::Calendar(q) => q.likely_next(best),
        }
    }

    /// The earliest (key, particle).
    #[inline(always)]
    pub fn min(&mut self) -> (f64, usize) {
        match self {
            Queue::Tree(q) => q.min(),
            Queue::Calendar(q) => q.min(),
        }
    }

    /// Replace all keys; `width` is the calendar's new bucket width.
    pub fn rebuild(&mut self, keys: &[f64], width: f64) {
        match self {
            Queue::Tree(q) => q.rebuild(keys.iter().copied()),
            Queue::Calendar(q) => q.rebuild_with_width(keys.iter().copied(), width),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// The calendar's guess of the next particle (a prefetch hint) is never the popped one, and
    /// with about two events per bucket, as the engine files them, it is the particle popped
    /// next in most steps (0.61 of them here).
    #[test]
    fn likely_next_guesses_the_next_pop_mostly() {
        let n = 4096;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let keys: Vec<f64> = (0..n).map(|_| rng.random::<f64>() * n as f64).collect();
        // Two events per bucket: the width is twice the mean spacing of the keys.
        let mut cal = CalendarQueue::new(n, 2.0);
        cal.rebuild_with_width(keys.iter().copied(), 2.0);
        let (mut hits, steps) = (0, 20000);
        let mut guess = None;
        for _ in 0..steps {
            let (k, i) = cal.min();
            hits += (guess == Some(i)) as usize;
            guess = cal.likely_next(i);
            assert_ne!(guess, Some(i));
            // Exponential waiting times with mean n: the steady state of a run.
            let nk = k - rng.random::<f64>().ln() * n as f64;
            cal.update(i, nk);
        }
        let rate = hits as f64 / steps as f64;
        assert!(rate > 0.5, "guessed the next pop in {rate:.2} of the steps");
        let empty = CalendarQueue::new(8, 1.0);
        assert_eq!(empty.likely_next(0), None);
    }

    /// Both queues pop the same sequence as a plain sort (DynamO's sorter test, event_sorters_test).
    #[test]
    fn queues_agree_with_a_reference_sort() {
        let n = 1000;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        // All keys ≥ 1, so that a key at half the earliest lies many days before the current one.
        let mut keys: Vec<f64> = (0..n).map(|_| 1.0 + rng.random::<f64>() * 10.0).collect();
        // Some exact ties and some infinities.
        keys[5] = keys[6];
        keys[7] = f64::INFINITY;
        let mut tree = TreeQueue::new(n);
        let mut cal = CalendarQueue::new(n, 0.02);
        tree.rebuild(keys.iter().copied());
        cal.rebuild_with_width(keys.iter().copied(), 0.02);
        let mut now = 0.0;
        // After a rebuild the current day is that of the earliest key; a later update may still
        // fall before it (the engine's global slot right after set-up).
        let early = 0.5 * keys.iter().copied().fold(f64::INFINITY, f64::min);
        keys[11] = early;
        tree.update(11, early);
        cal.update(11, early);
        for step in 0..20000 {
            let reference = keys
                .iter()
                .enumerate()
                .min_by(|a, b| a.1.partial_cmp(b.1).unwrap().then(a.0.cmp(&b.0)))
                .map(|(i, &k)| (k, i))
                .unwrap();
            assert_eq!(tree.min(), reference, "tree at step {step}");
            assert_eq!(cal.min(), reference, "calendar at step {step}");
            let (k, i) = reference;
            now = k.max(now);
            // Reschedule the popped particle and, sometimes, another one.
            let nk = now + rng.random::<f64>().powi(3) * 30.0;
            keys[i] = nk;
            tree.update(i, nk);
            cal.update(i, nk);
            if step % 3 == 0 {
                let j = rng.random_range(0..n);
                let nk = now + rng.random::<f64>() * 2.0;
                keys[j] = nk;
                tree.update(j, nk);
                cal.update(j, nk);
            }
        }
    }
}
