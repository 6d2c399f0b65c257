//! The Gauss–Newton SQP of the reference solver: QP subproblems, the exact-Hessian phase and
//! the line search, on the condensed model of [`crate::condense`].

use super::condense::{Linearization, evaluate, gradient_and_jacobians, linearize, penalty};
use super::qp::{DenseQp, solve_qp};
use super::second_order::{Curvature, Problem, second_order_test};
use super::{
    ConstraintBound, CostParts, Evaluation, InputConstraintRow, ReferenceOcp, ReferenceSettings,
    ReferenceSolution, ReferenceStatus, Weights,
};
use nalgebra::{DMatrix, DVector};

/// The QP step at a linearisation.
struct Step {
    /// `Δw`.
    dw: Vec<f64>,
    /// Predicted first-order change of the merit function (≤ 0 for a descent direction).
    predicted: f64,
    /// Largest multiplier of a linearised hard constraint.
    hard_multiplier: f64,
    /// Net multiplier `λ_hi − λ_lo` of every path constraint, stage-major (`k = 1..N`), so
    /// that the constraint part of `∇_w L` is `Σ m_{k,c} ∇h_c(x_k)`.
    multipliers: Vec<f64>,
    /// Clarabel iterations.
    qp_iterations: usize,
}

/// Builds and solves the QP in `z = [Δw; s]` (one slack per soft constraint and stage):
///
/// ```text
/// min ½ Δwᵀ (B + μI) Δw + gᵀ Δw + Σ (l1 s + l2 s²)
/// s.t. lo_w − w ≤ Δw ≤ hi_w − w,  s ≥ 0,
///      soft:  h + G Δw + s ≥ lo,   h + G Δw − s ≤ hi   (finite sides only)
///      hard:  lo ≤ h + G Δw ≤ hi   (an equality when lo = hi)
/// ```
///
/// `B` is the Gauss–Newton Hessian or the safeguarded exact Lagrangian Hessian.
#[allow(clippy::too_many_arguments)]
fn qp_step(
    lin: &Linearization,
    hessian: &DMatrix<f64>,
    bounds: &[ConstraintBound],
    inputs: &[InputConstraintRow],
    w: &[f64],
    w_lo: &[f64],
    w_hi: &[f64],
    mu: f64,
    qp_tol: f64,
    nu_merit: f64,
    settings: &ReferenceSettings,
) -> Result<Step, ()> {
    let nw = w.len();
    let n_stages = lin.constraint_jacobians.len();
    let soft: Vec<usize> = (0..bounds.len())
        .filter(|&c| bounds[c].soft.is_some())
        .collect();
    let ns = soft.len() * n_stages;
    let nz = nw + ns;
    let mut p = DMatrix::<f64>::zeros(nz, nz);
    p.view_mut((0, 0), (nw, nw)).copy_from(hessian);
    for i in 0..nw {
        p[(i, i)] += mu;
    }
    let mut q = vec![0.0; nz];
    q[..nw].copy_from_slice(lin.gradient.as_slice());
    let mut eq = Vec::new();
    let mut ineq = Vec::new();
    let unit = |i: usize, s: f64| {
        let mut r = vec![0.0; nz];
        r[i] = s;
        r
    };
    for i in 0..nw {
        if w_hi[i].is_finite() {
            ineq.push((unit(i, 1.0), w_hi[i] - w[i]));
        }
        if w_lo[i].is_finite() {
            ineq.push((unit(i, -1.0), w[i] - w_lo[i]));
        }
    }
    let mut hard_rows = Vec::new();
    // (row of the QP, index into `multipliers`, sign) of every constraint row.
    let mut mult_rows = Vec::new();
    for k in 0..n_stages {
        let g = &lin.constraint_jacobians[k];
        let hk = &lin.eval.constraints[k];
        let grow = |c: usize, sign: f64| -> Vec<f64> {
            let mut r = vec![0.0; nz];
            for j in 0..nw {
                r[j] = sign * g[(c, j)];
            }
            r
        };
        for (c, b) in bounds.iter().enumerate() {
            match b.soft {
                Some((l1, l2)) => {
                    let si = nw + k * soft.len() + soft.iter().position(|&x| x == c).unwrap_or(0);
                    q[si] = l1;
                    p[(si, si)] = 2.0 * l2;
                    ineq.push((unit(si, -1.0), 0.0));
                    if b.lo.is_finite() {
                        let mut r = grow(c, -1.0);
                        r[si] = -1.0;
                        mult_rows.push((ineq.len(), k * bounds.len() + c, -1.0));
                        ineq.push((r, hk[c] - b.lo));
                    }
                    if b.hi.is_finite() {
                        let mut r = grow(c, 1.0);
                        r[si] = -1.0;
                        mult_rows.push((ineq.len(), k * bounds.len() + c, 1.0));
                        ineq.push((r, b.hi - hk[c]));
                    }
                }
                None => {
                    if b.lo == b.hi {
                        eq.push((grow(c, 1.0), b.lo - hk[c]));
                        continue;
                    }
                    if b.lo.is_finite() {
                        hard_rows.push(ineq.len());
                        mult_rows.push((ineq.len(), k * bounds.len() + c, -1.0));
                        ineq.push((grow(c, -1.0), hk[c] - b.lo));
                    }
                    if b.hi.is_finite() {
                        hard_rows.push(ineq.len());
                        mult_rows.push((ineq.len(), k * bounds.len() + c, 1.0));
                        ineq.push((grow(c, 1.0), b.hi - hk[c]));
                    }
                }
            }
        }
    }
    // Hard linear input constraints on every move m: lo ≤ a·(w_m + Δw_m) ≤ hi.
    let nu = inputs.first().map_or(0, |c| c.coeffs.len());
    for m in 0..nw.checked_div(nu).unwrap_or(0) {
        for c in inputs {
            let mut r = vec![0.0; nz];
            let mut value = 0.0;
            for (j, a) in c.coeffs.iter().enumerate() {
                r[m * nu + j] = *a;
                value += a * w[m * nu + j];
            }
            if c.lo == c.hi {
                eq.push((r, c.lo - value));
                continue;
            }
            if c.hi.is_finite() {
                ineq.push((r.clone(), c.hi - value));
            }
            if c.lo.is_finite() {
                ineq.push((r.iter().map(|v| -v).collect(), value - c.lo));
            }
        }
    }
    let qp = DenseQp { p, q, eq, ineq };
    let sol = solve_qp(&qp, qp_tol, settings.max_iter_qp).map_err(|_| ())?;
    let dw = sol.z[..nw].to_vec();
    // Predicted change of the merit J + ν·(hard violation): gᵀΔw, plus the change of the
    // soft penalties of the linearised constraints, minus ν times the current hard violation
    // (the linearised hard constraints hold at Δw). Each penalty is convex in h, so this bounds
    // the directional derivative of the merit from above.
    let mut predicted = lin.gradient.dot(&DVector::from_column_slice(&dw));
    for k in 0..n_stages {
        let g = &lin.constraint_jacobians[k];
        let hk = &lin.eval.constraints[k];
        for (c, b) in bounds.iter().enumerate() {
            if b.soft.is_some() {
                let lin_h = hk[c] + (0..nw).map(|j| g[(c, j)] * dw[j]).sum::<f64>();
                predicted += penalty(lin_h, b) - penalty(hk[c], b);
            }
        }
    }
    predicted -= nu_merit * total_hard_violation(&lin.eval, bounds);
    let hard_multiplier = hard_rows.iter().map(|&r| sol.y_ineq[r]).fold(0.0, f64::max);
    // Equality rows (hard lo = hi) carry no multiplier into the Lagrangian Hessian; such
    // constraints then get Gauss–Newton-like treatment in the Newton phase (documented).
    let mut multipliers = vec![0.0; n_stages * bounds.len()];
    for (row, idx, sign) in mult_rows {
        multipliers[idx] += sign * sol.y_ineq[row];
    }
    Ok(Step {
        dw,
        predicted,
        hard_multiplier,
        multipliers,
        qp_iterations: sol.iterations,
    })
}

/// The exact Hessian of the Lagrangian `J_s(w) + Σ m_{k,c} h_c(x_k(w))` (multipliers `m` from
/// the previous QP) by central differences of its exact gradient (condensed sensitivities),
/// step `hessian_fd_step`, symmetrised, then made a safe QP Hessian:
/// - an input at a bound whose Lagrangian gradient pushes it outward is decoupled (its row and
///   column zeroed, its diagonal the Gauss–Newton one), so curvature along a blocked direction
///   cannot distort the step in the free ones;
/// - on the free block, eigenvalues below `1e-8 · max(1, |λ|max)` are raised to that floor
///   (never triggered at a strict local minimum, where the reduced Hessian is positive definite).
///
/// `None` if a value is non-finite. The fixed point is unaffected by the choice of Hessian: a
/// zero step means the KKT conditions hold whatever positive definite `B` the QP used.
#[allow(clippy::too_many_arguments)]
fn exact_hessian(
    ocp: &dyn ReferenceOcp,
    x0: &[f64],
    p: &[f64],
    wt: &Weights,
    w: &[f64],
    lin: &Linearization,
    multipliers: &[f64],
    (w_lo, w_hi): (&[f64], &[f64]),
    settings: &ReferenceSettings,
) -> Option<DMatrix<f64>> {
    let nw = w.len();
    let nh = ocp.nh();
    let grad_l = |gradient: &DVector<f64>, jacobians: &[DMatrix<f64>]| -> DVector<f64> {
        let mut g = gradient.clone();
        for (k, jac) in jacobians.iter().enumerate() {
            for c in 0..nh {
                let m = multipliers[k * nh + c];
                if m != 0.0 {
                    g += jac.row(c).transpose() * m;
                }
            }
        }
        g
    };
    let wm = crate::fd::central_jacobian(w, settings.hessian_fd_step, |ws| {
        let (gradient, jacobians) = gradient_and_jacobians(ocp, x0, p, wt, ws);
        grad_l(&gradient, &jacobians).as_slice().to_vec()
    });
    let wm = (&wm + wm.transpose()) * 0.5;
    if wm.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let g0 = grad_l(&lin.gradient, &lin.constraint_jacobians);
    let free: Vec<usize> = (0..nw)
        .filter(|&i| !((w[i] <= w_lo[i] && g0[i] > 0.0) || (w[i] >= w_hi[i] && g0[i] < 0.0)))
        .collect();
    let mut sub = DMatrix::<f64>::zeros(free.len(), free.len());
    for (a, &i) in free.iter().enumerate() {
        for (b, &j) in free.iter().enumerate() {
            sub[(a, b)] = wm[(i, j)];
        }
    }
    let eig = sub.symmetric_eigen();
    let floor = 1e-8 * eig.eigenvalues.amax().max(1.0);
    let clipped = eig.eigenvalues.map(|l| l.max(floor));
    let sub = &eig.eigenvectors * DMatrix::from_diagonal(&clipped) * eig.eigenvectors.transpose();
    let mut b = DMatrix::<f64>::zeros(nw, nw);
    for i in 0..nw {
        b[(i, i)] = lin.hessian[(i, i)].max(floor);
    }
    for (a, &i) in free.iter().enumerate() {
        for (c, &j) in free.iter().enumerate() {
            b[(i, j)] = sub[(a, c)];
        }
    }
    Some(b)
}

/// `Σ_k Σ_hard violation` (the l1 measure the merit function uses).
fn total_hard_violation(e: &Evaluation, bounds: &[ConstraintBound]) -> f64 {
    e.violations
        .iter()
        .map(|v| {
            v.iter()
                .zip(bounds)
                .filter(|(_, b)| b.soft.is_none())
                .map(|(s, _)| *s)
                .sum::<f64>()
        })
        .sum()
}

/// The merit function of the line search: `J(w) + ν Σ hard violations` (just `J` when the
/// problem has no hard constraints, as the paper's does).
pub(super) fn merit(e: &Evaluation, bounds: &[ConstraintBound], nu_merit: f64) -> f64 {
    e.cost + nu_merit * total_hard_violation(e, bounds)
}

/// Whether every number of an evaluation is finite.
fn finite(e: &Evaluation) -> bool {
    e.cost.is_finite() && e.trajectory.iter().flatten().all(|v| v.is_finite())
}

/// Solves the condensed, move-blocked OCP from `x0` with parameters `p` in `mode`, starting
/// from `w_init` (clamped into the input bounds), by Gauss–Newton SQP:
///
/// 1. condense (RK4 with sensitivities) and build the Gauss–Newton model at `w`;
/// 2. solve the QP of `qp_step` with clarabel (Levenberg term `μ`, ×100 on failure, 3 tries);
/// 3. backtrack `α ← ls_backtrack · α` from 1 until
///    `merit(w + αΔw) ≤ merit(w) + ls_armijo · α · predicted`;
/// 4. stop with [`ReferenceStatus::Solved`] once `‖Δw‖∞ ≤ tol_step` (the tiny step is still
///    taken if it does not raise the merit beyond rounding).
///
/// Invalid input (dimensions, non-finite numbers, negative weights, `Tc` out of range)
/// returns [`ReferenceStatus::InvalidInput`] with `w` = the clamped `w_init` when it has the
/// right length (otherwise zeros clamped into the bounds), and no trajectory.
pub fn solve(
    ocp: &dyn ReferenceOcp,
    x0: &[f64],
    p: &[f64],
    mode: usize,
    w_init: &[f64],
    settings: &ReferenceSettings,
) -> ReferenceSolution {
    let hz = ocp.horizon();
    let nu = ocp.nu();
    let nw = nu * hz.tc;
    let (u_lo, u_hi) = ocp.u_bounds();
    let w_lo: Vec<f64> = (0..nw).map(|i| u_lo[i % nu]).collect();
    let w_hi: Vec<f64> = (0..nw).map(|i| u_hi[i % nu]).collect();
    let clamp = |w: &[f64]| -> Vec<f64> {
        (0..nw)
            .map(|i| w.get(i).copied().unwrap_or(0.0).clamp(w_lo[i], w_hi[i]))
            .collect()
    };
    let wt = ocp.weights(mode, p);
    let bounds = ocp.constraint_bounds();
    let inputs = ocp.input_constraints();
    let valid = valid_input(ocp, x0, p, w_init, &wt, &bounds, &inputs, (&u_lo, &u_hi));
    let mut w = clamp(w_init);
    if !valid {
        return ended(w, ReferenceStatus::InvalidInput, 0, &Counts::new(), None);
    }
    let mut nu_merit = 0.0;
    let mut newton = false;
    let mut multipliers = vec![0.0; hz.n * bounds.len()];
    let mut counts = Counts::new();
    let mut escapes = 0;
    for iteration in 1..=settings.max_iter {
        let lin = linearize(ocp, x0, p, &wt, mode, &w);
        if !finite(&lin.eval)
            || lin.gradient.iter().any(|v| !v.is_finite())
            || lin.hessian.iter().any(|v| !v.is_finite())
        {
            return ended(
                w,
                ReferenceStatus::NonFinite,
                iteration,
                &counts,
                Some(lin.eval),
            );
        }
        // The model Hessian: Gauss–Newton, or in the Newton phase the safeguarded exact
        // Lagrangian Hessian, with Gauss–Newton as the fallback when its QP fails.
        let exact = newton
            .then(|| {
                let (w_box, m) = ((&w_lo[..], &w_hi[..]), &multipliers);
                exact_hessian(ocp, x0, p, &wt, &w, &lin, m, w_box, settings)
            })
            .flatten();
        let step = robust_qp_step(
            &lin,
            exact.as_ref(),
            &bounds,
            &inputs,
            &w,
            (&w_lo, &w_hi),
            nu_merit,
            settings,
        );
        if let Some((_, true)) = step {
            counts.newton_iterations += 1;
        }
        let Some((step, _)) = step else {
            return ended(
                w,
                ReferenceStatus::QpFailure,
                iteration,
                &counts,
                Some(lin.eval),
            );
        };
        counts.qp_iterations += step.qp_iterations;
        if step.hard_multiplier > 0.0 {
            nu_merit = f64::max(nu_merit, 2.0 * step.hard_multiplier);
        }
        let norm = step.dw.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        counts.last_step = norm;
        let phi0 = merit(&lin.eval, &bounds, nu_merit);
        let trial = |alpha: f64| -> Vec<f64> {
            clamp(
                &(0..nw)
                    .map(|i| w[i] + alpha * step.dw[i])
                    .collect::<Vec<_>>(),
            )
        };
        if converged(norm, step.predicted, phi0, settings) {
            let status = if settings.second_order {
                let pb = Problem {
                    ocp,
                    x0,
                    p,
                    wt: &wt,
                    mode,
                    w_lo: &w_lo,
                    w_hi: &w_hi,
                    bounds: &bounds,
                };
                let rows_active = step.multipliers.iter().any(|&m| m != 0.0)
                    || input_rows_active(&inputs, &w, nu);
                let escape = escapes < settings.max_escapes;
                let found = second_order_test(
                    &pb,
                    &w,
                    &step.multipliers,
                    (phi0, nu_merit),
                    rows_active,
                    escape,
                    settings,
                );
                match found {
                    Curvature::Minimum => ReferenceStatus::Solved,
                    Curvature::Saddle => ReferenceStatus::Saddle,
                    Curvature::Undecided => ReferenceStatus::FirstOrderOnly,
                    Curvature::Escaped(wn) => {
                        w = wn;
                        escapes += 1;
                        newton = false;
                        continue;
                    }
                }
            } else {
                ReferenceStatus::Solved
            };
            let wn = trial(1.0);
            let en = evaluate(ocp, x0, p, mode, &wn);
            let keep =
                finite(&en) && merit(&en, &bounds, nu_merit) <= phi0 + 1e-14 * (1.0 + phi0.abs());
            let (w_final, e) = if keep { (wn, en) } else { (w, lin.eval) };
            return ended(w_final, status, iteration, &counts, Some(e));
        }
        let accepted = line_search(
            &trial,
            |wn| evaluate(ocp, x0, p, mode, wn),
            |e| merit(e, &bounds, nu_merit),
            phi0,
            step.predicted,
            settings,
        );
        match accepted {
            Some(wn) => {
                w = wn;
                multipliers = step.multipliers;
                if norm <= settings.tol_newton_switch || iteration >= settings.max_iter_gauss_newton
                {
                    newton = true;
                }
            }
            None => {
                return ended(
                    w,
                    ReferenceStatus::LineSearchFailure,
                    iteration,
                    &counts,
                    Some(lin.eval),
                );
            }
        }
    }
    let e = evaluate(ocp, x0, p, mode, &w);
    ended(
        w,
        ReferenceStatus::MaxIterations,
        settings.max_iter,
        &counts,
        Some(e),
    )
}

/// `true` when some hard input row holds with equality (to `1e-9`) at a move of `w`.
fn input_rows_active(rows: &[InputConstraintRow], w: &[f64], nu: usize) -> bool {
    w.chunks(nu.max(1)).any(|u| {
        rows.iter().any(|r| {
            let v: f64 = r.coeffs.iter().zip(u).map(|(a, b)| a * b).sum();
            (v - r.lo).abs() <= 1e-9 * (1.0 + r.lo.abs())
                || (v - r.hi).abs() <= 1e-9 * (1.0 + r.hi.abs())
        })
    })
}

/// Whether the problem data are valid for [`solve`]: dimensions, finite numbers, `Tc` in
/// range, non-negative weights and penalties, ordered bounds.
#[allow(clippy::too_many_arguments)]
fn valid_input(
    ocp: &dyn ReferenceOcp,
    x0: &[f64],
    p: &[f64],
    w_init: &[f64],
    wt: &Weights,
    bounds: &[ConstraintBound],
    inputs: &[InputConstraintRow],
    (u_lo, u_hi): (&[f64], &[f64]),
) -> bool {
    let hz = ocp.horizon();
    let nu = ocp.nu();
    let nw = nu * hz.tc;
    x0.len() == ocp.nx()
        && w_init.len() == nw
        && hz.n >= 1
        && hz.tc >= 1
        && hz.tc <= hz.n
        && hz.substeps >= 1
        && hz.dt.is_finite()
        && x0.iter().chain(p).chain(w_init).all(|v| v.is_finite())
        && wt.q.len() == ocp.ny()
        && wt.q_terminal.len() == ocp.ny()
        && wt.r.len() == nu
        && wt
            .q
            .iter()
            .chain(&wt.r)
            .chain(&wt.q_terminal)
            .all(|v| *v >= 0.0)
        && bounds.len() == ocp.nh()
        && bounds
            .iter()
            .all(|b| b.lo <= b.hi && b.soft.is_none_or(|(l1, l2)| l1 >= 0.0 && l2 >= 0.0))
        && (0..nu).all(|j| u_lo[j] <= u_hi[j])
        && inputs
            .iter()
            .all(|c| c.coeffs.len() == nu && c.lo <= c.hi && c.coeffs.iter().all(|a| a.is_finite()))
}

/// The QP step at `w`: with the exact Hessian when there is one, and with the Gauss–Newton
/// Hessian of `lin` when there is none or its QP fails. On a QP failure the Levenberg term
/// and clarabel's tolerance are raised (×100 each, 3 times); the polishing of `qp::solve_qp`
/// restores the accuracy whenever the active set is identified. Returns the step and whether
/// it used the exact Hessian, `None` when every QP failed.
#[allow(clippy::too_many_arguments)]
fn robust_qp_step(
    lin: &Linearization,
    exact: Option<&DMatrix<f64>>,
    bounds: &[ConstraintBound],
    inputs: &[InputConstraintRow],
    w: &[f64],
    (w_lo, w_hi): (&[f64], &[f64]),
    nu_merit: f64,
    settings: &ReferenceSettings,
) -> Option<(Step, bool)> {
    for (is_exact, hess) in exact
        .map(|h| (true, h))
        .into_iter()
        .chain(core::iter::once((false, &lin.hessian)))
    {
        let mut mu = settings.reg_min;
        let mut qp_tol = settings.tol_qp;
        for _ in 0..4 {
            if let Ok(s) = qp_step(
                lin, hess, bounds, inputs, w, w_lo, w_hi, mu, qp_tol, nu_merit, settings,
            ) {
                return Some((s, is_exact));
            }
            mu = (mu * 100.0).max(1e-8);
            qp_tol = (qp_tol * 100.0).min(1e-6);
        }
    }
    None
}

/// Backtracking from `α = 1` (`trial(α)` the clamped point, `evaluate` and `merit` its merit)
/// until the Armijo test against `phi0` and the QP's `predicted` decrease holds; `None` below
/// [`ReferenceSettings::tol_min_step`].
fn line_search(
    trial: &dyn Fn(f64) -> Vec<f64>,
    evaluate: impl Fn(&[f64]) -> Evaluation,
    merit: impl Fn(&Evaluation) -> f64,
    phi0: f64,
    predicted: f64,
    settings: &ReferenceSettings,
) -> Option<Vec<f64>> {
    let mut alpha = 1.0;
    while alpha >= settings.tol_min_step {
        let wn = trial(alpha);
        let en = evaluate(&wn);
        // Armijo, with a rounding allowance of 10 ulp of the merit: near the optimum the
        // decrease of a Gauss–Newton step (~H Δw², Δw ~ 1e-10) is far below the rounding
        // of J, and without the allowance the line search would reject the step forever.
        if finite(&en)
            && merit(&en)
                <= phi0
                    + settings.ls_armijo * alpha * predicted.min(0.0)
                    + 10.0 * f64::EPSILON * (1.0 + phi0.abs())
        {
            return Some(wn);
        }
        alpha *= settings.ls_backtrack;
    }
    None
}

/// The convergence test of [`solve`]: a step below `tol_step`, or a step below
/// `1e4 · tol_step` whose predicted decrease is below 10 ulp of the merit `phi0`
/// (ill-conditioned problems reach the rounding floor of the gradient before `tol_step`;
/// further iterations cannot lower J).
fn converged(norm: f64, predicted: f64, phi0: f64, settings: &ReferenceSettings) -> bool {
    let rounding = 10.0 * f64::EPSILON * (1.0 + phi0.abs());
    norm <= settings.tol_step || (norm <= 1e4 * settings.tol_step && predicted.abs() <= rounding)
}

/// What [`solve`] counts while it iterates, for its solution.
struct Counts {
    /// Clarabel iterations so far.
    qp_iterations: usize,
    /// SQP iterations with the exact Hessian so far.
    newton_iterations: usize,
    /// `‖Δw‖∞` of the last step computed.
    last_step: f64,
}

impl Counts {
    /// Nothing counted yet.
    fn new() -> Self {
        Self {
            qp_iterations: 0,
            newton_iterations: 0,
            last_step: f64::NAN,
        }
    }
}

/// The solution reported when [`solve`] ends with `status` at `w`: the cost, its parts, the
/// trajectory and outputs of `e` (NaN and empty without an evaluation).
fn ended(
    w: Vec<f64>,
    status: ReferenceStatus,
    iterations: usize,
    counts: &Counts,
    e: Option<Evaluation>,
) -> ReferenceSolution {
    let (cost, cost_parts, trajectory, outputs) = match e {
        Some(e) => (e.cost, e.parts, e.trajectory, e.outputs),
        None => (f64::NAN, CostParts::default(), Vec::new(), Vec::new()),
    };
    ReferenceSolution {
        w,
        cost,
        cost_parts,
        status,
        iterations,
        qp_iterations: counts.qp_iterations,
        newton_iterations: counts.newton_iterations,
        last_step: counts.last_step,
        trajectory,
        outputs,
    }
}
