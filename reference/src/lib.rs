//! The reference solver: plain, slow, dynamic-dimension, obviously right, and the oracle
//! pieces around it.
//!
//! It solves the condensed, move-blocked optimal control problem below for any model behind
//! the small [`ReferenceOcp`] trait (slices in, `Vec`/`DMatrix` out). It knows no spec and
//! shares no code with the generated solver: its own RK4 with forward sensitivities by the
//! chain rule on the supplied Jacobians, its own condensing, an SQP whose QP subproblems (with
//! explicit slacks for the soft constraints) are solved by `clarabel` and polished on their
//! active set, and a backtracking line search on the exact cost. The QP Hessian is
//! Gauss–Newton first and then the exact Lagrangian Hessian (central differences of the exact
//! condensed gradient, safeguarded to be positive definite), because Gauss–Newton alone
//! converges too slowly on the fish to serve as an oracle (see
//! [`ReferenceSettings::tol_newton_switch`]).
//!
//! The oracle around the solver:
//! - [`spec_ocp`]: any spec as a [`ReferenceOcp`], through the interpreter;
//! - [`dual`]: the forward-mode dual numbers that differentiate the interpreter;
//! - [`fd`]: finite differences, the derivative check with a step;
//! - [`kkt`]: a first-order KKT checker that uses neither solver;
//! - [`differential`]: the comparison of a generated solver with this one at seeded states,
//!   the harness of every differential test.
//!
//! # Tolerances
//! - stop when `‖Δw‖∞ ≤ 1e-10` ([`ReferenceSettings::tol_step`]); with the quadratic (Newton)
//!   final phase the distance to the optimum is then of the same order;
//! - QP: clarabel gap/feasibility `1e-12`, then active-set polishing (exact up to rounding);
//! - line search: Armijo `1e-4` with a 10-ulp rounding allowance on the merit.
//!
//! # The problem
//!
//! Decision variables `w = [u_0, …, u_{Tc−1}]` (`nu · Tc` numbers); the input applied on
//! interval `k` is `u_k = w[min(k, Tc−1)]`. From the fixed `x_0`, `x_{k+1}` is `substeps`
//! classical RK4 steps of length `dt / substeps` with `u_k` held. The cost is
//!
//! ```text
//! J(w) = Σ_{k=1..N} [ Σ_i q_i y_i(x_k)² + Σ_c (l1_c s_{k,c} + l2_c s_{k,c}²) ]
//!      + Σ_{k=0..N−1} Σ_j r_j u_{k,j}²  +  Σ_i qT_i y_i(x_N)²
//! ```
//!
//! with `s_{k,c} = max(0, lo_c − h_c(x_k), h_c(x_k) − hi_c)` for each soft constraint (no ½,
//! `x_0` not costed). Hard constraints `lo_c ≤ h_c(x_k) ≤ hi_c` (k = 1..N) are constraints of
//! the problem; the input bounds are a box on `w`, and the hard linear input constraints
//! `lo ≤ a · u_m ≤ hi` ([`ReferenceOcp::input_constraints`]) hold on every free move `u_m` (a
//! `w_init` that violates them is made feasible by the first full step).
// The reference solver is std-only test tooling, not the hot path: the crate-level no-panic
// lints (meant for the allocation-free runtime) do not apply, and indexing is the plain way to
// write dense linear algebra. Misuse is still reported as a status, not a panic, by `solve`.
#![allow(
    clippy::indexing_slicing,
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic
)]

mod condense;
pub mod differential;
pub mod dual;
pub mod ekf;
pub mod fd;
pub mod kkt;
mod qp;
mod second_order;
mod solver;
pub mod spec_ocp;
pub mod spec_ocp_loop;
#[cfg(test)]
mod tests;

/// The matrix and vector types of the trait, re-exported so implementers need no nalgebra
/// dependency of their own.
pub use nalgebra::{DMatrix, DVector};

pub use condense::evaluate;
pub use solver::solve;

/// Prediction horizon and integrator of a [`ReferenceOcp`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Horizon {
    /// Number of prediction intervals `N` (≥ 1).
    pub n: usize,
    /// Number of free control moves `Tc` (`1 ≤ Tc ≤ N`).
    pub tc: usize,
    /// Interval length (s).
    pub dt: f64,
    /// RK4 substeps per interval (≥ 1).
    pub substeps: usize,
}

/// Bounds of one path constraint `lo ≤ h(x) ≤ hi`, evaluated at `x_1..x_N`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConstraintBound {
    /// Lower bound (`f64::NEG_INFINITY` when absent).
    pub lo: f64,
    /// Upper bound (`f64::INFINITY` when absent).
    pub hi: f64,
    /// `Some((l1, l2))`: soft, penalty `l1 s + l2 s²` on the violation `s`; `None`: hard.
    pub soft: Option<(f64, f64)>,
}

/// A hard linear input constraint `lo ≤ Σ_j coeffs[j] u_j ≤ hi`, imposed on every free move.
#[derive(Clone, Debug, PartialEq)]
pub struct InputConstraintRow {
    /// One coefficient per input.
    pub coeffs: Vec<f64>,
    /// Lower bound (`f64::NEG_INFINITY` when absent).
    pub lo: f64,
    /// Upper bound (`f64::INFINITY` when absent).
    pub hi: f64,
}

/// Cost weights of one mode (all must be ≥ 0).
#[derive(Clone, Debug, PartialEq)]
pub struct Weights {
    /// Stage weights on the outputs, `ny` numbers, applied at `k = 1..N`.
    pub q: Vec<f64>,
    /// Weights on the inputs, `nu` numbers, applied at `k = 0..N−1`.
    pub r: Vec<f64>,
    /// Terminal weights on the outputs, `ny` numbers, added at `k = N`.
    pub q_terminal: Vec<f64>,
}

/// A model and its optimal control problem, seen by the reference solver.
///
/// Every method takes slices (`x`: `nx`, `u`: `nu`, `p`: the runtime parameters) and returns
/// owned values. Jacobians are `rows × columns` with `J[(i, j)] = ∂f_i/∂x_j`.
pub trait ReferenceOcp {
    /// Number of states.
    fn nx(&self) -> usize;
    /// Number of inputs.
    fn nu(&self) -> usize;
    /// Number of outputs (the least-squares residuals the weights `q` apply to).
    fn ny(&self) -> usize;
    /// Number of path constraints.
    fn nh(&self) -> usize;
    /// Horizon and integrator.
    fn horizon(&self) -> Horizon;
    /// Input bounds `(lo, hi)`, `nu` numbers each (infinite allowed).
    fn u_bounds(&self) -> (Vec<f64>, Vec<f64>);
    /// Bounds and softness of each path constraint, `nh` entries.
    fn constraint_bounds(&self) -> Vec<ConstraintBound>;
    /// Hard linear input constraints, each imposed on every free move (`nu` coefficients
    /// each). Default: none.
    fn input_constraints(&self) -> Vec<InputConstraintRow> {
        Vec::new()
    }
    /// The ODE right-hand side `f(x, u, p)`, `nx` numbers.
    fn dynamics(&self, x: &[f64], u: &[f64], p: &[f64]) -> Vec<f64>;
    /// `(∂f/∂x, ∂f/∂u)`: `nx × nx` and `nx × nu`.
    fn dynamics_jacobians(&self, x: &[f64], u: &[f64], p: &[f64]) -> (DMatrix<f64>, DMatrix<f64>);
    /// The outputs `y(x, p)`, `ny` numbers.
    fn outputs(&self, x: &[f64], p: &[f64]) -> Vec<f64>;
    /// `∂y/∂x`: `ny × nx`.
    fn outputs_jacobian(&self, x: &[f64], p: &[f64]) -> DMatrix<f64>;
    /// The path constraint functions `h(x, p)`, `nh` numbers.
    fn constraints(&self, x: &[f64], p: &[f64]) -> Vec<f64>;
    /// `∂h/∂x`: `nh × nx`.
    fn constraints_jacobian(&self, x: &[f64], p: &[f64]) -> DMatrix<f64>;
    /// The cost weights of `mode` (may depend on the parameters).
    fn weights(&self, mode: usize, p: &[f64]) -> Weights;
}

/// Settings of [`solve`], named as the runtime's `Settings` (`max_*` limits, `tol_*`
/// tolerances, `ls_*` line search, `reg_*` regularisation). The defaults are tight: the
/// reference is an oracle, not a controller.
#[derive(Clone, Debug, PartialEq)]
pub struct ReferenceSettings {
    /// SQP iteration limit. Default 200 (converged fish solves take ≤ 25; a solve that has
    /// not converged by then sits at a non-smooth point of the cost, see the crate note).
    pub max_iter: usize,
    /// Converged when a step has `‖Δw‖∞ ≤ tol_step`, or `‖Δw‖∞ ≤ 1e4 · tol_step` with a
    /// predicted decrease below 10 ulp of the cost (the rounding floor of an ill-conditioned
    /// problem). Default `1e-10`: the differential tests compare controls to `1e-5`; in the
    /// final Newton phase the last step bounds the distance to the optimum (in the linear
    /// Gauss–Newton phase only up to a factor `1/(1 − rate)`, which is why it is not the end).
    pub tol_step: f64,
    /// Switch from Gauss–Newton to the (safeguarded) exact Lagrangian Hessian once an accepted
    /// step has `‖Δw‖∞ ≤ tol_newton_switch`, or after `max_iter_gauss_newton` iterations, and
    /// stay there (Gauss–Newton remains the per-iteration fallback if the exact QP fails).
    /// Default `1e-3`. Gauss–Newton alone converges only linearly, and on the fish (stage 2,
    /// heading straight at the target) its rate is about 0.99; near the solution the exact
    /// Hessian makes the convergence quadratic up to the `~1e-6` relative error of its
    /// finite-difference approximation.
    pub tol_newton_switch: f64,
    /// See `tol_newton_switch`; default 10 (`usize::MAX` with a negative `tol_newton_switch`:
    /// pure Gauss–Newton).
    pub max_iter_gauss_newton: usize,
    /// Central-difference step on `w` for the exact Hessian (differences of the exact,
    /// sensitivity-based gradient). Default `1e-6`: rounding `~1e-13 / 1e-6` and truncation
    /// `~h²` both stay below `1e-6` relative.
    pub hessian_fd_step: f64,
    /// Initial Levenberg term `μ I` added to the Gauss–Newton Hessian of the QP (does not move
    /// the fixed point: at `Δw = 0` it vanishes). Multiplied by 100 on a QP failure, up to 3
    /// times.
    pub reg_min: f64,
    /// Armijo constant of the backtracking line search.
    pub ls_armijo: f64,
    /// Backtracking factor of the line search.
    pub ls_backtrack: f64,
    /// Smallest step length tried before the line search gives up.
    pub tol_min_step: f64,
    /// Clarabel's gap and feasibility tolerances for the QP subproblems.
    pub tol_qp: f64,
    /// Clarabel's iteration limit.
    pub max_iter_qp: u32,
    /// Second-order termination: `Solved` only where the Lagrangian Hessian is positive
    /// definite on the free coordinates, with the negative-curvature escape of the generated
    /// solver otherwise (see `Settings::second_order` of the runtime). Default on.
    pub second_order: bool,
    /// Curvature tolerance, relative to `max(1, max |∇²L_F|)`. Default `1e-8`.
    pub tol_curvature: f64,
    /// Escapes per solve. Default 4.
    pub max_escapes: usize,
    /// First escape length as a fraction of the widest finite input range. Default `0.25`.
    pub escape_radius: f64,
}

impl Default for ReferenceSettings {
    fn default() -> Self {
        Self {
            max_iter: 200,
            tol_step: 1e-10,
            tol_newton_switch: 1e-3,
            max_iter_gauss_newton: 10,
            hessian_fd_step: 1e-6,
            reg_min: 1e-12,
            ls_armijo: 1e-4,
            ls_backtrack: 0.5,
            tol_min_step: 1e-12,
            tol_qp: 1e-12,
            max_iter_qp: 400,
            second_order: true,
            tol_curvature: 1e-8,
            max_escapes: 4,
            escape_radius: 0.25,
        }
    }
}

/// How [`solve`] ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ReferenceStatus {
    /// The step met the convergence test of [`ReferenceSettings::tol_step`] and (with
    /// [`ReferenceSettings::second_order`]) the reduced Hessian is positive definite.
    Solved,
    /// A KKT point with negative curvature on the free coordinates, no active rows, and no
    /// descent along it (or the escapes spent).
    Saddle,
    /// A KKT point whose second-order status is undecided (singular reduced Hessian, or
    /// negative curvature under active rows without descent).
    FirstOrderOnly,
    /// [`ReferenceSettings::max_iter`] reached.
    MaxIterations,
    /// Clarabel failed on a QP subproblem even after raising the Levenberg term.
    QpFailure,
    /// The line search found no acceptable step down to [`ReferenceSettings::tol_min_step`].
    LineSearchFailure,
    /// The model returned a non-finite value at an iterate.
    NonFinite,
    /// Dimensions, non-finite inputs or negative weights.
    InvalidInput,
}

/// The cost split by term (each entry summed over the horizon); their sum is the cost.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CostParts {
    /// `Σ_{k=1..N} q_i y_i(x_k)²` per output `i`.
    pub outputs: Vec<f64>,
    /// `Σ_{k=0..N−1} r_j u_{k,j}²` per input `j`.
    pub inputs: Vec<f64>,
    /// `qT_i y_i(x_N)²` per output `i`.
    pub terminal: Vec<f64>,
    /// `Σ_{k=1..N} (l1 s_k + l2 s_k²)` per constraint (0 for hard ones).
    pub soft: Vec<f64>,
}

impl CostParts {
    /// The total cost: the sum of every part.
    pub fn total(&self) -> f64 {
        self.outputs.iter().sum::<f64>()
            + self.inputs.iter().sum::<f64>()
            + self.terminal.iter().sum::<f64>()
            + self.soft.iter().sum::<f64>()
    }
}

/// The value of one control sequence (see [`evaluate`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Evaluation {
    /// The cost `J(w)`.
    pub cost: f64,
    /// The cost by term.
    pub parts: CostParts,
    /// `x_0..x_N` (`N + 1` states).
    pub trajectory: Vec<Vec<f64>>,
    /// `y(x_0)..y(x_N)` (`N + 1` output vectors; `y(x_0)` is reported, not costed).
    pub outputs: Vec<Vec<f64>>,
    /// `h(x_1)..h(x_N)` (`N` vectors).
    pub constraints: Vec<Vec<f64>>,
    /// Violation `max(0, lo − h, h − hi)` of every constraint at `x_1..x_N` (`N` vectors).
    pub violations: Vec<Vec<f64>>,
    /// Largest violation of a hard constraint (0 when there is none).
    pub hard_violation: f64,
}

/// The result of [`solve`].
#[derive(Clone, Debug, PartialEq)]
pub struct ReferenceSolution {
    /// The free moves `[u_0, …, u_{Tc−1}]`, flattened (`nu · Tc` numbers), within the bounds.
    pub w: Vec<f64>,
    /// `J(w)`.
    pub cost: f64,
    /// The cost by term.
    pub cost_parts: CostParts,
    /// How the solve ended.
    pub status: ReferenceStatus,
    /// SQP iterations (QP subproblems solved).
    pub iterations: usize,
    /// Clarabel iterations, summed.
    pub qp_iterations: usize,
    /// Of `iterations`, how many used the exact Hessian (the rest: Gauss–Newton).
    pub newton_iterations: usize,
    /// `‖Δw‖∞` of the last step computed.
    pub last_step: f64,
    /// `x_0..x_N`.
    pub trajectory: Vec<Vec<f64>>,
    /// `y(x_0)..y(x_N)`.
    pub outputs: Vec<Vec<f64>>,
}
