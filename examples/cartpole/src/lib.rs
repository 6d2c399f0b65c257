//! Cart-pole swing-up and balance by the controller that `build.rs` compiles from
//! `model/cartpole.nmpc`, in closed loop on a plant integrated from the same spec's ODE.
//!
//! The plant is the generated model's own right-hand side (`Model::dynamics`) integrated by
//! classical RK4 with [`PLANT_SUBSTEPS`] substeps per control period: ten times finer than the
//! controller's prediction.

#![forbid(unsafe_code)]

include!(concat!(env!("OUT_DIR"), "/cartpole.rs"));

use cartpole::{DT, N, NP, NU, NW, NX};
use tsov_runtime::{Model as _, SqpStatus};

/// RK4 substeps of the plant per control period.
pub const PLANT_SUBSTEPS: usize = 10;

/// Balanced: the pole within this of upright (rad), 1°.
pub const ANGLE_TOL: f64 = core::f64::consts::PI / 180.0;
/// Balanced: the pole's angular velocity within this (rad/s).
pub const RATE_TOL: f64 = 0.05;

/// The force bound (N), from the spec.
pub const F_MAX: f64 = 80.0;

/// One classical RK4 step of length `h` of the spec's ODE.
pub fn rk4(x: &mut [f64; NX], u: &[f64; NU], p: &[f64; NP], h: f64) {
    let m = cartpole::Model;
    let (mut k1, mut k2, mut k3, mut k4) = ([0.0; NX], [0.0; NX], [0.0; NX], [0.0; NX]);
    let at = |x: &[f64; NX], k: &[f64; NX], a: f64| -> [f64; NX] {
        core::array::from_fn(|i| x[i] + a * k[i])
    };
    m.dynamics(x, u, p, &mut k1);
    m.dynamics(&at(x, &k1, 0.5 * h), u, p, &mut k2);
    m.dynamics(&at(x, &k2, 0.5 * h), u, p, &mut k3);
    m.dynamics(&at(x, &k3, h), u, p, &mut k4);
    for i in 0..NX {
        x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
}

/// Advances the plant by one control period with the input held.
pub fn plant_period(x: &mut [f64; NX], u: &[f64; NU], p: &[f64; NP]) {
    let h = DT / PLANT_SUBSTEPS as f64;
    for _ in 0..PLANT_SUBSTEPS {
        rk4(x, u, p, h);
    }
}

/// How the first (cold) solve is started.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ColdStart {
    /// The controller's own cold start (every move at the input nearest zero).
    Controller,
    /// The plan of [`feedback_plan`], passed to the controller before the first step.
    FeedbackPlan,
}

/// `a` wrapped into `(-π, π]`.
pub fn wrap(a: f64) -> f64 {
    let t = core::f64::consts::TAU;
    a - t * ((a + core::f64::consts::PI) / t).floor()
}

/// A classical hybrid law: energy pumping toward the upright energy far from upright (with a
/// full push when the pole is at rest hanging, where the pumping law is zero), a PD law on
/// the pole within 0.5 rad of upright. Clamped to the force bound.
pub fn feedback_law(x: &[f64; NX]) -> f64 {
    let (l, g) = (cartpole::L, cartpole::G);
    let (theta, dtheta) = (wrap(x[1]), x[3]);
    let f = if theta.abs() < 0.5 {
        -(40.0 * theta + 8.0 * dtheta) + (1.0 * x[0] + 2.0 * x[2])
    } else {
        // Energy per unit pole mass, 0 at rest upright, -2 g l at rest hanging.
        let e = 0.5 * l * l * dtheta * dtheta + g * l * (theta.cos() - 1.0);
        let pump = dtheta * theta.cos();
        if pump.abs() < 1e-6 {
            F_MAX
        } else {
            20.0 * e * pump.signum()
        }
    };
    f.clamp(-F_MAX, F_MAX)
}

/// A plan over the horizon: [`feedback_law`] rolled out on the model.
pub fn feedback_plan(x0: &[f64; NX]) -> [f64; NW] {
    let p = [0.0; NP];
    let mut x = *x0;
    let mut w = [0.0; NW];
    for k in 0..N.min(NW / NU) {
        let u = [feedback_law(&x)];
        w[k * NU..(k + 1) * NU].copy_from_slice(&u);
        rk4(&mut x, &u, &p, DT);
    }
    w
}

/// One control period of a closed loop.
#[derive(Clone, Copy, Debug)]
pub struct Record {
    /// Time at the start of the period (s).
    pub t: f64,
    /// Measured state.
    pub x: [f64; NX],
    /// Force applied (N).
    pub u: [f64; NU],
    /// Solver status.
    pub status: SqpStatus,
    /// SQP iterations.
    pub iterations: usize,
    /// Wall-clock seconds of the solve.
    pub solve_time: f64,
}

/// A closed loop's transcript.
#[derive(Clone, Debug)]
pub struct Run {
    /// Every period.
    pub records: Vec<Record>,
    /// Final state.
    pub final_state: [f64; NX],
}

impl Run {
    /// Largest |θ| over the run (rad), θ as integrated (not wrapped): above π the pole went
    /// over the top.
    pub fn max_abs_angle(&self) -> f64 {
        self.records
            .iter()
            .map(|r| r.x[1].abs())
            .chain([self.final_state[1].abs()])
            .fold(0.0, f64::max)
    }

    /// Balanced upright (θ wrapped: a pole that went over the top and is upright one turn
    /// on counts; [`Run::max_abs_angle`] tells it apart) over every period from `from`
    /// seconds on, and at the end.
    pub fn balanced_from(&self, from: f64) -> bool {
        let ok = |x: &[f64; NX]| wrap(x[1]).abs() <= ANGLE_TOL && x[3].abs() <= RATE_TOL;
        self.records
            .iter()
            .filter(|r| r.t >= from)
            .all(|r| ok(&r.x))
            && ok(&self.final_state)
    }

    /// First time from which the pole stays within [`ANGLE_TOL`] of upright (s).
    pub fn time_to_balance(&self) -> Option<f64> {
        let mut since = None;
        for r in &self.records {
            if wrap(r.x[1]).abs() <= ANGLE_TOL {
                since.get_or_insert(r.t);
            } else {
                since = None;
            }
        }
        since
    }
}

/// The spec's two controllers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Cost {
    /// `balance`: the angle error itself.
    Angle,
    /// `periodic`: `(sin θ, 1 − cos θ)`.
    Periodic,
}

impl Cost {
    /// The controller's name in the spec.
    pub fn name(self) -> &'static str {
        match self {
            Cost::Angle => "balance",
            Cost::Periodic => "periodic",
        }
    }
}

/// Gauss–Newton iterations after which a solve switches to the Newton Hessian whatever its
/// step (`Settings::max_iter_gauss_newton`), as the reference solver does by default: far
/// from a minimum of the swing-up cost (a large-residual problem) Gauss–Newton can crawl for
/// the whole iteration budget.
pub const GAUSS_NEWTON_ITERATIONS: usize = 10;

/// The SQP iteration limit, the reference solver's default: from a cold start far from
/// upright a solve can need more than the runtime's default 100 (the generated solver's
/// Newton phase converges in more iterations than the reference's on some such states).
pub const MAX_ITERATIONS: usize = 200;

/// The controller `cost` with this example's settings: the defaults,
/// [`GAUSS_NEWTON_ITERATIONS`] and [`MAX_ITERATIONS`].
pub fn controller(cost: Cost) -> cartpole::Controller {
    let fresh = cartpole::Controller::new();
    // Both names are in the spec.
    let mut ctl = fresh.clone().named(cost.name()).unwrap_or(fresh);
    let settings = tsov_runtime::Settings {
        max_iter_gauss_newton: GAUSS_NEWTON_ITERATIONS,
        max_iter: MAX_ITERATIONS,
        ..*ctl.settings()
    };
    // Valid settings: the defaults with a positive iteration count.
    let _ = ctl.set_settings(settings);
    ctl
}

/// Runs the closed loop from `start` for `seconds` with the controller `cost`, the first
/// solve started as `cold`.
pub fn run(start: [f64; NX], seconds: f64, cost: Cost, cold: ColdStart) -> Run {
    run_to(start, 0.0, seconds, cost, cold)
}

/// [`run`] with the cart target `p_target` (m), set through the spec's `target p_T;`.
pub fn run_to(start: [f64; NX], p_target: f64, seconds: f64, cost: Cost, cold: ColdStart) -> Run {
    let mut ctl = controller(cost);
    // A finite target is always accepted.
    let _ = ctl.set_target(&[p_target]);
    if cold == ColdStart::FeedbackPlan {
        ctl.inspect_mut().set_controls(&feedback_plan(&start));
    }
    let p = *ctl.params();
    let mut x = start;
    let steps = (seconds / DT).round() as usize;
    let mut records = Vec::with_capacity(steps);
    for k in 0..steps {
        let clock = std::time::Instant::now();
        let Ok(step) = ctl.step(&x) else { break };
        let solve_time = clock.elapsed().as_secs_f64();
        records.push(Record {
            t: k as f64 * DT,
            x,
            u: step.u,
            status: step.status,
            iterations: step.iterations,
            solve_time,
        });
        plant_period(&mut x, &step.u, &p);
    }
    Run {
        records,
        final_state: x,
    }
}
