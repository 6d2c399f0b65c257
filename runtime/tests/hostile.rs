//! Hostile inputs: NaN, ±inf and huge states and parameters give `Err` or an in-bounds input
//! with a status, never a panic; an `Err` changes nothing.
// Matrix code reads best with explicit row/column counters.
#![allow(clippy::needless_range_loop)]

mod common;

use common::fish::{Fish, FishController};
use proptest::prelude::*;
use tsov_runtime::{Model, ParamError, StepError};

fn assert_in_bounds(u: &[f64; 2]) {
    for j in 0..2 {
        assert!(
            u[j] >= Fish::U_LO[j] && u[j] <= Fish::U_HI[j],
            "u = {u:?} out of bounds"
        );
    }
}

/// Finite values spanning tiny to huge magnitudes, plus the special ones.
fn hostile_value() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -10.0..10.0f64,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
        1 => Just(1e300),
        1 => Just(-1e300),
        1 => Just(f64::MAX),
        1 => Just(f64::MIN_POSITIVE),
        1 => Just(5e-324),
        1 => (-300.0..300.0f64).prop_map(|e| 10f64.powf(e)),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    #[test]
    fn hostile_states_never_panic(state in prop::array::uniform6(hostile_value())) {
        let mut ctl = FishController::new();
        // Warm the controller up so there is state an Err must not disturb.
        ctl.step(&[0.0; 6]).unwrap();
        let (w, mode) = (*ctl.inspect().controls(), ctl.mode());
        match ctl.step(&state) {
            Err(StepError::NonFiniteState) => {
                prop_assert!(state.iter().any(|v| !v.is_finite()));
                prop_assert_eq!(ctl.inspect().controls(), &w);
                prop_assert_eq!(ctl.mode(), mode);
            }
            Ok(step) => {
                prop_assert!(state.iter().all(|v| v.is_finite()));
                assert_in_bounds(&step.u);
                // The next step from a sane state still works.
                let next = ctl.step(&[0.0; 6]).unwrap();
                assert_in_bounds(&next.u);
            }
            Err(e) => prop_assert!(false, "a fixed-size state cannot fail with {}", e),
        }
    }

    #[test]
    fn hostile_params_never_panic(target in prop::array::uniform2(hostile_value()),
                                  state in prop::array::uniform6(-5.0..5.0f64)) {
        let mut ctl = FishController::new();
        let before = *ctl.params();
        match ctl.set_target(target[0], target[1]) {
            Err(ParamError::NonFinite) => {
                prop_assert!(target.iter().any(|v| !v.is_finite()));
                prop_assert_eq!(ctl.params(), &before);
            }
            Err(e) => prop_assert!(false, "unexpected {e:?}"),
            Ok(()) => {}
        }
        let step = ctl.step(&state).unwrap();
        assert_in_bounds(&step.u);
    }
}

#[test]
fn huge_target_gives_a_status_and_a_safe_input() {
    let mut ctl = FishController::new();
    ctl.set_target(1e300, -1e300).unwrap();
    let step = ctl.step(&[0.0; 6]).unwrap();
    assert_in_bounds(&step.u);
    println!("target 1e300: {:?}", step.status);
    assert!(ctl.set_param(7, 1.0).is_err());
    assert!(ctl.set_param(0, f64::NAN).is_err());
    assert!(ctl.set_param_named("nope", 1.0).is_err());
    ctl.set_param_named("X_T", 2.0).unwrap();
    assert_eq!(ctl.params()[0], 2.0);
}

#[test]
fn huge_state_gives_a_status_and_a_safe_input() {
    let mut ctl = FishController::new();
    for state in [
        [1e300; 6],
        [0.0, 0.0, 0.0, 1e300, -1e300, 1e300],
        [0.0, 0.0, 1e18, 0.0, 0.0, 0.0],
    ] {
        let step = ctl.step(&state).unwrap();
        assert_in_bounds(&step.u);
        println!("state {state:?}: {:?} u {:?}", step.status, step.u);
    }
    let mut w = [f64::NAN; 10];
    w[0] = 7.0;
    ctl.inspect_mut().set_controls(&w);
    assert_eq!(ctl.inspect().controls()[0], 0.5, "clamped into the bounds");
    assert_eq!(
        ctl.inspect().controls()[1],
        0.0,
        "NaN becomes the safe input"
    );
}
