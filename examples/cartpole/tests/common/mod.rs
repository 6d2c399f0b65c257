//! The differential comparison of a generated solver with the reference solver, shared by
//! this crate's tests: both solve the same OCP from the same cold start; they agree, or each
//! one's answer is a fixed point of the other solver (two distinct local optima of the same
//! problem), or the test fails.

#![allow(dead_code)]

use tsov_reference::spec_ocp::SpecOcp;
use tsov_reference::{ReferenceSettings, ReferenceStatus};

/// Controls agree within this (‖Δw‖∞). Both solvers stop at `‖Δw‖∞ ≤ 1e-10`; what is left
/// is the conditioning of the reduced Hessian at the optimum, as for the fish.
pub const TOL_CONTROLS: f64 = 1e-5;
/// Costs agree within this, relative.
pub const TOL_COST_REL: f64 = 1e-7;
/// The generated and the reference cost of the same controls agree within this, relative:
/// the two code paths define the same problem to rounding.
pub const TOL_SAME_PROBLEM: f64 = 1e-9;

/// A small, seeded generator (SplitMix64): the tests need reproducible states, not quality.
pub struct Rng(u64);

impl Rng {
    /// A generator from `seed`.
    pub fn new(seed: u64) -> Self {
        Rng(seed)
    }
    /// Uniform in `[0, 1)`.
    pub fn unit(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in `[lo, hi)`.
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
}

/// The seed of a randomised test: `TSOV_SEED` if set, else `default`.
pub fn seed(default: u64) -> u64 {
    std::env::var("TSOV_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

/// The number of cases of a randomised test: `TSOV_CASES` if set (to reproduce a failure
/// quickly), else `default`.
pub fn cases(default: usize) -> usize {
    std::env::var("TSOV_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

/// What a generated solve returned.
pub struct GenSolve {
    /// Converged (a `Solved`-class status).
    pub converged: bool,
    /// The status, for messages.
    pub status: String,
    /// Iterations.
    pub iterations: usize,
    /// The controls.
    pub w: Vec<f64>,
    /// `J(w)`.
    pub cost: f64,
}

/// The generated solver, as the comparison needs it: a solve from given controls, and the
/// cost of given controls.
pub trait Generated {
    /// One OCP solve from `x0` with params `p`, started at `w0`.
    fn solve(&mut self, x0: &[f64], p: &[f64], w0: &[f64]) -> GenSolve;
    /// `J(w)` from `x0` with params `p`.
    fn cost(&mut self, x0: &[f64], p: &[f64], w: &[f64]) -> f64;
}

/// How one case ended.
#[derive(Debug)]
pub enum Outcome {
    /// Same controls and cost.
    Agree { iterations: (usize, usize) },
    /// Different points, each a fixed point of the other solver: distinct local optima.
    Distinct { gen_cost: f64, ref_cost: f64 },
    /// A failure, with the reason.
    Mismatch(String),
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// Compares the two solvers on the OCP from `x0` with params `p` in the reference's `mode`
/// (the generated solver's mode is its own), both started at `w0`.
pub fn compare(
    solver: &mut dyn Generated,
    ocp: &SpecOcp,
    mode: usize,
    x0: &[f64],
    p: &[f64],
    w0: &[f64],
) -> Outcome {
    let settings = ReferenceSettings::default();
    let g = solver.solve(x0, p, w0);
    let r = tsov_reference::solve(ocp, x0, p, mode, w0, &settings);
    let r_ok = r.status == ReferenceStatus::Solved;
    // Same problem: the generated J of the reference's controls is the reference's J.
    let j = solver.cost(x0, p, &r.w);
    if (j - r.cost).abs() > TOL_SAME_PROBLEM * (1.0 + r.cost.abs()) {
        return Outcome::Mismatch(format!(
            "generated J at the reference's w is {j:.12e}, the reference's {:.12e}",
            r.cost
        ));
    }
    if !g.converged || !r_ok {
        return Outcome::Mismatch(format!(
            "not both converged: generated {} ({} it), reference {:?} ({} it)",
            g.status, g.iterations, r.status, r.iterations
        ));
    }
    let dw = max_diff(&g.w, &r.w);
    let dj = (g.cost - r.cost).abs() / (1.0 + r.cost.abs());
    if dw <= TOL_CONTROLS && dj <= TOL_COST_REL {
        return Outcome::Agree {
            iterations: (g.iterations, r.iterations),
        };
    }
    // Different points: each must be where the other solver stops too.
    let r_from_g = tsov_reference::solve(ocp, x0, p, mode, &g.w, &settings);
    let g_from_r = solver.solve(x0, p, &r.w);
    let moved_r = max_diff(&r_from_g.w, &g.w);
    let moved_g = max_diff(&g_from_r.w, &r.w);
    if r_from_g.status == ReferenceStatus::Solved
        && g_from_r.converged
        && moved_r <= TOL_CONTROLS
        && moved_g <= TOL_CONTROLS
    {
        Outcome::Distinct {
            gen_cost: g.cost,
            ref_cost: r.cost,
        }
    } else {
        Outcome::Mismatch(format!(
            "controls differ by {dw:.3e}, cost by {dj:.3e} (J solver {:.9e}, ref {:.9e}); the \
             reference started at the generated answer moves {moved_r:.3e} ({:?}), the \
             generated started at the reference's moves {moved_g:.3e} ({})",
            g.cost, r.cost, r_from_g.status, g_from_r.status
        ))
    }
}

/// Runs `compare` on every case (`(x0, p)`) in `mode`, on two threads, and fails with every
/// mismatch and the seed.
pub fn run_cases<G: Generated>(
    seed: u64,
    mode: usize,
    cases: &[(Vec<f64>, Vec<f64>)],
    make: impl Fn() -> (G, SpecOcp) + Sync,
    w0: &[f64],
) {
    let half = cases.len().div_ceil(2);
    let outcomes: Vec<Outcome> = std::thread::scope(|s| {
        let handles: Vec<_> = cases
            .chunks(half.max(1))
            .map(|chunk| {
                let make = &make;
                s.spawn(move || {
                    let (mut solver, ocp) = make();
                    chunk
                        .iter()
                        .map(|(x0, p)| compare(&mut solver, &ocp, mode, x0, p, w0))
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().unwrap_or_default())
            .collect()
    });
    let mut agree = 0;
    let mut distinct = 0;
    let mut mismatches = Vec::new();
    let (mut it_gen, mut it_ref) = (0, 0);
    for (i, o) in outcomes.iter().enumerate() {
        match o {
            Outcome::Agree { iterations } => {
                agree += 1;
                it_gen += iterations.0;
                it_ref += iterations.1;
            }
            Outcome::Distinct { gen_cost, ref_cost } => {
                distinct += 1;
                println!(
                    "case {i}: distinct local optima, J solver {gen_cost:.6}, ref {ref_cost:.6}"
                );
            }
            Outcome::Mismatch(m) => mismatches.push(format!(
                "case {i} x0 {:?} p {:?}: {m}",
                cases[i].0, cases[i].1
            )),
        }
    }
    println!(
        "seed {seed}: {} cases, {agree} agree (mean iterations: generated {:.1}, reference {:.1}), \
         {distinct} distinct local optima, {} mismatches",
        outcomes.len(),
        it_gen as f64 / agree.max(1) as f64,
        it_ref as f64 / agree.max(1) as f64,
        mismatches.len()
    );
    assert_eq!(
        outcomes.len(),
        cases.len(),
        "seed {seed}: a worker thread failed"
    );
    assert!(
        mismatches.is_empty(),
        "seed {seed} (rerun with TSOV_SEED={seed}):\n{}",
        mismatches.join("\n")
    );
}
