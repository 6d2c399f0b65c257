//! `tsov.Estimator`: the generated extended Kalman filter of a spec with `measure` items,
//! compiled into the package, behind one object-safe front ([`DynEkf`]) implemented once
//! for every `tsov_runtime::Estimator`.

use pyo3::prelude::*;
use pyo3::types::PyDict;
use tsov_runtime::estimator::Measurement;
use tsov_runtime::{Estimator as Rt, Model};

use crate::controller::index_of;
use crate::convert::{array1, array2, finite_vector, value_error};

/// What Python needs of an estimator, with slices for arrays. Every method that fails
/// leaves the estimate unchanged (the runtime's contract).
pub trait DynEkf: Send + Sync {
    /// The time update with `u` held over one period.
    fn predict(&mut self, u: &[f64]) -> Result<(), String>;
    /// The measurement update: the innovation and the normalised innovation squared.
    fn update(&mut self, z: &[f64]) -> Result<(Vec<f64>, f64), String>;
    /// The state estimate.
    fn state(&self) -> Vec<f64>;
    /// Its covariance, row by row.
    fn covariance(&self) -> Vec<Vec<f64>>;
    /// Sets the estimate with a diagonal covariance of standard deviations `std`.
    fn set_state_diag(&mut self, x: &[f64], std: &[f64]) -> Result<(), String>;
    /// The params.
    fn params(&self) -> Vec<f64>;
    /// Sets the params.
    fn set_params(&mut self, p: &[f64]) -> Result<(), String>;
    /// The gate.
    fn gate(&self) -> f64;
    /// Sets the gate.
    fn set_gate(&mut self, g: f64) -> Result<(), String>;
    /// Back to `x = 0`, `P = I`, the default params and gate.
    fn reset(&mut self);
}

/// Names of a model's estimator.
pub struct EkfMeta {
    pub model: &'static str,
    pub states: Vec<&'static str>,
    pub inputs: Vec<&'static str>,
    pub params: Vec<&'static str>,
    pub measurements: Vec<&'static str>,
    pub dt: f64,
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
    const NM: usize,
> DynEkf for Rt<M, NX, NU, NP, NY, NH, NM>
where
    M: Model<NX, NU, NP, NY, NH> + Measurement<NX, NP, NM> + Default + Send + Sync,
{
    fn predict(&mut self, u: &[f64]) -> Result<(), String> {
        Rt::predict(self, &arr::<NU>(u, "u")?).map_err(|e| e.to_string())
    }
    fn update(&mut self, z: &[f64]) -> Result<(Vec<f64>, f64), String> {
        let r = Rt::update(self, &arr::<NM>(z, "measurement")?).map_err(|e| e.to_string())?;
        Ok((r.innovation.to_vec(), r.nis))
    }
    fn state(&self) -> Vec<f64> {
        Rt::state(self).to_vec()
    }
    fn covariance(&self) -> Vec<Vec<f64>> {
        Rt::covariance(self).iter().map(|r| r.to_vec()).collect()
    }
    fn set_state_diag(&mut self, x: &[f64], std: &[f64]) -> Result<(), String> {
        let (x, std) = (arr::<NX>(x, "state")?, arr::<NX>(std, "std")?);
        Rt::set_state_diag(self, &x, &std).map_err(|e| e.to_string())
    }
    fn params(&self) -> Vec<f64> {
        Rt::params(self).to_vec()
    }
    fn set_params(&mut self, p: &[f64]) -> Result<(), String> {
        Rt::set_params(self, &arr::<NP>(p, "params")?).map_err(|e| e.to_string())
    }
    fn gate(&self) -> f64 {
        Rt::gate(self)
    }
    fn set_gate(&mut self, g: f64) -> Result<(), String> {
        Rt::set_gate(self, g).map_err(|e| e.to_string())
    }
    fn reset(&mut self) {
        *self = Rt::new();
    }
}

/// The generated estimators compiled into the package, by model name.
pub const ESTIMATORS: [&str; 1] = ["robotic_fish_ekf"];

/// The estimator of model `model`, and its names.
fn build(model: &str) -> Result<(Box<dyn DynEkf>, EkfMeta), String> {
    macro_rules! make {
        ($m:ident) => {{
            use tsov_generated::$m as g;
            type M = g::Model;
            let meta = EkfMeta {
                model: <M as Model<{ g::NX }, { g::NU }, { g::NP }, { g::NY }, { g::NH }>>::NAME,
                states:
                    <M as Model<{ g::NX }, { g::NU }, { g::NP }, { g::NY }, { g::NH }>>::STATE_NAMES
                        .to_vec(),
                inputs:
                    <M as Model<{ g::NX }, { g::NU }, { g::NP }, { g::NY }, { g::NH }>>::INPUT_NAMES
                        .to_vec(),
                params:
                    <M as Model<{ g::NX }, { g::NU }, { g::NP }, { g::NY }, { g::NH }>>::PARAM_NAMES
                        .to_vec(),
                measurements:
                    <M as Measurement<{ g::NX }, { g::NP }, { g::NM }>>::MEASUREMENT_NAMES.to_vec(),
                dt: <M as Model<{ g::NX }, { g::NU }, { g::NP }, { g::NY }, { g::NH }>>::DT,
            };
            (Box::new(g::Estimator::new()) as Box<dyn DynEkf>, meta)
        }};
    }
    Ok(match model {
        "robotic_fish_ekf" => make!(robotic_fish_ekf),
        _ => {
            return Err(format!(
                "no estimator `{model}` in this package (estimators: {})",
                ESTIMATORS.join(", ")
            ));
        }
    })
}

/// The generated extended Kalman filter of a spec with `measure` items, compiled into the
/// package (see `tsov.estimators()`).
///
/// `Estimator(name)`: `x = 0`, `P = I`, the spec's parameter defaults (its noise levels), its
/// period and the default chi-square gate (the 99.9 % quantile). `predict(u)` is the time
/// update over one period, `update(z)` the Joseph-form measurement update; a measurement the
/// gate rejects, or one with a NaN, raises ValueError and leaves the estimate unchanged.
#[pyclass(module = "tsov")]
pub struct Estimator {
    inner: Box<dyn DynEkf>,
    meta: EkfMeta,
}

#[pymethods]
impl Estimator {
    #[new]
    fn new(name: &str) -> PyResult<Self> {
        let (inner, meta) = build(name).map_err(value_error)?;
        Ok(Estimator { inner, meta })
    }

    /// The time update over one period with the input `u` held. A non-finite `u`, or a
    /// prediction that leaves the finite numbers, raises ValueError.
    fn predict(&mut self, u: Vec<f64>) -> PyResult<()> {
        finite_vector(&u, self.meta.inputs.len(), "u")?;
        self.inner.predict(&u).map_err(value_error)
    }

    /// The measurement update with `z` (in `measurement_names` order): returns a dict with
    /// `innovation` (float64 array, angles wrapped) and `nis` (the normalised innovation
    /// squared). A measurement with a NaN or an infinity, or one the chi-square gate
    /// rejects as an outlier, raises ValueError (its message gives the NIS and the gate) and
    /// leaves the estimate unchanged.
    fn update<'py>(&mut self, py: Python<'py>, z: Vec<f64>) -> PyResult<Bound<'py, PyDict>> {
        finite_vector(&z, self.meta.measurements.len(), "measurement")?;
        let (innovation, nis) = self.inner.update(&z).map_err(value_error)?;
        let d = PyDict::new(py);
        d.set_item("innovation", array1(py, &innovation)?)?;
        d.set_item("nis", nis)?;
        Ok(d)
    }

    /// Sets the estimate to `state` with the diagonal covariance `diag(std**2)`.
    fn set_state(&mut self, state: Vec<f64>, std: Vec<f64>) -> PyResult<()> {
        let n = self.meta.states.len();
        finite_vector(&state, n, "state")?;
        finite_vector(&std, n, "std")?;
        self.inner.set_state_diag(&state, &std).map_err(value_error)
    }

    /// Sets one parameter (a noise level, a model constant), by name or index, to a finite
    /// value; a noise level that would come out negative raises ValueError.
    fn set_param(&mut self, param: &Bound<'_, PyAny>, value: f64) -> PyResult<()> {
        let i = index_of(param, &self.meta.params, "parameter")?;
        let mut p = self.inner.params();
        if let Some(slot) = p.get_mut(i) {
            *slot = value;
        }
        self.inner.set_params(&p).map_err(value_error)
    }

    /// Back to `x = 0`, `P = I`, the default parameters and gate.
    fn reset(&mut self) {
        self.inner.reset();
    }

    /// The state estimate (float64 array, in `state_names` order).
    #[getter]
    fn state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        array1(py, &self.inner.state())
    }

    /// The covariance of the estimate (NX × NX float64 array).
    #[getter]
    fn covariance<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        array2(py, &self.inner.covariance(), self.meta.states.len())
    }

    /// The parameter vector (float64 array, in `param_names` order).
    #[getter]
    fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        array1(py, &self.inner.params())
    }

    /// The chi-square gate on the normalised innovation squared.
    #[getter]
    fn gate(&self) -> f64 {
        self.inner.gate()
    }

    /// Sets the gate (`math.inf` accepts every finite measurement); NaN or a value <= 0
    /// raises ValueError.
    #[setter]
    fn set_gate(&mut self, gate: f64) -> PyResult<()> {
        self.inner.set_gate(gate).map_err(value_error)
    }

    /// The model name.
    #[getter]
    fn model(&self) -> &'static str {
        self.meta.model
    }

    /// The state names.
    #[getter]
    fn state_names(&self) -> Vec<&'static str> {
        self.meta.states.clone()
    }

    /// The input names.
    #[getter]
    fn input_names(&self) -> Vec<&'static str> {
        self.meta.inputs.clone()
    }

    /// The parameter names.
    #[getter]
    fn param_names(&self) -> Vec<&'static str> {
        self.meta.params.clone()
    }

    /// The measurement names (the spec's `measure` items).
    #[getter]
    fn measurement_names(&self) -> Vec<&'static str> {
        self.meta.measurements.clone()
    }

    /// The prediction period in seconds (the spec's `dt`).
    #[getter]
    fn dt(&self) -> f64 {
        self.meta.dt
    }

    fn __repr__(&self) -> String {
        format!(
            "tsov.Estimator('{}', states={}, measurements={})",
            self.meta.model,
            self.meta.states.len(),
            self.meta.measurements.len()
        )
    }
}
