//! The SQP on hand-written models: exactness on a linear-quadratic problem, and on the fish a
//! first-order optimality check by code that is not the solver (one-sided coordinate
//! differences of the exact merit `J(w)` from `evaluate`).
// Matrix code reads best with explicit row/column counters.
#![allow(clippy::needless_range_loop)]

mod common;

use common::Rng;
use common::fish::{Fish, FishController};
use common::linear::DiController;
use tsov_runtime::{Model, Settings, SqpStatus};

/// `w` is a local minimiser of `J` along every coordinate: each feasible one-sided difference
/// quotient is ≥ −tol. At a minimiser the quotients are ≈ ½·h·∂²J ≥ 0 (or the kink's slope);
/// anywhere else some quotient is ≈ −|∂J| < 0.
fn check_coordinate_optimality<const NW: usize>(
    mut eval: impl FnMut(&[f64; NW]) -> f64,
    w: &[f64; NW],
    lo: impl Fn(usize) -> f64,
    hi: impl Fn(usize) -> f64,
    what: &str,
) {
    let j0 = eval(w);
    // h = 1e-7 on inputs of size ≤ 0.5; the tolerance covers the rounding of J, 1e-15·|J|/h.
    let h = 1e-7;
    let tol = 1e-6 * (1.0 + j0.abs());
    for i in 0..NW {
        for dir in [-1.0, 1.0] {
            let mut wt = *w;
            wt[i] += dir * h;
            if wt[i] < lo(i) || wt[i] > hi(i) {
                continue;
            }
            let q = (eval(&wt) - j0) / h;
            assert!(
                q >= -tol,
                "{what}: J decreases along {dir:+} e_{i}: quotient {q:e} < -{tol:e} (J = {j0})"
            );
        }
    }
}

#[test]
fn linear_quadratic_problem_converges_in_one_step() {
    let mut ctl = DiController::new();
    let x0 = [0.0, 0.0];
    let info = ctl.inspect_mut().solve_ocp(&x0);
    // Gauss–Newton is exact here: the first QP lands on the optimum, the second confirms.
    assert_eq!(info.status, SqpStatus::Solved, "{info:?}");
    assert!(info.iterations <= 2, "{info:?}");
    // The hard velocity limit 0.3 is active somewhere along the prediction.
    let vmax = ctl
        .inspect()
        .predicted_states()
        .iter()
        .map(|x| x[1])
        .fold(f64::MIN, f64::max);
    assert!(vmax <= 0.3 + 1e-8 && vmax > 0.29, "max velocity {vmax}");
    assert!(info.res_ineq <= 1e-8);
    let w = *ctl.inspect().controls();
    // Against the exact merit with the hard constraint as a large exact penalty.
    let mut probe = DiController::new();
    check_coordinate_optimality(
        |w| {
            let c = probe.inspect_mut().evaluate(&x0, w);
            let viol: f64 = probe
                .inspect()
                .predicted_states()
                .iter()
                .map(|x| (x[1] - 0.3).max(0.0))
                .sum();
            c.total + 1e6 * viol
        },
        &w,
        |_| -1.0,
        |_| 1.0,
        "double integrator",
    );
}

#[test]
fn evaluate_splits_the_cost_and_matches_the_solver() {
    let mut ctl = FishController::new();
    ctl.set_target(2.0, 1.0).unwrap();
    let x0 = [0.0, 0.0, 0.0, 0.1, 0.0, 0.0];
    let info = ctl.inspect_mut().solve_ocp(&x0);
    assert!(info.status.is_converged(), "{info:?}");
    let w = *ctl.inspect().controls();
    let c = ctl.inspect_mut().evaluate(&x0, &w);
    assert_eq!(
        c, info.cost,
        "evaluate at the solution must reproduce the solver's cost"
    );
    let sum = c.outputs + c.inputs + c.soft + c.terminal;
    assert!((c.total - sum).abs() <= 1e-12 * c.total.abs());
    // Inputs term by hand: moves 0..3 once, move 4 eleven times, r = 0.01.
    let by_hand: f64 = (0..15)
        .map(|k| {
            let m = k.min(4);
            0.01 * (w[2 * m] * w[2 * m] + w[2 * m + 1] * w[2 * m + 1])
        })
        .sum();
    assert!(
        (c.inputs - by_hand).abs() <= 1e-15,
        "inputs {} vs {by_hand}",
        c.inputs
    );
    // Outputs by hand on the stored trajectory, stage-1 weights.
    let ys = ctl.inspect().predicted_outputs();
    let out: f64 = ys
        .iter()
        .map(|y| 100.0 * y[0] * y[0] + 100.0 * y[1] * y[1] + 10.0 * y[2] * y[2])
        .sum();
    assert!((c.outputs - out).abs() <= 1e-12 * out);
    let soft: f64 = ys
        .iter()
        .map(|y| {
            let s = (-y[0]).max(0.0);
            1e3 * s + 1e5 * s * s
        })
        .sum();
    assert!((c.soft - soft).abs() <= 1e-12 * (1.0 + soft));
}

#[test]
fn fish_ocp_solutions_are_coordinatewise_optimal() {
    let seed = 0x5EED_0005;
    println!("seed {seed:#x}");
    let mut rng = Rng(seed);
    let mut solved = 0;
    let mut iters = Vec::new();
    for case in 0..40 {
        let target = [rng.range(-5.0, 5.0), rng.range(-5.0, 5.0)];
        let x0 = [
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
            rng.range(-3.1, 3.1),
            rng.range(0.0, 0.15),
            rng.range(-0.03, 0.03),
            rng.range(-0.2, 0.2),
        ];
        let mode = if rng.uniform() < 0.5 { 0 } else { 1 };
        let mut ctl = FishController::new();
        ctl.set_target(target[0], target[1]).unwrap();
        ctl.set_mode(mode).unwrap();
        let info = ctl.inspect_mut().solve_ocp(&x0);
        iters.push(info.iterations);
        let w = *ctl.inspect().controls();
        for (i, v) in w.iter().enumerate() {
            assert!(*v >= Fish::U_LO[i % 2] && *v <= Fish::U_HI[i % 2]);
        }
        if !info.status.is_converged() {
            println!("case {case}: {info:?}");
            continue;
        }
        solved += 1;
        let mut probe = FishController::new();
        probe.set_target(target[0], target[1]).unwrap();
        probe.set_mode(mode).unwrap();
        check_coordinate_optimality(
            |w| probe.inspect_mut().evaluate(&x0, w).total,
            &w,
            |i| Fish::U_LO[i % 2],
            |i| Fish::U_HI[i % 2],
            &format!("seed {seed:#x} case {case} x0 {x0:?} target {target:?} mode {mode}"),
        );
        // Restarting at the solution (now with the Gauss–Newton Hessian, reset at each solve):
        // converged within a few QPs, without moving by more than the solver's step
        // guarantee — 1e-8, or `tol_floor_step` when the first solve stopped at the rounding
        // floor, where a flat direction leaves `w` determined only to that step.
        let at_floor = info.step_norm > ctl.settings().tol_step;
        let tol_restart = if at_floor {
            ctl.settings().tol_floor_step
        } else {
            1e-8
        };
        let again = ctl.inspect_mut().solve_ocp(&x0);
        assert!(
            again.status.is_converged() && again.iterations <= 5,
            "case {case}: {again:?}"
        );
        for (a, b) in ctl.inspect().controls().iter().zip(&w) {
            assert!(
                (a - b).abs() <= tol_restart,
                "case {case}: restart moved the solution {a} vs {b}"
            );
        }
    }
    iters.sort_unstable();
    println!(
        "solved {solved}/40, iterations median {} max {}",
        iters[20], iters[39]
    );
    assert!(solved >= 36, "only {solved}/40 cold solves converged");
}

#[test]
fn forced_mode_uses_its_weights_and_supervisor_latches() {
    let mut ctl = FishController::new();
    assert_eq!(ctl.mode_name(), "stage1");
    // Target straight ahead: |alpha_h| = 0 < eta, so the supervisor switches at once.
    let step = ctl.step(&[0.0; 6]).unwrap();
    assert!(step.mode_switched && step.mode == 1);
    // Target behind: the guard no longer holds, but the switch is latched.
    ctl.set_target(-4.0, 0.0).unwrap();
    let step = ctl.step(&[0.0; 6]).unwrap();
    assert_eq!(step.mode, 1);
    assert!(!step.mode_switched);
    ctl.reset();
    assert_eq!(ctl.mode(), 0);
    let step = ctl.step(&[0.0; 6]).unwrap();
    assert_eq!(step.mode, 0, "target behind: stays in stage 1");
    assert!(ctl.set_mode(2).is_err());
    ctl.set_mode_named("stage2").unwrap();
    let info = ctl.inspect_mut().solve_ocp(&[0.0; 6]);
    assert_eq!(info.mode, 1);
}

#[test]
fn settings_are_validated() {
    assert!(Settings::default().validate().is_ok());
    let bad = [
        Settings {
            max_iter: 0,
            ..Settings::default()
        },
        Settings {
            tol_step: f64::NAN,
            ..Settings::default()
        },
        Settings {
            tol_stat: -1.0,
            ..Settings::default()
        },
        Settings {
            ls_backtrack: 1.0,
            ..Settings::default()
        },
        Settings {
            reg_min: 1.0,
            reg_max: 0.5,
            ..Settings::default()
        },
        Settings {
            max_time: 1e-3,
            clock: None,
            ..Settings::default()
        },
        Settings {
            max_time: f64::NAN,
            ..Settings::default()
        },
    ];
    for s in bad {
        assert!(s.validate().is_err(), "{s:?} should be rejected");
        assert!(FishController::new().with_settings(s).is_err());
    }
}

#[test]
fn time_budget_stops_the_solve() {
    // A clock that advances one second per reading: any finite budget below 1 s ends the
    // solve after the first iteration.
    use std::sync::atomic::{AtomicU64, Ordering};
    static TICKS: AtomicU64 = AtomicU64::new(0);
    fn clock() -> f64 {
        TICKS.fetch_add(1, Ordering::Relaxed) as f64
    }
    let settings = Settings {
        max_time: 0.5,
        clock: Some(clock),
        ..Settings::default()
    };
    let mut ctl = FishController::new().with_settings(settings).unwrap();
    ctl.set_target(-3.0, 2.0).unwrap();
    let info = ctl.inspect_mut().solve_ocp(&[0.0; 6]);
    assert_eq!(info.status, SqpStatus::TimeBudget, "{info:?}");
    assert_eq!(info.iterations, 1);
    assert!(info.solve_time.is_some());
}

#[test]
fn warm_start_shifts_by_one_move() {
    let mut ctl = FishController::new();
    let w: [f64; 10] = core::array::from_fn(|i| {
        if i % 2 == 0 {
            0.05 * i as f64
        } else {
            0.01 * i as f64
        }
    });
    ctl.inspect_mut().set_controls(&w);
    ctl.inspect_mut().shift_warm_start();
    let s = ctl.inspect().controls();
    assert_eq!(s[..8], w[2..]);
    assert_eq!(s[8..], w[8..]);
}
