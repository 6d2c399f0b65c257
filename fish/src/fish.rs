//! The robotic fish's physical constants (paper Table 1) and the error outputs of Sect. 3.
//!
//! Everything here is written by hand from the paper, independently of the spec and of the
//! generated controller: the plants and the metrics must not share code with the model the
//! controllers were compiled from, or a modelling error would cancel out in the comparison.

use std::f64::consts::PI;

/// Mass in surge including added mass, `M_x = m_b + m_ax` (kg).
pub const M_X: f64 = 1.0 + 2.0;
/// Mass in sway including added mass, `M_y = m_b + m_ay` (kg).
pub const M_Y: f64 = 1.0 + 2.0;
/// Yaw moment of inertia including added inertia, `Λ_z = Λ_b + Λ_az` (kg·m²).
pub const LAMBDA_Z: f64 = 0.01 + 0.01;
/// Surge damping coefficient `K_x`.
pub const K_X: f64 = 2.0;
/// Sway damping coefficient `K_y`.
pub const K_Y: f64 = 20.0;
/// Yaw damping coefficient `K_τ`.
pub const K_TAU: f64 = 0.1;
/// Tail coefficient `K_t = m L² / 2` (kg·m²).
pub const K_T: f64 = 0.0053;
/// Scaling of the averaged tail force, `K_force`.
pub const K_FORCE: f64 = 40.0;
/// Scaling of the averaged tail moment, `K_moment` (a constant of the paper's model (4)).
pub const K_MOMENT: f64 = -10.0;
/// Distance from the centre of gravity to the tail joint, `r_bt` (m).
pub const R_BT: f64 = -0.2;
/// Tail length `L` (m).
pub const TAIL_LENGTH: f64 = 0.13;
/// Velocity-constraint time constant `τ` of eq. (9) (s), paper Sect. 4.
pub const TAU: f64 = 50.0;
/// Lower bound of the thrust input `u1`.
pub const U1_MIN: f64 = 0.0;
/// Upper bound of the thrust input `u1`.
pub const U1_MAX: f64 = 0.5;
/// Bound of the steering input: `|u2| <= U2_MAX`.
pub const U2_MAX: f64 = 0.2;

/// Clamps an input to the paper's box `0 <= u1 <= 0.5`, `|u2| <= 0.2`; a non-finite component
/// becomes 0 (no thrust, no steering).
pub fn clamp_input(u: [f64; 2]) -> [f64; 2] {
    let finite_or_zero = |v: f64| if v.is_finite() { v } else { 0.0 };
    [
        finite_or_zero(u[0]).clamp(U1_MIN, U1_MAX),
        finite_or_zero(u[1]).clamp(-U2_MAX, U2_MAX),
    ]
}

/// Wraps an angle to `(−π, π]`.
pub fn wrap_angle(a: f64) -> f64 {
    let w = a.rem_euclid(2.0 * PI); // [0, 2π)
    if w > PI { w - 2.0 * PI } else { w }
}

/// The velocity bound of eq. (9): `V_max(r) = M_x / (K_x τ) · (exp(K_x r / M_x) − 1)` (m/s).
pub fn v_max(r: f64) -> f64 {
    M_X / (K_X * TAU) * ((K_X * r / M_X).exp() - 1.0)
}

/// Free deceleration, eq. (6): the surge velocity `t` seconds after thrust stops from `v0`,
/// when `v = ω = 0` and `u1 = u2 = 0`: `u(t) = 1 / (1/v0 + K_x t / M_x)`.
pub fn free_deceleration(v0: f64, t: f64) -> f64 {
    if v0 <= 0.0 {
        return 0.0;
    }
    1.0 / (1.0 / v0 + K_X / M_X * t)
}

/// Free movement distance over `[0, t]`, eq. (7): `d = M_x / K_x · ln(1 + K_x v0 t / M_x)`.
pub fn free_distance(v0: f64, t: f64) -> f64 {
    M_X / K_X * (1.0 + K_X * v0 * t / M_X).ln()
}

/// The error outputs of Sect. 3 at a state, computed exactly (no regularisation).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct ErrorOutputs {
    /// Distance to the target `r` (m).
    pub r: f64,
    /// Resultant speed `V_c = sqrt(u² + v²)` (m/s).
    pub speed: f64,
    /// Velocity error `V_e = V_max(r) − V_c`, eq. (12) (m/s).
    pub v_e: f64,
    /// Heading error `α_h = φ − ψ` wrapped to `(−π, π]`, eq. (11) (rad).
    pub alpha_h: f64,
    /// Velocity-orientation error `α_v = φ − γ − ψ` wrapped to `(−π, π]`, eq. (18), with
    /// `γ = atan2(v, u)`; at rest (`u = v = 0`) `γ = 0` so `α_v = α_h` (rad).
    pub alpha_v: f64,
}

impl ErrorOutputs {
    /// Evaluates the outputs at `state = [X, Y, ψ, u, v, ω]` for the target `(x_t, y_t)`.
    pub fn at(state: &[f64; 6], target: [f64; 2]) -> Self {
        let [x, y, psi, u, v, _omega] = *state;
        let x_e = target[0] - x;
        let y_e = target[1] - y;
        let r = x_e.hypot(y_e);
        let speed = u.hypot(v);
        // Target in the body frame; atan2 of it is wrap(φ − ψ) without computing φ.
        let x_b = psi.cos() * x_e + psi.sin() * y_e;
        let y_b = -psi.sin() * x_e + psi.cos() * y_e;
        let alpha_h = if r > 0.0 { y_b.atan2(x_b) } else { 0.0 };
        let gamma = if speed > 0.0 { v.atan2(u) } else { 0.0 };
        ErrorOutputs {
            r,
            speed,
            v_e: v_max(r) - speed,
            alpha_h,
            alpha_v: wrap_angle(alpha_h - gamma),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_angle_range() {
        for k in -20..=20 {
            let a = f64::from(k) * 0.7;
            let w = wrap_angle(a);
            assert!(w > -PI && w <= PI, "wrap({a}) = {w}");
            assert!(
                ((a - w) / (2.0 * PI)).fract().abs() < 1e-9
                    || ((a - w) / (2.0 * PI)).fract().abs() > 1.0 - 1e-9
            );
        }
        assert_eq!(wrap_angle(PI), PI);
        assert_eq!(wrap_angle(-PI), PI);
    }

    #[test]
    fn outputs_at_rest_at_origin() {
        let o = ErrorOutputs::at(&[0.0; 6], [0.0, 4.0]);
        assert!((o.r - 4.0).abs() < 1e-12);
        assert!((o.alpha_h - PI / 2.0).abs() < 1e-12);
        assert_eq!(o.alpha_h, o.alpha_v);
        assert!((o.v_e - v_max(4.0)).abs() < 1e-12);
        let behind = ErrorOutputs::at(&[0.0; 6], [-4.0, 0.0]);
        assert!(
            (behind.alpha_h - PI).abs() < 1e-12,
            "target behind: α_h = π"
        );
    }

    #[test]
    fn free_distance_inverts_v_max() {
        // Eq. (9) is eq. (8) with equality: the free distance from V_max(r) over τ is r.
        for r in [0.1, 1.0, 4.0] {
            let d = free_distance(v_max(r), TAU);
            assert!((d - r).abs() < 1e-9, "r = {r}, d = {d}");
        }
    }
}
