//! Closed-loop parking on the plant integrated from the spec's ODE (RK4, ten substeps per
//! control period).
//!
//! Success criterion: after 20 s the unicycle is within 1 cm and 1° of the target pose, and it
//! was within that tolerance over the whole last second (parked, not passing through).

use tsov_example_unicycle::{ColdStart, HEADING_TOL, POSITION_TOL, Run, park, wrap};

fn assert_parked(run: &Run) {
    let late = run.records.iter().filter(|r| r.t >= 19.0);
    for r in late {
        let pos = (r.x[0] - run.target[0]).hypot(r.x[1] - run.target[1]);
        let head = wrap(r.x[2] - run.target[2]).abs();
        assert!(
            pos <= POSITION_TOL && head <= HEADING_TOL,
            "target {:?}: at t = {:.1} s the pose {:?} is {:.2} mm and {:.3}° away",
            run.target,
            r.t,
            r.x,
            pos * 1e3,
            head.to_degrees()
        );
    }
    assert!(
        run.parked(),
        "target {:?}: final pose {:?} is {:.2} mm and {:.3}° away",
        run.target,
        run.final_state,
        run.position_error() * 1e3,
        run.heading_error().to_degrees()
    );
}

/// The sideways target straight beside the start: the controller must manoeuvre (the start
/// is on the symmetric "stand still" stationary point of the OCP). The first solve starts
/// from the embedder's feedback plan.
#[test]
fn parks_sideways_from_the_feedback_plan() {
    let run = park([0.0; 3], [0.0, 0.5, 0.0], 20.0, ColdStart::FeedbackPlan);
    assert_parked(&run);
    // A unicycle moves sideways only by turning: the heading must leave 0 on the way.
    let turn = run.records.iter().map(|r| r.x[2].abs()).fold(0.0, f64::max);
    assert!(
        turn >= 0.1,
        "no manoeuvre: the heading stayed within {turn} rad of 0"
    );
}

/// The same target from the controller's own cold start (no plan): this needs the solver
/// to leave the zero plan, which is a first-order stationary point of the OCP by symmetry
/// (a saddle). It fails while the solver stops at first-order points.
#[test]
fn parks_sideways_from_the_controllers_cold_start() {
    let run = park([0.0; 3], [0.0, 0.5, 0.0], 20.0, ColdStart::Controller);
    assert_parked(&run);
}

/// Targets ahead and turned, and behind and reversed.
#[test]
fn parks_to_poses_ahead_and_behind() {
    for target in [[1.0, 0.5, 1.0], [-0.8, 0.2, 3.0], [0.3, -0.6, -1.5]] {
        assert_parked(&park([0.0; 3], target, 20.0, ColdStart::FeedbackPlan));
    }
}
