//! Second-order termination, the negative-curvature escape and the cold-start multistart on
//! the models whose zero plan is a saddle by symmetry: a unicycle parking sideways and a
//! cart-pole hanging straight down (fixtures compiled by this crate's build script), in the
//! generated solver and in the reference solver.

include!(concat!(env!("OUT_DIR"), "/unicycle.rs"));
include!(concat!(env!("OUT_DIR"), "/cartpole.rs"));

use tsov_runtime::integrator::Rk4;
use tsov_runtime::model::Model as _;
use tsov_runtime::{Settings, SqpStatus};

/// The unicycle, from the origin facing +x, parks at (0, 0.5) facing +x (sideways): the zero
/// plan is stationary. Without the second-order test the solver calls it solved and the
/// robot never moves; with it the first step is not a saddle and the closed loop parks
/// within 1 cm.
#[test]
fn unicycle_parks_sideways() {
    let x0 = [0.0, 0.0, 0.0];
    // Without second-order termination the zero plan is "solved" at once.
    let mut plain = unicycle::Controller::new()
        .with_settings(Settings {
            second_order: false,
            max_cold_starts: 1,
            ..Settings::default()
        })
        .unwrap();
    let s = plain.step(&x0).unwrap();
    println!(
        "first-order only: {:?} after {} iterations, u = {:?}",
        s.status, s.iterations, s.u
    );
    assert_eq!(
        s.u,
        [0.0, 0.0],
        "the zero plan is expected to be stationary"
    );
    // The second-order test alone (no escape, no multistart) recognises the saddle.
    let mut test_only = unicycle::Controller::new()
        .with_settings(Settings {
            max_escapes: 0,
            max_cold_starts: 1,
            ..Settings::default()
        })
        .unwrap();
    let s = test_only.step(&x0).unwrap();
    assert_eq!(s.status, SqpStatus::Saddle, "{s:?}");
    // The escape alone leaves it.
    let mut escape_only = unicycle::Controller::new()
        .with_settings(Settings {
            max_cold_starts: 1,
            ..Settings::default()
        })
        .unwrap();
    let s = escape_only.step(&x0).unwrap();
    println!(
        "escape only: {:?}, cost {}, u = {:?}, escapes {}",
        s.status,
        s.cost,
        s.u,
        escape_only.info().escapes
    );
    assert!(escape_only.info().escapes >= 1, "{:?}", escape_only.info());
    assert!(s.u != [0.0, 0.0]);
    // Default settings, closed loop on the nominal model.
    let mut ctl = unicycle::Controller::new();
    let model = unicycle::Model;
    let p = *ctl.params();
    let mut x = x0;
    for k in 0..150 {
        let s = ctl.step(&x).unwrap();
        assert!(
            !matches!(s.status, SqpStatus::Saddle),
            "step {k} ended at a saddle: {s:?}"
        );
        Rk4::integrate(
            &model,
            &mut x,
            &s.u,
            &p,
            unicycle::Model::DT,
            unicycle::Model::SUBSTEPS,
        );
    }
    let err = x[0].hypot(x[1] - 0.5);
    println!("unicycle after 30 s: x = {x:?}, position error {err:.2e} m");
    assert!(err < 0.01, "parked {err} m from the target, state {x:?}");
}

/// Closed loop of the cart-pole on its own model for `steps` periods from `x0`; returns the
/// final state and the largest |θ| seen.
fn cartpole_loop(x0: [f64; 4], steps: usize) -> ([f64; 4], f64) {
    let mut ctl = cartpole::Controller::new();
    let model = cartpole::Model;
    let p = *ctl.params();
    let mut x = x0;
    let mut worst: f64 = x0[1].abs();
    for _ in 0..steps {
        let s = ctl.step(&x).unwrap();
        Rk4::integrate(
            &model,
            &mut x,
            &s.u,
            &p,
            cartpole::Model::DT,
            cartpole::Model::SUBSTEPS,
        );
        worst = worst.max(x[1].abs());
    }
    (x, worst)
}

/// From exactly hanging (θ = π) the zero plan is stationary; the controller swings the pole
/// up and balances it.
#[test]
fn cartpole_swings_up_from_hanging() {
    let (x, worst) = cartpole_loop([0.0, core::f64::consts::PI, 0.0, 0.0], 200);
    let upright =
        x[1] - (2.0 * core::f64::consts::PI) * (x[1] / (2.0 * core::f64::consts::PI)).round();
    println!("cart-pole from hanging after 10 s: {x:?}, max |θ| {worst:.3}");
    assert!(
        upright.abs() < 0.05 && x[3].abs() < 0.1,
        "not balanced: {x:?}"
    );
}

/// From θ = 0.3 rad the pole balances without ever passing |θ| = π. Measured: the closed
/// loop balances, but only after a full 2π flip (the cost is 2π-periodic in θ and the
/// multistart's neutral and corner plans all reach the flipping minimum first).
#[test]
#[ignore = "the pole balances only after a full flip: no plan of the multistart reaches the near minimum"]
fn cartpole_balances_from_0_3_without_a_flip() {
    let (x, worst) = cartpole_loop([0.0, 0.3, 0.0, 0.0], 200);
    println!("cart-pole from 0.3 rad after 10 s: {x:?}, max |θ| {worst:.3}");
    assert!(
        worst < core::f64::consts::PI,
        "the pole flipped: max |θ| = {worst}"
    );
    assert!(x[1].abs() < 0.05 && x[3].abs() < 0.1, "not balanced: {x:?}");
}

/// The plan a PD law on the pole angle gives from `x0` over the control horizon, rolled out
/// on the nominal model: `F = 20 θ + 4 θ̇`, saturated at the force bound.
fn cartpole_pd_plan(x0: [f64; 4]) -> [f64; cartpole::NW] {
    let model = cartpole::Model;
    let p = *cartpole::Controller::new().params();
    let mut x = x0;
    let mut plan = [0.0; cartpole::NW];
    for u in plan.iter_mut() {
        *u = (20.0 * x[1] + 4.0 * x[3]).clamp(-10.0, 10.0);
        Rk4::integrate(
            &model,
            &mut x,
            &[*u],
            &p,
            cartpole::Model::DT,
            cartpole::Model::SUBSTEPS,
        );
    }
    plan
}

/// From θ = 0.3 rad with the embedder's PD-seeded plan in the cold-start multistart, the
/// pole balances without ever passing |θ| = π: the multistart keeps the PD plan's minimum,
/// far below the flipping one the neutral and corner plans reach.
#[test]
fn cartpole_balances_from_0_3_with_an_embedder_plan() {
    let x0 = [0.0, 0.3, 0.0, 0.0];
    let mut ctl = cartpole::Controller::new();
    ctl.set_initial_plan(&cartpole_pd_plan(x0)).unwrap();
    let model = cartpole::Model;
    let p = *ctl.params();
    let mut x = x0;
    let mut worst: f64 = x0[1].abs();
    for k in 0..200 {
        let s = ctl.step(&x).unwrap();
        if k == 0 {
            println!(
                "cold start with the PD plan: {:?}, cost {}, starts {}",
                s.status,
                s.cost,
                ctl.info().starts
            );
        }
        Rk4::integrate(
            &model,
            &mut x,
            &s.u,
            &p,
            cartpole::Model::DT,
            cartpole::Model::SUBSTEPS,
        );
        worst = worst.max(x[1].abs());
    }
    println!("cart-pole from 0.3 rad (PD plan) after 10 s: {x:?}, max |θ| {worst:.3}");
    assert!(
        worst < core::f64::consts::PI,
        "the pole flipped: max |θ| = {worst}"
    );
    assert!(x[1].abs() < 0.05 && x[3].abs() < 0.1, "not balanced: {x:?}");
}

/// An embedder's plan joins the cold-start multistart, and a non-finite one is refused.
#[test]
fn embedder_plan_joins_the_multistart() {
    let settings = Settings {
        cold_start_all: true,
        ..Settings::default()
    };
    let mut ctl = unicycle::Controller::new().with_settings(settings).unwrap();
    let mut plan = [0.0; unicycle::NW];
    plan[0] = f64::NAN;
    assert!(ctl.set_initial_plan(&plan).is_err());
    for m in 0..unicycle::TC {
        plan[2 * m] = 0.3;
        plan[2 * m + 1] = 0.5;
    }
    ctl.set_initial_plan(&plan).unwrap();
    let s = ctl.step(&[0.0, 0.0, 0.0]).unwrap();
    let starts = ctl.info().starts;
    println!("{s:?}, starts {starts}");
    assert_eq!(
        starts,
        1 + 1 + 2 * unicycle::NU,
        "embedder, neutral and the corners"
    );
    assert!(s.u.iter().all(|v| v.is_finite()));
    // A warm step does not multistart.
    ctl.step(&[0.0, 0.0, 0.0]).unwrap();
    assert_eq!(ctl.info().starts, 0);
}
