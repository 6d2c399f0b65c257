//! Any spec file through the interpreter path: `tsov.check`, `tsov.solve` and
//! `tsov.simulate` (the spec interpreted, Jacobians by dual numbers, the reference solver's
//! SQP with clarabel QPs: `tsov_reference::spec_ocp`).

use std::path::PathBuf;

use pyo3::exceptions::{PyKeyError, PyRuntimeError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use tsov_model_spec::spec::ModelSpec;
use tsov_reference::spec_ocp::{SpecOcp, SpecOcpError};
use tsov_reference::spec_ocp_loop::{SpecMpc, SpecPlant, cold_start};
use tsov_reference::{ReferenceSettings, ReferenceStatus};

use crate::convert::{
    array_int, array1, array2, finite_vector, read_error, spec_error, value_error,
};

/// Loads and validates the spec at `path`: `SpecError` for a bad spec, `OSError` for a file
/// that cannot be read.
fn load(py: Python<'_>, path: &PathBuf) -> PyResult<SpecOcp> {
    if let Err(e) = std::fs::metadata(path) {
        return Err(read_error(path, &e));
    }
    SpecOcp::load(path).map_err(|e| match e {
        SpecOcpError::Spec(e) => spec_error(py, &e),
    })
}

/// The names of a spec's items (states, inputs, params, ...), in order.
macro_rules! names {
    ($items:expr) => {
        $items.iter().map(|s| s.name.as_str()).collect::<Vec<_>>()
    };
}

/// The spec's items as a dict of names, dimensions and the horizon.
fn describe<'py>(py: Python<'py>, spec: &ModelSpec) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("name", &spec.name)?;
    d.set_item("nx", spec.states.len())?;
    d.set_item("nu", spec.inputs.len())?;
    d.set_item("np", spec.params.len())?;
    d.set_item("ny", spec.outputs.len())?;
    d.set_item("nh", spec.constraints.len())?;
    d.set_item("n", spec.horizon.n)?;
    d.set_item("dt", spec.horizon.dt)?;
    d.set_item("tc", spec.horizon.tc)?;
    d.set_item("substeps", spec.horizon.substeps)?;
    d.set_item("states", names!(spec.states))?;
    d.set_item("inputs", names!(spec.inputs))?;
    d.set_item(
        "input_bounds",
        spec.inputs.iter().map(|s| (s.lo, s.hi)).collect::<Vec<_>>(),
    )?;
    d.set_item("params", names!(spec.params))?;
    d.set_item(
        "param_defaults",
        spec.params.iter().map(|s| s.default).collect::<Vec<_>>(),
    )?;
    d.set_item("outputs", names!(spec.outputs))?;
    d.set_item("constraints", names!(spec.constraints))?;
    d.set_item("modes", names!(spec.modes))?;
    d.set_item("controllers", names!(spec.controllers))?;
    let target: Vec<&str> = spec
        .target
        .map(|(x, y)| vec![spec.params[x].name.as_str(), spec.params[y].name.as_str()])
        .unwrap_or_default();
    d.set_item("target", target)?;
    Ok(d)
}

/// Validates the spec at `path` and describes it: a dict with `name`, the dimensions
/// (`nx`, `nu`, `np`, `ny`, `nh`), the horizon (`n`, `dt`, `tc`, `substeps`) and the names
/// of `states`, `inputs` (with `input_bounds`), `params` (with `param_defaults`),
/// `outputs`, `constraints`, `modes`, `controllers` and the `target` parameters.
///
/// Raises `tsov.SpecError` (with `file`, `line`, `column` and `message`) when the spec does
/// not parse or validate, `FileNotFoundError`/`OSError` when it cannot be read.
#[pyfunction]
pub fn check<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyDict>> {
    let ocp = load(py, &path)?;
    describe(py, ocp.spec())
}

/// A spec's problem at one state: parameters, controller and mode resolved.
struct Problem {
    ocp: SpecOcp,
    params: Vec<f64>,
    controller: usize,
}

fn problem(
    py: Python<'_>,
    path: &PathBuf,
    target: Option<Vec<f64>>,
    params: Option<&Bound<'_, PyDict>>,
    controller: Option<&str>,
) -> PyResult<Problem> {
    let ocp = load(py, path)?;
    let spec = ocp.spec();
    let mut p = ocp.default_params();
    if let Some(t) = target {
        let Some((ix, iy)) = spec.target else {
            return Err(value_error(format!(
                "spec `{}` declares no target parameters",
                spec.name
            )));
        };
        finite_vector(&t, 2, "target")?;
        p[ix] = t[0];
        p[iy] = t[1];
    }
    if let Some(d) = params {
        for (k, v) in d.iter() {
            let name: String = k.extract()?;
            let i = spec
                .params
                .iter()
                .position(|q| q.name == name)
                .ok_or_else(|| {
                    let names: Vec<&str> = spec.params.iter().map(|q| q.name.as_str()).collect();
                    PyKeyError::new_err(format!(
                        "no parameter `{name}` (parameters: {})",
                        names.join(", ")
                    ))
                })?;
            let v: f64 = v.extract()?;
            if !v.is_finite() {
                return Err(value_error(format!("parameter `{name}` must be finite")));
            }
            p[i] = v;
        }
    }
    let controller = match controller {
        None => 0,
        Some(name) => spec
            .controllers
            .iter()
            .position(|c| c.name == name)
            .ok_or_else(|| {
                let names: Vec<&str> = spec.controllers.iter().map(|c| c.name.as_str()).collect();
                value_error(format!(
                    "no controller `{name}` (controllers: {})",
                    names.join(", ")
                ))
            })?,
    };
    if spec.controllers.is_empty() || spec.modes.is_empty() {
        return Err(value_error(format!(
            "spec `{}` has no controller or no mode",
            spec.name
        )));
    }
    Ok(Problem {
        ocp,
        params: p,
        controller,
    })
}

/// The reference solver's status as the CLI prints it (`solved`, `maxiterations`, ...).
fn status_name(s: ReferenceStatus) -> String {
    format!("{s:?}").to_lowercase()
}

/// Solves the spec's OCP once from `state` with the reference solver, as `tsov solve
/// --solver reference` does: the target and `params` (a dict of names) over the spec's
/// defaults, the mode the controller's supervisor picks at `state` from its initial mode
/// (or `mode`, a name), and `init` (the free moves, flat) or the cold start.
///
/// Returns a dict: `mode`, `controls` (flat, nu * Tc), `cost`, `cost_parts` (`outputs`,
/// `inputs`, `soft`, `terminal`), `status`, `iterations`, `qp_iterations`, `trajectory`
/// (N + 1, nx), `outputs` (N + 1, ny) and `output_names`.
#[pyfunction]
#[pyo3(signature = (spec_path, state, target=None, params=None, mode=None, controller=None, init=None))]
#[allow(clippy::too_many_arguments)]
pub fn solve<'py>(
    py: Python<'py>,
    spec_path: PathBuf,
    state: Vec<f64>,
    target: Option<Vec<f64>>,
    params: Option<&Bound<'py, PyDict>>,
    mode: Option<&str>,
    controller: Option<&str>,
    init: Option<Vec<f64>>,
) -> PyResult<Bound<'py, PyDict>> {
    let pr = problem(py, &spec_path, target, params, controller)?;
    let spec = pr.ocp.spec();
    finite_vector(&state, spec.states.len(), "state")?;
    let mode = match mode {
        Some(m) => pr.ocp.mode_index(m).ok_or_else(|| {
            let names: Vec<&str> = spec.modes.iter().map(|m| m.name.as_str()).collect();
            value_error(format!("no mode `{m}` (modes: {})", names.join(", ")))
        })?,
        None => {
            let initial = spec.controllers[pr.controller].initial;
            pr.ocp
                .evaluator()
                .next_mode(pr.controller, initial, &state, &pr.params)
        }
    };
    let w0 = match init {
        Some(w) => {
            finite_vector(&w, spec.inputs.len() * spec.horizon.tc, "init")?;
            w
        }
        None => cold_start(&pr.ocp),
    };
    let sol = py.detach(|| {
        tsov_reference::solve(
            &pr.ocp,
            &state,
            &pr.params,
            mode,
            &w0,
            &ReferenceSettings::default(),
        )
    });
    let d = PyDict::new(py);
    let cp = &sol.cost_parts;
    let parts = PyDict::new(py);
    parts.set_item("outputs", cp.outputs.iter().sum::<f64>())?;
    parts.set_item("inputs", cp.inputs.iter().sum::<f64>())?;
    parts.set_item("soft", cp.soft.iter().sum::<f64>())?;
    parts.set_item("terminal", cp.terminal.iter().sum::<f64>())?;
    d.set_item("solver", "reference")?;
    d.set_item("mode", spec.modes[mode].name.as_str())?;
    d.set_item("controls", array1(py, &sol.w)?)?;
    d.set_item("cost", sol.cost)?;
    d.set_item("cost_parts", parts)?;
    d.set_item("status", status_name(sol.status))?;
    d.set_item("iterations", sol.iterations)?;
    d.set_item("qp_iterations", sol.qp_iterations)?;
    d.set_item(
        "trajectory",
        array2(py, &sol.trajectory, spec.states.len())?,
    )?;
    d.set_item("outputs", array2(py, &sol.outputs, spec.outputs.len())?)?;
    d.set_item(
        "output_names",
        spec.outputs
            .iter()
            .map(|o| o.name.as_str())
            .collect::<Vec<_>>(),
    )?;
    Ok(d)
}

/// Closed-loop simulation of the spec against its own dynamics, as `tsov sim --spec` runs
/// it: every control period `dt` the controller's supervisor picks the mode, the reference
/// solver solves the OCP warm-started from the previous solution shifted by one move
/// (`tsov_reference::spec_ocp_loop::SpecMpc`), and the first move drives the plant, the
/// spec's dynamics integrated by RK4 with `plant_substeps` steps per period (default: 10
/// times the spec's substeps). `duration` (default 5 N dt) is rounded up to whole periods.
///
/// Returns a dict of arrays: `t` (K + 1), `x` (K + 1, nx), `u` (K, nu), `cost` (the OCP
/// cost of each solve, K), `iterations` (K), and lists `status` and `mode` (K each), with
/// `state_names` and `input_names`.
#[pyfunction]
#[pyo3(signature = (spec_path, state=None, target=None, duration=None, params=None, controller=None, plant_substeps=None))]
#[allow(clippy::too_many_arguments)]
pub fn simulate<'py>(
    py: Python<'py>,
    spec_path: PathBuf,
    state: Option<Vec<f64>>,
    target: Option<Vec<f64>>,
    duration: Option<f64>,
    params: Option<&Bound<'py, PyDict>>,
    controller: Option<&str>,
    plant_substeps: Option<usize>,
) -> PyResult<Bound<'py, PyDict>> {
    let pr = problem(py, &spec_path, target, params, controller)?;
    let spec = pr.ocp.spec();
    let (nx, nu) = (spec.states.len(), spec.inputs.len());
    let mut x = state.unwrap_or_else(|| vec![0.0; nx]);
    finite_vector(&x, nx, "state")?;
    let dt = spec.horizon.dt;
    let duration = duration.unwrap_or(5.0 * spec.horizon.n as f64 * dt);
    if !(duration.is_finite() && duration > 0.0) {
        return Err(value_error("duration must be a positive number of seconds"));
    }
    let steps = (duration / dt - 1e-9).ceil();
    if steps > 1e6 {
        return Err(value_error(format!(
            "duration {duration} s is {steps} control periods of {dt} s (at most 1000000)"
        )));
    }
    let steps = (steps as usize).max(1);
    let plant = match plant_substeps {
        Some(0) => return Err(value_error("plant_substeps must be at least 1")),
        Some(n) => SpecPlant::with_substeps(&pr.ocp, n),
        None => SpecPlant::new(&pr.ocp),
    };
    let mut mpc = SpecMpc::new(&pr.ocp, pr.controller, pr.params.clone())
        .ok_or_else(|| value_error("no such controller"))?;
    let (mut xs, mut us, mut costs, mut iters) = (vec![x.clone()], vec![], vec![], vec![]);
    let (mut statuses, mut modes) = (vec![], vec![]);
    let diverged = py.detach(|| {
        for k in 0..steps {
            let sol = mpc.control(&x);
            let u = sol.w.get(..nu).map(<[f64]>::to_vec).unwrap_or_default();
            x = plant.step(&x, &u, &pr.params, dt);
            us.push(u);
            xs.push(x.clone());
            costs.push(sol.cost);
            iters.push(sol.iterations);
            statuses.push(status_name(sol.status));
            modes.push(
                spec.modes
                    .get(mpc.mode())
                    .map_or(String::new(), |m| m.name.clone()),
            );
            if x.iter().any(|v| !v.is_finite()) {
                return Some(k);
            }
        }
        None
    });
    if let Some(k) = diverged {
        return Err(PyRuntimeError::new_err(format!(
            "the plant's state is not finite after {:.6} s (the spec's ODE diverged)",
            (k + 1) as f64 * dt
        )));
    }
    let t: Vec<f64> = (0..=steps).map(|k| k as f64 * dt).collect();
    let d = PyDict::new(py);
    d.set_item("t", array1(py, &t)?)?;
    d.set_item("x", array2(py, &xs, nx)?)?;
    d.set_item("u", array2(py, &us, nu)?)?;
    d.set_item("cost", array1(py, &costs)?)?;
    d.set_item("iterations", array_int(py, &iters)?)?;
    d.set_item("status", statuses)?;
    d.set_item("mode", modes)?;
    d.set_item("state_names", names!(spec.states))?;
    d.set_item("input_names", names!(spec.inputs))?;
    Ok(d)
}
