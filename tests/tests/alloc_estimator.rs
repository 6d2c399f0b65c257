//! The generated estimator's `predict` and `update` never touch the heap (counted by a
//! global allocator over 200 periods, accepted and rejected measurements alike).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

use tsov_generated::robotic_fish_ekf::{Estimator, NX};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    // Per thread: the test harness's own threads may allocate while this one counts.
    static COUNTING: Cell<bool> = const { Cell::new(false) };
}

fn counting() -> bool {
    COUNTING.try_with(Cell::get).unwrap_or(false)
}

// A global allocator is an `unsafe impl` by definition; it forwards unchanged and only counts.
#[allow(unsafe_code)]
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if counting() {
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
        if counting() {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn predict_and_update_allocate_nothing_over_200_periods() {
    let mut f = Estimator::new();
    f.set_state_diag(&[0.0; NX], &[0.05; NX]).unwrap();
    let (mut accepted, mut refused) = (0, 0);
    COUNTING.set(true);
    for k in 0..200 {
        let t = k as f64;
        f.predict(&[0.3, 0.05 * (0.1 * t).sin()]).unwrap();
        let s = *f.state();
        // Every 7th measurement is an outlier, every 11th is not finite.
        let z = if k % 11 == 0 {
            [f64::NAN, s[1], s[2]]
        } else if k % 7 == 0 {
            [s[0] + 10.0, s[1], s[2]]
        } else {
            [
                s[0] + 0.001 * (t * 1.3).sin(),
                s[1] + 0.001 * (t * 0.7).cos(),
                s[2],
            ]
        };
        match f.update(&z) {
            Ok(_) => accepted += 1,
            Err(_) => refused += 1,
        }
    }
    COUNTING.set(false);
    assert_eq!(
        ALLOCATIONS.load(Ordering::Relaxed),
        0,
        "the estimator allocated"
    );
    assert!(
        accepted > 150 && refused > 40,
        "accepted {accepted}, refused {refused}"
    );
}
