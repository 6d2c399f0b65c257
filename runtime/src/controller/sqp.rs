//! One OCP solve: Gauss–Newton SQP on the condensed OCP, globalised by an Armijo line search
//! on the exact merit, with Levenberg regularisation and the Newton fallback.
//!
//! Each iteration runs the same phases in order: the iteration's Hessian (Gauss–Newton, or in
//! Newton mode a fresh or reused second-order correction on top), the QP (with a Gauss–Newton
//! fall-back and growing regularisation when it fails), the convergence tests, the merit
//! model, the line search (or, in RTI, the full step), and the updates of the regularisation
//! and of the Newton regime.
// Every index is a loop counter over a const-length array (`NW`, `NG`).
#![allow(clippy::indexing_slicing)]
#![allow(clippy::needless_range_loop)]

use core::ops::ControlFlow;

use super::Controller;
use super::feasible::{clamp_moves, make_feasible};
use super::second_order::{Curvature, clip_definite};
use crate::linalg::norm_inf;
use crate::model::Model;
use crate::qp::{QpSettings, QpStatus};
use crate::settings::{CostParts, PhaseTimes, SolveInfo, SqpStatus};

/// What one SQP iteration hands to the next.
#[derive(Clone, Copy, Debug)]
pub(super) struct SqpState<const NG: usize> {
    /// Cost parts at the current iterate (whose linearisation is the stored one).
    pub(super) cost: CostParts,
    /// Hard-constraint violation at the current iterate.
    pub(super) hard: f64,
    /// Second-order iterations (Gauss–Newton plus the correction `soc`).
    pub(super) newton: bool,
    /// The last iteration was in the confirmed local regime, so the next one may reuse `soc`
    /// instead of recomputing it.
    pub(super) reuse_ok: bool,
    /// `‖dw‖∞` of the previous step.
    pub(super) prev_step: f64,
    /// The last QP's row multipliers.
    pub(super) lam: [f64; NG],
    /// Negative-curvature escapes taken in this solve.
    pub(super) escapes: usize,
}

impl<const NG: usize> Default for SqpState<NG> {
    fn default() -> Self {
        Self {
            cost: CostParts::default(),
            hard: 0.0,
            newton: false,
            reuse_ok: false,
            prev_step: f64::INFINITY,
            lam: [0.0; NG],
            escapes: 0,
        }
    }
}

/// The Hessian an iteration's QP was solved with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum HessianKind {
    /// Gauss–Newton (not in Newton mode).
    GaussNewton,
    /// A freshly computed second-order correction.
    Fresh,
    /// The stored second-order correction.
    Reused,
    /// Gauss–Newton after the reused correction's QP failed.
    FellBack,
}

impl HessianKind {
    /// The name in the `trace` output.
    #[cfg(feature = "trace")]
    fn name(self) -> &'static str {
        match self {
            Self::GaussNewton => "gn",
            Self::Fresh => "fresh",
            Self::Reused => "reused",
            Self::FellBack => "fellback",
        }
    }
}

/// How an iteration's QP ended.
#[derive(Clone, Copy, Debug)]
struct QpOutcome {
    /// Status of the last QP solved.
    status: QpStatus,
    /// The Hessian it was solved with.
    hessian: HessianKind,
    /// The Hessian was used as built (no fall-back, no regularisation beyond `reg_min`): only
    /// then may its step confirm the local regime.
    clean: bool,
}

/// The line search's outcome.
struct Trial<const NW: usize> {
    /// An acceptable step was found.
    accepted: bool,
    /// The step length tried last.
    alpha: f64,
    /// The controls tried last.
    w: [f64; NW],
    /// The cost parts and hard violation of `w` when its linearisation is the stored one
    /// (the full step), else `None`.
    linearized: Option<(CostParts, f64)>,
}

/// The merit at the current iterate and the QP model's prediction of its change.
#[derive(Clone, Copy, Debug)]
struct MeritModel {
    /// `J + ν · violation` at the current iterate.
    merit: f64,
    /// Predicted change of the merit along the full step (`≤ 0`).
    predicted: f64,
    /// The merit's own rounding, below which a decrease is not measurable.
    noise: f64,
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
    /// One OCP solve from `x0` in the current mode, starting from the current controls (no
    /// supervisor, no shift). The controls stay within the input bounds whatever happens.
    pub(super) fn solve_ocp(&mut self, x0: &[f64; NX]) -> SolveInfo {
        let t0 = self.now();
        let (mut info, mut st, failure) = self.begin_solve(x0);
        let qp_settings = QpSettings {
            max_iter: self.settings.max_iter_qp,
            tol_feas: self.settings.tol_qp,
        };
        info.status = SqpStatus::MaxIterations;
        if let Some(status) = failure {
            info.status = status;
        } else {
            for iter in 0..self.settings.max_iter {
                let next = self.sqp_iteration(iter, &mut st, &mut info, &qp_settings, t0);
                if next.is_break() {
                    break;
                }
            }
        }
        self.finish_solve(t0, info, &st)
    }

    /// The solve's start: the initial state and weights, the solver state reset, the
    /// initial linearisation. `Some(NonFiniteInput)` when the state, parameters or weights
    /// are not finite, `Some(ModelNonFinite)` when they are but the linearisation is not.
    pub(super) fn begin_solve(
        &mut self,
        x0: &[f64; NX],
    ) -> (SolveInfo, SqpState<NG>, Option<SqpStatus>) {
        self.x0 = *x0;
        self.load_weights();
        clamp_moves(&mut self.w, &M::U_LO, &M::U_HI);
        let info = SolveInfo {
            mode: self.mode,
            res_stat: f64::NAN,
            step_norm: f64::NAN,
            ..SolveInfo::default()
        };
        self.reg = self.settings.reg_min;
        self.hard_penalty = 1.0;
        self.lin_count = 0;
        self.phases = PhaseTimes::default();
        // A stored second-order correction is reused only for the problem it was computed
        // for: same mode and parameters, and controls that came from a solve (shifted with
        // them by `shift_warm_start`).
        if !(self.settings.newton_enable
            && self.settings.newton_reuse
            && self.has_solution
            && self.soc_mode == self.mode
            && self.soc_params == self.params)
        {
            self.soc_valid = false;
        }
        // A warm solve may start in Newton mode (`Settings::newton_warm_start`): from the
        // stored, shifted correction when there is one for this problem (the reuse rules
        // then refresh it), else from a fresh Hessian.
        let warm_newton = self.settings.newton_enable
            && self.settings.newton_warm_start
            && self.has_solution
            && self.settings.warm_start;
        let newton = warm_newton;
        let reuse_ok = warm_newton && self.soc_valid && self.settings.newton_warm_reuse;

        let params_ok = self.params.iter().all(|v| v.is_finite());
        let weights_ok = self
            .q
            .iter()
            .chain(&self.r)
            .chain(&self.qt)
            .all(|v| v.is_finite());
        let (cost, hard) = self.relinearize();
        trace!("TRACE w0 {:?}", self.w);
        trace!(
            "TRACE start newton={} reuse_ok={} merit={:.12e} grad={:.3e}",
            newton,
            reuse_ok,
            cost.total + self.hard_penalty * hard,
            norm_inf(&self.grad)
        );
        let model_ok =
            cost.total.is_finite() && hard.is_finite() && self.grad.iter().all(|v| v.is_finite());
        let failure = if !(params_ok && weights_ok && x0.iter().all(|v| v.is_finite())) {
            Some(SqpStatus::NonFiniteInput)
        } else if !model_ok {
            Some(SqpStatus::ModelNonFinite)
        } else {
            None
        };
        let st = SqpState {
            cost,
            hard,
            newton,
            reuse_ok,
            prev_step: f64::INFINITY,
            lam: [0.0; NG],
            escapes: 0,
        };
        (info, st, failure)
    }

    /// One SQP iteration; `Break` ends the solve with `info.status` set (or, in RTI, left
    /// at `MaxIterations`).
    pub(super) fn sqp_iteration(
        &mut self,
        iter: usize,
        st: &mut SqpState<NG>,
        info: &mut SolveInfo,
        qp_settings: &QpSettings,
        t0: Option<f64>,
    ) -> ControlFlow<()> {
        // The Gauss–Newton Hessian of this linearisation, to fall back on.
        let gn_hess = self.qp.data.h;
        let t_hess = self.phase_clock();
        let reused = self.iteration_hessian(st);
        let t_qp = self.phase_clock();
        self.phases.hessian += super::phases::elapsed(t_hess, t_qp);
        let qp = self.solve_qp(st, reused, &gn_hess, info, qp_settings);
        self.phases.qp += super::phases::elapsed(t_qp, self.phase_clock());
        info.qp_status = qp.status;
        if !qp.status.is_solved() {
            info.status = SqpStatus::QpFailure;
            return ControlFlow::Break(());
        }
        info.iterations = iter + 1;
        st.lam = self.qp.lam_rows;
        let dw = self.qp_step(st, info);
        let step_norm = info.step_norm;
        if !(step_norm.is_finite() && info.res_stat.is_finite()) {
            // The inputs were checked finite when the solve began.
            info.status = SqpStatus::ModelNonFinite;
            return ControlFlow::Break(());
        }
        if self.kkt_converged(iter, st, info, &qp) {
            return self.at_kkt_point(st, info, &gn_hess);
        }
        let model = self.merit_model(st, &dw);
        if self.at_rounding_floor(iter, st, info, &qp, &model) {
            return self.at_kkt_point(st, info, &gn_hess);
        }
        if self.full_step_only() {
            // Real-time iteration: the full step, no line search; the stored prediction
            // stays the one at the linearisation point.
            let w_old = self.w;
            for a in 0..NW {
                self.w[a] = w_old[a] + dw[a];
            }
            clamp_moves(&mut self.w, &M::U_LO, &M::U_HI);
            return ControlFlow::Break(());
        }
        let (t_ls, lin_before) = (self.phase_clock(), self.phases.linearize);
        let trial = self.line_search(&dw, &model);
        self.phases.line_search +=
            super::phases::elapsed(t_ls, self.phase_clock()) - (self.phases.linearize - lin_before);
        if !trial.accepted {
            // The stored linearisation is the rejected trial's: restore `w`'s.
            (st.cost, st.hard) = self.relinearize();
            if qp.hessian == HessianKind::Reused {
                // The reused correction misled the step: retry from the same point with a
                // fresh difference Hessian instead of giving up.
                st.reuse_ok = false;
                return ControlFlow::Continue(());
            }
            info.status = SqpStatus::MinStep;
            return ControlFlow::Break(());
        }
        trace!(
            "TRACE it={} hess={} reg={:.1e} step={:.3e} stat={:.3e} merit={:.12e} pred={:.3e} alpha={:.3e} bt={} qpit={} act={} clean={}",
            iter,
            qp.hessian.name(),
            self.reg,
            step_norm,
            info.res_stat,
            model.merit,
            model.predicted,
            trial.alpha,
            (libm::log(trial.alpha) / libm::log(self.settings.ls_backtrack) + 0.5) as i32,
            self.qp.iterations,
            self.qp.active_count(),
            qp.clean
        );
        // Levenberg update: trust the model more after a full step.
        self.reg = if trial.alpha == 1.0 {
            (self.reg * 0.1).max(self.settings.reg_min)
        } else {
            (self.reg * 10.0).min(self.settings.reg_max)
        };
        self.update_newton_regime(iter, st, &qp, step_norm);
        st.prev_step = step_norm;
        self.accept_step(st, info, trial, step_norm, t0)
    }

    /// A KKT point: `Solved` when the second-order test certifies a minimum (or is off),
    /// `Saddle` or `FirstOrderOnly` when it does not; after an escape, the SQP iterations
    /// go on from the new point in Gauss–Newton mode.
    fn at_kkt_point(
        &mut self,
        st: &mut SqpState<NG>,
        info: &mut SolveInfo,
        gn: &[[f64; NW]; NW],
    ) -> ControlFlow<()> {
        if !self.settings.second_order || self.full_step_only() {
            // A single full step tests nothing; a feedback reports its preparation's
            // curvature verdict.
            info.status = match self.prepared.info.status {
                s @ (SqpStatus::Saddle | SqpStatus::FirstOrderOnly)
                    if self.settings.second_order && self.prepared.in_feedback =>
                {
                    s
                }
                _ => SqpStatus::Solved,
            };
            return ControlFlow::Break(());
        }
        let merit = st.cost.total + self.hard_penalty * st.hard;
        let escape = st.escapes < self.settings.max_escapes;
        let found = self.second_order_test(gn, &st.lam, merit, escape);
        trace!("TRACE second_order {:?} escapes={}", found, st.escapes);
        info.status = match found {
            Curvature::Minimum => SqpStatus::Solved,
            Curvature::Saddle => SqpStatus::Saddle,
            Curvature::Undecided => SqpStatus::FirstOrderOnly,
            Curvature::Escaped => {
                st.escapes += 1;
                info.escapes = st.escapes;
                (st.cost, st.hard) = self.relinearize();
                st.newton = false;
                st.reuse_ok = false;
                st.prev_step = f64::INFINITY;
                self.reg = self.settings.reg_min;
                self.soc_valid = false;
                return ControlFlow::Continue(());
            }
        };
        ControlFlow::Break(())
    }

    /// In Newton mode, puts the iteration's Hessian `H_GN + S` into the QP data: the stored
    /// correction when the last step confirmed the local regime, else a fresh one. `true`
    /// when the stored one was reused.
    fn iteration_hessian(&mut self, st: &SqpState<NG>) -> bool {
        let mut reused = false;
        if st.newton {
            let lam_box = self.qp.lam_box;
            // Reused only in the local regime (the last step below `tol_newton_reuse`): far
            // out a fresh Hessian steers the iterates into the same basin as always.
            if !(st.reuse_ok && self.soc_valid && self.settings.newton_reuse) {
                self.newton_hessian(&st.lam, &lam_box);
            } else {
                self.apply_soc(&lam_box);
                reused = true;
            }
            // The line search globalises; μ only has to make H definite.
            self.reg = self.settings.reg_min;
        }
        reused
    }

    /// Builds and solves the iteration's QP, with growing regularisation if it fails (an
    /// indefinite difference Hessian, or rounding in a badly scaled Gauss–Newton one).
    fn solve_qp(
        &mut self,
        st: &SqpState<NG>,
        reused: bool,
        gn_hess: &[[f64; NW]; NW],
        info: &mut SolveInfo,
        qp_settings: &QpSettings,
    ) -> QpOutcome {
        let mut hessian = match (st.newton, reused) {
            (false, _) => HessianKind::GaussNewton,
            (true, false) => HessianKind::Fresh,
            (true, true) => HessianKind::Reused,
        };
        self.build_qp();
        let mut qp_status = self.qp.solve(qp_settings);
        info.qp_iterations += self.qp.iterations;
        if hessian == HessianKind::Reused
            && !qp_status.is_solved()
            && qp_status != QpStatus::Infeasible
        {
            // The reused correction does not fit here (indefinite on the current free set):
            // Gauss–Newton for this iteration, a fresh difference Hessian next.
            self.qp.data.h = *gn_hess;
            hessian = HessianKind::FellBack;
            // Warm from the last solved set (a `NotConvex` failure keeps it): only the
            // Hessian changed, and any set is a valid warm start.
            self.build_qp();
            qp_status = self.qp.solve(qp_settings);
            info.qp_iterations += self.qp.iterations;
        }
        let clean = hessian != HessianKind::FellBack && qp_status.is_solved();
        if hessian == HessianKind::Fresh
            && self.settings.second_order
            && !qp_status.is_solved()
            && qp_status != QpStatus::Infeasible
            && clip_definite(&mut self.qp.data.h)
        {
            // An indefinite fresh Hessian (near a saddle, or just after leaving one): its
            // eigenvalue-modified version, as in the reference solver, instead of a Levenberg
            // shift that grows to the Hessian's scale and crawls.
            self.build_qp();
            qp_status = self.qp.solve(qp_settings);
            info.qp_iterations += self.qp.iterations;
        }
        let mut retries = 0;
        while !qp_status.is_solved() && qp_status != QpStatus::Infeasible && retries < 10 {
            // Relative to the Hessian's scale: near the target the output Jacobians reach
            // 1e6 and an absolute μ would be lost in rounding.
            let scale = self.hessian_scale();
            self.reg = (self.reg * 10.0)
                .max(1e-10 * scale)
                .min(self.settings.reg_max.max(1e-2 * scale));
            if retries == 9 && st.newton {
                // Give up on the difference Hessian for this iteration.
                self.qp.data.h = *gn_hess;
            }
            // Warm, as above.
            self.build_qp();
            qp_status = self.qp.solve(qp_settings);
            info.qp_iterations += self.qp.iterations;
            retries += 1;
        }
        QpOutcome {
            status: qp_status,
            hessian,
            clean,
        }
    }

    /// The solved QP's step `dw`, with its norm, the stationarity residual at `w` with the
    /// QP's multipliers (`∇_w L − λ_box`) and the current violation recorded in `info`.
    fn qp_step(&self, st: &SqpState<NG>, info: &mut SolveInfo) -> [f64; NW] {
        let mut dw = [0.0; NW];
        dw.copy_from_slice(&self.qp.z[..NW]);
        let step_norm = norm_inf(&dw);
        let mut stat = self.lagrangian_gradient(&st.lam);
        for a in 0..NW {
            stat[a] -= self.qp.lam_box[a];
        }
        info.res_stat = norm_inf(&stat);
        info.step_norm = step_norm;
        info.res_ineq = st.hard;
        dw
    }

    /// The KKT test: a small undamped step or a small stationarity residual, with the hard
    /// constraints met.
    #[cfg_attr(not(feature = "trace"), allow(unused_variables))]
    fn kkt_converged(
        &self,
        iter: usize,
        st: &SqpState<NG>,
        info: &SolveInfo,
        qp: &QpOutcome,
    ) -> bool {
        let step_norm = info.step_norm;
        // A small step only certifies a fixed point when μ did not shrink it.
        let undamped = self.reg <= 1e-8 * self.hessian_scale();
        let converged = ((undamped && step_norm <= self.settings.tol_step)
            || info.res_stat <= self.settings.tol_stat)
            && st.hard <= self.settings.tol_ineq;
        if converged {
            trace!(
                "TRACE end iter={} test={} step={:.3e} stat={:.3e} reg={:.1e} hess={} qpit={} act={}",
                iter,
                if info.res_stat <= self.settings.tol_stat {
                    "stat"
                } else {
                    "step"
                },
                step_norm,
                info.res_stat,
                self.reg,
                qp.hessian.name(),
                self.qp.iterations,
                self.qp.active_count()
            );
        }
        converged
    }

    /// Raises the exact penalty for hard constraints above the largest hard multiplier and
    /// returns the merit with the QP model's predicted decrease along `dw`.
    fn merit_model(&mut self, st: &SqpState<NG>, dw: &[f64; NW]) -> MeritModel {
        // (Only the path rows: the input rows are enforced exactly, not penalised.)
        for (r, l) in st.lam.iter().enumerate().take(N * NH) {
            let i = r % NH.max(1);
            if M::CONSTRAINTS.get(i).is_some_and(|c| c.soft.is_none()) {
                self.hard_penalty = self.hard_penalty.max(2.0 * l.abs());
            }
        }
        // Predicted change of the merit: the QP model (without the Levenberg term) at dz
        // minus its value at 0.
        let merit = st.cost.total + self.hard_penalty * st.hard;
        let model_dz = self.qp.objective - 0.5 * self.reg * crate::linalg::dot(dw, dw);
        let predicted = (model_dz - (st.cost.soft + self.hard_penalty * st.hard)).min(0.0);
        // Below this the merit's own rounding (a few ulp of |J| per stage) hides the
        // decrease, so a line search would only measure noise.
        let noise = 1e-13 * (1.0 + merit.abs());
        MeritModel {
            merit,
            predicted,
            noise,
        }
    }

    /// The rounding floor: a tiny step whose predicted decrease is below the merit's own
    /// rounding cannot be improved on by iterating. Large costs (PE/PCPE modes, `J ~ 1e4`)
    /// reach it with `‖∇L‖∞ ~ 1e-6 > tol_stat` and would otherwise end in `MaxIterations`;
    /// the reference solver stops by the same rule.
    #[cfg_attr(not(feature = "trace"), allow(unused_variables))]
    fn at_rounding_floor(
        &self,
        iter: usize,
        st: &SqpState<NG>,
        info: &SolveInfo,
        qp: &QpOutcome,
        model: &MeritModel,
    ) -> bool {
        let floor = !self.full_step_only()
            && info.step_norm <= self.settings.tol_floor_step
            && -model.predicted <= model.noise
            && st.hard <= self.settings.tol_ineq;
        if floor {
            trace!(
                "TRACE end iter={} test=floor step={:.3e} stat={:.3e} pred={:.3e} hess={}",
                iter,
                info.step_norm,
                info.res_stat,
                model.predicted,
                qp.hessian.name()
            );
        }
        floor
    }

    /// Backtracking Armijo line search along `dw` on the exact merit.
    fn line_search(&mut self, dw: &[f64; NW], model: &MeritModel) -> Trial<NW> {
        let w_old = self.w;
        let mut alpha = 1.0;
        let mut accepted = false;
        let mut w_trial = self.w;
        // The full step is tried with a linearisation (not a bare simulation): it is
        // accepted almost always, and then it is also the next iteration's linearisation, so
        // the forward simulation is not done twice.
        let mut linearized_trial: Option<(CostParts, f64)> = None;
        for ls in 0..self.settings.max_iter_ls {
            for a in 0..NW {
                w_trial[a] = w_old[a] + alpha * dw[a];
            }
            clamp_moves(&mut w_trial, &M::U_LO, &M::U_HI);
            let (c_trial, h_trial) = if ls == 0 {
                self.w = w_trial;
                let r = self.relinearize();
                self.w = w_old;
                linearized_trial = Some(r);
                r
            } else {
                linearized_trial = None;
                self.merit_of(&w_trial)
            };
            let m_trial = c_trial.total + self.hard_penalty * h_trial;
            let armijo = m_trial <= model.merit + self.settings.ls_armijo * alpha * model.predicted;
            let in_noise = -model.predicted <= model.noise && m_trial <= model.merit + model.noise;
            if armijo || in_noise {
                accepted = true;
                break;
            }
            alpha *= self.settings.ls_backtrack;
            if alpha < self.settings.tol_min_step {
                break;
            }
        }
        Trial {
            accepted,
            alpha,
            w: w_trial,
            linearized: linearized_trial,
        }
    }

    /// The Newton regime after an accepted step of `‖dw‖∞ = step_norm`: Gauss–Newton
    /// contracts too slowly in the local regime, so it switches to the Newton Hessian for the
    /// rest of the solve (at once, without the contraction test, below `tol_newton_local`;
    /// and after `max_iter_gauss_newton` Gauss–Newton iterations whatever the step);
    /// in Newton mode, whether the next iteration may reuse the stored correction.
    fn update_newton_regime(
        &mut self,
        iter: usize,
        st: &mut SqpState<NG>,
        qp: &QpOutcome,
        step_norm: f64,
    ) {
        let stalled = iter >= 1 && step_norm > 0.3 * st.prev_step;
        let local = step_norm < self.settings.tol_newton_switch
            && (stalled || step_norm < self.settings.tol_newton_local);
        let crawling = iter.saturating_add(1) >= self.settings.max_iter_gauss_newton;
        if self.settings.newton_enable && !st.newton && (local || crawling) {
            st.newton = true;
            self.reg = self.settings.reg_min;
            // A correction carried over from the previous control step is tried when this
            // Gauss–Newton step already was a clean one in the local regime.
            st.reuse_ok = qp.clean && step_norm <= self.settings.tol_newton_reuse;
        } else if st.newton {
            // The local regime: a step below `tol_newton_reuse` whose Hessian was positive
            // definite as built (a clean QP: no fall-back, no regularisation), and, when the
            // correction was already reused, that still contracted by `newton_reuse_ratio`.
            // Otherwise the next iteration pays for a fresh Hessian, as without reuse.
            // Requiring a definite Hessian keeps the iterates near saddles and in indefinite
            // regions on the path of fresh Hessians, where a stale correction can lead to a
            // different local minimum; once the Hessian is definite and the step small,
            // Newton's local convergence tolerates the stale correction and ends at the same
            // point.
            let contracted = step_norm <= self.settings.newton_reuse_ratio * st.prev_step;
            st.reuse_ok = qp.clean
                && step_norm <= self.settings.tol_newton_reuse
                && (qp.hessian != HessianKind::Reused || contracted);
        }
    }

    /// Moves to the accepted trial point (its linearisation becomes the stored one) and runs
    /// the tests that end a solve after a step: stagnation, non-finite cost, time budget.
    #[cfg_attr(not(feature = "trace"), allow(unused_variables))]
    fn accept_step(
        &mut self,
        st: &mut SqpState<NG>,
        info: &mut SolveInfo,
        trial: Trial<NW>,
        step_norm: f64,
        t0: Option<f64>,
    ) -> ControlFlow<()> {
        self.w = trial.w;
        (st.cost, st.hard) = match trial.linearized {
            Some(r) => r,
            None => self.relinearize(),
        };
        // The stationarity residual at the new point with this iteration's multipliers: the
        // certificate a KKT test without the next QP would use.
        #[cfg(feature = "trace")]
        {
            let mut stat_old = self.lagrangian_gradient(&st.lam);
            for a in 0..NW {
                stat_old[a] -= self.qp.lam_box[a];
            }
            trace!(
                "TRACE kkt stat_old={:.3e} hard={:.3e}",
                norm_inf(&stat_old),
                st.hard
            );
        }
        // Stagnation: the accepted move is below the step tolerance although the full step
        // was not (μ or the line search shrank it). This happens where the problem is nearly
        // non-smooth (alpha_v near zero speed makes the Jacobians blow up to 1e9): iterating
        // further only measures rounding.
        if trial.alpha * step_norm <= self.settings.tol_step {
            info.status = SqpStatus::MinStep;
            return ControlFlow::Break(());
        }
        if !st.cost.total.is_finite() {
            info.status = SqpStatus::ModelNonFinite;
            return ControlFlow::Break(());
        }
        if let Some(status) = self.budget_spent(t0) {
            info.status = status;
            return ControlFlow::Break(());
        }
        ControlFlow::Continue(())
    }

    /// Whether a finite time budget is spent: `TimeBudget` when the clock says so,
    /// `ClockFault` when the clock cannot say (a non-finite time, or one before the solve's
    /// start), which counts as spent. `None` without a finite budget or a clock.
    fn budget_spent(&self, t0: Option<f64>) -> Option<SqpStatus> {
        if !self.settings.max_time.is_finite() {
            return None;
        }
        let (start, now) = (t0?, self.now()?);
        if !(start.is_finite() && now.is_finite() && now >= start) {
            Some(SqpStatus::ClockFault)
        } else if now - start > self.settings.max_time {
            Some(SqpStatus::TimeBudget)
        } else {
            None
        }
    }

    /// The solve's end: every stored move made feasible, the solve's information recorded.
    pub(super) fn finish_solve(
        &mut self,
        t0: Option<f64>,
        mut info: SolveInfo,
        st: &SqpState<NG>,
    ) -> SolveInfo {
        // Every stored move feasible, to rounding and beyond the QP's tolerance: the first is
        // returned, the others warm-start the next step.
        if !M::INPUT_CONSTRAINTS.is_empty() {
            for m in 0..TC {
                let mut u = [0.0; NU];
                u.copy_from_slice(&self.w[m * NU..(m + 1) * NU]);
                make_feasible(&mut u, &M::U_LO, &M::U_HI, M::INPUT_CONSTRAINTS);
                self.w[m * NU..(m + 1) * NU].copy_from_slice(&u);
            }
        }
        trace!(
            "TRACE done status={} iterations={} linearizations={}",
            info.status, info.iterations, self.lin_count
        );
        trace!("TRACE w1 {:?}", self.w);
        info.cost = st.cost;
        info.res_ineq = st.hard;
        info.linearizations = self.lin_count;
        info.phases = self.phases;
        self.cost = st.cost;
        self.has_solution = true;
        if let (Some(start), Some(now)) = (t0, self.now()) {
            let elapsed = now - start;
            // A clock that failed gives no solve time rather than a wrong one.
            info.solve_time = (elapsed.is_finite() && elapsed >= 0.0).then_some(elapsed);
        }
        self.info = info;
        info
    }

    /// Largest absolute diagonal entry of the Hessian (at least 1): the scale for relative
    /// regularisation.
    fn hessian_scale(&self) -> f64 {
        (0..NW)
            .map(|a| self.qp.data.h[a][a].abs())
            .fold(1.0, f64::max)
    }
}
