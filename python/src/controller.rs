//! `tsov.Controller`: a generated controller compiled into the package, behind one
//! object-safe front ([`Dyn`]) implemented once for every `tsov_runtime::Controller`.

use pyo3::exceptions::{PyKeyError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use tsov_runtime::{Controller as Rt, Model, Settings, SqpStatus};

use crate::convert::{array1, array2, finite_vector, value_error};
use crate::settings;

/// What Python needs of a controller, with slices for arrays.
pub trait Dyn: Send + Sync {
    /// Names and dimensions.
    fn meta(&self) -> Meta;
    /// One control step from `x`: the input and what the solver did.
    fn step(&mut self, x: &[f64]) -> Result<(Vec<f64>, StepData), String>;
    /// Sets parameter `i`.
    fn set_param(&mut self, i: usize, v: f64) -> Result<(), String>;
    /// Sets the target parameters (as many values as the spec declares).
    fn set_target(&mut self, values: &[f64]) -> Result<(), String>;
    /// The parameter vector.
    fn params(&self) -> Vec<f64>;
    /// Forces mode `m`.
    fn set_mode(&mut self, m: usize) -> Result<(), String>;
    /// The current mode.
    fn mode(&self) -> usize;
    /// Cold start in the initial mode.
    fn reset(&mut self);
    /// The settings.
    fn settings(&self) -> Settings;
    /// Validates and sets the settings.
    fn set_settings(&mut self, s: Settings) -> Result<(), String>;
    /// `x_0 .. x_N` of the stored prediction.
    fn predicted_states(&self) -> Vec<Vec<f64>>;
    /// The free moves of the current solution, one row per move.
    fn controls(&self) -> Vec<Vec<f64>>;
    /// The model's dynamics.
    fn dynamics(&self, x: &[f64], u: &[f64], p: &[f64]) -> Result<Vec<f64>, String>;
}

/// Names and dimensions of a model and its selected controller.
pub struct Meta {
    pub model: &'static str,
    pub states: Vec<&'static str>,
    pub inputs: Vec<&'static str>,
    pub params: Vec<&'static str>,
    pub outputs: Vec<&'static str>,
    pub modes: Vec<&'static str>,
    pub controllers: Vec<&'static str>,
    pub controller: usize,
    pub u_lo: Vec<f64>,
    pub u_hi: Vec<f64>,
    pub dt: f64,
    pub n: usize,
    pub tc: usize,
    pub target: Vec<usize>,
}

/// What one step reports besides the input.
pub struct StepData {
    pub status: SqpStatus,
    pub iterations: usize,
    pub qp_iterations: usize,
    pub linearizations: usize,
    pub cost: f64,
    pub res_stat: f64,
    pub mode: usize,
    pub mode_switched: bool,
    pub solve_time: Option<f64>,
}

fn arr<const K: usize>(v: &[f64], what: &str) -> Result<[f64; K], String> {
    <[f64; K]>::try_from(v).map_err(|_| format!("{what}: expected {K} numbers, got {}", v.len()))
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
> Dyn for Rt<M, NX, NU, NP, NY, NH, N, TC, NW, NZ, NG, NR>
where
    M: Model<NX, NU, NP, NY, NH> + Send + Sync,
{
    fn meta(&self) -> Meta {
        Meta {
            model: M::NAME,
            states: M::STATE_NAMES.to_vec(),
            inputs: M::INPUT_NAMES.to_vec(),
            params: M::PARAM_NAMES.to_vec(),
            outputs: M::OUTPUT_NAMES.to_vec(),
            modes: M::MODE_NAMES.to_vec(),
            controllers: M::CONTROLLERS.iter().map(|c| c.name).collect(),
            controller: self.controller_index(),
            u_lo: M::U_LO.to_vec(),
            u_hi: M::U_HI.to_vec(),
            dt: M::DT,
            n: N,
            tc: TC,
            target: M::TARGET.to_vec(),
        }
    }
    fn step(&mut self, x: &[f64]) -> Result<(Vec<f64>, StepData), String> {
        let x = arr::<NX>(x, "state")?;
        let s = Rt::step(self, &x).map_err(|e| e.to_string())?;
        let info = self.info();
        let data = StepData {
            status: s.status,
            iterations: s.iterations,
            qp_iterations: s.qp_iterations,
            linearizations: info.linearizations,
            cost: s.cost,
            res_stat: info.res_stat,
            mode: s.mode,
            mode_switched: s.mode_switched,
            solve_time: s.solve_time,
        };
        Ok((s.u.to_vec(), data))
    }
    fn set_param(&mut self, i: usize, v: f64) -> Result<(), String> {
        Rt::set_param(self, i, v).map_err(|e| e.to_string())
    }
    fn set_target(&mut self, values: &[f64]) -> Result<(), String> {
        Rt::set_target_slice(self, values).map_err(|e| e.to_string())
    }
    fn params(&self) -> Vec<f64> {
        Rt::params(self).to_vec()
    }
    fn set_mode(&mut self, m: usize) -> Result<(), String> {
        Rt::set_mode(self, m).map_err(|e| e.to_string())
    }
    fn mode(&self) -> usize {
        Rt::mode(self)
    }
    fn reset(&mut self) {
        Rt::reset(self);
    }
    fn settings(&self) -> Settings {
        *Rt::settings(self)
    }
    fn set_settings(&mut self, s: Settings) -> Result<(), String> {
        Rt::set_settings(self, s).map_err(|e| e.to_string())
    }
    fn predicted_states(&self) -> Vec<Vec<f64>> {
        let view = self.inspect();
        std::iter::once(view.initial_state())
            .chain(view.predicted_states().iter())
            .map(|x| x.to_vec())
            .collect()
    }
    fn controls(&self) -> Vec<Vec<f64>> {
        self.inspect()
            .controls()
            .chunks(NU)
            .map(<[f64]>::to_vec)
            .collect()
    }
    fn dynamics(&self, x: &[f64], u: &[f64], p: &[f64]) -> Result<Vec<f64>, String> {
        let (x, u, p) = (arr::<NX>(x, "x")?, arr::<NU>(u, "u")?, arr::<NP>(p, "p")?);
        let mut out = [0.0; NX];
        self.model().dynamics(&x, &u, &p, &mut out);
        Ok(out.to_vec())
    }
}

/// The generated controllers compiled into the package, by model name.
pub const MODELS: [&str; 3] = ["robotic_fish", "robotic_fish_default", "robotic_fish_beat"];

/// Builds controller `controller` (default: the spec's first) of model `model`.
fn build(model: &str, controller: Option<&str>) -> Result<Box<dyn Dyn>, String> {
    macro_rules! make {
        ($m:ident) => {{
            let c = tsov_generated::$m::Controller::new();
            match controller {
                None => Box::new(c) as Box<dyn Dyn>,
                Some(name) => Box::new(c.named(name).map_err(|_| {
                    let names: Vec<&str> = <tsov_generated::$m::Model as Model<
                        { tsov_generated::$m::NX },
                        { tsov_generated::$m::NU },
                        { tsov_generated::$m::NP },
                        { tsov_generated::$m::NY },
                        { tsov_generated::$m::NH },
                    >>::CONTROLLERS
                        .iter()
                        .map(|c| c.name)
                        .collect();
                    format!(
                        "model `{model}` has no controller `{name}` (controllers: {})",
                        names.join(", ")
                    )
                })?),
            }
        }};
    }
    Ok(match model {
        "robotic_fish" => make!(robotic_fish),
        "robotic_fish_default" => make!(robotic_fish_default),
        "robotic_fish_beat" => make!(robotic_fish_beat),
        _ => {
            return Err(format!(
                "no generated controller `{model}` in this package (models: {})",
                MODELS.join(", ")
            ));
        }
    })
}

/// A generated NMPC controller compiled into the package (see `tsov.models()`).
///
/// `Controller(name, controller=None, settings=None)`: the model `name`, its controller
/// `controller` (default: the spec's first) in its initial mode, the spec's parameter
/// defaults and the runtime's default settings updated by the dict `settings`.
#[pyclass(module = "tsov")]
pub struct Controller {
    inner: Box<dyn Dyn>,
    meta: Meta,
}

/// An index from a name or an integer, for the items `names` lists.
pub(crate) fn index_of(item: &Bound<'_, PyAny>, names: &[&str], what: &str) -> PyResult<usize> {
    if let Ok(i) = item.extract::<usize>() {
        return if i < names.len() {
            Ok(i)
        } else {
            Err(value_error(format!(
                "no {what} with index {i} ({} {what}s)",
                names.len()
            )))
        };
    }
    let name: String = item.extract()?;
    names.iter().position(|n| *n == name).ok_or_else(|| {
        PyKeyError::new_err(format!(
            "no {what} `{name}` ({what}s: {})",
            names.join(", ")
        ))
    })
}

#[pymethods]
impl Controller {
    #[new]
    #[pyo3(signature = (name, controller=None, settings=None))]
    fn new(
        name: &str,
        controller: Option<&str>,
        settings: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let inner = build(name, controller).map_err(value_error)?;
        let meta = inner.meta();
        let mut c = Controller { inner, meta };
        if let Some(s) = settings {
            c.set_settings(s)?;
        }
        Ok(c)
    }

    /// One control period from the measured `state`: returns `(u, info)`, the input to
    /// apply (a float64 array, always within the input bounds) and a dict with `status`,
    /// `converged`, `iterations`, `qp_iterations`, `linearizations`, `cost`, `res_stat`,
    /// `mode`, `mode_index`, `mode_switched` and `solve_time` (seconds). A non-finite state
    /// raises ValueError and changes nothing.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        state: Vec<f64>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyDict>)> {
        finite_vector(&state, self.meta.states.len(), "state")?;
        let (u, d) = self.inner.step(&state).map_err(value_error)?;
        let info = PyDict::new(py);
        info.set_item("status", d.status.as_str())?;
        info.set_item("converged", d.status.is_converged())?;
        info.set_item("iterations", d.iterations)?;
        info.set_item("qp_iterations", d.qp_iterations)?;
        info.set_item("linearizations", d.linearizations)?;
        info.set_item("cost", d.cost)?;
        info.set_item("res_stat", d.res_stat)?;
        info.set_item("mode", self.meta.modes.get(d.mode).copied().unwrap_or(""))?;
        info.set_item("mode_index", d.mode)?;
        info.set_item("mode_switched", d.mode_switched)?;
        info.set_item("solve_time", d.solve_time)?;
        Ok((array1(py, &u)?, info))
    }

    /// Sets the target parameters: `set_target(a, b, ...)` or `set_target([a, b, ...])`, as
    /// many values as the spec declares.
    #[pyo3(signature = (*values))]
    fn set_target(&mut self, values: Vec<Bound<'_, PyAny>>) -> PyResult<()> {
        let flat: Vec<f64> = match values.as_slice() {
            [one] if one.extract::<f64>().is_err() => one.extract()?,
            _ => values
                .iter()
                .map(|v| v.extract())
                .collect::<PyResult<_>>()?,
        };
        if self.meta.target.is_empty() {
            return Err(value_error(format!(
                "model `{}` declares no target parameters",
                self.meta.model
            )));
        }
        if flat.len() != self.meta.target.len() {
            return Err(value_error(format!(
                "set_target: expected {} values, got {}",
                self.meta.target.len(),
                flat.len()
            )));
        }
        self.inner.set_target(&flat).map_err(value_error)
    }

    /// Sets one parameter, by name or index, to a finite value.
    fn set_param(&mut self, param: &Bound<'_, PyAny>, value: f64) -> PyResult<()> {
        let i = index_of(param, &self.meta.params, "parameter")?;
        self.inner.set_param(i, value).map_err(value_error)
    }

    /// The current parameter vector (float64 array, in `param_names` order).
    #[getter]
    fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        array1(py, &self.inner.params())
    }

    /// Forces the supervisor into a mode, by name or index (the spec's guards take over
    /// again at the next step).
    fn set_mode(&mut self, mode: &Bound<'_, PyAny>) -> PyResult<()> {
        let i = index_of(mode, &self.meta.modes, "mode")?;
        self.inner.set_mode(i).map_err(value_error)
    }

    /// The current mode's name.
    #[getter]
    fn mode(&self) -> &'static str {
        self.meta
            .modes
            .get(self.inner.mode())
            .copied()
            .unwrap_or("")
    }

    /// Back to the initial mode and the cold-start guess; parameters and settings are kept.
    fn reset(&mut self) {
        self.inner.reset();
    }

    /// The solver settings as a dict (the runtime's `Settings` fields, without `clock`).
    #[getter]
    fn settings<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        settings::to_dict(py, &self.inner.settings())
    }

    /// Updates the settings from a dict of fields; every field is validated and nothing
    /// changes on an error (ValueError, or KeyError for an unknown field).
    fn set_settings(&mut self, settings: &Bound<'_, PyDict>) -> PyResult<()> {
        let s = settings::from_dict(settings, self.inner.settings())?;
        self.inner
            .set_settings(s)
            .map_err(|e| PyValueError::new_err(format!("invalid settings: {e}")))
    }

    /// The prediction of the last solve, `x_0 .. x_N`: an array of shape (N + 1, nx).
    fn predicted_states<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        array2(py, &self.inner.predicted_states(), self.meta.states.len())
    }

    /// The current solution (the next step's warm start): the free moves, shape (TC, nu).
    fn controls<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        array2(py, &self.inner.controls(), self.meta.inputs.len())
    }

    /// The model's dynamics `f(x, u, p)` (`p`: the controller's parameters by default).
    #[pyo3(signature = (x, u, p=None))]
    fn dynamics<'py>(
        &self,
        py: Python<'py>,
        x: Vec<f64>,
        u: Vec<f64>,
        p: Option<Vec<f64>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let p = p.unwrap_or_else(|| self.inner.params());
        let xdot = self.inner.dynamics(&x, &u, &p).map_err(value_error)?;
        array1(py, &xdot)
    }

    /// The model's name.
    #[getter]
    fn name(&self) -> &'static str {
        self.meta.model
    }
    /// The selected controller's name.
    #[getter]
    fn controller(&self) -> &'static str {
        self.meta
            .controllers
            .get(self.meta.controller)
            .copied()
            .unwrap_or("")
    }
    /// Number of states.
    #[getter]
    fn nx(&self) -> usize {
        self.meta.states.len()
    }
    /// Number of inputs.
    #[getter]
    fn nu(&self) -> usize {
        self.meta.inputs.len()
    }
    /// Number of parameters.
    #[getter]
    fn np(&self) -> usize {
        self.meta.params.len()
    }
    /// Prediction intervals.
    #[getter]
    fn horizon(&self) -> usize {
        self.meta.n
    }
    /// Free control moves.
    #[getter]
    fn tc(&self) -> usize {
        self.meta.tc
    }
    /// Interval length (s): the control period.
    #[getter]
    fn dt(&self) -> f64 {
        self.meta.dt
    }
    /// State names, in order.
    #[getter]
    fn state_names(&self) -> Vec<&'static str> {
        self.meta.states.clone()
    }
    /// Input names, in order.
    #[getter]
    fn input_names(&self) -> Vec<&'static str> {
        self.meta.inputs.clone()
    }
    /// Parameter names, in order.
    #[getter]
    fn param_names(&self) -> Vec<&'static str> {
        self.meta.params.clone()
    }
    /// Output names, in order.
    #[getter]
    fn output_names(&self) -> Vec<&'static str> {
        self.meta.outputs.clone()
    }
    /// Mode names, in order.
    #[getter]
    fn mode_names(&self) -> Vec<&'static str> {
        self.meta.modes.clone()
    }
    /// Controller names of the spec, in order.
    #[getter]
    fn controller_names(&self) -> Vec<&'static str> {
        self.meta.controllers.clone()
    }
    /// Input bounds `(lo, hi)`, two float64 arrays.
    #[getter]
    fn input_bounds<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        Ok((array1(py, &self.meta.u_lo)?, array1(py, &self.meta.u_hi)?))
    }

    fn __repr__(&self) -> String {
        format!(
            "tsov.Controller({:?}, controller={:?})",
            self.meta.model,
            self.controller()
        )
    }
}
