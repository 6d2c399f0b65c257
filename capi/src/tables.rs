//! The vocabulary every generated C API shares: the status codes, the solve statuses and the
//! settings fields. One table each, rendered into both `tsov.h` and every Rust layer, so the
//! two sides cannot disagree on a number or a name.

/// One `tsov_status` code.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StatusCode {
    /// The C name without the `TSOV_` prefix (`OK`, `ERR_NULL_POINTER`, ...).
    pub name: &'static str,
    /// Its value (0 for success, positive for errors).
    pub value: i32,
    /// What it means, one sentence (the text of `tsov_status_message`).
    pub message: &'static str,
}

/// Every `tsov_status` code, in value order. Values are part of the ABI: new codes are added
/// at the end, existing ones never change.
pub const STATUS_CODES: &[StatusCode] = &[
    StatusCode {
        name: "OK",
        value: 0,
        message: "success",
    },
    StatusCode {
        name: "ERR_NULL_POINTER",
        value: 1,
        message: "a required pointer is NULL",
    },
    StatusCode {
        name: "ERR_MISALIGNED",
        value: 2,
        message: "a pointer is not aligned for its type (the controller memory needs the \
                  alignment of _align(), double arrays 8 bytes)",
    },
    StatusCode {
        name: "ERR_BUFFER_TOO_SMALL",
        value: 3,
        message: "a buffer is shorter than the data it must hold",
    },
    StatusCode {
        name: "ERR_LENGTH",
        value: 4,
        message: "wrong number of values",
    },
    StatusCode {
        name: "ERR_OVERLAP",
        value: 5,
        message: "an output buffer overlaps the controller's memory",
    },
    StatusCode {
        name: "ERR_NOT_INITIALIZED",
        value: 6,
        message: "the handle is not an initialised controller of this model",
    },
    StatusCode {
        name: "ERR_NON_FINITE_STATE",
        value: 7,
        message: "the measured state contains NaN or an infinity; nothing was changed",
    },
    StatusCode {
        name: "ERR_NON_FINITE_VALUE",
        value: 8,
        message: "a parameter, target, input or measurement value is NaN or an infinity",
    },
    StatusCode {
        name: "ERR_UNKNOWN_PARAM",
        value: 9,
        message: "no parameter with this index",
    },
    StatusCode {
        name: "ERR_UNKNOWN_MODE",
        value: 10,
        message: "no mode with this index",
    },
    StatusCode {
        name: "ERR_UNKNOWN_CONTROLLER",
        value: 11,
        message: "no controller with this index",
    },
    StatusCode {
        name: "ERR_NO_TARGET",
        value: 12,
        message: "the spec declares no target parameters",
    },
    StatusCode {
        name: "ERR_SETTING_ITERATION_LIMIT",
        value: 13,
        message: "an iteration limit is zero",
    },
    StatusCode {
        name: "ERR_SETTING_TOLERANCE",
        value: 14,
        message: "a tolerance is not a finite positive number (or out of its interval)",
    },
    StatusCode {
        name: "ERR_SETTING_LINE_SEARCH",
        value: 15,
        message: "a line-search setting is outside its open interval",
    },
    StatusCode {
        name: "ERR_SETTING_REGULARISATION",
        value: 16,
        message: "the regularisation bounds are not 0 < reg_min <= reg_max < inf",
    },
    StatusCode {
        name: "ERR_SETTING_TIME_BUDGET",
        value: 17,
        message: "max_time is NaN or not positive (INFINITY: no budget)",
    },
    StatusCode {
        name: "ERR_SETTING_NO_CLOCK",
        value: 18,
        message: "a finite max_time needs a clock (_set_clock)",
    },
    StatusCode {
        name: "ERR_SETTING_FLAG",
        value: 19,
        message: "a bool setting holds a value other than 0 or 1",
    },
    StatusCode {
        name: "ERR_ABI_MISMATCH",
        value: 20,
        message: "the header and the linked library were generated from different specs or \
                  ABI versions",
    },
    StatusCode {
        name: "ERR_MEASUREMENT_REJECTED",
        value: 21,
        message: "the estimator's chi-square gate rejected the measurement as an outlier; the \
                  estimate is unchanged",
    },
    StatusCode {
        name: "ERR_ESTIMATOR_SINGULAR",
        value: 22,
        message: "the estimator's innovation covariance is not positive definite; the estimate \
                  is unchanged",
    },
    StatusCode {
        name: "ERR_ESTIMATOR_DIVERGED",
        value: 23,
        message: "the estimator's prediction or update left the finite numbers; the estimate \
                  is unchanged",
    },
    StatusCode {
        name: "ERR_ESTIMATOR_SETTING",
        value: 24,
        message: "an estimator noise level or gate is negative or not finite",
    },
];

/// The value of the status called `name` (a generator bug if it does not exist).
pub fn status(name: &str) -> i32 {
    STATUS_CODES
        .iter()
        .find(|s| s.name == name)
        .map_or(-1, |s| s.value)
}

/// One `tsov_solve_status` value: a runtime `SqpStatus` variant.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SolveStatus {
    /// The C name without the `TSOV_SOLVE_` prefix.
    pub name: &'static str,
    /// The runtime's `SqpStatus` variant.
    pub variant: &'static str,
    /// Its value.
    pub value: i32,
    /// What it means.
    pub message: &'static str,
}

/// Every `tsov_solve_status`, in value order (the runtime's `SqpStatus`, which the layer
/// matches exhaustively: a new runtime status fails the layer's build until it is added here).
pub const SOLVE_STATUSES: &[SolveStatus] = &[
    SolveStatus {
        name: "UNSOLVED",
        variant: "Unsolved",
        value: 0,
        message: "no solve has run yet",
    },
    SolveStatus {
        name: "SOLVED",
        variant: "Solved",
        value: 1,
        message: "converged: step and constraint-violation tolerances met",
    },
    SolveStatus {
        name: "MAX_ITERATIONS",
        variant: "MaxIterations",
        value: 2,
        message: "max_iter SQP iterations without convergence; the iterate decreased the merit",
    },
    SolveStatus {
        name: "MIN_STEP",
        variant: "MinStep",
        value: 3,
        message: "the line search found no acceptable step above tol_min_step",
    },
    SolveStatus {
        name: "QP_FAILURE",
        variant: "QpFailure",
        value: 4,
        message: "the QP subproblem failed (infeasible hard constraints or no convergence)",
    },
    SolveStatus {
        name: "TIME_BUDGET",
        variant: "TimeBudget",
        value: 5,
        message: "the time budget max_time ran out",
    },
    SolveStatus {
        name: "NON_FINITE_INPUT",
        variant: "NonFiniteInput",
        value: 6,
        message: "the state, parameters or weights given to the solve are not finite",
    },
    SolveStatus {
        name: "CLOCK_FAULT",
        variant: "ClockFault",
        value: 7,
        message: "the clock of a finite time budget failed (non-finite or backwards): budget spent",
    },
    SolveStatus {
        name: "MODEL_NON_FINITE",
        variant: "ModelNonFinite",
        value: 8,
        message: "finite inputs, but the model produced a non-finite value",
    },
    SolveStatus {
        name: "SADDLE",
        variant: "Saddle",
        value: 9,
        message: "a KKT point with negative curvature that the escape could not leave: a saddle",
    },
    SolveStatus {
        name: "FIRST_ORDER_ONLY",
        variant: "FirstOrderOnly",
        value: 10,
        message: "a KKT point whose second-order test is undecided: no certified minimum",
    },
];

/// The C and Rust type of one settings field.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FieldKind {
    /// An iteration limit: `uint32_t` in C, `usize` in the runtime.
    Limit,
    /// A real number: `double`.
    Real,
    /// A switch: `bool` in C, read as a byte and checked to be 0 or 1.
    Flag,
}

/// One field of `tsov_settings`, named as in the runtime's `Settings`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SettingsField {
    /// The field name (the same in C and in `tsov_runtime::Settings`).
    pub name: &'static str,
    /// Its type.
    pub kind: FieldKind,
    /// One line for the header.
    pub doc: &'static str,
}

const fn field(name: &'static str, kind: FieldKind, doc: &'static str) -> SettingsField {
    SettingsField { name, kind, doc }
}

/// The fields of `tsov_settings`: every field of the runtime's `Settings` except `clock`
/// (set with `_set_clock`). The order is the C struct's: doubles, then limits, then flags,
/// so that the struct has no padding between fields on any ABI.
pub const SETTINGS_FIELDS: &[SettingsField] = &[
    field(
        "tol_step",
        FieldKind::Real,
        "converged when the QP step has |dw|inf <= tol_step",
    ),
    field(
        "tol_stat",
        FieldKind::Real,
        "also converged when |grad L|inf <= tol_stat",
    ),
    field(
        "tol_floor_step",
        FieldKind::Real,
        "also converged at the merit's rounding floor with a step <= tol_floor_step",
    ),
    field(
        "tol_ineq",
        FieldKind::Real,
        "largest hard-constraint violation accepted",
    ),
    field(
        "tol_qp",
        FieldKind::Real,
        "QP feasibility tolerance (relative to 1 + |bound|)",
    ),
    field(
        "ls_armijo",
        FieldKind::Real,
        "Armijo fraction of the predicted decrease, in (0, 0.5)",
    ),
    field(
        "ls_backtrack",
        FieldKind::Real,
        "line-search backtracking factor, in (0, 1)",
    ),
    field(
        "tol_min_step",
        FieldKind::Real,
        "smallest line-search step before MIN_STEP",
    ),
    field(
        "reg_min",
        FieldKind::Real,
        "initial and smallest Levenberg regularisation",
    ),
    field(
        "reg_max",
        FieldKind::Real,
        "largest Levenberg regularisation",
    ),
    field(
        "tol_newton_local",
        FieldKind::Real,
        "a Gauss-Newton step below this switches to Newton at once (0: never)",
    ),
    field(
        "tol_newton_switch",
        FieldKind::Real,
        "step norm below which the Newton phase may engage",
    ),
    field(
        "newton_reuse_ratio",
        FieldKind::Real,
        "largest contraction accepted from a reused Newton correction, in (0, 1)",
    ),
    field(
        "tol_newton_reuse",
        FieldKind::Real,
        "a Newton correction is reused only after a step <= this",
    ),
    field(
        "max_time",
        FieldKind::Real,
        "wall-clock budget per solve in seconds (INFINITY: none; finite needs _set_clock)",
    ),
    field(
        "max_iter",
        FieldKind::Limit,
        "SQP iterations per solve (>= 1)",
    ),
    field(
        "max_iter_qp",
        FieldKind::Limit,
        "active-set changes per QP (>= 1)",
    ),
    field(
        "max_iter_ls",
        FieldKind::Limit,
        "backtracking steps per line search (>= 1)",
    ),
    field(
        "newton_enable",
        FieldKind::Flag,
        "switch to a Newton phase where Gauss-Newton stops contracting",
    ),
    field(
        "newton_exact",
        FieldKind::Flag,
        "the Newton phase uses the exact Lagrangian Hessian",
    ),
    field(
        "newton_warm_start",
        FieldKind::Flag,
        "warm-started solves start in the Newton phase",
    ),
    field(
        "newton_warm_reuse",
        FieldKind::Flag,
        "with newton_warm_start, reuse the stored correction",
    ),
    field(
        "newton_reuse",
        FieldKind::Flag,
        "reuse the Newton second-order correction",
    ),
    field(
        "warm_start",
        FieldKind::Flag,
        "start from the previous solution shifted by one move",
    ),
    field(
        "rti",
        FieldKind::Flag,
        "real-time iteration: one SQP iteration per step",
    ),
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn status_values_are_dense_and_unique() {
        for (i, s) in STATUS_CODES.iter().enumerate() {
            assert_eq!(s.value, i as i32, "{}", s.name);
        }
        for (i, s) in SOLVE_STATUSES.iter().enumerate() {
            assert_eq!(s.value, i as i32, "{}", s.name);
        }
        assert_eq!(status("OK"), 0);
        assert_eq!(status("no such status"), -1);
    }

    #[test]
    fn settings_fields_are_grouped_by_type() {
        let kinds: Vec<FieldKind> = SETTINGS_FIELDS.iter().map(|f| f.kind).collect();
        let mut sorted = kinds.clone();
        sorted.sort_by_key(|k| match k {
            FieldKind::Real => 0,
            FieldKind::Limit => 1,
            FieldKind::Flag => 2,
        });
        assert_eq!(kinds, sorted);
    }
}
