//! `step()` never touches the heap: a counting global allocator over a 100-step TSOV closed
//! loop toward (4, 0), after construction.
// Matrix code reads best with explicit row/column counters.
#![allow(clippy::needless_range_loop)]

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

use common::fish::{Fish, FishController};
use tsov_runtime::integrator::Rk4;

struct Counting;

thread_local! {
    /// Counting is per thread so the test harness's own threads cannot add to the count
    /// (const-initialised: reading it never allocates).
    static COUNTING: Cell<bool> = const { Cell::new(false) };
}
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

// `unsafe_code` is forbidden in the library; a global allocator is an `unsafe impl` by
// definition, and this test is the one place that needs one.
#[allow(unsafe_code)]
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.with(Cell::get) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` came from `System.alloc` with this layout.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if COUNTING.with(Cell::get) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn step_allocates_nothing_over_a_closed_loop() {
    let mut ctl = FishController::new();
    ctl.set_target(&[4.0, 0.0]).unwrap();
    let mut x = [0.0; 6];
    let p = [4.0, 0.0];
    let mut steps = 0;
    let mut iterations = 0;
    for _ in 0..100 {
        COUNTING.with(|c| c.set(true));
        let step = ctl.step(&x);
        COUNTING.with(|c| c.set(false));
        let step = step.unwrap();
        steps += 1;
        iterations += step.iterations;
        Rk4::integrate(&Fish, &mut x, &step.u, &p, 1.0, 100);
    }
    let n = ALLOCATIONS.load(Ordering::SeqCst);
    println!("{steps} steps, {iterations} SQP iterations, {n} allocations");
    // Guard against a vacuous pass: the solver really worked.
    assert!(iterations >= steps);
    assert_eq!(n, 0, "step() allocated {n} times over {steps} steps");
}
