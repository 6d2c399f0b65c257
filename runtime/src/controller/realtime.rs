//! The real-time split of a control period: [`Controller::prepare`] does everything that does
//! not need the measured state, [`Controller::feedback`] the rest.
//!
//! **Preparation** runs the supervisor at the predicted state `x̄` (the model's one-period
//! prediction from the last measured state and the applied input, or the state given to
//! [`Controller::prepare_at`]), shifts the plan, runs the policy's SQP iterations there and
//! leaves the linearisation of the final iterate together with its sensitivities to the
//! initial state: `Φ_k = ∂x_k/∂x_0` (propagated as `Φ_{k+1} = A_k Φ_k`), the Gauss–Newton
//! cross term `H_wx = Σ_k Σ_i 2 q_i J_iᵀ (∂y_i/∂x · Φ_k)` (`J_i = ∂y_i/∂w`), the cost gradient
//! `∂J/∂x_0` and the constraint rows `∂h(x_k)/∂x_0`.
//!
//! **Feedback** takes the measured state `x`, sets `Δ = x − x̄` and corrects the condensed QP
//! to first order: `g ← g + H_wx Δ`, `h_k ← h_k + ∂h_k/∂x_0 Δ`, `J ← J + ∂J/∂x_0 · Δ`. That is
//! the initial-value embedding of a Gauss–Newton real-time iteration (the QP of the
//! linearisation in `(x_0, w)` with `x_0` fixed at the measurement); the Hessian is the
//! prepared one. One QP solve, warm from the prepared active set, and the full step give the
//! input. When the supervisor picks another mode for `x` than for `x̄`, the prepared QP
//! belongs to the wrong weights and the feedback prepares again at `x` first
//! ([`Step::prepared_in_feedback`]).
//!
//! With no state change (`x == x̄`) the feedback adds nothing, so `prepare_at(x)` followed by
//! `feedback(x)` is exactly the RTI `step(x)` (`Settings::rti`, or `Policy::RealTime` with
//! no iterations): the same operations in the same order.
// Every index is a loop counter over a const-length array.
#![allow(clippy::indexing_slicing)]
#![allow(clippy::needless_range_loop)]

use super::feasible::{clamp_moves, make_feasible};
use super::sqp::SqpState;
use super::{Controller, Step, StepError};
use crate::integrator::Rk4;
use crate::model::Model;
use crate::qp::QpSettings;
use crate::settings::{CostParts, Policy, SolveInfo, SqpStatus};

/// What a preparation leaves for the feedback.
#[derive(Clone, Debug)]
pub(super) struct Prepared<const NX: usize, const NU: usize, const NW: usize, const NG: usize> {
    /// The linearisation records the sensitivities to the initial state.
    pub(super) track: bool,
    /// The running iteration is a feedback's (a full step, no line search).
    pub(super) in_feedback: bool,
    /// A preparation is waiting for its feedback.
    valid: bool,
    /// The state the preparation linearised at.
    x_pred: [f64; NX],
    /// The mode before the preparation's supervisor ran.
    mode_before: usize,
    /// `Φ = ∂x_k/∂x_0` of the stage being linearised; after the linearisation, of `x_N`.
    phi: [[f64; NX]; NX],
    /// `H_wx`, the Gauss–Newton cross term of the gradient.
    hwx: [[f64; NX]; NW],
    /// `∂h(x_k)/∂x_0`, row `k·NH + i` (the path rows).
    ahx: [[f64; NX]; NG],
    /// `∂/∂x_0` of the output part of the cost.
    gx_out: [f64; NX],
    /// `∂/∂x_0` of the terminal part of the cost.
    gx_term: [f64; NX],
    /// The SQP state at the prepared linearisation.
    state: SqpState<NG>,
    /// The solve's information so far.
    pub(super) info: SolveInfo,
    /// The prepared linearisation is finite.
    finite: bool,
    /// Seconds the preparation took.
    prepare_time: Option<f64>,
    /// The last measured state and the input returned for it (for the next prediction).
    last: Option<([f64; NX], [f64; NU])>,
}

impl<const NX: usize, const NU: usize, const NW: usize, const NG: usize> Default
    for Prepared<NX, NU, NW, NG>
{
    fn default() -> Self {
        Self {
            track: false,
            in_feedback: false,
            valid: false,
            x_pred: [0.0; NX],
            mode_before: 0,
            phi: [[0.0; NX]; NX],
            hwx: [[0.0; NX]; NW],
            ahx: [[0.0; NX]; NG],
            gx_out: [0.0; NX],
            gx_term: [0.0; NX],
            state: SqpState::default(),
            info: SolveInfo::default(),
            finite: false,
            prepare_time: None,
            last: None,
        }
    }
}

/// The first-order prediction of a prepared linearisation for a measured state
/// ([`Controller::predict_feedback`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FeedbackPrediction<const NX: usize> {
    /// The terminal state `x_N + Φ_N Δ`.
    pub terminal_state: [f64; NX],
    /// The cost `J + ∂J/∂x_0 · Δ` (all four parts).
    pub cost: f64,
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
    /// The preparation phase, at the model's prediction of the next measured state: one
    /// period `M::DT` of the model from the last state given to [`Controller::feedback`] (or
    /// `step`) with the input it returned. Before any feedback there is nothing to predict
    /// from and this does nothing; the first [`Controller::feedback`] then prepares itself.
    pub fn prepare(&mut self) {
        if let Some((x, u)) = self.prepared.last {
            let mut xp = x;
            Rk4::integrate(&self.model, &mut xp, &u, &self.params, M::DT, M::SUBSTEPS);
            if xp.iter().all(|v| v.is_finite()) {
                self.prepare_unchecked(&xp);
            }
        }
    }

    /// The preparation phase at a predicted state `x` the embedder supplies (an estimator's
    /// prediction, say). A non-finite `x` returns an error and changes nothing.
    pub fn prepare_at(&mut self, x: &[f64; NX]) -> Result<(), StepError> {
        if !x.iter().all(|v| v.is_finite()) {
            return Err(StepError::NonFiniteState);
        }
        self.prepare_unchecked(x);
        Ok(())
    }

    /// `true` when a preparation waits for its feedback.
    pub fn is_prepared(&self) -> bool {
        self.prepared.valid
    }

    /// The feedback phase: the prepared QP corrected for the measured state `x`, solved once,
    /// and the first move returned (within the input bounds and constraints whatever the
    /// status). Without a waiting preparation it prepares at `x` first. A non-finite `x`
    /// returns an error and changes nothing.
    pub fn feedback(&mut self, x: &[f64; NX]) -> Result<Step<NU>, StepError> {
        if !x.iter().all(|v| v.is_finite()) {
            return Err(StepError::NonFiniteState);
        }
        let mut prepared_in_feedback = false;
        if !self.prepared.valid {
            self.prepare_unchecked(x);
            prepared_in_feedback = true;
        }
        let t0 = self.now();
        let previous = self.prepared.mode_before;
        let mode = self.supervised_mode(previous, x);
        if mode != self.mode {
            // The measurement switches the mode: the prepared QP has the other weights.
            self.mode = mode;
            self.prepare_solve(x);
            prepared_in_feedback = true;
        }
        self.prepared.valid = false;
        let mut st = self.prepared.state;
        let mut info = self.prepared.info;
        if self.prepared.finite && !info.status.is_failed() {
            self.correct_for_state(x, &mut st);
            // The feedback's Hessian: the prepared Gauss–Newton one, or with the stored
            // second-order correction when the reuse rules allow it (no fresh correction:
            // its linearisations do not belong in the feedback).
            if st.newton && !(st.reuse_ok && self.soc_valid && self.settings.newton_reuse) {
                st.newton = false;
            }
            let qp_settings = QpSettings {
                max_iter: self.settings.max_iter_qp,
                tol_feas: self.settings.tol_qp,
            };
            self.prepared.in_feedback = true;
            info.status = SqpStatus::MaxIterations;
            let iter = info.iterations;
            let _ = self.sqp_iteration(iter, &mut st, &mut info, &qp_settings, t0);
            self.prepared.in_feedback = false;
        }
        let t_end = self.now();
        let mut info = self.finish_solve(None, info, &st);
        let mut u = [0.0; NU];
        u.copy_from_slice(&self.w[..NU]);
        make_feasible(&mut u, &M::U_LO, &M::U_HI, M::INPUT_CONSTRAINTS);
        self.remember_applied(x, &u);
        let feedback_time = match (t0, t_end) {
            (Some(a), Some(b)) => Some(b - a),
            _ => None,
        };
        info.solve_time = match (self.prepared.prepare_time, feedback_time) {
            (Some(a), Some(b)) => Some(a + b),
            _ => None,
        };
        self.info.solve_time = info.solve_time;
        Ok(Step {
            u,
            status: info.status,
            iterations: info.iterations,
            qp_iterations: info.qp_iterations,
            cost: info.cost.total,
            mode: self.mode,
            mode_switched: self.mode != previous,
            solve_time: info.solve_time,
            prepare_time: self.prepared.prepare_time,
            feedback_time,
            prepared_in_feedback,
            phases: info.phases,
        })
    }

    /// The first-order prediction of the prepared linearisation for a measured state `x`
    /// (`None` without a waiting preparation): the correction the feedback applies, for
    /// analysis and tests.
    pub fn predict_feedback(&self, x: &[f64; NX]) -> Option<FeedbackPrediction<NX>> {
        if !self.prepared.valid {
            return None;
        }
        let p = &self.prepared;
        let mut terminal_state = self.xs[N - 1];
        let mut cost = p.state.cost.total;
        for l in 0..NX {
            let d = x[l] - p.x_pred[l];
            for i in 0..NX {
                terminal_state[i] += p.phi[i][l] * d;
            }
            cost += (p.gx_out[l] + p.gx_term[l]) * d;
        }
        Some(FeedbackPrediction {
            terminal_state,
            cost,
        })
    }

    /// The mode the supervisor picks for `x` coming from mode `from` (as `step` does).
    fn supervised_mode(&self, from: usize, x: &[f64; NX]) -> usize {
        let mode = self
            .model
            .next_mode(self.controller_index, from, x, &self.params);
        if mode >= M::MODE_NAMES.len() && !M::MODE_NAMES.is_empty() {
            from
        } else {
            mode
        }
    }

    /// The preparation at a finite state: supervisor, shift, and the policy's solve.
    fn prepare_unchecked(&mut self, x: &[f64; NX]) {
        let t = self.now();
        self.prepared.mode_before = self.mode;
        self.mode = self.supervised_mode(self.mode, x);
        if self.has_solution && self.settings.warm_start {
            self.shift_warm_start();
        } else if !self.settings.warm_start {
            self.w = [0.0; NW];
            clamp_moves(&mut self.w, &M::U_LO, &M::U_HI);
        }
        let mut starts = 0;
        if self.cold {
            // No previous plan: the real-time cold start (the plans ranked by one
            // simulation each), as the RTI step does.
            self.cold = false;
            starts = self.rank_cold_plans(x);
        }
        self.prepare_solve(x);
        self.prepared.info.starts = starts;
        self.prepared.prepare_time = match (t, self.now()) {
            (Some(a), Some(b)) => Some(b - a),
            _ => None,
        };
    }

    /// The policy's SQP iterations at `x` (line-searched, stopped by the tolerances, the
    /// iteration count or `max_time`), ending at a linearisation with the sensitivities to
    /// the initial state.
    fn prepare_solve(&mut self, x: &[f64; NX]) {
        let iterations = if self.settings.rti {
            0
        } else {
            match self.settings.policy {
                Policy::Converged => self.settings.max_iter,
                Policy::RealTime { iterations } => iterations.min(self.settings.max_iter),
            }
        };
        let t0 = self.now();
        self.prepared.track = true;
        let (mut info, mut st, failure) = self.begin_solve(x);
        let qp_settings = QpSettings {
            max_iter: self.settings.max_iter_qp,
            tol_feas: self.settings.tol_qp,
        };
        if let Some(status) = failure {
            info.status = status;
        } else {
            for iter in 0..iterations {
                info.status = SqpStatus::MaxIterations;
                if self
                    .sqp_iteration(iter, &mut st, &mut info, &qp_settings, t0)
                    .is_break()
                {
                    break;
                }
            }
        }
        self.prepared.track = false;
        // A solve that ended on a converged QP, a failed one or a budget keeps its stored
        // linearisation at `w`; one whose last trial was a bare simulation re-linearised in
        // `accept_step`, so the stored data always belongs to `w`.
        let finite = failure.is_none() && !info.status.is_failed();
        self.prepared.state = st;
        self.prepared.info = info;
        self.prepared.finite = finite;
        self.prepared.x_pred = *x;
        self.prepared.valid = true;
    }

    /// Applies `Δ = x − x̄` to the prepared QP data, the stored cost and violation, and sets
    /// the initial state to `x`. `Δ = 0` changes nothing.
    fn correct_for_state(&mut self, x: &[f64; NX], st: &mut SqpState<NG>) {
        let mut delta = [0.0; NX];
        for l in 0..NX {
            delta[l] = x[l] - self.prepared.x_pred[l];
        }
        if delta.iter().all(|&d| d == 0.0) {
            return;
        }
        self.x0 = *x;
        let p = &self.prepared;
        for a in 0..NW {
            let mut acc = 0.0;
            for l in 0..NX {
                acc += p.hwx[a][l] * delta[l];
            }
            self.grad[a] += acc;
        }
        let mut cost: CostParts = st.cost;
        for l in 0..NX {
            cost.outputs += p.gx_out[l] * delta[l];
            cost.terminal += p.gx_term[l] * delta[l];
        }
        let mut hard = 0.0;
        cost.soft = 0.0;
        for k in 0..N {
            for (i, c) in M::CONSTRAINTS.iter().enumerate().take(NH) {
                let row = &p.ahx[k * NH + i];
                let mut v = self.hs[k][i];
                for l in 0..NX {
                    v += row[l] * delta[l];
                }
                self.hs[k][i] = v;
                let s = super::condense::violation(v, c.lo, c.hi);
                match c.soft {
                    Some(pen) => cost.soft += pen.l1 * s + pen.l2 * s * s,
                    None => hard += s,
                }
            }
        }
        cost.total = cost.outputs + cost.inputs + cost.soft + cost.terminal;
        st.cost = cost;
        st.hard = hard;
    }

    /// During a preparation's linearisation, after stage `k`: `Φ_{k+1} = A_k Φ_k` and the
    /// stage's terms of `H_wx`, `∂J/∂x_0` and `∂h/∂x_0`. `live` are the weighted outputs,
    /// `scaled` the stage's rows `2 q_i J_i` in the order `stage_outputs` wrote them.
    pub(super) fn track_initial_state(
        &mut self,
        k: usize,
        ncols: usize,
        x: &[f64; NX],
        live: &[usize],
        scaled: &[[f64; NW]],
    ) {
        #[cfg(not(feature = "compact-solver"))]
        let inert = &M::INERT_STATES;
        #[cfg(feature = "compact-solver")]
        let inert = &[false; NX];
        let a = &self.sens.a;
        let p = &mut self.prepared;
        if k == 0 {
            p.phi = [[0.0; NX]; NX];
            for i in 0..NX {
                p.phi[i][i] = 1.0;
            }
            p.hwx = [[0.0; NX]; NW];
            p.gx_out = [0.0; NX];
            p.gx_term = [0.0; NX];
        }
        let mut next = [[0.0; NX]; NX];
        for i in 0..NX {
            for l in 0..NX {
                let ail = if inert[l] {
                    if l == i { 1.0 } else { 0.0 }
                } else {
                    a[i][l]
                };
                if ail != 0.0 {
                    for c in 0..NX {
                        next[i][c] += ail * p.phi[l][c];
                    }
                }
            }
        }
        p.phi = next;
        let mut y = [0.0; NY];
        self.model.outputs(x, &self.params, &mut y);
        let mut row = 0;
        for &i in live {
            let terminal = if k == N - 1 { self.qt[i] } else { 0.0 };
            if self.q[i] == 0.0 && terminal == 0.0 {
                continue;
            }
            // ∂y_i/∂x_0 = (∂y_i/∂x) Φ.
            let mut dy = [0.0; NX];
            for m in 0..NX {
                let d = self.jy[i][m];
                if d != 0.0 {
                    for c in 0..NX {
                        dy[c] += d * p.phi[m][c];
                    }
                }
            }
            for c in 0..NX {
                p.gx_out[c] += 2.0 * self.q[i] * y[i] * dy[c];
                p.gx_term[c] += 2.0 * terminal * y[i] * dy[c];
            }
            if self.q[i] + terminal == 0.0 {
                continue;
            }
            if let Some(sr) = scaled.get(row) {
                for b in 0..ncols.min(NW) {
                    for c in 0..NX {
                        p.hwx[b][c] += sr[b] * dy[c];
                    }
                }
            }
            row += 1;
        }
        for i in 0..NH {
            let mut r = [0.0; NX];
            for m in 0..NX {
                let d = self.jh[i][m];
                if d != 0.0 {
                    for c in 0..NX {
                        r[c] += d * p.phi[m][c];
                    }
                }
            }
            p.ahx[k * NH + i] = r;
        }
    }

    /// Records the measured state and the input returned for it: what `prepare` predicts
    /// from.
    pub(super) fn remember_applied(&mut self, x: &[f64; NX], u: &[f64; NU]) {
        self.prepared.last = Some((*x, *u));
        self.prepared.valid = false;
    }

    /// `true` while an iteration must take the full QP step without a line search: RTI, or
    /// a feedback.
    pub(super) fn full_step_only(&self) -> bool {
        self.settings.rti || self.prepared.in_feedback
    }

    /// `step` under the real-time policy: the preparation at the measured state, then its
    /// feedback.
    pub(super) fn realtime_step(&mut self, x: &[f64; NX]) -> Result<Step<NU>, StepError> {
        self.prepare_at(x)?;
        let mut step = self.feedback(x)?;
        step.prepared_in_feedback = false;
        Ok(step)
    }
}
