//! The HOV-PID baseline (paper Sect. 4.1): a saturated PID on the heading error `α_h` for the
//! steering input `u2` and a saturated PI on the velocity error `V_e` (eq. 12, `V_max` of eq. 9
//! with `τ = 50`) for the thrust `u1`.
//!
//! # Gains and how they were chosen
//!
//! Heading: near `ω = 0` the quadratic yaw damping vanishes and (4c) is the double integrator
//! `ψ̈ = b·(−u2)` with `b = K_moment K_t r_bt / (2 Λ_z) = 0.265`. Note the sign: a positive
//! `u2` turns the fish clockwise, so `u2 = −PID(α_h)`. With PD control this gives
//! `ψ̈ + b K_d ψ̇ + b K_p ψ = b K_p φ`; placing the poles at `ω_n = 0.35 rad/s` (a tenth of
//! the 1 s sampling's Nyquist frequency π, so the zero-order hold barely matters) with
//! `ζ ≈ 0.9` gives `K_p = ω_n² / b = 0.46` and `K_d = 2ζω_n / b = 2.4`. A small
//! `K_i = 0.02` removes the steady offset the sway coupling leaves while the fish swims.
//!
//! Speed: at the target speed `u*` the surge equation (4a) needs `u1 = 2 K_x u*² / (K_force
//! K_t) ≈ 18.9 u*²` (`≈ 0.2` at `0.1 m/s`). `K_p = 10` saturates the thrust when the fish is
//! 5 cm/s slower than `V_max` and stops it as soon as it is faster; `K_i = 0.5` (time constant
//! `K_p / K_i = 20 s`, slower than the surge dynamics' ≈ 5–10 s) supplies the holding thrust.
//! No derivative term: `V_e` contains the measured speed, and its difference is noisy.
//!
//! These were checked once on the eight targets of Sect. 4.1 for sane behaviour (turns
//! without oscillation, no thrust while far too fast); they are not tuned to reproduce any
//! figure of the paper.
//!
//! Anti-windup: conditional integration (the integrator is frozen while the output is
//! saturated and the error would drive it further into saturation) plus a clamp on the
//! integral term's contribution to the input range.

use std::time::Instant;

use crate::closed_loop::{ControlDecision, FeedbackController};
use crate::fish::{ErrorOutputs, U1_MAX, U1_MIN, U2_MAX, wrap_angle};

/// Gains of one saturated PID loop `out = K_p e + K_i ∫e dt + K_d de/dt`, clamped to `[lo, hi]`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct PidGains {
    /// Proportional gain.
    pub kp: f64,
    /// Integral gain.
    pub ki: f64,
    /// Derivative gain.
    pub kd: f64,
    /// Output lower bound.
    pub lo: f64,
    /// Output upper bound.
    pub hi: f64,
}

/// The state of one PID loop.
#[derive(Clone, Copy, Debug, Default)]
struct PidLoop {
    integral: f64,
    previous: Option<f64>,
}

impl PidLoop {
    /// One update with error `e` (and its increment `de` since the last update) over `dt`.
    fn update(&mut self, g: &PidGains, e: f64, de: Option<f64>, dt: f64) -> f64 {
        let deriv = match de {
            Some(de) if dt > 0.0 => de / dt,
            _ => 0.0,
        };
        let candidate = self.integral + e * dt;
        let i_term = |i: f64| (g.ki * i).clamp(g.lo - g.hi, g.hi - g.lo);
        let raw = g.kp * e + i_term(candidate) + g.kd * deriv;
        let out = raw.clamp(g.lo, g.hi);
        // Conditional integration: accept the new integral unless the output is saturated and
        // the error pushes further into the saturation.
        let winding_up = (raw > g.hi && e * g.ki > 0.0) || (raw < g.lo && e * g.ki < 0.0);
        if !winding_up {
            self.integral = candidate;
            if g.ki != 0.0 {
                // Keep the stored integral consistent with the clamped term.
                self.integral = i_term(self.integral) / g.ki;
            }
        }
        self.previous = Some(e);
        out
    }
}

/// The HOV-PID baseline. See the module docs for the gains.
#[derive(Clone, Debug)]
pub struct PidController {
    /// Heading loop: error `α_h`, output `−u2`.
    pub heading: PidGains,
    /// Speed loop: error `V_e`, output `u1`.
    pub speed: PidGains,
    target: [f64; 2],
    heading_loop: PidLoop,
    speed_loop: PidLoop,
    last_t: Option<f64>,
}

impl PidController {
    /// The baseline with the module's gains.
    pub fn new() -> Self {
        PidController {
            heading: PidGains {
                kp: 0.46,
                ki: 0.02,
                kd: 2.4,
                lo: -U2_MAX,
                hi: U2_MAX,
            },
            speed: PidGains {
                kp: 10.0,
                ki: 0.5,
                kd: 0.0,
                lo: U1_MIN,
                hi: U1_MAX,
            },
            target: [0.0, 0.0],
            heading_loop: PidLoop::default(),
            speed_loop: PidLoop::default(),
            last_t: None,
        }
    }
}

impl Default for PidController {
    fn default() -> Self {
        Self::new()
    }
}

impl FeedbackController for PidController {
    fn name(&self) -> &str {
        "hov-pid"
    }

    fn reset(&mut self) {
        self.heading_loop = PidLoop::default();
        self.speed_loop = PidLoop::default();
        self.last_t = None;
    }

    fn set_target(&mut self, x: f64, y: f64) {
        self.target = [x, y];
    }

    fn control(&mut self, t: f64, x: &[f64; 6]) -> ControlDecision {
        let started = Instant::now();
        let o = ErrorOutputs::at(x, self.target);
        let dt = self.last_t.map_or(0.0, |t0| t - t0);
        self.last_t = Some(t);
        let dh = self
            .heading_loop
            .previous
            .map(|p| wrap_angle(o.alpha_h - p));
        let steer = self.heading_loop.update(&self.heading, o.alpha_h, dh, dt);
        let dv = self.speed_loop.previous.map(|p| o.v_e - p);
        let u1 = self.speed_loop.update(&self.speed, o.v_e, dv, dt);
        ControlDecision {
            u: [u1, 0.0 - steer], // 0 − steer: no "-0" in the CSV
            status: "PID".to_owned(),
            converged: true,
            mode: "hov".to_owned(),
            solve_us: started.elapsed().as_secs_f64() * 1e6,
            iterations: 0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::closed_loop::run_closed_loop;
    use crate::plant::AveragedPlant;

    #[test]
    fn turns_toward_the_target() {
        let mut pid = PidController::new();
        pid.set_target(0.0, 4.0); // to the left: α_h = π/2 > 0
        let d = pid.control(0.0, &[0.0; 6]);
        assert!(d.u[1] < 0.0, "left turn needs u2 < 0, got {:?}", d.u);
        assert!(d.u[0] > 0.0 && d.u[0] <= U1_MAX);
    }

    #[test]
    fn pid_closed_loop_toward_4_0() {
        let mut pid = PidController::new();
        let mut plant = AveragedPlant::new();
        let rec = run_closed_loop(
            &mut pid,
            &mut plant,
            [4.0, 0.0],
            [0.0; 6],
            100.0,
            1.0,
            0.0,
            0,
        );
        let s = &rec.summary;
        println!("HOV-PID to (4, 0): {}", serde_json::to_string(s).unwrap());
        // The paper's HOV-PID behaviour: it reaches the target but, braked by drag only, passes
        // it too fast to stop and drifts off (Sect. 4.1). Plausible, not successful.
        let closest = rec
            .rows
            .iter()
            .map(|r| r.outputs.r)
            .fold(f64::INFINITY, f64::min);
        assert!(
            closest < 0.1,
            "passes within 0.1 m of the target: {closest}"
        );
        assert!(
            s.terminal_error_m < 2.0,
            "ends near the target: {}",
            s.terminal_error_m
        );
        assert!(
            s.path_length_m > 3.9 && s.path_length_m < 12.0,
            "path length {}",
            s.path_length_m
        );
        let phases = rec.braking_phases();
        println!("HOV-PID to (4, 0) braking phases: {phases:?}");
        assert!(
            matches!(phases.thrust_stop_s, Some(t) if t < 30.0),
            "thrust stops early (V_e < 0): {phases:?}"
        );
        assert!(s.final_speed_mps < 0.2);
        assert_eq!(s.converged_fraction, 1.0);
        assert!(
            rec.rows
                .iter()
                .all(|r| (0.0..=0.5).contains(&r.u[0]) && r.u[1].abs() <= 0.2)
        );
    }

    #[test]
    fn anti_windup_bounds_integral() {
        let g = PidGains {
            kp: 1.0,
            ki: 1.0,
            kd: 0.0,
            lo: 0.0,
            hi: 0.5,
        };
        let mut l = PidLoop::default();
        for _ in 0..1000 {
            l.update(&g, 10.0, None, 1.0);
        }
        // Saturated high from the first step: the integral must not have grown.
        assert!(l.integral <= 0.5 + 1e-12, "integral {}", l.integral);
        let out = l.update(&g, -0.1, None, 1.0);
        assert!(
            out < 0.5,
            "leaves saturation as soon as the error changes sign: {out}"
        );
    }
}
