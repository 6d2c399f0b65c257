//! `tsov._native`, the extension module of the Python package `tsov` (built by maturin; the
//! package's `__init__.py` re-exports it and defines `tsov.SpecError`):
//!
//! - `tsov.Controller(name)`: the generated controllers compiled into the package
//!   (`tsov.models()`), with `step(state) -> (u, info)`, `set_target`, `set_param`,
//!   `set_mode`, `reset`, `settings` / `set_settings`, the prediction and the dynamics;
//! - `tsov.Estimator(name)`: the generated extended Kalman filters compiled into the package
//!   (`tsov.estimators()`), with `predict(u)`, `update(z)`, `state` and `covariance`;
//! - `tsov.check(path)`, `tsov.solve(path, state, ...)` and `tsov.simulate(path, ...)`: any
//!   spec through the interpreter and the reference solver.
//!
//! Arrays come back as float64 numpy arrays, results as plain dicts. Bad arguments raise
//! `ValueError` (`KeyError` for an unknown name, `TypeError` for a value of the wrong type),
//! a bad spec `tsov.SpecError`; nothing panics.

mod controller;
mod convert;
mod estimator;
mod interp;
mod settings;

use pyo3::prelude::*;

/// The generated controllers compiled into this package, by model name.
#[pyfunction]
fn models() -> Vec<&'static str> {
    controller::MODELS.to_vec()
}

/// The generated estimators compiled into this package, by model name.
#[pyfunction]
fn estimators() -> Vec<&'static str> {
    estimator::ESTIMATORS.to_vec()
}

/// The names of the solver settings (`Controller.settings` keys).
#[pyfunction]
fn setting_names() -> Vec<&'static str> {
    settings::names()
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<controller::Controller>()?;
    m.add_class::<estimator::Estimator>()?;
    m.add_function(wrap_pyfunction!(models, m)?)?;
    m.add_function(wrap_pyfunction!(estimators, m)?)?;
    m.add_function(wrap_pyfunction!(setting_names, m)?)?;
    m.add_function(wrap_pyfunction!(interp::check, m)?)?;
    m.add_function(wrap_pyfunction!(interp::solve, m)?)?;
    m.add_function(wrap_pyfunction!(interp::simulate, m)?)?;
    Ok(())
}
