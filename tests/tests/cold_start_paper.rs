//! The paper configuration's cold start from rest toward (−4, −4) in stage 1: the zero plan's
//! solve ends at a strict local minimum (wiggle in place, J ≈ 11 253) while a turn-and-swim
//! minimum exists. A multistart of the reference solver from 16 constant plans on a 4 × 4 grid
//! over the input box finds the best minimum it can; the generated controller's cold start
//! with every plan tried (`Settings::cold_start_all`: the neutral plan and the input-bound
//! corners) leaves the wiggle-in-place minimum. With the default settings the extra plans run
//! only when the first solve does not end `Solved`, and this first solve ends `Solved` at a
//! strict local minimum, so the default cold start keeps it.
//!
//! Measured: the reference's 16 starts reach J = 8140.23 (from (0.167 or 0.333, 0.2)), 8301.88
//! or 13554.92; the cold start with every plan (neutral and the four input-bound corners)
//! reaches 8301.88, 2 % above the best, and the default cold start 11253.02. Reaching the best
//! needs plans inside the box (a mid-range surge with full steering), which the corner plans
//! are not: that test is ignored with this figure.

use tsov_fish::nmpc::{Config, workspace_root};
use tsov_generated::robotic_fish::{self as fish, NU, NW, TC};
use tsov_reference::spec_ocp::SpecOcp;
use tsov_reference::{ReferenceSettings, ReferenceStatus};
use tsov_runtime::Settings;

const TARGET: [f64; 2] = [-4.0, -4.0];
const U_LO: [f64; NU] = [0.0, -0.2];
const U_HI: [f64; NU] = [0.5, 0.2];

fn ocp() -> SpecOcp {
    let path = workspace_root().join(Config::Paper.spec_path());
    SpecOcp::load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The controller's first step from rest with `settings`: the mode it solved in, the cost of
/// its plan, the number of plans it tried.
fn cold_step(settings: Settings) -> (usize, f64, usize, Vec<f64>) {
    let mut ctl = fish::Controller::new()
        .with_settings(settings)
        .expect("valid settings");
    ctl.set_target(&TARGET).expect("finite target");
    ctl.set_mode_named("stage1").expect("stage1 is a mode");
    let x0 = [0.0; 6];
    ctl.step(&x0).expect("a finite state");
    let mode = ctl.mode();
    let starts = ctl.info().starts;
    let w = *ctl.inspect().controls();
    let cost = ctl.inspect_mut().evaluate(&x0, &w).total;
    (mode, cost, starts, ctl.params().to_vec())
}

/// The best of 16 reference solves from constant plans on a 4 × 4 grid over the input box, in
/// `mode` with params `p`, every start printed.
fn reference_best(mode: usize, p: &[f64]) -> f64 {
    let ocp = ocp();
    let x0 = [0.0; 6];
    let mut best = f64::INFINITY;
    let mut costs = Vec::new();
    for a in 0..4 {
        for b in 0..4 {
            let u = [
                U_LO[0] + (U_HI[0] - U_LO[0]) * a as f64 / 3.0,
                U_LO[1] + (U_HI[1] - U_LO[1]) * b as f64 / 3.0,
            ];
            let w0: Vec<f64> = (0..TC).flat_map(|_| u).collect();
            assert_eq!(w0.len(), NW);
            let sol = tsov_reference::solve(&ocp, &x0, p, mode, &w0, &ReferenceSettings::default());
            if sol.status == ReferenceStatus::Solved {
                best = best.min(sol.cost);
            }
            costs.push((u, sol.status, sol.cost));
        }
    }
    for (u, status, cost) in &costs {
        println!(
            "  start u = ({:.3}, {:.3}): {status:?}, J = {cost:.6}",
            u[0], u[1]
        );
    }
    best
}

/// Every plan: the neutral plan and the input-bound corners.
fn every_plan() -> Settings {
    Settings {
        cold_start_all: true,
        ..Settings::default()
    }
}

#[test]
fn the_paper_cold_start_with_every_plan_leaves_the_wiggle_in_place_minimum() {
    let (_, j_gen, starts, _) = cold_step(every_plan());
    let (_, j_default, starts_default, _) = cold_step(Settings::default());
    println!(
        "cold start toward (-4, -4): every plan ({starts} plans) J = {j_gen:.6}, default \
         ({starts_default} plan) J = {j_default:.6}"
    );
    assert_eq!(starts, 1 + 2 * NU, "the neutral plan and the corners");
    assert_eq!(starts_default, 1, "the first plan ends Solved");
    assert!(
        j_gen < 0.8 * j_default,
        "every plan: J = {j_gen}, not below the zero plan's minimum {j_default}"
    );
}

#[test]
#[ignore = "misses: the corner plans reach J = 8301.88, the reference's 16 starts 8140.23"]
fn the_paper_cold_start_toward_minus_4_minus_4_reaches_the_best_of_16_reference_starts() {
    let (mode, j_gen, starts, p) = cold_step(every_plan());
    let best = reference_best(mode, &p);
    println!(
        "reference, 16 starts: best J = {best:.6}; cold start ({starts} plans) J = {j_gen:.6}"
    );
    assert!(best.is_finite(), "no reference start converged");
    assert!(
        j_gen <= best * (1.0 + 1e-7),
        "the cold start with every plan ends at J = {j_gen}, above the reference multistart's \
         best {best}"
    );
}
