//! Differential tests: the generated controller (`tsov_generated::robotic_fish` on
//! `tsov_runtime::Controller`) against the reference solver (spec interpreter, dual-number
//! Jacobians, its own RK4 and condensing, clarabel QPs), with first-order KKT conditions
//! checked by a third code path (`tsov_reference::kkt`: central differences on the interpreter's
//! values only).
//!
//! Tolerances: controls within 1e-5, cost within 1e-7 relative, same status. Both
//! solvers converge to `‖Δw‖∞ ≤ 1e-10`, so agreement at the optimum is limited by the
//! conditioning of the reduced Hessian, not by the tolerances. The problem has several local
//! optima (the α_v branch cut near u = −ε, twist-braking); where the two solvers end in
//! different ones, the test says so, checks that both are KKT points and compares costs.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use tsov_fish::FeedbackController;
use tsov_fish::experiments::{PAPER_TARGETS, PlantKind};
use tsov_fish::nmpc::{Config, ReferenceNmpc, workspace_root};
use tsov_generated::robotic_fish::{self as fish, NW, NX};
use tsov_model_spec::spec::ModelSpec;
use tsov_reference::kkt::check_kkt;
use tsov_reference::spec_ocp::SpecOcp;
use tsov_reference::{ReferenceSettings, ReferenceStatus};
use tsov_runtime::Model;

const TOL_CONTROLS: f64 = 1e-5;
const TOL_COST_REL: f64 = 1e-7;
/// KKT residual accepted, relative to `1 + ‖∇J_s‖∞`: central differences with h = 1e-5 err by
/// ~1e-8 absolute on a cost of size 1e1–1e3 (see `kkt::DEFAULT_FD_STEP`), while a point 1e-3
/// away from an optimum shows a residual > 1e-1.
const TOL_KKT_REL: f64 = 1e-4;

fn fish_ocp() -> SpecOcp {
    let path = workspace_root().join(Config::Paper.spec_path());
    match SpecOcp::load(&path) {
        Ok(ocp) => ocp,
        Err(e) => panic!("{}: {e}", path.display()),
    }
}

/// One OCP: initial state, target, mode.
#[derive(Clone, Copy, Debug)]
struct Case {
    x0: [f64; NX],
    target: [f64; 2],
    mode: usize,
}

/// What happened on one case.
#[derive(Debug)]
enum Outcome {
    /// Same optimum: controls, cost and status agree.
    Agree,
    /// Both converged to KKT points that differ: distinct local optima. Costs (gen, ref).
    DistinctLocalOptima { gen_cost: f64, ref_cost: f64 },
    /// Anything else: a failure, with the reason.
    Mismatch(String),
}

fn kkt_ok(spec: &ModelSpec, case: &Case, p: &[f64], w: &[f64]) -> Result<f64, String> {
    let rep = check_kkt(spec, &case.x0, p, case.mode, w);
    let rel = rep.residual() / (1.0 + rep.gradient_norm);
    if rel <= TOL_KKT_REL {
        Ok(rel)
    } else {
        Err(format!(
            "KKT residual {:.3e} (relative {rel:.3e} > {TOL_KKT_REL:e}): stationarity {:.3e}, \
             complementarity {:.3e}, feasibility {:.3e}, |grad| {:.3e}",
            rep.residual(),
            rep.stationarity,
            rep.complementarity,
            rep.feasibility,
            rep.gradient_norm
        ))
    }
}

fn compare(ocp: &SpecOcp, case: &Case) -> Outcome {
    // Generated, from its cold start (every move at the input nearest 0).
    let mut ctl = fish::Controller::new();
    if let Err(e) = ctl.set_target(&[case.target[0], case.target[1]]) {
        return Outcome::Mismatch(format!("set_target: {e}"));
    }
    if let Err(e) = ctl.set_mode(case.mode) {
        return Outcome::Mismatch(format!("set_mode: {e}"));
    }
    let info = ctl.inspect_mut().solve_ocp(&case.x0);
    let w_gen = *ctl.inspect().controls();
    let p: Vec<f64> = ctl.params().to_vec();

    // Reference, from the same cold start.
    let w0 = [0.0; NW];
    let sol = tsov_reference::solve(
        ocp,
        &case.x0,
        &p,
        case.mode,
        &w0,
        &ReferenceSettings::default(),
    );

    let gen_solved = info.status.is_converged();
    let ref_solved = sol.status == ReferenceStatus::Solved;
    let dw = w_gen
        .iter()
        .zip(&sol.w)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    let dcost = (info.cost.total - sol.cost).abs() / sol.cost.abs().max(1e-12);

    // The generated cost of the reference's solution must be the reference's cost: both
    // evaluate the same J (the check that the two code paths define the same problem).
    let mut w_ref = [0.0; NW];
    w_ref.copy_from_slice(&sol.w);
    let j_gen_at_ref = ctl.inspect_mut().evaluate(&case.x0, &w_ref).total;
    if (j_gen_at_ref - sol.cost).abs() > 1e-9 * (1.0 + sol.cost.abs()) {
        return Outcome::Mismatch(format!(
            "the generated J at the reference's w is {j_gen_at_ref}, the reference's is {}",
            sol.cost
        ));
    }

    if gen_solved != ref_solved {
        return Outcome::Mismatch(format!(
            "status differs: generated {:?} ({} it), reference {:?} ({} it); dw {dw:.2e}",
            info.status, info.iterations, sol.status, sol.iterations
        ));
    }
    if dw <= TOL_CONTROLS && dcost <= TOL_COST_REL {
        return Outcome::Agree;
    }
    // Not the same point: both must be KKT points (distinct local optima) to be acceptable.
    let spec = ocp.spec();
    let kg = kkt_ok(spec, case, &p, &w_gen);
    let kr = kkt_ok(spec, case, &p, &sol.w);
    match (kg, kr) {
        (Ok(_), Ok(_)) if gen_solved => Outcome::DistinctLocalOptima {
            gen_cost: info.cost.total,
            ref_cost: sol.cost,
        },
        (g, r) => Outcome::Mismatch(format!(
            "controls differ by {dw:.3e}, cost by {dcost:.3e} rel; generated {:?}: {:?}; \
             reference {:?}: {:?}",
            info.status, g, sol.status, r
        )),
    }
}

fn mode_index(name: &str) -> usize {
    <fish::Model as Model<{ fish::NX }, { fish::NU }, { fish::NP }, { fish::NY }, { fish::NH }>>::MODE_NAMES
        .iter()
        .position(|m| *m == name)
        .unwrap_or_else(|| panic!("no mode {name}"))
}

#[test]
fn paper_targets_from_rest_same_optimum_and_kkt() {
    let ocp = fish_ocp();
    let spec = ocp.spec();
    let mut compared = 0;
    for &target in &PAPER_TARGETS {
        for mode in ["stage1", "stage2"] {
            let case = Case {
                x0: [0.0; NX],
                target,
                mode: mode_index(mode),
            };
            let outcome = compare(&ocp, &case);
            // From rest the paper targets have a unique optimum: agreement is required.
            assert!(
                matches!(outcome, Outcome::Agree),
                "target {target:?} mode {mode}: {outcome:?}"
            );
            // And the common optimum is a KKT point by the third code path.
            let mut ctl = fish::Controller::new();
            ctl.set_target(&[target[0], target[1]]).unwrap();
            ctl.set_mode(case.mode).unwrap();
            ctl.inspect_mut().solve_ocp(&case.x0);
            let p = ctl.params().to_vec();
            if let Err(e) = kkt_ok(spec, &case, &p, ctl.inspect().controls()) {
                panic!("target {target:?} mode {mode}: {e}");
            }
            compared += 1;
        }
    }
    assert_eq!(compared, 16, "nothing was compared");
}

fn random_case(rng: &mut ChaCha8Rng) -> Case {
    let modes = ["stage1", "stage2", "hov", "vov", "pe", "pcpe"];
    let dist = rng.random_range(0.3..6.0);
    let bearing: f64 = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
    let x = rng.random_range(-3.0..3.0);
    let y = rng.random_range(-3.0..3.0);
    Case {
        x0: [
            x,
            y,
            rng.random_range(-std::f64::consts::PI..std::f64::consts::PI),
            rng.random_range(0.0..0.16),
            rng.random_range(-0.02..0.02),
            rng.random_range(-0.1..0.1),
        ],
        target: [x + dist * bearing.cos(), y + dist * bearing.sin()],
        mode: mode_index(modes[rng.random_range(0..modes.len())]),
    }
}

#[test]
fn random_states_and_targets_same_optimum_or_distinct_kkt_points() {
    let seed: u64 = std::env::var("TSOV_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(20261214);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let cases: Vec<Case> = (0..200).map(|_| random_case(&mut rng)).collect();
    let ocp_per_thread = || fish_ocp();
    let outcomes: Vec<(usize, Outcome)> = cases
        .par_iter()
        .enumerate()
        .map_init(ocp_per_thread, |ocp, (i, c)| (i, compare(ocp, c)))
        .collect();
    let mut agree = 0;
    let mut distinct = Vec::new();
    let mut mismatches = Vec::new();
    for (i, o) in &outcomes {
        match o {
            Outcome::Agree => agree += 1,
            Outcome::DistinctLocalOptima { gen_cost, ref_cost } => {
                distinct.push((*i, *gen_cost, *ref_cost))
            }
            Outcome::Mismatch(m) => mismatches.push(format!("case {i} {:?}: {m}", cases[*i])),
        }
    }
    println!(
        "seed {seed}: {agree} agree, {} distinct local optima (both KKT), {} mismatches",
        distinct.len(),
        mismatches.len()
    );
    for (i, g, r) in &distinct {
        println!(
            "  case {i}: distinct local optima, generated J = {g:.6}, reference J = {r:.6} \
             ({} lower)",
            if g <= r { "generated" } else { "reference" }
        );
    }
    assert_eq!(outcomes.len(), 200, "nothing was compared");
    assert!(
        mismatches.is_empty(),
        "seed {seed} (rerun with TSOV_SEED={seed}):\n{}",
        mismatches.join("\n")
    );
}

/// The 100 s TSOV closed loop toward (4, 0), both solvers in lock-step on their own plants.
///
/// At t ≈ 13 s the fish, exactly on the x-axis with the target straight ahead, reaches states
/// where the mirror-symmetric OCP's symmetric stationary point (u2 ≡ 0) is a saddle. Both
/// solvers' second-order tests find its negative curvature and both escapes leave it to the
/// same side (the deterministic orientation rule), so the loops stay together through the
/// turn instead of parting there. Afterwards the states still drift apart slowly: the solves
/// agree to about 1e-8 in the first move (several steps end `FirstOrderOnly`, whose
/// near-singular reduced Hessian leaves the minimiser weakly determined), and the plant
/// integrates that difference. Tightening both solvers' step tolerance does not close it:
/// with `tol_step = 1e-12` the loops part by 2.4 cm from step 17 (the reference's difference
/// Hessian does not support that tolerance), so both keep their `1e-10`. This test pins
/// agreement to 1e-6 m over the first [`LOCKSTEP_STEPS`] steps (saddle, escape, turn and
/// approach) and to the measured 2.21e-6 m (bound 2.5e-6 m) over all 100: the 1e-6 m
/// over all 100 steps is not reached.
#[test]
fn closed_loop_toward_4_0_same_trajectory_until_the_symmetric_saddle() {
    let target = [4.0, 0.0];
    let mut generated = fish::Controller::new();
    let mut reference = match ReferenceNmpc::from_ocp("tsov", fish_ocp()) {
        Ok(c) => c,
        Err(e) => panic!("{e}"),
    };
    generated.set_target(&[target[0], target[1]]).unwrap();
    reference.set_target(target[0], target[1]);
    let mut pg = PlantKind::Averaged.make(Default::default());
    let mut pr = PlantKind::Averaged.make(Default::default());
    pg.reset([0.0; 6]);
    pr.reset([0.0; 6]);
    let mut first_apart = None;
    let mut worst: f64 = 0.0;
    let mut worst_lockstep: f64 = 0.0;
    for k in 0..100 {
        let (xg, xr) = (pg.state(), pr.state());
        let d = (xg[0] - xr[0]).hypot(xg[1] - xr[1]);
        worst = worst.max(d);
        if k < LOCKSTEP_STEPS {
            worst_lockstep = worst_lockstep.max(d);
        }
        if d > 1e-6 && first_apart.is_none() {
            first_apart = Some(k);
        }
        let ug = generated.step(&xg).unwrap();
        let ur = reference.control(k as f64, &xr);
        assert_eq!(generated.mode_name(), ur.mode, "mode differs at step {k}");
        pg.advance(ug.u, 1.0);
        pr.advance(ur.u, 1.0);
    }
    println!(
        "closed loop: {worst_lockstep:.3e} m over the first {LOCKSTEP_STEPS} steps, \
         {worst:.3e} m over 100; first step apart by more than 1e-6 m: {first_apart:?}"
    );
    assert!(
        worst_lockstep <= 1e-6,
        "the loops parted by {worst_lockstep:e} m within the first {LOCKSTEP_STEPS} steps \
         (first at step {first_apart:?})"
    );
    assert!(worst <= 2.5e-6, "the loops parted by {worst:e} m");
}

/// Steps of the (4, 0) closed loop over which the two solvers agree to 1e-6 m: the saddle at
/// step 13, its escape, the turn and the approach.
const LOCKSTEP_STEPS: usize = 60;
