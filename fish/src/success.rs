//! The one success rule of the fish study: **at the target and at rest over ground**.
//!
//! A fish has arrived when it is within [`DISTANCE_M`] of the target and its velocity over
//! ground (body velocity rotated to the world frame plus the water current) is below
//! [`SPEED_MPS`]. Every part of the study judges by this rule and only this rule:
//!
//! - a closed-loop run (`tsov sim`, the paper's runs, each `tsov sweep` case) *succeeds* when
//!   the rule holds at the end of the run;
//! - its *time to arrive* is the first plant sample (every
//!   [`crate::closed_loop::FINE_SAMPLE_S`]) at which the rule holds;
//! - a leg of the deployment mission (`tsov deploy`) ends when the rule holds at a control
//!   instant.
//!
//! Speed over ground, not through the water: holding station in a current means swimming
//! against it at the current's speed, and a fish carried away by a current is not at rest.

/// Success: within this distance of the target (m).
pub const DISTANCE_M: f64 = 0.05;
/// Success: below this speed over ground (m/s).
pub const SPEED_MPS: f64 = 0.01;

/// Whether a fish at `position` with velocity over ground `ground_velocity` is at the target
/// and at rest by the rule of this module.
pub fn arrived(position: [f64; 2], ground_velocity: [f64; 2], target: [f64; 2]) -> bool {
    distance(position, target) < DISTANCE_M && speed(ground_velocity) < SPEED_MPS
}

/// Distance from `position` to `target` (m).
pub fn distance(position: [f64; 2], target: [f64; 2]) -> f64 {
    (target[0] - position[0]).hypot(target[1] - position[1])
}

/// The magnitude of a velocity (m/s).
pub fn speed(velocity: [f64; 2]) -> f64 {
    velocity[0].hypot(velocity[1])
}

/// The velocity over ground of the fish state `[X, Y, ψ, u, v, ω]` in a current `[c_X, c_Y]`
/// (m/s): `R(ψ)(u, v) + c`.
pub fn ground_velocity(state: &[f64; 6], current: [f64; 2]) -> [f64; 2] {
    let [_, _, psi, u, v, _] = *state;
    let (s, c) = psi.sin_cos();
    [c * u - s * v + current[0], s * u + c * v + current[1]]
}

/// Why a run that did not succeed failed, from its end point: `far` (more than 0.5 m from the
/// target), `near` (within 0.5 m but not within [`DISTANCE_M`]) or `moving` (within the
/// distance but not at rest); `None` when it succeeded.
pub fn failure(terminal_distance_m: f64, success: bool) -> Option<&'static str> {
    if success {
        None
    } else if terminal_distance_m.is_nan() || terminal_distance_m > 0.5 {
        Some("far")
    } else if terminal_distance_m >= DISTANCE_M {
        Some("near")
    } else {
        Some("moving")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rest_is_judged_over_ground() {
        // Holding station against a 5 cm/s current: swimming at 5 cm/s through the water.
        let holding = [4.0, 0.0, std::f64::consts::PI, 0.05, 0.0, 0.0];
        let v = ground_velocity(&holding, [0.05, 0.0]);
        assert!(speed(v) < 1e-12, "{v:?}");
        assert!(arrived([4.0, 0.0], v, [4.0, 0.0]));
        // At rest in the water but carried by the current: not at rest.
        let drifting = [4.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        assert!(!arrived(
            [4.0, 0.0],
            ground_velocity(&drifting, [0.05, 0.0]),
            [4.0, 0.0]
        ));
        assert!(!arrived([4.0, 0.06], [0.0, 0.0], [4.0, 0.0]));
        assert!(!arrived([f64::NAN, 0.0], [0.0, 0.0], [4.0, 0.0]));
    }

    #[test]
    fn failures_are_classified() {
        assert_eq!(failure(0.01, true), None);
        assert_eq!(failure(0.6, false), Some("far"));
        assert_eq!(failure(f64::NAN, false), Some("far"));
        assert_eq!(failure(0.2, false), Some("near"));
        assert_eq!(failure(0.01, false), Some("moving"));
    }
}
