//! A kinematic unicycle parked to a pose by the controller that `build.rs` compiles from
//! `model/unicycle.nmpc`, in closed loop on a plant integrated from the same spec's ODE.
//!
//! The plant is the generated model's own right-hand side (`Model::dynamics`) integrated by
//! classical RK4 with [`PLANT_SUBSTEPS`] substeps per control period: ten times finer than the
//! controller's prediction, so the loop sees the model's integration error, not a perfect
//! copy of its own prediction.

#![forbid(unsafe_code)]

include!(concat!(env!("OUT_DIR"), "/unicycle.rs"));

use tsov_runtime::{Model as _, SqpStatus};
use unicycle::{DT, N, NP, NU, NW, NX};

/// RK4 substeps of the plant per control period.
pub const PLANT_SUBSTEPS: usize = 10;

/// Position tolerance of a parked pose (m).
pub const POSITION_TOL: f64 = 0.01;
/// Heading tolerance of a parked pose (rad): 1°.
pub const HEADING_TOL: f64 = core::f64::consts::PI / 180.0;

/// One classical RK4 step of length `h` of the spec's ODE.
pub fn rk4(x: &mut [f64; NX], u: &[f64; NU], p: &[f64; NP], h: f64) {
    let m = unicycle::Model;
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

/// A plan over the horizon from a classical go-to-pose feedback law (polar coordinates:
/// distance `ρ`, bearing `α` of the target seen from the robot, and `β` the target heading
/// seen from the line of sight), rolled out on the model and clamped to the input bounds.
/// It turns and drives toward the target, so that the first solve starts on a path that
/// moves instead of on the symmetric "stand still" stationary point.
pub fn feedback_plan(x0: &[f64; NX], target: &[f64; 3]) -> [f64; NW] {
    let p = params_for(target);
    let (lo, hi) =
        (
            <unicycle::Model as tsov_runtime::Model<
                NX,
                NU,
                NP,
                { unicycle::NY },
                { unicycle::NH },
            >>::U_LO,
            <unicycle::Model as tsov_runtime::Model<
                NX,
                NU,
                NP,
                { unicycle::NY },
                { unicycle::NH },
            >>::U_HI,
        );
    let mut x = *x0;
    let mut w = [0.0; NW];
    for k in 0..N.min(NW / NU) {
        let (dx, dy) = (target[0] - x[0], target[1] - x[1]);
        let rho = dx.hypot(dy);
        let alpha = wrap(dy.atan2(dx) - x[2]);
        let beta = wrap(target[2] - x[2] - alpha);
        let u = [
            (1.0 * rho).clamp(lo[0], hi[0]),
            (3.0 * alpha + 1.5 * beta).clamp(lo[1], hi[1]),
        ];
        w[k * NU..(k + 1) * NU].copy_from_slice(&u);
        rk4(&mut x, &u, &p, DT);
    }
    w
}

/// `a` wrapped into `(-π, π]`.
pub fn wrap(a: f64) -> f64 {
    let t = core::f64::consts::TAU;
    a - t * ((a + core::f64::consts::PI) / t).floor()
}

/// The parameter vector of a target pose `(x, y, θ)` (the other params at their defaults).
pub fn params_for(target: &[f64; 3]) -> [f64; NP] {
    let mut p = <unicycle::Model as tsov_runtime::Model<
        NX,
        NU,
        NP,
        { unicycle::NY },
        { unicycle::NH },
    >>::DEFAULT_PARAMS;
    p[unicycle::param::X_T] = target[0];
    p[unicycle::param::Y_T] = target[1];
    p[unicycle::param::THETA_T] = target[2];
    p
}

/// One control period of a closed loop.
#[derive(Clone, Copy, Debug)]
pub struct Record {
    /// Time at the start of the period (s).
    pub t: f64,
    /// Measured state.
    pub x: [f64; NX],
    /// Input applied.
    pub u: [f64; NU],
    /// Solver status.
    pub status: SqpStatus,
    /// SQP iterations.
    pub iterations: usize,
    /// Wall-clock seconds of the solve.
    pub solve_time: f64,
}

/// A closed loop's transcript and outcome.
#[derive(Clone, Debug)]
pub struct Run {
    /// Target pose.
    pub target: [f64; 3],
    /// Every period.
    pub records: Vec<Record>,
    /// Final state.
    pub final_state: [f64; NX],
}

impl Run {
    /// Position error of the final state (m).
    pub fn position_error(&self) -> f64 {
        (self.final_state[0] - self.target[0]).hypot(self.final_state[1] - self.target[1])
    }

    /// Heading error of the final state (rad).
    pub fn heading_error(&self) -> f64 {
        wrap(self.final_state[2] - self.target[2]).abs()
    }

    /// Within [`POSITION_TOL`] and [`HEADING_TOL`] of the target at the end.
    pub fn parked(&self) -> bool {
        self.position_error() <= POSITION_TOL && self.heading_error() <= HEADING_TOL
    }

    /// Largest distance travelled from the start's position, a measure of the manoeuvre (m).
    pub fn excursion(&self) -> f64 {
        let x0 = self.records.first().map_or(self.final_state, |r| r.x);
        self.records
            .iter()
            .map(|r| (r.x[0] - x0[0]).hypot(r.x[1] - x0[1]))
            .fold(0.0, f64::max)
    }
}

/// Gauss–Newton iterations after which a solve switches to the Newton Hessian whatever its
/// step (`Settings::max_iter_gauss_newton`): the parking cost is a large-residual problem on
/// which Gauss–Newton, far from the minimum, can crawl for the whole iteration budget.
pub const GAUSS_NEWTON_ITERATIONS: usize = 30;

/// The controller with this example's settings: the defaults and
/// [`GAUSS_NEWTON_ITERATIONS`].
pub fn controller() -> unicycle::Controller {
    let mut ctl = unicycle::Controller::new();
    let settings = tsov_runtime::Settings {
        max_iter_gauss_newton: GAUSS_NEWTON_ITERATIONS,
        ..*ctl.settings()
    };
    // Valid settings: the defaults with a positive iteration count.
    let _ = ctl.set_settings(settings);
    ctl
}

/// Parks from `start` to `target` (x, y, θ) for `seconds`, the first solve started as
/// `cold`.
pub fn park(start: [f64; NX], target: [f64; 3], seconds: f64, cold: ColdStart) -> Run {
    let mut ctl = controller();
    // A finite target is always accepted.
    let _ = ctl.set_target(&target);
    if cold == ColdStart::FeedbackPlan {
        ctl.inspect_mut()
            .set_controls(&feedback_plan(&start, &target));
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
        target,
        records,
        final_state: x,
    }
}
