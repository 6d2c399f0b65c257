//! `set_target`: exactly one value per declared target parameter (an array of `NT` on
//! `Controller`, a length-checked slice on `DynController`), all checked before any is set.

mod common;

use common::fish::FishController;
use common::linear::DiController;
use tsov_runtime::{DynController, Model, ParamError};

#[test]
fn the_array_sets_the_declared_params_in_order() {
    let mut ctl = FishController::new();
    ctl.set_target(&[3.5, -1.25]).unwrap();
    let t = <common::fish::Fish as Model<6, 2, 2, 3, 1>>::TARGET;
    assert_eq!(t, [0, 1]);
    assert_eq!(ctl.params(), &[3.5, -1.25]);
    let mut out = [0.0; 2];
    assert_eq!(ctl.target_into(&mut out), 2);
    assert_eq!(out, [3.5, -1.25]);
}

#[test]
fn a_slice_of_the_wrong_length_is_refused_and_changes_nothing() {
    let mut ctl: Box<dyn DynController> = Box::new(FishController::new());
    assert_eq!(ctl.target_params(), [0, 1]);
    let before = ctl.params().to_vec();
    for bad in [&[][..], &[1.0][..], &[1.0, 2.0, 3.0][..]] {
        assert_eq!(
            ctl.set_target(bad),
            Err(ParamError::TargetLength {
                expected: 2,
                got: bad.len()
            })
        );
        assert_eq!(ctl.params(), before.as_slice());
    }
    let e = ctl.set_target(&[1.0]).unwrap_err();
    assert_eq!(
        e.to_string(),
        "the spec declares 2 target parameters, got 1 value"
    );
    ctl.set_target(&[-2.0, 0.5]).unwrap();
    assert_eq!(ctl.params(), [-2.0, 0.5]);
}

#[test]
fn a_non_finite_value_is_refused_before_any_is_set() {
    let mut ctl = FishController::new();
    ctl.set_target(&[1.0, 1.0]).unwrap();
    assert_eq!(ctl.set_target(&[2.0, f64::NAN]), Err(ParamError::NonFinite));
    assert_eq!(ctl.params(), &[1.0, 1.0]);
}

#[test]
fn a_model_without_target_says_so() {
    let mut ctl = DiController::new();
    assert_eq!(ctl.set_target(&[]), Err(ParamError::NoTarget));
    let dynamic: &mut dyn DynController = &mut ctl;
    assert!(dynamic.target_params().is_empty());
    assert_eq!(dynamic.set_target(&[1.0]), Err(ParamError::NoTarget));
}
