//! Memory per run: the integration binary counts what each thread allocates, so a test can
//! check that a run without series allocates nothing proportional to its length (issue 15:
//! batches, tunings and Monte Carlo studies run millions of them).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

/// The system allocator, counting the bytes each thread asks for.
pub struct Counting;

thread_local! {
    static ALLOCATED: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCATED.try_with(|a| a.set(a.get() + layout.size()));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let _ = ALLOCATED.try_with(|a| a.set(a.get() + new_size.saturating_sub(layout.size())));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

/// Bytes this thread allocated while `f` ran.
fn allocated_by<T>(f: impl FnOnce() -> T) -> (usize, T) {
    let before = ALLOCATED.with(Cell::get);
    let out = f();
    (ALLOCATED.with(Cell::get) - before, out)
}

#[test]
fn a_run_without_series_allocates_nothing_proportional_to_its_length() {
    use ridelab_model::{presets, sim::run_with, Mode};
    for (name, mut s) in [("case1", presets::case1()), ("driveway", presets::driveway())] {
        for mode in Mode::ALL {
            let mut bytes = Vec::new();
            for duration in [4.0, 16.0] {
                s.sim.duration = duration;
                // Once to warm what a thread keeps between runs (the last road table).
                let _ = run_with(&s, mode, false).unwrap();
                let (b, r) = allocated_by(|| run_with(&s, mode, false).unwrap());
                assert!(r.series.t.is_empty(), "no series kept");
                bytes.push(b);
            }
            // Four times the length: the same allocations, give or take a few small buffers.
            assert!(bytes[1] <= bytes[0] + 1024, "{name} {mode:?}: {} bytes at 4 s, {} at 16 s", bytes[0], bytes[1]);
            assert!(bytes[1] < 64 * 1024, "{name} {mode:?}: {} bytes for a 16-s run", bytes[1]);
        }
    }
    // The counter counts: a run with its series allocates in proportion to them.
    let s = presets::case1();
    let (with_series, _) = allocated_by(|| ridelab_model::run(&s, Mode::Arc).unwrap());
    assert!(with_series > 8 * 2000 * 14, "{with_series} bytes with the series");
}
