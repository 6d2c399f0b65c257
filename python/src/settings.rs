//! The runtime's `Settings` as a Python dict: one entry per field (without `clock`, which
//! the package sets: the runtime's wall clock).

use pyo3::exceptions::{PyKeyError, PyTypeError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use tsov_runtime::Settings;

/// Every field, by type: `(limits, reals, flags)`. The same fields, in the same groups, as
/// the C API's `tsov_settings`.
macro_rules! fields {
    ($apply:ident) => {
        $apply!(
            [max_iter, max_iter_qp, max_iter_ls],
            [
                tol_step,
                tol_stat,
                tol_floor_step,
                tol_ineq,
                tol_qp,
                ls_armijo,
                ls_backtrack,
                tol_min_step,
                reg_min,
                reg_max,
                tol_newton_local,
                tol_newton_switch,
                newton_reuse_ratio,
                tol_newton_reuse,
                max_time
            ],
            [
                newton_enable,
                newton_exact,
                newton_warm_start,
                newton_warm_reuse,
                newton_reuse,
                warm_start,
                rti
            ]
        )
    };
}

/// The settings' field names, in the dict's order.
pub fn names() -> Vec<&'static str> {
    macro_rules! list {
        ([$($l:ident),*], [$($r:ident),*], [$($f:ident),*]) => {
            vec![$(stringify!($l),)* $(stringify!($r),)* $(stringify!($f),)*]
        };
    }
    fields!(list)
}

/// `s` as a dict.
pub fn to_dict<'py>(py: Python<'py>, s: &Settings) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    macro_rules! put {
        ([$($l:ident),*], [$($r:ident),*], [$($f:ident),*]) => {
            $(d.set_item(stringify!($l), s.$l)?;)*
            $(d.set_item(stringify!($r), s.$r)?;)*
            $(d.set_item(stringify!($f), s.$f)?;)*
        };
    }
    fields!(put);
    Ok(d)
}

/// `base` with the fields of `d` replaced; an unknown field is a KeyError, a value of the
/// wrong type a TypeError (validation is the runtime's, at `set_settings`).
pub fn from_dict(d: &Bound<'_, PyDict>, base: Settings) -> PyResult<Settings> {
    let mut s = base;
    for (key, value) in d.iter() {
        let key: String = key.extract()?;
        let wrong = |what: &str| PyTypeError::new_err(format!("setting `{key}` must be {what}"));
        macro_rules! set {
            ([$($l:ident),*], [$($r:ident),*], [$($f:ident),*]) => {
                match key.as_str() {
                    $(stringify!($l) => s.$l = value.extract::<usize>().map_err(|_| wrong("a non-negative integer"))?,)*
                    $(stringify!($r) => s.$r = value.extract::<f64>().map_err(|_| wrong("a number"))?,)*
                    $(stringify!($f) => s.$f = value.extract::<bool>().map_err(|_| wrong("a bool"))?,)*
                    _ => {
                        return Err(PyKeyError::new_err(format!(
                            "no setting `{key}` (settings: {})",
                            names().join(", ")
                        )))
                    }
                }
            };
        }
        fields!(set);
    }
    Ok(s)
}
