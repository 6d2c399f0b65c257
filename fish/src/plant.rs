//! Plants: the simulated fish a controller drives.
//!
//! A plant is the "real world" of a closed-loop run. Both plants here are written by hand from
//! the paper's equations and share nothing with the generated controller:
//!
//! - [`AveragedPlant`]: the averaged model (1) + (4a)–(4c), the model the controllers were
//!   designed on, integrated finely (classical RK4, `h = 0.01 s`);
//! - [`PeriodicPlant`](crate::periodic::PeriodicPlant): the periodic tail-beat model (3), a model
//!   the controllers were *not* designed on.
//!
//! The input is held constant over each call to [`Plant::advance`] (zero-order hold).

use crate::params::PlantParams;

/// A simulated fish with state `[X, Y, ψ, u, v, ω]` (world position, heading; body surge,
/// sway and yaw rate).
pub trait Plant {
    /// A short name for records (`averaged`, `periodic`).
    fn name(&self) -> &str;
    /// The current state `[X, Y, ψ, u, v, ω]`.
    fn state(&self) -> [f64; 6];
    /// Time since the last [`Plant::reset`] (s).
    fn time(&self) -> f64;
    /// Restarts at `state` with time 0.
    fn reset(&mut self, state: [f64; 6]);
    /// Advances by `duration` seconds with the input `u = [u1, u2]` held constant.
    fn advance(&mut self, u: [f64; 2], duration: f64);
    /// The velocity over ground `[Ẋ, Ẏ]` now: the body velocity rotated to the world frame
    /// plus the water current (m/s).
    fn ground_velocity(&self) -> [f64; 2];
}

/// A constant water current, added to the kinematics (1) as a world-frame drift (m/s).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct WaterCurrent {
    /// Drift in world X (m/s).
    pub vx: f64,
    /// Drift in world Y (m/s).
    pub vy: f64,
}

/// One classical RK4 step of `ẋ = f(t, x)` from `(t, x)` with step `h`.
pub(crate) fn rk4_step(
    f: impl Fn(f64, &[f64; 6]) -> [f64; 6],
    t: f64,
    x: &[f64; 6],
    h: f64,
) -> [f64; 6] {
    let axpy = |a: &[f64; 6], s: f64, b: &[f64; 6]| -> [f64; 6] {
        std::array::from_fn(|i| a[i] + s * b[i])
    };
    let k1 = f(t, x);
    let k2 = f(t + 0.5 * h, &axpy(x, 0.5 * h, &k1));
    let k3 = f(t + 0.5 * h, &axpy(x, 0.5 * h, &k2));
    let k4 = f(t + h, &axpy(x, h, &k3));
    std::array::from_fn(|i| x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
}

/// The number of equal steps no longer than `h_max` that cover `duration`.
pub(crate) fn step_count(duration: f64, h_max: f64) -> usize {
    if duration <= 0.0 {
        return 0;
    }
    // The small slack keeps 1.0 / 0.01 at 100 steps, not 101, despite rounding.
    let n = (duration / h_max - 1e-9).ceil();
    if n < 1.0 { 1 } else { n as usize }
}

/// Kinematics (1) plus a world-frame current: `[Ẋ, Ẏ, ψ̇]`.
pub(crate) fn kinematics(x: &[f64; 6], current: WaterCurrent) -> [f64; 3] {
    let [_, _, psi, u, v, omega] = *x;
    let (s, c) = psi.sin_cos();
    [
        c * u - s * v + current.vx,
        s * u + c * v + current.vy,
        omega,
    ]
}

/// The rigid-body and damping part of (3)/(4) (everything but the tail): `[u̇, v̇, ω̇]`.
pub(crate) fn body_dynamics(x: &[f64; 6], p: &PlantParams) -> [f64; 3] {
    let [_, _, _, u, v, omega] = *x;
    let (m_x, m_y, lambda_z) = (p.m_x(), p.m_y(), p.lambda_z());
    [
        v * omega - p.k_x / m_x * u.abs() * u,
        -u * omega - p.k_y / m_y * v.abs() * v,
        -(m_x - m_y) / lambda_z * u * v - p.k_tau / lambda_z * omega.abs() * omega,
    ]
}

/// The averaged model (1) + (4a)–(4c) with Table 1, integrated with classical RK4 at a step of
/// at most [`AveragedPlant::DEFAULT_STEP`] (`0.01 s`), input held over each `advance`.
#[derive(Clone, Debug)]
pub struct AveragedPlant {
    x: [f64; 6],
    t: f64,
    step: f64,
    current: WaterCurrent,
    params: PlantParams,
}

impl AveragedPlant {
    /// The integration step (s): 100 RK4 steps per 1 s control period. Halving it changes a
    /// 100 s run by less than 1e-7 m (checked in the tests).
    pub const DEFAULT_STEP: f64 = 0.01;

    /// A plant at rest at the origin, no current.
    pub fn new() -> Self {
        AveragedPlant {
            x: [0.0; 6],
            t: 0.0,
            step: Self::DEFAULT_STEP,
            current: WaterCurrent::default(),
            params: PlantParams::TABLE1,
        }
    }

    /// The same plant with other physical parameters (Table 1 by default).
    pub fn with_params(mut self, params: PlantParams) -> Self {
        self.params = params;
        self
    }

    /// The same plant with a constant water current.
    pub fn with_current(mut self, current: WaterCurrent) -> Self {
        self.current = current;
        self
    }

    /// The same plant with a different maximum RK4 step (s).
    pub fn with_step(mut self, step: f64) -> Self {
        self.step = step;
        self
    }

    /// The right-hand side of (1) + (4a)–(4c) with Table 1 at `x` for the input `u`.
    pub fn rhs(x: &[f64; 6], u: [f64; 2], current: WaterCurrent) -> [f64; 6] {
        Self::rhs_with(&PlantParams::TABLE1, x, u, current)
    }

    /// The right-hand side of (1) + (4a)–(4c) with the parameters `p`.
    pub fn rhs_with(p: &PlantParams, x: &[f64; 6], u: [f64; 2], current: WaterCurrent) -> [f64; 6] {
        let [xd, yd, psid] = kinematics(x, current);
        let [ud, vd, wd] = body_dynamics(x, p);
        [
            xd,
            yd,
            psid,
            ud + p.k_force * p.k_t / (2.0 * p.m_x()) * u[0],
            vd + p.k_force * p.k_t / (2.0 * p.m_y()) * u[1],
            wd - p.k_moment * p.k_t * p.r_bt / (2.0 * p.lambda_z()) * u[1],
        ]
    }
}

impl Default for AveragedPlant {
    fn default() -> Self {
        Self::new()
    }
}

impl Plant for AveragedPlant {
    fn name(&self) -> &str {
        "averaged"
    }

    fn state(&self) -> [f64; 6] {
        self.x
    }

    fn time(&self) -> f64 {
        self.t
    }

    fn reset(&mut self, state: [f64; 6]) {
        self.x = state;
        self.t = 0.0;
    }

    fn advance(&mut self, u: [f64; 2], duration: f64) {
        let n = step_count(duration, self.step);
        if n == 0 {
            return;
        }
        let h = duration / n as f64;
        let (current, params) = (self.current, self.params);
        for _ in 0..n {
            self.x = rk4_step(
                |_, x| Self::rhs_with(&params, x, u, current),
                self.t,
                &self.x,
                h,
            );
            self.t += h;
        }
    }

    fn ground_velocity(&self) -> [f64; 2] {
        let [xd, yd, _] = kinematics(&self.x, self.current);
        [xd, yd]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fish::free_deceleration;
    use crate::fish::{K_FORCE, K_T, K_X};

    #[test]
    fn free_deceleration_matches_eq6() {
        // v = ω = 0, u1 = u2 = 0: u̇ = −(K_x/M_x) u², whose solution is eq. (6); X follows (7).
        for v0 in [0.05, 0.15, 0.3] {
            let mut p = AveragedPlant::new();
            p.reset([0.0, 0.0, 0.0, v0, 0.0, 0.0]);
            for k in 1..=60 {
                p.advance([0.0, 0.0], 1.0);
                let t = f64::from(k);
                let s = p.state();
                let expect = free_deceleration(v0, t);
                assert!(
                    (s[3] - expect).abs() < 1e-9,
                    "v0 {v0}, t {t}: u = {} vs eq.(6) {expect}",
                    s[3]
                );
                let d = crate::fish::free_distance(v0, t);
                assert!(
                    (s[0] - d).abs() < 1e-9,
                    "v0 {v0}, t {t}: X = {} vs eq.(7) {d}",
                    s[0]
                );
                assert_eq!(
                    [s[1], s[2], s[4], s[5]],
                    [0.0; 4],
                    "motion stays on the x axis"
                );
            }
        }
    }

    #[test]
    fn steady_surge_speed() {
        // u1 constant, u2 = 0: u → sqrt(K_force K_t u1 / (2 K_x)).
        let mut p = AveragedPlant::new();
        p.advance([0.5, 0.0], 200.0);
        let expect = (K_FORCE * K_T * 0.5 / (2.0 * K_X)).sqrt();
        assert!(
            (p.state()[3] - expect).abs() < 1e-6,
            "{} vs {expect}",
            p.state()[3]
        );
    }

    #[test]
    fn yaw_and_sway_decay() {
        // No input: sway and yaw rate decay monotonically (quadratic damping; M_x = M_y).
        let mut p = AveragedPlant::new();
        p.reset([0.0, 0.0, 0.0, 0.0, 0.1, 0.5]);
        let mut last = p.state();
        for _ in 0..30 {
            p.advance([0.0, 0.0], 1.0);
            let s = p.state();
            let e = |x: &[f64; 6]| x[3] * x[3] + x[4] * x[4];
            assert!(
                e(&s) <= e(&last) + 1e-15,
                "kinetic energy u² + v² must not grow"
            );
            assert!(s[5].abs() <= last[5].abs() + 1e-15);
            last = s;
        }
    }

    #[test]
    fn step_halving_converges() {
        let run = |h: f64| {
            let mut p = AveragedPlant::new().with_step(h);
            for k in 0..100 {
                let u2 = if (k / 10) % 2 == 0 { 0.1 } else { -0.15 };
                p.advance([0.4, u2], 1.0);
            }
            p.state()
        };
        let a = run(0.01);
        let b = run(0.005);
        let d = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
        assert!(d < 1e-7, "h = 0.01 vs 0.005 differ by {d} m after 100 s");
    }

    #[test]
    fn current_drifts() {
        let mut p = AveragedPlant::new().with_current(WaterCurrent {
            vx: 0.01,
            vy: -0.02,
        });
        p.advance([0.0, 0.0], 10.0);
        let s = p.state();
        assert!((s[0] - 0.1).abs() < 1e-12 && (s[1] + 0.2).abs() < 1e-12);
    }

    #[test]
    fn step_count_rounding() {
        assert_eq!(step_count(1.0, 0.01), 100);
        assert_eq!(step_count(0.1, 0.01), 10);
        assert_eq!(step_count(0.015, 0.01), 2);
        assert_eq!(step_count(0.0, 0.01), 0);
    }
}
