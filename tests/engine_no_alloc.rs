//! The event loop does not allocate: a counting global allocator sees zero allocations while a
//! driven, inelastic engine runs (after set-up), with the calendar and the tree queue.

use granfluid::sim::{Engine, QueueKind, SimParams};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn event_loop_does_not_allocate() {
    for queue in [QueueKind::Calendar, QueueKind::Tree] {
        let mut p = SimParams::new(2000, 0.3, 0.8, 1);
        p.queue = queue;
        let mut e = Engine::new(&p).unwrap();
        e.begin_phase();
        e.run(1.0, &mut []);
        e.set_dynamics(0.8, Some((granfluid::theory::xi0_sq(0.3, 0.8, 1.0), 5.0)))
            .unwrap();
        e.begin_phase();
        e.run(1.0, &mut []);
        let before = ALLOCS.load(Ordering::Relaxed);
        e.run(10.0, &mut []);
        let after = ALLOCS.load(Ordering::Relaxed);
        let s = e.stats();
        assert!(
            s.collisions > 50_000 && s.kicks > 10_000 && s.hull_exits > 50_000 && s.syncs >= 10,
            "{s:?}"
        );
        assert_eq!(
            after - before,
            0,
            "{queue:?}: {} allocations in the event loop",
            after - before
        );
    }
}
