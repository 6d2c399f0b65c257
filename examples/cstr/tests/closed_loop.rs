//! Closed loops on the plant integrated from the spec's ODE (RK4, twenty substeps per
//! control period, the bounds checked at every substep).
//!
//! Success criterion: from the low-conversion steady state the reactor reaches the
//! open-loop-unstable operating point (c_A = 0.5 mol/L, T = 350 K) and stays within
//! 0.005 mol/L and 0.5 K of it over every period from 5 min to 10 min; asked for a set point
//! beyond the temperature limit (T = 362.3 K) it settles within 0.5 K of the limit. In both
//! the temperature never exceeds 360 K and the concentration stays within [0, 1] mol/L.

use tsov_example_cstr::{LOW_CONVERSION, Run, T_MAX, run};

fn assert_within_bounds(run: &Run, what: &str) {
    assert!(
        run.max_temperature <= T_MAX,
        "{what}: the temperature reached {:.4} K",
        run.max_temperature
    );
    let (lo, hi) = run.concentration_range;
    assert!(
        lo >= 0.0 && hi <= 1.0,
        "{what}: c_A left [0, 1]: [{lo}, {hi}]"
    );
}

#[test]
fn reaches_and_holds_the_unstable_operating_point() {
    let r = run(LOW_CONVERSION, [0.5, 350.0], 10.0);
    assert_within_bounds(&r, "to the operating point");
    assert!(
        r.settled_at(0.5, 350.0, 0.005, 0.5, 5.0),
        "not settled at (0.5, 350): final {:?}",
        r.final_state
    );
}

#[test]
fn a_set_point_beyond_the_limit_settles_at_the_limit() {
    let r = run([0.5, 350.0], [0.3, 362.3], 10.0);
    assert_within_bounds(&r, "toward T = 362.3 K");
    assert!(
        r.settled_at(r.final_state[0], T_MAX, 1.0, 0.5, 5.0),
        "not settled within 0.5 K of the limit: final {:?}",
        r.final_state
    );
}
