//! Statuses that tell the truth: a model overflow at finite inputs is `ModelNonFinite`, not
//! `NonFiniteInput`; a clock that fails under a finite time budget ends the solve with
//! `ClockFault`; settings under which `Solved` would mean nothing are rejected.

mod common;

use std::sync::atomic::{AtomicU64, Ordering};

use common::fish::{Fish, FishController};
use tsov_runtime::{Model, Settings, SettingsError, SqpStatus};

fn assert_in_bounds(u: &[f64; 2]) {
    for j in 0..2 {
        assert!(
            u[j] >= Fish::U_LO[j] && u[j] <= Fish::U_HI[j],
            "u = {u:?} out of bounds"
        );
    }
}

#[test]
fn a_model_overflow_at_finite_inputs_is_model_non_finite() {
    // The paper's velocity bound exp(K_x r / M_x) overflows beyond ~1065 m (its square in
    // the cost from ~532 m): every input is finite, the model is not.
    let mut ctl = FishController::new();
    ctl.set_target(2000.0, 0.0).unwrap();
    let step = ctl.step(&[0.0; 6]).unwrap();
    assert_eq!(step.status, SqpStatus::ModelNonFinite);
    assert!(step.status.is_failed());
    assert_in_bounds(&step.u);
    // A huge but finite velocity: the quadratic drag overflows.
    let mut ctl = FishController::new();
    let step = ctl.step(&[0.0, 0.0, 0.0, 1e200, 0.0, 0.0]).unwrap();
    assert_eq!(step.status, SqpStatus::ModelNonFinite);
    assert_in_bounds(&step.u);
}

#[test]
fn a_non_finite_state_given_to_the_solve_is_non_finite_input() {
    let mut ctl = FishController::new();
    let info = ctl
        .inspect_mut()
        .solve_ocp(&[f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0]);
    assert_eq!(info.status, SqpStatus::NonFiniteInput);
    assert_eq!(info.status.as_str(), "non_finite_input");
    assert_in_bounds(&[ctl.inspect().controls()[0], ctl.inspect().controls()[1]]);
}

fn nan_clock() -> f64 {
    f64::NAN
}

/// A clock that runs backwards by a second at every reading.
fn backward_clock() -> f64 {
    static T: AtomicU64 = AtomicU64::new(0);
    -(T.fetch_add(1, Ordering::Relaxed) as f64)
}

#[test]
fn a_failing_clock_exhausts_a_finite_budget_and_says_so() {
    for (clock, name) in [
        (nan_clock as fn() -> f64, "NaN"),
        (backward_clock as fn() -> f64, "backwards"),
    ] {
        let settings = Settings {
            max_time: 10.0,
            clock: Some(clock),
            ..Settings::default()
        };
        let mut ctl = FishController::new().with_settings(settings).unwrap();
        ctl.set_target(4.0, 0.0).unwrap();
        let step = ctl.step(&[0.0; 6]).unwrap();
        assert_eq!(step.status, SqpStatus::ClockFault, "{name} clock");
        assert!(step.status.is_inexact(), "{name} clock");
        assert_eq!(
            step.iterations, 1,
            "{name} clock: stops after the first step"
        );
        assert_eq!(step.solve_time, None, "{name} clock: no solve time");
        assert_in_bounds(&step.u);
    }
    // Without a finite budget the clock only times the solve, and a failing one times nothing.
    let settings = Settings {
        clock: Some(nan_clock),
        ..Settings::default()
    };
    let mut ctl = FishController::new().with_settings(settings).unwrap();
    let step = ctl.step(&[0.0; 6]).unwrap();
    assert_eq!(step.status, SqpStatus::Solved);
    assert_eq!(step.solve_time, None);
}

#[test]
fn tolerances_that_make_solved_meaningless_are_rejected() {
    for (settings, name) in [
        (
            Settings {
                tol_step: 1e300,
                ..Settings::default()
            },
            "tol_step",
        ),
        (
            Settings {
                tol_stat: 1.0,
                ..Settings::default()
            },
            "tol_stat",
        ),
        (
            Settings {
                tol_ineq: 0.5,
                ..Settings::default()
            },
            "tol_ineq",
        ),
        (
            Settings {
                tol_floor_step: 1e3,
                ..Settings::default()
            },
            "tol_floor_step",
        ),
        (
            Settings {
                tol_qp: 1e-3,
                ..Settings::default()
            },
            "tol_qp",
        ),
    ] {
        assert_eq!(
            settings.validate(),
            Err(SettingsError::LooseTolerance(name)),
            "{name}"
        );
        assert!(
            FishController::new().with_settings(settings).is_err(),
            "{name}"
        );
    }
    let e = Settings {
        tol_min_step: 1.0,
        ..Settings::default()
    }
    .validate();
    assert_eq!(e, Err(SettingsError::BadLineSearch("tol_min_step")));
    // Relative to the inputs: the fish's u2 spans 0.4, so a step test of 5e-3 (fine in
    // absolute terms) is above 1 % of that range and rejected by the controller.
    let loose = Settings {
        tol_step: 5e-3,
        ..Settings::default()
    };
    assert_eq!(loose.validate(), Ok(()));
    assert_eq!(
        loose.validate_for_inputs(&Fish::U_LO, &Fish::U_HI),
        Err(SettingsError::LooseTolerance("tol_step"))
    );
    assert!(FishController::new().with_settings(loose).is_err());
    let msg = SettingsError::LooseTolerance("tol_step").to_string();
    assert!(msg.contains("too loose for `Solved`"), "{msg}");
    assert!(
        FishController::new()
            .with_settings(Settings::default())
            .is_ok()
    );
}
