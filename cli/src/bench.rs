//! `tsov bench`: closed-loop step timings of the generated controller and the reference
//! solver on the same states, with heap allocations counted around every generated `step()`.
//!
//! For each of the paper's 8 targets, the generated TSOV controller flies a closed loop on
//! the averaged plant; every state it measures is then replayed through the reference
//! controller (its own supervisor and warm start), so both solvers are timed on the same
//! steps. Times are wall clock on a shared machine: quote medians, not single runs.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Instant;

use clap::Args;
use serde_json::json;
use tsov_sim::experiments::{PAPER_TARGETS, PlantKind};
use tsov_sim::nmpc::{self, Config, ReferenceNmpc};
use tsov_sim::{FeedbackController, WaterCurrent};

use crate::commands::{CliError, ConfigArg};

/// Counts heap allocations while `COUNTING` is set.
struct CountingAllocator;

static COUNTING: AtomicBool = AtomicBool::new(false);
static ALLOCATIONS: AtomicU64 = AtomicU64::new(0);

// A global allocator is an `unsafe impl` by definition; it forwards to the system allocator
// unchanged and only counts.
#[allow(unsafe_code)]
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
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
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

/// Arguments of `tsov bench`.
#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
    /// Problem configuration.
    #[arg(long, value_enum, default_value = "paper")]
    pub config: ConfigArg,
    /// Control steps per closed loop.
    #[arg(long, default_value_t = 100)]
    pub steps: usize,
    /// Replay the states through the reference solver on only the first `K` targets
    /// (the reference takes ~0.1–1 s per step); 0 skips it.
    #[arg(long, default_value_t = 8)]
    pub reference_targets: usize,
}

/// Median, p99 and max of `v` (µs), nearest-rank percentiles.
fn percentiles(v: &mut [f64]) -> (f64, f64, f64) {
    if v.is_empty() {
        return (f64::NAN, f64::NAN, f64::NAN);
    }
    v.sort_by(f64::total_cmp);
    let rank = |q: f64| {
        let i = ((q * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1;
        v[i]
    };
    (rank(0.5), rank(0.99), v[v.len() - 1])
}

/// `tsov bench`.
pub fn bench_cmd(a: &BenchArgs) -> Result<(), CliError> {
    let config: Config = a.config.into();
    let mut gen_us = Vec::new();
    let mut gen_converged = 0usize;
    let mut ref_us = Vec::new();
    let mut ref_converged = 0usize;
    let mut allocations = 0u64;
    let mut steps_counted = 0u64;
    // Reference vs generated on the same states, for the ratio.
    let mut paired_gen = Vec::new();
    let mut paired_ref = Vec::new();

    for (ti, &target) in PAPER_TARGETS.iter().enumerate() {
        let mut ctl = nmpc::build_generated("tsov", config).map_err(|e| CliError::Usage(e.0))?;
        ctl.set_target(target[0], target[1])
            .map_err(|e| CliError::Run(e.to_string()))?;
        let mut plant = PlantKind::Averaged.make(WaterCurrent::default());
        plant.reset([0.0; 6]);
        let mut states = Vec::with_capacity(a.steps);
        let mut times = Vec::with_capacity(a.steps);
        for _ in 0..a.steps {
            let x = plant.state();
            states.push(x);
            let before = ALLOCATIONS.load(Ordering::Relaxed);
            COUNTING.store(true, Ordering::Relaxed);
            let t0 = Instant::now();
            let step = ctl.step(&x);
            let dt = t0.elapsed().as_secs_f64() * 1e6;
            COUNTING.store(false, Ordering::Relaxed);
            allocations += ALLOCATIONS.load(Ordering::Relaxed) - before;
            steps_counted += 1;
            let step = step.map_err(|e| CliError::Run(format!("step failed: {e}")))?;
            if step.status.is_converged() {
                gen_converged += 1;
            }
            times.push(dt);
            plant.advance(step.u, 1.0);
        }
        if ti < a.reference_targets {
            let mut reference =
                ReferenceNmpc::new("tsov", config).map_err(|e| CliError::Run(e.0))?;
            reference.set_target(target[0], target[1]);
            for (k, x) in states.iter().enumerate() {
                let d = reference.control(k as f64, x);
                if d.converged {
                    ref_converged += 1;
                }
                ref_us.push(d.solve_us);
                paired_ref.push(d.solve_us);
                paired_gen.push(times[k]);
            }
        }
        gen_us.extend(times);
    }

    let n_gen = gen_us.len();
    let n_ref = ref_us.len();
    let (g50, g99, gmax) = percentiles(&mut gen_us);
    let (r50, r99, rmax) = percentiles(&mut ref_us);
    let (pg50, _, _) = percentiles(&mut paired_gen);
    let (pr50, _, _) = percentiles(&mut paired_ref);
    let out = json!({
        "config": config.name(),
        "targets": PAPER_TARGETS.len(),
        "steps_per_target": a.steps,
        "generated": {
            "median_us": g50, "p99_us": g99, "max_us": gmax,
            "converged_fraction": gen_converged as f64 / n_gen.max(1) as f64,
            "steps": n_gen,
        },
        "reference": {
            "median_us": r50, "p99_us": r99, "max_us": rmax,
            "converged_fraction": if n_ref == 0 { f64::NAN } else { ref_converged as f64 / n_ref as f64 },
            "steps": n_ref,
        },
        "ratio_reference_over_generated": pr50 / pg50,
        "allocations_per_step": allocations as f64 / steps_counted.max(1) as f64,
        "workspace_bytes": std::mem::size_of::<nmpc::FishController>(),
    });
    if a.json {
        let text = serde_json::to_string_pretty(&out).map_err(|e| CliError::Run(e.to_string()))?;
        crate::commands::print_out(&text)?;
    } else {
        println!(
            "generated: median {g50:.1} µs, p99 {g99:.1} µs, max {gmax:.1} µs over {n_gen} steps"
        );
        println!(
            "reference: median {r50:.1} µs, p99 {r99:.1} µs, max {rmax:.1} µs over {n_ref} steps"
        );
        println!(
            "ratio (median, same steps): {:.0}x; allocations per step: {}",
            pr50 / pg50,
            allocations as f64 / steps_counted.max(1) as f64
        );
    }
    Ok(())
}
