//! `tsov bench`: closed-loop step timings of the generated controller (converged SQP and RTI),
//! the reference solver and OpEn's PANOC on the same states, with heap allocations counted
//! around every generated `step()`.
//!
//! For each of the paper's 8 targets, the generated TSOV controller (converged SQP) flies a
//! closed loop on the averaged plant; every state it measures is then replayed through the
//! reference controller (its own supervisor and warm start) and through PANOC
//! (`optimization_engine`, on the same OCP: the same generated cost and its gradient from the
//! generated sensitivities, the same input bounds, the mode the SQP's supervisor chose, warm
//! started from its own previous solution shifted), so all three are timed on the same steps.
//! The RTI controller flies its own closed loop (its trajectory differs), reported with its
//! closed-loop result. Times are wall clock on a shared machine: quote medians, not single
//! runs. Instruction counts, which are repeatable on a shared machine, come from callgrind: when
//! `valgrind` is on `PATH` the bench runs itself under it (the hidden `--callgrind-workload`)
//! on the same closed loops and counts the instructions inside `Controller::step` only.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::RefCell;
use std::path::Path;
use std::process::Command;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Instant;

use clap::Args;
use optimization_engine::constraints::Rectangle;
use optimization_engine::panoc::{PANOCCache, PANOCOptimizer};
use optimization_engine::{Problem, SolverError};
use serde_json::json;
use tsov_fish::experiments::{PAPER_TARGETS, PlantKind};
use tsov_fish::nmpc::{Config, ReferenceNmpc};
use tsov_fish::{FeedbackController, WaterCurrent};
use tsov_runtime::{DynController, Settings};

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
    /// Refused: this command is specific to the robotic fish study (a clear message instead
    /// of clap's "unexpected argument").
    #[arg(long, hide = true, value_name = "FILE")]
    pub spec: Option<std::path::PathBuf>,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
    /// Problem configuration.
    #[arg(long, value_enum, default_value = "paper")]
    pub config: ConfigArg,
    /// Control steps per closed loop, 1 to 100000.
    #[arg(long, allow_negative_numbers = true, default_value_t = 100,
          value_parser = crate::args::count(1, crate::args::MAX_BENCH_STEPS))]
    pub steps: usize,
    /// Replay the states through the reference solver on only the first `K` targets, 0 to 8
    /// (the reference takes ~0.1–1 s per step); 0 skips it.
    #[arg(long, allow_negative_numbers = true, default_value_t = 8,
          value_parser = crate::args::count(0, 8))]
    pub reference_targets: usize,
    /// Replay the states through OpEn's PANOC on only the first `K` targets, 0 to 8; 0 skips
    /// it.
    #[arg(long, allow_negative_numbers = true, default_value_t = 8,
          value_parser = crate::args::count(0, 8))]
    pub panoc_targets: usize,
    /// PANOC tolerance on `‖u − T_γ(u)‖` (its fixed-point residual, in input units: the
    /// same quantity and value as the SQP's `tol_step`), in [1e-14, 1].
    #[arg(long, allow_negative_numbers = true, default_value_t = 1e-10,
          value_parser = crate::args::real(1e-14, crate::args::Low::Closed, 1.0, ""))]
    pub panoc_tol: f64,
    /// PANOC iteration limit per step, 1 to 1000000.
    #[arg(long, allow_negative_numbers = true, default_value_t = 20_000,
          value_parser = crate::args::count(1, 1_000_000))]
    pub panoc_max_iter: usize,
    /// Count the instructions inside `Controller::step` with callgrind (when `valgrind` is on
    /// `PATH`) over the 8 targets × this many steps (0 to 100000), converged SQP and RTI; 0
    /// skips it.
    #[arg(long, allow_negative_numbers = true, default_value_t = 40,
          value_parser = crate::args::count(0, crate::args::MAX_BENCH_STEPS))]
    pub instruction_steps: usize,
    /// Internal: run only the generated closed loops of this mode for the 8 targets ×
    /// `--steps` steps and print the step count: the workload the bench runs under callgrind.
    #[arg(long, value_enum, hide = true)]
    pub callgrind_workload: Option<LoopMode>,
}

/// The generated controller's two modes the bench flies.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum LoopMode {
    /// Converged SQP (the runtime's default settings).
    Sqp,
    /// Real-time iteration: one SQP iteration per step.
    Rti,
}

impl LoopMode {
    fn name(self) -> &'static str {
        match self {
            LoopMode::Sqp => "sqp",
            LoopMode::Rti => "rti",
        }
    }

    fn settings(self) -> Settings {
        Settings {
            rti: self == LoopMode::Rti,
            ..Settings::default()
        }
    }
}

/// The function whose instructions the callgrind workload counts (callgrind's
/// `--toggle-collect` pattern): `DynController::step`, which the bench calls through the
/// trait object (so it is a function of its own) and which only checks the slice lengths and
/// forwards to `Controller::step`. It is named rather than `Controller::step` itself because
/// the compiler may inline that into this wrapper, and a pattern matching both would toggle
/// twice on a nested call and switch the counting off inside the solver.
const STEP_PATTERN: &str = "*as tsov_runtime::controller::dynamic::DynController>::step";

/// Instructions per `DynController::step` counted by callgrind over a workload.
struct InstructionCount {
    per_step: f64,
    steps: usize,
}

/// Runs `tsov bench --callgrind-workload MODE` under callgrind and reads the instruction total
/// of the collected function from its output file. `Err` carries why it could not (no valgrind,
/// a failed run, an unreadable file), reported in the JSON instead of a number.
fn count_instructions(
    config: Config,
    mode: LoopMode,
    steps: usize,
) -> Result<InstructionCount, String> {
    let mode = mode.name();
    let exe = std::env::current_exe().map_err(|e| format!("own executable: {e}"))?;
    let out = std::env::temp_dir().join(format!(
        "tsov-bench-{}-{}-{mode}.callgrind",
        std::process::id(),
        config.name()
    ));
    let run = Command::new("valgrind")
        .arg("--tool=callgrind")
        .arg(format!("--toggle-collect={STEP_PATTERN}"))
        .arg(format!("--callgrind-out-file={}", out.display()))
        .arg(&exe)
        .args([
            "bench",
            "--config",
            config.name(),
            "--callgrind-workload",
            mode,
        ])
        .args(["--steps", &steps.to_string()])
        .output()
        .map_err(|e| format!("valgrind not runnable ({e}): instruction counts skipped"))?;
    let total = read_callgrind_total(&out);
    let _ = std::fs::remove_file(&out);
    if !run.status.success() {
        let stderr = String::from_utf8_lossy(&run.stderr);
        let last = stderr.lines().last().unwrap_or("");
        return Err(format!("callgrind run failed ({}): {last}", run.status));
    }
    let stdout = String::from_utf8_lossy(&run.stdout);
    let counted: usize = stdout
        .lines()
        .find_map(|l| l.strip_prefix("steps "))
        .and_then(|n| n.trim().parse().ok())
        .ok_or_else(|| format!("the workload printed no step count: {stdout}"))?;
    let total = total?;
    if counted == 0 || total == 0 {
        return Err(format!(
            "nothing counted ({total} instructions over {counted} steps): is `{STEP_PATTERN}` the step's symbol?"
        ));
    }
    Ok(InstructionCount {
        per_step: total as f64 / counted as f64,
        steps: counted,
    })
}

/// The `totals:` (or, without it, `summary:`) line of a callgrind output file: the events of
/// the collected functions only.
fn read_callgrind_total(path: &Path) -> Result<u64, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("callgrind output {}: {e}", path.display()))?;
    let field = |key: &str| {
        text.lines()
            .find_map(|l| l.strip_prefix(key))
            .and_then(|v| v.split_whitespace().next())
            .and_then(|v| v.parse::<u64>().ok())
    };
    field("totals:")
        .or_else(|| field("summary:"))
        .ok_or_else(|| format!("no totals in {}", path.display()))
}

/// The generated closed loops of one mode, nothing else: the process callgrind measures.
fn callgrind_workload(config: Config, mode: LoopMode, steps: usize) -> Result<(), CliError> {
    let settings = mode.settings();
    let mut counted = 0;
    for &target in PAPER_TARGETS.iter() {
        counted += closed_loop(config, settings, target, steps)?.us.len();
    }
    println!("steps {counted}");
    Ok(())
}

/// Whether this binary was compiled for x86-64 SIMD beyond the portable baseline (SSE2): the
/// counts and times depend on it (wider SIMD runs the same solve in fewer instructions).
fn build_features() -> serde_json::Value {
    json!({
        "arch": std::env::consts::ARCH,
        "avx": cfg!(target_feature = "avx"),
        "avx2": cfg!(target_feature = "avx2"),
        "fma": cfg!(target_feature = "fma"),
        "opt_level_release": !cfg!(debug_assertions),
    })
}

/// Median, p99 and max of `v` (µs), nearest-rank percentiles.
pub(crate) fn percentiles(v: &mut [f64]) -> (f64, f64, f64) {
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

/// A generated TSOV controller of `config` (boxed behind [`DynController`]; the fish's six
/// states and two inputs).
pub(crate) fn make_controller(config: Config) -> Result<Box<dyn DynController>, CliError> {
    let name = "tsov";
    let unknown = |_| CliError::Usage(format!("unknown controller `{name}`"));
    Ok(match config {
        Config::Paper => Box::new(
            tsov_generated::robotic_fish::Controller::new()
                .named(name)
                .map_err(unknown)?,
        ),
        Config::Default => Box::new(
            tsov_generated::robotic_fish_default::Controller::new()
                .named(name)
                .map_err(unknown)?,
        ),
        // The beat model's state carries the beat phase; the bench's closed loops and PANOC
        // comparison are written for the six-state fish.
        Config::Beat => {
            return Err(CliError::Usage(
                "`bench` measures the `paper` and `default` configurations; the `beat` \
                 configuration is measured by `sweep --config beat --plant periodic-whole`"
                    .into(),
            ));
        }
    })
}

/// A runtime error of the generated controller as the bench reports it.
pub(crate) fn run_error(e: impl std::fmt::Display) -> CliError {
    CliError::Run(e.to_string())
}

/// One generated closed loop toward `target`.
struct LoopRun {
    us: Vec<f64>,
    converged: usize,
    iterations: usize,
    /// SQP iterations of each step.
    step_iterations: Vec<f64>,
    allocations: u64,
    states: Vec<[f64; 6]>,
    modes: Vec<usize>,
    solutions: Vec<(Vec<f64>, f64)>,
    final_distance: f64,
}

fn closed_loop(
    config: Config,
    settings: Settings,
    target: [f64; 2],
    steps: usize,
) -> Result<LoopRun, CliError> {
    let mut ctl = make_controller(config)?;
    ctl.set_settings(settings).map_err(run_error)?;
    ctl.set_target(target[0], target[1]).map_err(run_error)?;
    let mut plant = PlantKind::Averaged.make(WaterCurrent::default());
    plant.reset([0.0; 6]);
    let mut run = LoopRun {
        us: Vec::with_capacity(steps),
        converged: 0,
        iterations: 0,
        step_iterations: Vec::with_capacity(steps),
        allocations: 0,
        states: Vec::with_capacity(steps),
        modes: Vec::with_capacity(steps),
        solutions: Vec::with_capacity(steps),
        final_distance: f64::NAN,
    };
    for _ in 0..steps {
        let x = plant.state();
        run.states.push(x);
        let before = ALLOCATIONS.load(Ordering::Relaxed);
        COUNTING.store(true, Ordering::Relaxed);
        let mut u = [0.0; 2];
        let t0 = Instant::now();
        let step = ctl.step(&x, &mut u);
        let dt = t0.elapsed().as_secs_f64() * 1e6;
        COUNTING.store(false, Ordering::Relaxed);
        run.allocations += ALLOCATIONS.load(Ordering::Relaxed) - before;
        let step = step.map_err(|e| CliError::Run(format!("step failed: {e}")))?;
        run.converged += usize::from(step.status.is_converged());
        run.iterations += step.iterations;
        run.step_iterations.push(step.iterations as f64);
        run.modes.push(ctl.mode());
        run.solutions.push((ctl.controls().to_vec(), step.cost));
        run.us.push(dt);
        plant.advance(u, 1.0);
    }
    let x = plant.state();
    run.final_distance = (x[0] - target[0]).hypot(x[1] - target[1]);
    Ok(run)
}

/// PANOC on the states of `run`, in the modes the SQP's supervisor chose.
struct PanocRun {
    us: Vec<f64>,
    converged: usize,
    iterations: Vec<f64>,
    /// `max |w_panoc − w_sqp|` per step.
    control_diff: Vec<f64>,
    /// `J_panoc / J_sqp − 1` per step.
    cost_rel: Vec<f64>,
}

fn panoc_replay(
    config: Config,
    target: [f64; 2],
    run: &LoopRun,
    tol: f64,
    max_iter: usize,
) -> Result<PanocRun, CliError> {
    let mut oracle = make_controller(config)?;
    oracle.set_target(target[0], target[1]).map_err(run_error)?;
    let nw = oracle.nw();
    let (u_lo, u_hi) = oracle.input_bounds();
    let lo: Vec<f64> = (0..nw).map(|i| u_lo[i % u_lo.len()]).collect();
    let hi: Vec<f64> = (0..nw).map(|i| u_hi[i % u_hi.len()]).collect();
    let oracle = RefCell::new(oracle);
    let mut cache = PANOCCache::new(nw, tol, 10);
    let mut u: Vec<f64> = lo
        .iter()
        .zip(&hi)
        .map(|(l, h)| 0.0f64.max(*l).min(*h))
        .collect();
    let mut out = PanocRun {
        us: Vec::new(),
        converged: 0,
        iterations: Vec::new(),
        control_diff: Vec::new(),
        cost_rel: Vec::new(),
    };
    let bounds = Rectangle::new(Some(&lo), Some(&hi));
    for (k, x) in run.states.iter().enumerate() {
        oracle
            .borrow_mut()
            .set_mode(run.modes[k])
            .map_err(run_error)?;
        if k > 0 {
            // Its own warm start: the previous solution shifted by one move.
            u.copy_within(2.., 0);
        }
        let f = |w: &[f64], c: &mut f64| -> Result<(), SolverError> {
            *c = oracle
                .borrow_mut()
                .cost_only(x, w)
                .map_err(|_| SolverError::Cost("controls of the wrong length"))?;
            Ok(())
        };
        let df = |w: &[f64], g: &mut [f64]| -> Result<(), SolverError> {
            oracle
                .borrow_mut()
                .cost_and_gradient(x, w, g)
                .map_err(|_| SolverError::Cost("controls of the wrong length"))?;
            Ok(())
        };
        let problem = Problem::new(&bounds, df, f);
        let mut opt = PANOCOptimizer::new(problem, &mut cache).with_max_iter(max_iter);
        let t0 = Instant::now();
        let status = opt.solve(&mut u);
        let dt = t0.elapsed().as_secs_f64() * 1e6;
        out.us.push(dt);
        if let Ok(s) = status {
            out.converged += usize::from(s.has_converged());
            out.iterations.push(s.iterations() as f64);
        }
        let (w_sqp, j_sqp) = &run.solutions[k];
        let diff = u
            .iter()
            .zip(w_sqp)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        out.control_diff.push(diff);
        let j = oracle.borrow_mut().cost_only(x, &u).map_err(run_error)?;
        out.cost_rel.push(j / j_sqp - 1.0);
    }
    Ok(out)
}

/// `tsov bench`.
pub fn bench_cmd(a: &BenchArgs) -> Result<(), CliError> {
    crate::commands::fish_only("bench", a.spec.is_some())?;
    let config: Config = a.config.into();
    if let Some(mode) = a.callgrind_workload {
        return callgrind_workload(config, mode, a.steps);
    }
    let (sqp, rti) = (LoopMode::Sqp.settings(), LoopMode::Rti.settings());
    let workspace = make_controller(config)?.workspace_bytes();
    let (mut gen_us, mut rti_us, mut ref_us, mut pan_us) = (vec![], vec![], vec![], vec![]);
    let (mut gen_conv, mut rti_conv, mut ref_conv, mut pan_conv) = (0, 0, 0, 0);
    let (mut gen_iters, mut allocations, mut steps_counted) = (0usize, 0u64, 0u64);
    let (mut gen_dist, mut rti_dist) = (vec![], vec![]);
    // The converged loop's steps other than each target's first (cold) step and the steps
    // right after a mode switch (a new OCP): where the tail of the step times comes from.
    let (mut gen_us_steady, mut gen_iters_each) = (vec![], vec![]);
    let (mut pan_iters, mut pan_diff, mut pan_cost) = (vec![], vec![], vec![]);
    // Same-step pairs for the ratios.
    let (mut paired_gen_ref, mut paired_ref) = (vec![], vec![]);
    let (mut paired_gen_pan, mut paired_pan) = (vec![], vec![]);

    for (ti, &target) in PAPER_TARGETS.iter().enumerate() {
        let run = closed_loop(config, sqp, target, a.steps)?;
        let run_rti = closed_loop(config, rti, target, a.steps)?;
        allocations += run.allocations + run_rti.allocations;
        steps_counted += (run.us.len() + run_rti.us.len()) as u64;
        gen_conv += run.converged;
        gen_iters += run.iterations;
        rti_conv += run_rti.converged;
        gen_dist.push(run.final_distance);
        rti_dist.push(run_rti.final_distance);
        rti_us.extend(&run_rti.us);
        if ti < a.reference_targets {
            let mut reference =
                ReferenceNmpc::new("tsov", config).map_err(|e| CliError::Run(e.0))?;
            reference.set_target(target[0], target[1]);
            for (k, x) in run.states.iter().enumerate() {
                let d = reference.control(k as f64, x);
                ref_conv += usize::from(d.converged);
                ref_us.push(d.solve_us);
                paired_ref.push(d.solve_us);
                paired_gen_ref.push(run.us[k]);
            }
        }
        if ti < a.panoc_targets {
            let p = panoc_replay(config, target, &run, a.panoc_tol, a.panoc_max_iter)?;
            pan_conv += p.converged;
            paired_pan.extend(&p.us);
            paired_gen_pan.extend(&run.us);
            pan_us.extend(p.us);
            pan_iters.extend(p.iterations);
            pan_diff.extend(p.control_diff);
            pan_cost.extend(p.cost_rel);
        }
        gen_iters_each.extend(&run.step_iterations);
        // Step k is steady when the supervisor kept the mode of step k − 1.
        gen_us_steady.extend(
            run.us
                .iter()
                .skip(1)
                .zip(run.modes.windows(2))
                .filter(|(_, m)| m[0] == m[1])
                .map(|(&us, _)| us),
        );
        gen_us.extend(run.us);
    }

    let frac = |c: usize, n: usize| {
        if n == 0 {
            f64::NAN
        } else {
            c as f64 / n as f64
        }
    };
    let (n_gen, n_rti, n_ref, n_pan) = (gen_us.len(), rti_us.len(), ref_us.len(), pan_us.len());
    let n_steady = gen_us_steady.len();
    let (g50, g99, gmax) = percentiles(&mut gen_us);
    let (gs50, gs99, gsmax) = percentiles(&mut gen_us_steady);
    let (gi50, gi99, gimax) = percentiles(&mut gen_iters_each);
    let (t50, t99, tmax) = percentiles(&mut rti_us);
    let (r50, r99, rmax) = percentiles(&mut ref_us);
    let (p50, p99, pmax) = percentiles(&mut pan_us);
    let (pgr, _, _) = percentiles(&mut paired_gen_ref);
    let (prr, _, _) = percentiles(&mut paired_ref);
    let (pgp, _, _) = percentiles(&mut paired_gen_pan);
    let (ppp, _, _) = percentiles(&mut paired_pan);
    let (pi50, _, pimax) = percentiles(&mut pan_iters);
    let (_, pd99, pdmax) = percentiles(&mut pan_diff);
    let (pc50, _, pcmax) = percentiles(&mut pan_cost);
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
    let instructions = if a.instruction_steps == 0 {
        json!({ "note": "skipped (--instruction-steps 0)" })
    } else {
        let counts = [LoopMode::Sqp, LoopMode::Rti]
            .map(|m| count_instructions(config, m, a.instruction_steps));
        let entry = |c: &Result<InstructionCount, String>| match c {
            Ok(c) => json!({ "per_step": c.per_step, "steps": c.steps }),
            Err(e) => json!({ "error": e }),
        };
        json!({
            "tool": "valgrind --tool=callgrind",
            "counted": format!("instructions inside `{STEP_PATTERN}` (= Controller::step), mean per step"),
            "workload": format!(
                "the generated closed loops of this bench (averaged plant, {} targets × {} steps, cold start at each target)",
                PAPER_TARGETS.len(),
                a.instruction_steps
            ),
            "sqp": entry(&counts[0]),
            "rti": entry(&counts[1]),
        })
    };
    let policies = crate::bench_policies::policies_report(config, a.steps)?;
    let out = json!({
        "policies": policies,
        "config": config.name(),
        "targets": PAPER_TARGETS.len(),
        "steps_per_target": a.steps,
        "generated": {
            "median_us": g50, "p99_us": g99, "max_us": gmax,
            "converged_fraction": frac(gen_conv, n_gen),
            "iterations_per_step": gen_iters as f64 / n_gen.max(1) as f64,
            "iterations_median_p99_max": [gi50, gi99, gimax],
            "mean_final_distance_m": mean(&gen_dist),
            "steps": n_gen,
            "steady": {
                "median_us": gs50, "p99_us": gs99, "max_us": gsmax,
                "steps": n_steady,
                "note": "the same steps without each target's first (cold-start) step and the steps right after a supervisor mode switch",
            },
        },
        "generated_rti": {
            "median_us": t50, "p99_us": t99, "max_us": tmax,
            "converged_fraction": frac(rti_conv, n_rti),
            "mean_final_distance_m": mean(&rti_dist),
            "final_distance_m": rti_dist,
            "steps": n_rti,
            "note": "own closed loop: one SQP iteration (linearise, QP, full step) per step",
        },
        "reference": {
            "median_us": r50, "p99_us": r99, "max_us": rmax,
            "converged_fraction": frac(ref_conv, n_ref),
            "steps": n_ref,
        },
        "panoc": {
            "median_us": p50, "p99_us": p99, "max_us": pmax,
            "converged_fraction": frac(pan_conv, n_pan),
            "tolerance": a.panoc_tol,
            "max_iter": a.panoc_max_iter,
            "median_iterations": pi50, "max_iterations": pimax,
            "p99_max_abs_control_diff_vs_sqp": pd99,
            "max_abs_control_diff_vs_sqp": pdmax,
            "median_cost_rel_diff_vs_sqp": pc50,
            "max_cost_rel_diff_vs_sqp": pcmax,
            "steps": n_pan,
            "note": "optimization_engine PANOC, L-BFGS memory 10, same generated cost and sensitivity gradient, same states and modes as the SQP, warm-started from its own shifted solution",
        },
        "ratio_reference_over_generated": prr / pgr,
        "ratio_panoc_over_generated": ppp / pgp,
        "allocations_per_step": allocations as f64 / steps_counted.max(1) as f64,
        "workspace_bytes": workspace,
        "instructions": instructions,
        "build": build_features(),
    });
    if a.json {
        let text = serde_json::to_string_pretty(&out).map_err(|e| CliError::Run(e.to_string()))?;
        crate::commands::print_out(&text)?;
    } else {
        println!(
            "generated SQP: median {g50:.1} µs, p99 {g99:.1} µs, max {gmax:.1} µs over {n_gen} steps"
        );
        println!(
            "generated RTI: median {t50:.1} µs, p99 {t99:.1} µs, max {tmax:.1} µs over {n_rti} steps"
        );
        println!(
            "reference:     median {r50:.1} µs, p99 {r99:.1} µs, max {rmax:.1} µs over {n_ref} steps"
        );
        println!(
            "PANOC:         median {p50:.1} µs, p99 {p99:.1} µs, max {pmax:.1} µs over {n_pan} steps"
        );
        println!(
            "ratios (median, same steps): reference {:.0}x, PANOC {:.1}x; allocations per step: {}; workspace {workspace} B",
            prr / pgr,
            ppp / pgp,
            allocations as f64 / steps_counted.max(1) as f64
        );
        if let Some(map) = out["policies"].as_object() {
            for (name, p) in map {
                println!(
                    "{name:18} feedback median {:.1} p99 {:.1} max {:.1} µs; prepare median {:.1} µs; step median {:.1} p99 {:.1} µs; {:.2} iterations; {}/8 targets",
                    p["feedback_us"]["median"].as_f64().unwrap_or(f64::NAN),
                    p["feedback_us"]["p99"].as_f64().unwrap_or(f64::NAN),
                    p["feedback_us"]["max"].as_f64().unwrap_or(f64::NAN),
                    p["prepare_us"]["median"].as_f64().unwrap_or(f64::NAN),
                    p["step_us"]["median"].as_f64().unwrap_or(f64::NAN),
                    p["step_us"]["p99"].as_f64().unwrap_or(f64::NAN),
                    p["iterations_mean"].as_f64().unwrap_or(f64::NAN),
                    p["targets_within_2cm_below_1cms"]
                );
            }
        }
        for mode in ["sqp", "rti"] {
            let c = &out["instructions"][mode];
            match c["per_step"].as_f64() {
                Some(n) => println!(
                    "instructions inside step ({mode}, callgrind): {:.1} k per step over {} steps",
                    n / 1e3,
                    c["steps"]
                ),
                None => println!(
                    "instructions inside step ({mode}): {}",
                    c["error"].as_str().unwrap_or("not counted")
                ),
            }
        }
    }
    Ok(())
}
