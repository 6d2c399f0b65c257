//! The generated fish controller's `step()` never touches the heap (counted by a global
//! allocator over a 100-step closed loop on the averaged plant, after construction), and a
//! non-finite measurement returns `Err` and changes nothing.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

use tsov_fish::Plant;
use tsov_fish::plant::AveragedPlant;
use tsov_generated::robotic_fish as fish;
use tsov_runtime::{Model, StepError};

const LO: [f64; 2] = <fish::Model as Model<6, 2, { fish::NP }, { fish::NY }, { fish::NH }>>::U_LO;
const HI: [f64; 2] = <fish::Model as Model<6, 2, { fish::NP }, { fish::NY }, { fish::NH }>>::U_HI;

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
fn generated_step_allocates_nothing_over_a_100_step_closed_loop() {
    for target in [[4.0, 0.0], [-4.0, 4.0], [0.0, -4.0]] {
        let mut ctl = Box::new(fish::Controller::new());
        ctl.set_target(target[0], target[1]).unwrap();
        let mut plant = AveragedPlant::new();
        plant.reset([0.0; 6]);
        let mut steps = 0;
        let before = ALLOCATIONS.load(Ordering::Relaxed);
        for _ in 0..100 {
            let x = plant.state();
            COUNTING.with(|c| c.set(true));
            let step = ctl.step(&x);
            COUNTING.with(|c| c.set(false));
            let step = step.unwrap();
            for (j, u) in step.u.iter().enumerate() {
                assert!((LO[j]..=HI[j]).contains(u), "input {j} = {u} out of bounds");
            }
            plant.advance(step.u, 1.0);
            steps += 1;
        }
        let allocations = ALLOCATIONS.load(Ordering::Relaxed) - before;
        assert_eq!(steps, 100, "nothing was stepped");
        assert_eq!(
            allocations, 0,
            "{allocations} heap allocations in 100 steps toward {target:?}"
        );
    }
}

#[test]
fn non_finite_measurement_is_an_error_and_changes_nothing() {
    let mut ctl = fish::Controller::new();
    ctl.set_target(4.0, -4.0).unwrap();
    ctl.step(&[0.0; 6]).unwrap();
    let (w, mode, params) = (*ctl.inspect().controls(), ctl.mode(), *ctl.params());
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        for i in 0..6 {
            let mut x = [0.1, -0.2, 0.3, 0.05, 0.0, 0.01];
            x[i] = bad;
            assert_eq!(
                ctl.step(&x),
                Err(StepError::NonFiniteState),
                "x[{i}] = {bad}"
            );
            assert_eq!(*ctl.inspect().controls(), w);
            assert_eq!(ctl.mode(), mode);
            assert_eq!(*ctl.params(), params);
        }
    }
}
