//! The embedding API: a Gauss–Newton SQP controller over a generated [`Model`], with the TSOV
//! mode supervisor.
//!
//! **Condensing.** With move blocking the OCP has only `NW = NU·TC` free inputs (10 for the
//! fish) against `N·NX = 90` states, so the states are eliminated: the forward sensitivities
//! `S_k = ∂x_k/∂w` are accumulated as `S_{k+1} = A_k S_k + B_k E_k` (`E_k` selects move
//! `min(k, TC−1)`), and the QP is dense in `w` plus one slack per soft constraint. Multiple
//! shooting would give a 100-variable sparse QP with 90 equality rows for the same problem and
//! buy robustness only on unstable dynamics over long horizons, which the fish is not (its
//! modes are damped).
//!
//! **Globalisation.** Backtracking Armijo line search on the exact merit `J(w)` (the true soft
//! penalty, plus an exact `ν·violation` penalty for hard constraints), with the QP model's
//! predicted decrease; Levenberg regularisation `μ I` on the Gauss–Newton Hessian, decreased
//! after full steps and increased after backtracking or QP trouble. `μ` regularises the *step*
//! only, so it does not move the converged point.
//!
//! **Layout.** The cut follows the data each part owns and the order of one control step:
//! this module holds the controller's state and what an embedder calls (construction,
//! settings, parameters, modes, [`Controller::step`]); `error` the misuse errors; `feasible`
//! the projection of moves into the input box and input constraints; `kernels` and
//! `condense` the linearisation of the condensed OCP, its merit and its QP; `newton` the
//! second-order correction of the Newton iterations and its reuse; `sqp` one OCP solve, phase
//! by phase; `inspect` the analysis and test surface ([`Inspect`], [`InspectMut`]); `dynamic`
//! the object-safe [`DynController`] over every controller.

use crate::integrator::{Rk4, Sensitivities};
use crate::model::Model;
use crate::qp::DenseQp;
use crate::settings::{
    CostParts, PhaseTimes, Policy, Settings, SettingsError, SolveInfo, SqpStatus,
};

/// Per-iteration analysis output (feature `trace`); compiles to nothing otherwise, so the
/// release hot path is unchanged.
#[cfg(feature = "trace")]
macro_rules! trace {
    ($($t:tt)*) => { std::eprintln!($($t)*) };
}
#[cfg(not(feature = "trace"))]
macro_rules! trace {
    ($($t:tt)*) => {};
}

mod cold_start;
mod condense;
mod dynamic;
mod error;
mod feasible;
mod inspect;
mod kernels;
mod newton;
mod phases;
mod realtime;
mod second_order;
mod sqp;

pub use dynamic::{DynController, StepInfo};
pub use error::{ConfigError, LengthError, ParamError, StepError};
pub use inspect::{Inspect, InspectMut};
pub use realtime::FeedbackPrediction;

use feasible::{clamp_moves, make_feasible};

/// The input applied for one control period, with what the solver did to get it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Step<const NU: usize> {
    /// Input to apply; always within `M::U_LO ..= M::U_HI` and satisfying every row of
    /// `M::INPUT_CONSTRAINTS` exactly (as evaluated in floating point).
    pub u: [f64; NU],
    /// SQP outcome of this step.
    pub status: SqpStatus,
    /// SQP iterations.
    pub iterations: usize,
    /// QP active-set changes, summed over the SQP iterations.
    pub qp_iterations: usize,
    /// Predicted cost `J(w)` of the returned solution.
    pub cost: f64,
    /// Mode used for this step (after the supervisor ran).
    pub mode: usize,
    /// `true` when the supervisor switched mode at this step.
    pub mode_switched: bool,
    /// Wall-clock seconds of the solve, when a clock is configured (with
    /// [`Controller::feedback`]: its preparation's plus its own).
    pub solve_time: Option<f64>,
    /// Seconds of the preparation this step's feedback used (`None` for a converged `step`
    /// or without a clock).
    pub prepare_time: Option<f64>,
    /// Seconds from the measured state to the input: the feedback phase (`None` for a
    /// converged `step` or without a clock).
    pub feedback_time: Option<f64>,
    /// The feedback prepared itself: no preparation was waiting, or the measured state
    /// switched the mode.
    pub prepared_in_feedback: bool,
    /// Seconds per phase of the solve (with `Settings::phase_times`).
    pub phases: PhaseTimes,
}

/// An NMPC controller for model `M`: Gauss–Newton SQP on the condensed, move-blocked OCP plus
/// the TSOV mode supervisor. `NW = NU * TC` (free moves), `NZ = NW + N * NH` (QP variables:
/// control steps and constraint slacks), `NG = N * NH + TC * NC` (QP rows: one elastic
/// two-sided row per path constraint and stage, then one plain row per input constraint and
/// free move, with `NC = M::INPUT_CONSTRAINTS.len()`), `NR = NZ (NZ + 1) / 2` (the QP's packed
/// triangular factor); stable Rust has no generic const expressions, hence the redundant
/// dimensions (checked at compile time).
///
/// All memory is inside the struct: construct once, then [`Controller::step`] neither
/// allocates nor panics.
#[derive(Clone, Debug)]
pub struct Controller<
    M,
    const NX: usize,
    const NU: usize,
    const NP: usize,
    const NY: usize,
    const NH: usize,
    const N: usize,
    const TC: usize,
    const NW: usize,
    const NZ: usize,
    const NG: usize,
    const NR: usize,
> where
    M: Model<NX, NU, NP, NY, NH>,
{
    model: M,
    settings: Settings,
    controller_index: usize,
    mode: usize,
    params: [f64; NP],
    /// Current solution / warm start (always within the input bounds).
    w: [f64; NW],
    /// `w` came from a solve (so the next step may shift it).
    has_solution: bool,
    x0: [f64; NX],
    xs: [[f64; NX]; N],
    hs: [[f64; NH]; N],
    rk4: Rk4<NX, NU>,
    sens: Sensitivities<NX, NU>,
    jy: [[f64; NX]; NY],
    jh: [[f64; NX]; NH],
    q: [f64; NY],
    r: [f64; NU],
    qt: [f64; NY],
    grad: [f64; NW],
    /// The QP workspace. Its data also holds the stored linearisation's Gauss–Newton (or
    /// difference) Hessian `data.h` and constraint rows `data.a[k·NH + i] = ∂h_i(x_{k+1})/∂w`,
    /// written by `linearize` and read by `build_qp`, so they are not stored twice.
    qp: DenseQp<NW, NZ, NG, NR>,
    reg: f64,
    hard_penalty: f64,
    cost: CostParts,
    info: SolveInfo,
    /// Linearisations run by the current `solve_ocp` (reported in `SolveInfo`).
    lin_count: usize,
    /// Second-order correction `S = ∇²L − H_GN` of the last difference Hessian, on the
    /// coordinates that were free then (zero elsewhere), in the coordinates of `w` (shifted with
    /// it). Reused with the fresh Gauss–Newton part while the iterates contract, so the
    /// linearisations of a difference Hessian (one per free coordinate) are paid rarely.
    soc: [[f64; NW]; NW],
    /// `soc` holds a correction for the current mode and parameters.
    soc_valid: bool,
    /// Mode `soc` was computed in.
    soc_mode: usize,
    /// Parameters `soc` was computed with.
    soc_params: [f64; NP],
    /// The next step is a cold start (no previous plan): the multistart of `cold_start`.
    cold: bool,
    /// The embedder's initial plan (`set_initial_plan`), tried first at the next cold start.
    plan: [f64; NW],
    /// `plan` is set and not yet used.
    plan_set: bool,
    /// What a preparation leaves for its feedback (`realtime`).
    prepared: realtime::Prepared<NX, NU, NW, NG>,
    /// The current solve's time per phase.
    phases: PhaseTimes,
}

impl<
    M,
    const NX: usize,
    const NU: usize,
    const NP: usize,
    const NY: usize,
    const NH: usize,
    const N: usize,
    const TC: usize,
    const NW: usize,
    const NZ: usize,
    const NG: usize,
    const NR: usize,
> Default for Controller<M, NX, NU, NP, NY, NH, N, TC, NW, NZ, NG, NR>
where
    M: Model<NX, NU, NP, NY, NH> + Default,
{
    fn default() -> Self {
        Self::new()
    }
}

impl<
    M,
    const NX: usize,
    const NU: usize,
    const NP: usize,
    const NY: usize,
    const NH: usize,
    const N: usize,
    const TC: usize,
    const NW: usize,
    const NZ: usize,
    const NG: usize,
    const NR: usize,
> Controller<M, NX, NU, NP, NY, NH, N, TC, NW, NZ, NG, NR>
where
    M: Model<NX, NU, NP, NY, NH> + Default,
{
    /// The spec's default controller (`M::CONTROLLERS[0]`) with default settings and
    /// `M::DEFAULT_PARAMS`. Inconsistent dimensions are a compile-time error.
    pub fn new() -> Self {
        Self::from_model(M::default())
    }
}

impl<
    M,
    const NX: usize,
    const NU: usize,
    const NP: usize,
    const NY: usize,
    const NH: usize,
    const N: usize,
    const TC: usize,
    const NW: usize,
    const NZ: usize,
    const NG: usize,
    const NR: usize,
> Controller<M, NX, NU, NP, NY, NH, N, TC, NW, NZ, NG, NR>
where
    M: Model<NX, NU, NP, NY, NH>,
{
    /// As [`Controller::new`] for an explicit model value.
    pub fn from_model(model: M) -> Self {
        const {
            assert!(N == M::N, "const N differs from Model::N");
            assert!(TC == M::TC, "const TC differs from Model::TC");
            assert!(NU >= 1, "need at least one input");
            assert!(TC >= 1 && TC <= N, "need 1 <= TC <= N");
            assert!(NW == NU * TC, "need NW = NU * TC");
            assert!(NZ == NW + N * NH, "need NZ = NW + N * NH");
            assert!(
                NG == N * NH + TC * M::INPUT_CONSTRAINTS.len(),
                "need NG = N * NH + TC * M::INPUT_CONSTRAINTS.len()"
            );
            assert!(NR == NZ * (NZ + 1) / 2, "need NR = NZ * (NZ + 1) / 2");
        }
        let (controller_index, mode) = match M::CONTROLLERS.first() {
            Some(c) => (0, c.initial_mode),
            None => (0, 0),
        };
        let mut ctl = Self {
            model,
            settings: Settings::default(),
            controller_index,
            mode,
            params: M::DEFAULT_PARAMS,
            w: [0.0; NW],
            has_solution: false,
            x0: [0.0; NX],
            xs: [[0.0; NX]; N],
            hs: [[0.0; NH]; N],
            rk4: Rk4::default(),
            sens: Sensitivities::default(),
            jy: [[0.0; NX]; NY],
            jh: [[0.0; NX]; NH],
            q: [0.0; NY],
            r: [0.0; NU],
            qt: [0.0; NY],
            grad: [0.0; NW],
            qp: DenseQp::new(),
            reg: 0.0,
            hard_penalty: 0.0,
            cost: CostParts::default(),
            info: SolveInfo::default(),
            lin_count: 0,
            soc: [[0.0; NW]; NW],
            soc_valid: false,
            soc_mode: 0,
            soc_params: [0.0; NP],
            cold: true,
            plan: [0.0; NW],
            plan_set: false,
            prepared: realtime::Prepared::default(),
            phases: PhaseTimes::default(),
        };
        ctl.reset();
        ctl
    }

    /// Selects controller `index` of `M::CONTROLLERS` and resets to its initial mode.
    pub fn with_controller(mut self, index: usize) -> Result<Self, ConfigError> {
        let info = M::CONTROLLERS
            .get(index)
            .ok_or(ConfigError::UnknownController)?;
        self.controller_index = index;
        self.mode = info.initial_mode;
        self.reset();
        Ok(self)
    }

    /// Selects the controller named `name` (`tsov`, `hov`, ...).
    pub fn named(self, name: &str) -> Result<Self, ConfigError> {
        let index = M::CONTROLLERS
            .iter()
            .position(|c| c.name == name)
            .ok_or(ConfigError::UnknownController)?;
        self.with_controller(index)
    }

    /// Replaces the settings after validating them.
    pub fn with_settings(mut self, settings: Settings) -> Result<Self, ConfigError> {
        self.set_settings(settings)?;
        Ok(self)
    }

    /// Replaces the settings after validating them (unchanged on error).
    pub fn set_settings(&mut self, settings: Settings) -> Result<(), SettingsError> {
        settings.validate_for_inputs(&M::U_LO, &M::U_HI)?;
        self.settings = settings;
        Ok(())
    }

    /// The current settings.
    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    /// The model value.
    pub fn model(&self) -> &M {
        &self.model
    }

    /// Index of the selected controller in `M::CONTROLLERS`.
    pub fn controller_index(&self) -> usize {
        self.controller_index
    }

    /// Sets parameter `index` (finite values only).
    pub fn set_param(&mut self, index: usize, value: f64) -> Result<(), ParamError> {
        if !value.is_finite() {
            return Err(ParamError::NonFinite);
        }
        let slot = self
            .params
            .get_mut(index)
            .ok_or(ParamError::UnknownIndex(index))?;
        *slot = value;
        Ok(())
    }

    /// Sets the parameter named `name` (finite values only).
    pub fn set_param_named(&mut self, name: &str, value: f64) -> Result<(), ParamError> {
        let index = M::PARAM_NAMES
            .iter()
            .position(|&n| n == name)
            .ok_or(ParamError::UnknownName)?;
        self.set_param(index, value)
    }

    /// The current parameter vector.
    pub fn params(&self) -> &[f64; NP] {
        &self.params
    }

    /// Sets the target: one value for each parameter of the spec's `target A, B, ...;`, in
    /// that order (`M::Target` is `[f64; NT]`). All values are checked before any is set.
    pub fn set_target(&mut self, target: &M::Target) -> Result<(), ParamError> {
        self.set_target_slice(target.as_ref())
    }

    /// [`Controller::set_target`] from a slice, whose length is checked at run time
    /// ([`ParamError::TargetLength`]).
    pub fn set_target_slice(&mut self, values: &[f64]) -> Result<(), ParamError> {
        if M::TARGET.is_empty() {
            return Err(ParamError::NoTarget);
        }
        if values.len() != M::TARGET.len() {
            return Err(ParamError::TargetLength {
                expected: M::TARGET.len(),
                got: values.len(),
            });
        }
        if values.iter().any(|v| !v.is_finite()) {
            return Err(ParamError::NonFinite);
        }
        if let Some(&bad) = M::TARGET.iter().find(|&&i| i >= NP) {
            return Err(ParamError::UnknownIndex(bad));
        }
        for (&i, &v) in M::TARGET.iter().zip(values) {
            self.set_param(i, v)?;
        }
        Ok(())
    }

    /// The current target values, written into `out` (one per target parameter; entries
    /// beyond `M::TARGET.len()` are left alone). Returns how many were written.
    pub fn target_into(&self, out: &mut [f64]) -> usize {
        let mut n = 0;
        for (o, &i) in out.iter_mut().zip(M::TARGET) {
            if let Some(&v) = self.params.get(i) {
                *o = v;
                n += 1;
            }
        }
        n
    }

    /// Forces the supervisor into `mode` (an index into `M::MODE_NAMES`).
    pub fn set_mode(&mut self, mode: usize) -> Result<(), ConfigError> {
        if mode >= M::MODE_NAMES.len() {
            return Err(ConfigError::UnknownMode);
        }
        self.mode = mode;
        Ok(())
    }

    /// Forces the supervisor into the mode named `name`.
    pub fn set_mode_named(&mut self, name: &str) -> Result<(), ConfigError> {
        let mode = M::MODE_NAMES
            .iter()
            .position(|&n| n == name)
            .ok_or(ConfigError::UnknownMode)?;
        self.set_mode(mode)
    }

    /// The current mode (index into `M::MODE_NAMES`).
    pub fn mode(&self) -> usize {
        self.mode
    }

    /// The current mode's name (`""` if the spec declares no modes).
    pub fn mode_name(&self) -> &'static str {
        M::MODE_NAMES.get(self.mode).copied().unwrap_or("")
    }

    /// Back to the controller's initial mode and the cold-start guess (every move at the
    /// input nearest zero); parameters and settings are kept.
    pub fn reset(&mut self) {
        if let Some(c) = M::CONTROLLERS.get(self.controller_index) {
            self.mode = c.initial_mode;
        }
        self.w = [0.0; NW];
        clamp_moves(&mut self.w, &M::U_LO, &M::U_HI);
        self.has_solution = false;
        self.cold = true;
        self.qp.cold_start();
        self.info = SolveInfo::default();
        self.reg = self.settings.reg_min;
        self.prepared = realtime::Prepared::default();
    }

    /// Makes the next [`Controller::step`] a cold start whose multistart tries `plan` first
    /// (clamped into the input bounds), then the plans of `Settings::max_cold_starts`. A
    /// non-finite entry is an error and changes nothing.
    pub fn set_initial_plan(&mut self, plan: &[f64; NW]) -> Result<(), ParamError> {
        if !plan.iter().all(|v| v.is_finite()) {
            return Err(ParamError::NonFinite);
        }
        self.plan = *plan;
        clamp_moves(&mut self.plan, &M::U_LO, &M::U_HI);
        self.plan_set = true;
        self.cold = true;
        self.has_solution = false;
        Ok(())
    }

    /// Makes the next [`Controller::step`] a cold start (the multistart of
    /// `Settings::max_cold_starts`) while keeping the mode: for a target change or mode
    /// switch after which the previous plan is no guide.
    pub fn request_cold_start(&mut self) {
        self.cold = true;
        self.has_solution = false;
    }

    /// Information about the last solve.
    pub fn info(&self) -> &SolveInfo {
        &self.info
    }

    /// The analysis and test surface, read-only: the stored prediction, the controls, the
    /// last QP. Not needed to run the controller.
    pub fn inspect(&self) -> Inspect<'_, Self> {
        Inspect::new(self)
    }

    /// The analysis and test surface with the calls that change the controller: one OCP
    /// solve without the supervisor, cost and derivative evaluations at given controls,
    /// seeding the controls. Not needed to run the controller.
    pub fn inspect_mut(&mut self) -> InspectMut<'_, Self> {
        InspectMut::new(self)
    }

    /// Shifts the solution by one move (`u_k ← u_{k+1}`, the last repeated): the warm start
    /// for the next control period. The stored second-order correction moves with it.
    fn shift_warm_start(&mut self) {
        if TC > 1 {
            self.w.copy_within(NU.., 0);
            self.shift_soc();
        }
    }

    /// One control period: the supervisor picks the mode from the measured state, the
    /// solution is shifted, the OCP solved, and the first move returned (always within the
    /// input bounds, whatever the status). A non-finite `x` returns an error and changes
    /// nothing.
    pub fn step(&mut self, x: &[f64; NX]) -> Result<Step<NU>, StepError> {
        if !x.iter().all(|v| v.is_finite()) {
            return Err(StepError::NonFiniteState);
        }
        if let Policy::RealTime { .. } = self.settings.policy {
            return self.realtime_step(x);
        }
        let previous = self.mode;
        self.mode = self
            .model
            .next_mode(self.controller_index, self.mode, x, &self.params);
        if self.mode >= M::MODE_NAMES.len() && !M::MODE_NAMES.is_empty() {
            // A generated guard never does this; keep a mode whose weights exist.
            self.mode = previous;
        }
        if self.has_solution && self.settings.warm_start {
            self.shift_warm_start();
        } else if !self.settings.warm_start {
            self.w = [0.0; NW];
            clamp_moves(&mut self.w, &M::U_LO, &M::U_HI);
        }
        let info = if self.cold {
            self.cold = false;
            if self.settings.rti {
                // One full step per period: the real-time cold start, as a preparation does.
                let starts = self.rank_cold_plans(x);
                let mut info = self.solve_ocp(x);
                info.starts = starts;
                self.info.starts = starts;
                info
            } else {
                self.solve_cold(x)
            }
        } else {
            self.solve_ocp(x)
        };
        let mut u = [0.0; NU];
        u.copy_from_slice(&self.w[..NU]);
        make_feasible(&mut u, &M::U_LO, &M::U_HI, M::INPUT_CONSTRAINTS);
        self.remember_applied(x, &u);
        Ok(Step {
            u,
            status: info.status,
            iterations: info.iterations,
            qp_iterations: info.qp_iterations,
            cost: info.cost.total,
            mode: self.mode,
            mode_switched: self.mode != previous,
            solve_time: info.solve_time,
            prepare_time: None,
            feedback_time: None,
            prepared_in_feedback: false,
            phases: info.phases,
        })
    }

    /// Loads the current mode's weights (with the current parameters) into `q`, `r`, `qt`.
    fn load_weights(&mut self) {
        self.model.weights(
            self.mode,
            &self.params,
            &mut self.q,
            &mut self.r,
            &mut self.qt,
        );
    }

    /// The configured clock's time, if any.
    fn now(&self) -> Option<f64> {
        self.settings.clock.map(|c| c())
    }
}
