//! One object-safe interface over every generated controller, whatever its dimensions: the
//! state, input and controls are slices whose lengths are checked against the controller's
//! const dimensions. Closed loops, benches and tools that choose a spec at run time hold a
//! `Box<dyn DynController>` (or a `&mut dyn DynController`) instead of naming the controller's
//! twelve const generics.

use super::error::{ConfigError, LengthError, ParamError, StepError};
use super::{Controller, Step};
use crate::model::Model;
use crate::settings::{PhaseTimes, Settings, SettingsError, SolveInfo, SqpStatus};

/// What one control period did, without the input (which [`DynController::step`] writes into
/// the caller's slice): the fields of [`Step`] other than `u`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepInfo {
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
    /// Wall-clock seconds of the solve, when a clock is configured.
    pub solve_time: Option<f64>,
    /// Seconds of the preparation a feedback used ([`Step::prepare_time`]).
    pub prepare_time: Option<f64>,
    /// Seconds of the feedback phase ([`Step::feedback_time`]).
    pub feedback_time: Option<f64>,
    /// The feedback prepared itself ([`Step::prepared_in_feedback`]).
    pub prepared_in_feedback: bool,
    /// Seconds per phase ([`Step::phases`]).
    pub phases: PhaseTimes,
}

impl<const NU: usize> Step<NU> {
    /// The step without its input.
    pub fn info(&self) -> StepInfo {
        StepInfo {
            status: self.status,
            iterations: self.iterations,
            qp_iterations: self.qp_iterations,
            cost: self.cost,
            mode: self.mode,
            mode_switched: self.mode_switched,
            solve_time: self.solve_time,
            prepare_time: self.prepare_time,
            feedback_time: self.feedback_time,
            prepared_in_feedback: self.prepared_in_feedback,
            phases: self.phases,
        }
    }
}

/// A controller behind slices: [`Controller`]'s embedder calls, plus the few analysis calls
/// of [`Inspect`](super::Inspect) and [`InspectMut`](super::InspectMut) that closed loops and
/// benches use on a controller chosen at run time. Implemented for every [`Controller`]; each
/// method does what the controller's method of the same name does, after checking the slice
/// lengths (a wrong length is an error and changes nothing).
pub trait DynController: Send {
    /// Number of states `NX` (the length of `x`).
    fn nx(&self) -> usize;
    /// Number of inputs `NU` (the length of `u`).
    fn nu(&self) -> usize;
    /// Number of free moves' entries `NW = NU · TC` (the length of the controls `w`).
    fn nw(&self) -> usize;
    /// The spec's state names (`Model::STATE_NAMES`).
    fn state_names(&self) -> &'static [&'static str];
    /// The spec's input names (`Model::INPUT_NAMES`).
    fn input_names(&self) -> &'static [&'static str];
    /// The input bounds `(Model::U_LO, Model::U_HI)`, one entry per input.
    fn input_bounds(&self) -> (&'static [f64], &'static [f64]);

    /// The current settings.
    fn settings(&self) -> &Settings;
    /// Replaces the settings after validating them (unchanged on error).
    fn set_settings(&mut self, settings: Settings) -> Result<(), SettingsError>;
    /// The current parameter vector.
    fn params(&self) -> &[f64];
    /// Sets parameter `index` (finite values only).
    fn set_param(&mut self, index: usize, value: f64) -> Result<(), ParamError>;
    /// Sets the parameter named `name` (finite values only).
    fn set_param_named(&mut self, name: &str, value: f64) -> Result<(), ParamError>;
    /// Sets the target position `(x, y)` through `Model::TARGET`.
    fn set_target(&mut self, x: f64, y: f64) -> Result<(), ParamError>;
    /// The current mode (index into `Model::MODE_NAMES`).
    fn mode(&self) -> usize;
    /// The current mode's name (`""` if the spec declares no modes).
    fn mode_name(&self) -> &'static str;
    /// Forces the supervisor into `mode`.
    fn set_mode(&mut self, mode: usize) -> Result<(), ConfigError>;
    /// Forces the supervisor into the mode named `name`.
    fn set_mode_named(&mut self, name: &str) -> Result<(), ConfigError>;
    /// Back to the controller's initial mode and the cold-start guess.
    fn reset(&mut self);
    /// One control period from the measured state `x` (`nx()` entries): the input to apply
    /// is written into `u` (`nu()` entries).
    fn step(&mut self, x: &[f64], u: &mut [f64]) -> Result<StepInfo, StepError>;
    /// [`Controller::prepare`].
    fn prepare(&mut self);
    /// [`Controller::prepare_at`].
    fn prepare_at(&mut self, x: &[f64]) -> Result<(), StepError>;
    /// [`Controller::feedback`], the input written into `u`.
    fn feedback(&mut self, x: &[f64], u: &mut [f64]) -> Result<StepInfo, StepError>;
    /// Information about the last solve.
    fn info(&self) -> &SolveInfo;

    /// The current solution or warm start (`nw()` entries), as [`Inspect::controls`].
    ///
    /// [`Inspect::controls`]: super::Inspect::controls
    fn controls(&self) -> &[f64];
    /// Seeds the next solve with `w`, as [`InspectMut::set_controls`].
    ///
    /// [`InspectMut::set_controls`]: super::InspectMut::set_controls
    fn set_controls(&mut self, w: &[f64]) -> Result<(), LengthError>;
    /// Predicted state `x_k` of the stored prediction, as [`Inspect::state_at`].
    ///
    /// [`Inspect::state_at`]: super::Inspect::state_at
    fn state_at(&self, k: usize) -> Option<&[f64]>;
    /// The exact merit `J(w)` from `x0`, as [`InspectMut::cost_only`].
    ///
    /// [`InspectMut::cost_only`]: super::InspectMut::cost_only
    fn cost_only(&mut self, x0: &[f64], w: &[f64]) -> Result<f64, LengthError>;
    /// The exact merit `J(w)` from `x0`, returned, and its gradient, written into `g` (`nw()`
    /// entries), as [`InspectMut::cost_and_gradient`].
    ///
    /// [`InspectMut::cost_and_gradient`]: super::InspectMut::cost_and_gradient
    fn cost_and_gradient(
        &mut self,
        x0: &[f64],
        w: &[f64],
        g: &mut [f64],
    ) -> Result<f64, LengthError>;
    /// Bytes of the controller value (its whole solver workspace).
    fn workspace_bytes(&self) -> usize;
    /// A boxed copy of the controller in its current state (for multi-start solves that try
    /// several warm starts from the same state).
    #[cfg(feature = "std")]
    fn boxed_clone(&self) -> std::boxed::Box<dyn DynController>;
}

/// The model is `Clone + Send + 'static` (generated models are plain values) so that the
/// controller can be sent to a closed-loop thread and copied by
/// [`DynController::boxed_clone`].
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
> DynController for Controller<M, NX, NU, NP, NY, NH, N, TC, NW, NZ, NG, NR>
where
    M: Model<NX, NU, NP, NY, NH> + Clone + Send + 'static,
{
    fn nx(&self) -> usize {
        NX
    }
    fn nu(&self) -> usize {
        NU
    }
    fn nw(&self) -> usize {
        NW
    }
    fn state_names(&self) -> &'static [&'static str] {
        const { &M::STATE_NAMES }
    }
    fn input_names(&self) -> &'static [&'static str] {
        const { &M::INPUT_NAMES }
    }
    fn input_bounds(&self) -> (&'static [f64], &'static [f64]) {
        (const { &M::U_LO }, const { &M::U_HI })
    }

    fn settings(&self) -> &Settings {
        Controller::settings(self)
    }
    fn set_settings(&mut self, settings: Settings) -> Result<(), SettingsError> {
        Controller::set_settings(self, settings)
    }
    fn params(&self) -> &[f64] {
        Controller::params(self)
    }
    fn set_param(&mut self, index: usize, value: f64) -> Result<(), ParamError> {
        Controller::set_param(self, index, value)
    }
    fn set_param_named(&mut self, name: &str, value: f64) -> Result<(), ParamError> {
        Controller::set_param_named(self, name, value)
    }
    fn set_target(&mut self, x: f64, y: f64) -> Result<(), ParamError> {
        Controller::set_target(self, x, y)
    }
    fn mode(&self) -> usize {
        Controller::mode(self)
    }
    fn mode_name(&self) -> &'static str {
        Controller::mode_name(self)
    }
    fn set_mode(&mut self, mode: usize) -> Result<(), ConfigError> {
        Controller::set_mode(self, mode)
    }
    fn set_mode_named(&mut self, name: &str) -> Result<(), ConfigError> {
        Controller::set_mode_named(self, name)
    }
    fn reset(&mut self) {
        Controller::reset(self);
    }
    fn step(&mut self, x: &[f64], u: &mut [f64]) -> Result<StepInfo, StepError> {
        let x = LengthError::array::<NX>("x", x)?;
        let u = LengthError::array_mut::<NU>("u", u)?;
        let step = Controller::step(self, x)?;
        *u = step.u;
        Ok(step.info())
    }
    fn prepare(&mut self) {
        Controller::prepare(self);
    }
    fn prepare_at(&mut self, x: &[f64]) -> Result<(), StepError> {
        let x = LengthError::array::<NX>("x", x)?;
        Controller::prepare_at(self, x)
    }
    fn feedback(&mut self, x: &[f64], u: &mut [f64]) -> Result<StepInfo, StepError> {
        let x = LengthError::array::<NX>("x", x)?;
        let u = LengthError::array_mut::<NU>("u", u)?;
        let step = Controller::feedback(self, x)?;
        *u = step.u;
        Ok(step.info())
    }
    fn info(&self) -> &SolveInfo {
        Controller::info(self)
    }

    fn controls(&self) -> &[f64] {
        self.inspect().controls()
    }
    fn set_controls(&mut self, w: &[f64]) -> Result<(), LengthError> {
        let w = LengthError::array::<NW>("w", w)?;
        self.inspect_mut().set_controls(w);
        Ok(())
    }
    fn state_at(&self, k: usize) -> Option<&[f64]> {
        self.inspect().state_at(k).map(|x| x.as_slice())
    }
    fn cost_only(&mut self, x0: &[f64], w: &[f64]) -> Result<f64, LengthError> {
        let x0 = LengthError::array::<NX>("x0", x0)?;
        let w = LengthError::array::<NW>("w", w)?;
        Ok(self.inspect_mut().cost_only(x0, w))
    }
    fn cost_and_gradient(
        &mut self,
        x0: &[f64],
        w: &[f64],
        g: &mut [f64],
    ) -> Result<f64, LengthError> {
        let x0 = LengthError::array::<NX>("x0", x0)?;
        let w = LengthError::array::<NW>("w", w)?;
        let g = LengthError::array_mut::<NW>("g", g)?;
        let (cost, grad) = self.inspect_mut().cost_and_gradient(x0, w);
        *g = grad;
        Ok(cost)
    }
    fn workspace_bytes(&self) -> usize {
        core::mem::size_of::<Self>()
    }
    #[cfg(feature = "std")]
    fn boxed_clone(&self) -> std::boxed::Box<dyn DynController> {
        std::boxed::Box::new(self.clone())
    }
}
