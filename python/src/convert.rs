//! Rust values to Python ones: numpy arrays of float64, and the package's exceptions.

use pyo3::exceptions::{PyFileNotFoundError, PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyList;

/// A 1-D float64 numpy array holding `v`.
pub fn array1<'py>(py: Python<'py>, v: &[f64]) -> PyResult<Bound<'py, PyAny>> {
    let list = PyList::new(py, v)?;
    py.import("numpy")?.call_method1("array", (list, "float64"))
}

/// A 2-D float64 numpy array of `rows` rows of `cols` numbers (`cols` fixes the shape of an
/// empty array).
pub fn array2<'py>(py: Python<'py>, rows: &[Vec<f64>], cols: usize) -> PyResult<Bound<'py, PyAny>> {
    let np = py.import("numpy")?;
    if rows.is_empty() {
        return np.call_method1("zeros", ((0usize, cols), "float64"));
    }
    let list = PyList::new(
        py,
        rows.iter()
            .map(|r| PyList::new(py, r))
            .collect::<PyResult<Vec<_>>>()?,
    )?;
    np.call_method1("array", (list, "float64"))
}

/// A 1-D integer numpy array holding `v`.
pub fn array_int<'py>(py: Python<'py>, v: &[usize]) -> PyResult<Bound<'py, PyAny>> {
    let list = PyList::new(py, v)?;
    py.import("numpy")?.call_method1("array", (list, "int64"))
}

/// `tsov.SpecError(message, file, line, column)` for a spec that does not parse or validate.
pub fn spec_error(py: Python<'_>, e: &tsov_model_spec::SpecError) -> PyErr {
    let raised = py
        .import("tsov")
        .and_then(|m| m.getattr("SpecError"))
        .and_then(|cls| {
            cls.call1((
                e.message.as_str(),
                e.file.as_str(),
                e.line,
                e.column,
                e.to_string(),
            ))
        });
    match raised {
        Ok(err) => PyErr::from_value(err),
        Err(other) => other,
    }
}

/// An OS error reading `path`, as the matching Python exception.
pub fn read_error(path: &std::path::Path, e: &std::io::Error) -> PyErr {
    let message = format!("{}: {e}", path.display());
    if e.kind() == std::io::ErrorKind::NotFound {
        PyFileNotFoundError::new_err(message)
    } else {
        PyOSError::new_err(message)
    }
}

/// `ValueError(message)`.
pub fn value_error(message: impl Into<String>) -> PyErr {
    PyValueError::new_err(message.into())
}

/// Checks that `v` has `n` finite numbers; `what` names it in the message.
pub fn finite_vector(v: &[f64], n: usize, what: &str) -> PyResult<()> {
    if v.len() != n {
        return Err(value_error(format!(
            "{what}: expected {n} numbers, got {}",
            v.len()
        )));
    }
    if let Some(i) = v.iter().position(|x| !x.is_finite()) {
        return Err(value_error(format!(
            "{what}: item {i} is {} (must be finite)",
            v[i]
        )));
    }
    Ok(())
}
