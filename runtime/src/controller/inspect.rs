//! The analysis and test surface of a [`Controller`], apart from what an embedder calls:
//! the stored prediction, the controls, the last QP, one OCP solve without the supervisor,
//! and cost and derivative evaluations at given controls (the oracles the differential tests,
//! the benches and the peer solvers use).
//!
//! [`Controller::inspect`] gives the read-only [`Inspect`], [`Controller::inspect_mut`] the
//! [`InspectMut`] whose calls change the controller's stored prediction or controls.
// Every index is a loop counter over a const-length array.
#![allow(clippy::indexing_slicing)]
#![allow(clippy::needless_range_loop)]

use super::Controller;
use super::feasible::clamp_moves;
use crate::model::Model;
use crate::qp::DenseQp;
use crate::settings::{CostParts, SolveInfo};

/// Read-only view of a controller for analysis and tests (from [`Controller::inspect`]).
#[derive(Debug)]
pub struct Inspect<'a, C> {
    ctl: &'a C,
}

impl<C> Clone for Inspect<'_, C> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<C> Copy for Inspect<'_, C> {}

/// View of a controller for analysis and tests whose calls change its stored prediction or
/// controls (from [`Controller::inspect_mut`]); [`InspectMut::view`] gives the read-only
/// calls.
#[derive(Debug)]
pub struct InspectMut<'a, C> {
    ctl: &'a mut C,
}

impl<'a, C> Inspect<'a, C> {
    /// The view of `ctl`.
    pub(super) fn new(ctl: &'a C) -> Self {
        Self { ctl }
    }
}

impl<'a, C> InspectMut<'a, C> {
    /// The view of `ctl`.
    pub(super) fn new(ctl: &'a mut C) -> Self {
        Self { ctl }
    }

    /// The read-only calls.
    pub fn view(&self) -> Inspect<'_, C> {
        Inspect::new(self.ctl)
    }
}

impl<
    'a,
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
> Inspect<'a, Controller<M, NX, NU, NP, NY, NH, N, TC, NW, NZ, NG, NR>>
where
    M: Model<NX, NU, NP, NY, NH>,
{
    /// The current solution (or warm start): moves `[u_0, …, u_{TC−1}]`, `NU` entries each.
    pub fn controls(&self) -> &'a [f64; NW] {
        &self.ctl.w
    }

    /// Initial state `x_0` of the stored prediction.
    pub fn initial_state(&self) -> &'a [f64; NX] {
        &self.ctl.x0
    }

    /// Predicted states `x_1 … x_N` of the stored prediction.
    pub fn predicted_states(&self) -> &'a [[f64; NX]; N] {
        &self.ctl.xs
    }

    /// Predicted state `x_k`, `k = 0..=N` (`None` beyond `N`).
    pub fn state_at(&self, k: usize) -> Option<&'a [f64; NX]> {
        if k == 0 {
            Some(&self.ctl.x0)
        } else {
            self.ctl.xs.get(k - 1)
        }
    }

    /// Outputs `y(x_1) … y(x_N)` of the stored prediction, evaluated on demand with the
    /// current parameters (the linearisation computes only the outputs the cost weighs, so
    /// report-only outputs are not stored).
    pub fn predicted_outputs(&self) -> [[f64; NY]; N] {
        let mut ys = [[0.0; NY]; N];
        for (y, x) in ys.iter_mut().zip(&self.ctl.xs) {
            self.ctl.model.outputs(x, &self.ctl.params, y);
        }
        ys
    }

    /// Outputs `y(x_k)`, `k = 0..=N` (`None` beyond `N`), evaluated on demand with the
    /// current parameters.
    pub fn outputs_at(&self, k: usize) -> Option<[f64; NY]> {
        let x = self.state_at(k)?;
        let mut y = [0.0; NY];
        self.ctl.model.outputs(x, &self.ctl.params, &mut y);
        Some(y)
    }

    /// Constraint values `h(x_1) … h(x_N)` of the stored prediction.
    pub fn predicted_constraints(&self) -> &'a [[f64; NH]; N] {
        &self.ctl.hs
    }

    /// Cost of the stored prediction.
    pub fn cost(&self) -> &'a CostParts {
        &self.ctl.cost
    }

    /// The last QP subproblem (its data, solution, multipliers and warm-start active set), for
    /// inspection and benchmarks. Its Hessian block `data.h` and rows `data.a` are the stored
    /// linearisation's (the controller keeps them only there), so after a solve that ended
    /// past a line-search step they belong to the new point, not to the QP that was solved.
    pub fn qp(&self) -> &'a DenseQp<NW, NZ, NG, NR> {
        &self.ctl.qp
    }

    /// `∇_w L = ∇J − Σ λ_r ∇(row r)` at the stored prediction (set by
    /// [`InspectMut::evaluate`] or a solve) for QP row multipliers `lam`: the stationarity
    /// residual before the bound multipliers.
    pub fn lagrangian_gradient_at(&self, lam: &[f64; NG]) -> [f64; NW] {
        self.ctl.lagrangian_gradient(lam)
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
> InspectMut<'_, Controller<M, NX, NU, NP, NY, NH, N, TC, NW, NZ, NG, NR>>
where
    M: Model<NX, NU, NP, NY, NH>,
{
    /// One OCP solve from `x0` in the current mode, starting from the current controls (no
    /// supervisor, no shift). The controls stay within the input bounds whatever happens.
    pub fn solve_ocp(&mut self, x0: &[f64; NX]) -> SolveInfo {
        self.ctl.solve_ocp(x0)
    }

    /// Seeds the next solve with `w` (clamped into the input bounds; NaN entries become the
    /// safe input) and uses it unshifted at the next `step`.
    pub fn set_controls(&mut self, w: &[f64; NW]) {
        let ctl = &mut *self.ctl;
        ctl.w = *w;
        clamp_moves(&mut ctl.w, &M::U_LO, &M::U_HI);
        ctl.has_solution = false;
        ctl.cold = false;
        ctl.qp.cold_start();
    }

    /// Shifts the solution by one move (`u_k ← u_{k+1}`, the last repeated), as
    /// [`Controller::step`] does before each solve.
    pub fn shift_warm_start(&mut self) {
        self.ctl.shift_warm_start();
    }

    /// Cost parts of controls `w` from `x0` in the current mode, with no optimisation; the
    /// stored prediction (trajectory, outputs) and the solution become `w` as given.
    pub fn evaluate(&mut self, x0: &[f64; NX], w: &[f64; NW]) -> CostParts {
        self.ctl.evaluate(x0, w)
    }

    /// The exact merit `J(w)` from `x0` in the current mode (least squares plus the soft
    /// penalties `l1 s + l2 s²`, hard violations excluded) and its gradient `∇_w J`, from the
    /// generated sensitivities. The soft penalty's `l1 s` term is not differentiable where a
    /// constraint is exactly active; there the one-sided derivative of the satisfied side is
    /// returned. The stored prediction and controls become `w` (as [`InspectMut::evaluate`]).
    /// This is the first-order oracle a first-order solver (OpEn's PANOC) needs.
    pub fn cost_and_gradient(&mut self, x0: &[f64; NX], w: &[f64; NW]) -> (f64, [f64; NW]) {
        let ctl = &mut *self.ctl;
        let cost = ctl.evaluate(x0, w);
        let mut g = ctl.grad;
        for k in 0..N {
            for (i, c) in M::CONSTRAINTS.iter().enumerate() {
                let Some(p) = c.soft else { continue };
                let h = ctl.hs[k][i];
                // d(l1 v + l2 v²)/dh with v = lo − h below, v = h − hi above.
                let dh = if h < c.lo {
                    -(p.l1 + 2.0 * p.l2 * (c.lo - h))
                } else if h > c.hi {
                    p.l1 + 2.0 * p.l2 * (h - c.hi)
                } else {
                    0.0
                };
                if dh != 0.0 {
                    for a in 0..NW {
                        g[a] += dh * ctl.qp.data.a[k * NH + i][a];
                    }
                }
            }
        }
        (cost.total, g)
    }

    /// The exact merit `J(w)` from `x0` in the current mode (as in
    /// [`InspectMut::cost_and_gradient`]) from a forward simulation without sensitivities;
    /// only the stored initial state becomes `x0`.
    pub fn cost_only(&mut self, x0: &[f64; NX], w: &[f64; NW]) -> f64 {
        let ctl = &mut *self.ctl;
        ctl.load_weights();
        ctl.x0 = *x0;
        let (cost, _) = ctl.merit_of(w);
        cost.total
    }

    /// The Lagrangian Hessian `∇²_w L` of controls `w` from `x0` in the current mode, for path-
    /// row multipliers `lam` (as the QP reports them, [`Inspect::qp`]`().lam_rows`): exact (the
    /// second-order adjoint, `exact = true`; `None` when the model has more than 16 substeps
    /// per interval or the result is not finite) or from forward differences of the exact
    /// gradient (every coordinate free). It is what the Newton iterations use; the stored
    /// prediction and solution become `w`, as [`InspectMut::evaluate`].
    pub fn lagrangian_hessian(
        &mut self,
        x0: &[f64; NX],
        w: &[f64; NW],
        lam: &[f64; NG],
        exact: bool,
    ) -> Option<[[f64; NW]; NW]> {
        let ctl = &mut *self.ctl;
        ctl.evaluate(x0, w);
        let free = [0.0; NZ];
        if exact {
            if !ctl.exact_hessian(lam, &free) {
                return None;
            }
        } else {
            ctl.difference_hessian(lam, &free);
        }
        let h = ctl.qp.data.h;
        // The stored linearisation back to Gauss–Newton, as after `evaluate`.
        ctl.linearize();
        ctl.soc_valid = false;
        Some(h)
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
    /// Cost parts of controls `w` from `x0` in the current mode, with no optimisation; the
    /// stored prediction (trajectory, outputs) and the solution become `w` as given.
    fn evaluate(&mut self, x0: &[f64; NX], w: &[f64; NW]) -> CostParts {
        self.load_weights();
        self.x0 = *x0;
        self.w = *w;
        self.has_solution = false;
        self.qp.cold_start();
        let (cost, _) = self.linearize();
        self.cost = cost;
        cost
    }
}
