//! The differential comparison of a generated solver with the reference solver, for the
//! differential tests of any spec's generated controller.
//!
//! Both solvers solve the same OCP from the same start. A case passes in one of three ways,
//! each checked, none by widening a tolerance:
//! - **agree**: controls within [`TOL_CONTROLS`] and costs within [`TOL_COST_REL`];
//! - **same optimum, flat valley**: the controls differ by more than [`TOL_CONTROLS`], but the
//!   costs agree to [`TOL_SAME_OPTIMUM`] and the first-order KKT checker of [`crate::kkt`] (a
//!   third code path, neither solver's derivatives) finds both points stationary to
//!   [`TOL_KKT`]: a valley of the cost so flat that neither solver pins its minimiser down to
//!   [`TOL_CONTROLS`], though both reach its floor;
//! - **distinct local optima**: different costs, and each answer is a fixed point of the other
//!   solver (started there, it moves less than [`TOL_CONTROLS`] and reports converged).
//!
//! Every case also checks that the two code paths define the same problem: the generated
//! cost of the reference's controls is the reference's cost to [`TOL_SAME_PROBLEM`].
//!
//! The generated solver is seen through the small [`Generated`] trait, which an embedder's
//! test implements in a dozen lines for its controller; [`run_cases`] runs the cases on two
//! threads and fails with every mismatch and the seed. [`Rng`], [`seed`] and [`cases`] make
//! the cases reproducible (`TSOV_SEED`, `TSOV_CASES`).
//!
//! ```no_run
//! use tsov_reference::differential::{GenSolve, Generated, Rng, run_cases};
//! use tsov_reference::spec_ocp::SpecOcp;
//!
//! struct MySolver; // the generated controller, in a real test
//! impl Generated for MySolver {
//!     fn solve(&mut self, x0: &[f64], p: &[f64], w0: &[f64]) -> GenSolve {
//!         unimplemented!("set p and w0, solve the OCP from x0, report")
//!     }
//!     fn cost(&mut self, x0: &[f64], p: &[f64], w: &[f64]) -> f64 {
//!         unimplemented!("J(w) from x0 with params p")
//!     }
//! }
//!
//! let mut rng = Rng::new(7);
//! let cases: Vec<(Vec<f64>, Vec<f64>)> =
//!     (0..200).map(|_| (vec![rng.range(-1.0, 1.0)], vec![])).collect();
//! let load = || SpecOcp::load("model/my_model.nmpc").expect("a valid spec");
//! run_cases(7, 0, &cases, || (MySolver, load()), &[0.0; 10]);
//! ```

use crate::kkt::check_kkt;
use crate::spec_ocp::SpecOcp;
use crate::{ReferenceSettings, ReferenceStatus};

/// Controls agree within this (‖Δw‖∞). Both solvers stop at `‖Δw‖∞ ≤ 1e-10`; what is left
/// is the conditioning of the reduced Hessian at the optimum.
pub const TOL_CONTROLS: f64 = 1e-5;
/// Costs agree within this, relative (`|ΔJ| / (1 + |J|)`).
pub const TOL_COST_REL: f64 = 1e-7;
/// The generated and the reference cost of the same controls agree within this, relative:
/// the two code paths define the same problem to rounding.
pub const TOL_SAME_PROBLEM: f64 = 1e-9;
/// Two different points of a flat valley have the same optimal cost within this, relative.
pub const TOL_SAME_OPTIMUM: f64 = 1e-9;
/// A point is a KKT point when [`crate::kkt::KktReport::relative_residual`] is at most this.
pub const TOL_KKT: f64 = 1e-6;

/// A small, seeded generator (SplitMix64): the tests need reproducible states, not quality.
#[derive(Clone, Debug)]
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
#[derive(Clone, Debug)]
pub struct GenSolve {
    /// Converged (a `Solved` status: first- and second-order conditions met).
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
#[derive(Clone, Debug)]
pub enum Outcome {
    /// Same controls and cost; the iterations (generated, reference).
    Agree {
        /// Iterations of the generated and of the reference solve.
        iterations: (usize, usize),
    },
    /// Different controls at the same optimal cost, both KKT points.
    FlatValley {
        /// `‖Δw‖∞` between the two answers.
        dw: f64,
        /// Relative cost difference.
        dj: f64,
        /// The KKT checker's relative residuals at the generated and the reference answer.
        kkt: (f64, f64),
    },
    /// Different points, each a fixed point of the other solver: distinct local optima.
    Distinct {
        /// The generated solver's cost.
        gen_cost: f64,
        /// The reference solver's cost.
        ref_cost: f64,
    },
    /// Neither solver converged, and both stopped with the same status from the same start:
    /// the solvers behave alike on a problem neither solves within its limits.
    SameFailure {
        /// The status both reported (the generated solver's spelling).
        status: String,
        /// Iterations of the generated and of the reference solve.
        iterations: (usize, usize),
    },
    /// A failure, with the reason.
    Mismatch(String),
}

/// A status name without case or underscores: `max_iterations` and `MaxIterations` alike.
fn status_key(name: &str) -> String {
    name.chars()
        .filter(|c| *c != '_')
        .flat_map(char::to_lowercase)
        .collect()
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// [`compare_with`] with the reference solver's default settings.
pub fn compare(
    solver: &mut dyn Generated,
    ocp: &SpecOcp,
    mode: usize,
    x0: &[f64],
    p: &[f64],
    w0: &[f64],
) -> Outcome {
    compare_with(&ReferenceSettings::default(), solver, ocp, mode, x0, p, w0)
}

/// Compares the two solvers on the OCP from `x0` with params `p` in the reference's `mode`
/// (the generated solver's mode is its own), both started at `w0`, the reference with
/// `settings`.
pub fn compare_with(
    settings: &ReferenceSettings,
    solver: &mut dyn Generated,
    ocp: &SpecOcp,
    mode: usize,
    x0: &[f64],
    p: &[f64],
    w0: &[f64],
) -> Outcome {
    let g = solver.solve(x0, p, w0);
    let r = crate::solve(ocp, x0, p, mode, w0, settings);
    let r_ok = r.status == ReferenceStatus::Solved;
    // Same problem: the generated J of the reference's controls is the reference's J.
    let j = solver.cost(x0, p, &r.w);
    if (j - r.cost).abs() > TOL_SAME_PROBLEM * (1.0 + r.cost.abs()) {
        return Outcome::Mismatch(format!(
            "generated J at the reference's w is {j:.12e}, the reference's {:.12e}",
            r.cost
        ));
    }
    if !g.converged && !r_ok && status_key(&g.status) == status_key(&format!("{:?}", r.status)) {
        return Outcome::SameFailure {
            status: g.status,
            iterations: (g.iterations, r.iterations),
        };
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
    if dj <= TOL_SAME_OPTIMUM {
        let kg = check_kkt(ocp.spec(), x0, p, mode, &g.w).relative_residual();
        let kr = check_kkt(ocp.spec(), x0, p, mode, &r.w).relative_residual();
        if kg <= TOL_KKT && kr <= TOL_KKT {
            return Outcome::FlatValley {
                dw,
                dj,
                kkt: (kg, kr),
            };
        }
    }
    // Different points: each must be where the other solver stops too.
    let r_from_g = crate::solve(ocp, x0, p, mode, &g.w, settings);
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

/// The tally of a [`run_cases`] run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Summary {
    /// Cases compared.
    pub cases: usize,
    /// Cases that agree.
    pub agree: usize,
    /// Cases at the same optimal cost in a flat valley.
    pub flat_valley: usize,
    /// Cases at distinct local optima.
    pub distinct: usize,
    /// Cases where neither solver converged and both stopped with the same status.
    pub same_failure: usize,
    /// Mismatches, one message each (with the case's index, state and params).
    pub mismatches: Vec<String>,
    /// Mean iterations of the generated and the reference solver over the agreeing cases.
    pub mean_iterations: (f64, f64),
}

/// [`run_cases_with`] with the reference solver's default settings.
pub fn run_cases<G: Generated>(
    seed: u64,
    mode: usize,
    cases: &[(Vec<f64>, Vec<f64>)],
    make: impl Fn() -> (G, SpecOcp) + Sync,
    w0: &[f64],
) -> Summary {
    run_cases_with(&ReferenceSettings::default(), seed, mode, cases, make, w0)
}

/// Runs [`compare_with`] on every case (`(x0, p)`) in `mode`, on two threads, each with a
/// solver and an OCP from `make`; prints the tally and every case that is not an agreement,
/// and panics with every mismatch and the seed (the test's failure).
///
/// # Panics
/// On any mismatch, or when a worker thread panicked.
pub fn run_cases_with<G: Generated>(
    settings: &ReferenceSettings,
    seed: u64,
    mode: usize,
    cases: &[(Vec<f64>, Vec<f64>)],
    make: impl Fn() -> (G, SpecOcp) + Sync,
    w0: &[f64],
) -> Summary {
    run_cases_allowing(settings, seed, mode, cases, make, w0, 0)
}

/// [`run_cases_with`] that accepts up to `same_failures` cases where neither solver converges
/// and both stop with the same status (for an OCP that neither solves from every start within
/// its limits; the count is the test's measured figure, so that a regression fails).
///
/// # Panics
/// On any mismatch, on more than `same_failures` same failures, or when a worker thread
/// panicked.
pub fn run_cases_allowing<G: Generated>(
    settings: &ReferenceSettings,
    seed: u64,
    mode: usize,
    cases: &[(Vec<f64>, Vec<f64>)],
    make: impl Fn() -> (G, SpecOcp) + Sync,
    w0: &[f64],
    same_failures: usize,
) -> Summary {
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
                        .map(|(x0, p)| compare_with(settings, &mut solver, &ocp, mode, x0, p, w0))
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().unwrap_or_default())
            .collect()
    });
    let summary = tally(cases, &outcomes);
    println!(
        "seed {seed}: {} cases, {} agree (mean iterations: generated {:.1}, reference {:.1}), \
         {} same optimum in a flat valley, {} distinct local optima, {} same failures, {} \
         mismatches",
        summary.cases,
        summary.agree,
        summary.mean_iterations.0,
        summary.mean_iterations.1,
        summary.flat_valley,
        summary.distinct,
        summary.same_failure,
        summary.mismatches.len()
    );
    assert_eq!(
        outcomes.len(),
        cases.len(),
        "seed {seed}: a worker thread failed"
    );
    assert!(
        summary.same_failure <= same_failures,
        "seed {seed}: {} cases where neither solver converged (at most {same_failures} allowed)",
        summary.same_failure
    );
    assert!(
        summary.mismatches.is_empty(),
        "seed {seed} (rerun with TSOV_SEED={seed}):\n{}",
        summary.mismatches.join("\n")
    );
    summary
}

/// Counts the outcomes and prints every case that is not an agreement.
fn tally(cases: &[(Vec<f64>, Vec<f64>)], outcomes: &[Outcome]) -> Summary {
    let mut s = Summary {
        cases: outcomes.len(),
        ..Summary::default()
    };
    let (mut it_gen, mut it_ref) = (0, 0);
    for (i, (o, case)) in outcomes.iter().zip(cases).enumerate() {
        match o {
            Outcome::Agree { iterations } => {
                s.agree += 1;
                it_gen += iterations.0;
                it_ref += iterations.1;
            }
            Outcome::FlatValley { dw, dj, kkt } => {
                s.flat_valley += 1;
                println!(
                    "case {i}: same optimum in a flat valley, controls {dw:.3e} apart, cost \
                     {dj:.3e}, KKT residuals {:.1e} / {:.1e}",
                    kkt.0, kkt.1
                );
            }
            Outcome::Distinct { gen_cost, ref_cost } => {
                s.distinct += 1;
                println!(
                    "case {i}: distinct local optima, J solver {gen_cost:.6}, ref {ref_cost:.6}"
                );
            }
            Outcome::SameFailure { status, iterations } => {
                s.same_failure += 1;
                println!(
                    "case {i}: neither converged, both {status} ({} / {} iterations)",
                    iterations.0, iterations.1
                );
            }
            Outcome::Mismatch(m) => s
                .mismatches
                .push(format!("case {i} x0 {:?} p {:?}: {m}", case.0, case.1)),
        }
    }
    let n = s.agree.max(1) as f64;
    s.mean_iterations = (it_gen as f64 / n, it_ref as f64 / n);
    s
}
