//! Integration with sensitivities, condensing, cost, and the Gauss–Newton SQP.

use super::qp::{DenseQp, solve_qp};
use super::{
    ConstraintBound, CostParts, Evaluation, Horizon, InputConstraintRow, ReferenceOcp,
    ReferenceSettings, ReferenceSolution, ReferenceStatus, Weights,
};
use super::second_order::{Curvature, Problem, second_order_test};
use nalgebra::{DMatrix, DVector};

/// `true` when some hard input row holds with equality (to `1e-9`) at a move of `w`.
fn input_rows_active(rows: &[InputConstraintRow], w: &[f64], nu: usize) -> bool {
    w.chunks(nu.max(1)).any(|u| {
        rows.iter().any(|r| {
            let v: f64 = r.coeffs.iter().zip(u).map(|(a, b)| a * b).sum();
            (v - r.lo).abs() <= 1e-9 * (1.0 + r.lo.abs()) || (v - r.hi).abs() <= 1e-9 * (1.0 + r.hi.abs())
        })
    })
}

/// `x + h/6 (k1 + 2 k2 + 2 k3 + k4)`, the RK4 update shared by the value and the
/// sensitivity integrators so that both produce bit-identical states.
fn rk4_combine(x: &[f64], k: [&[f64]; 4], h: f64) -> Vec<f64> {
    (0..x.len())
        .map(|i| x[i] + h / 6.0 * (k[0][i] + 2.0 * k[1][i] + 2.0 * k[2][i] + k[3][i]))
        .collect()
}

/// `x + a k`.
fn axpy(x: &[f64], a: f64, k: &[f64]) -> Vec<f64> {
    x.iter().zip(k).map(|(xi, ki)| xi + a * ki).collect()
}

/// One classical RK4 step of length `h` with `u` held.
fn rk4_step(ocp: &dyn ReferenceOcp, x: &[f64], u: &[f64], p: &[f64], h: f64) -> Vec<f64> {
    let k1 = ocp.dynamics(x, u, p);
    let k2 = ocp.dynamics(&axpy(x, 0.5 * h, &k1), u, p);
    let k3 = ocp.dynamics(&axpy(x, 0.5 * h, &k2), u, p);
    let k4 = ocp.dynamics(&axpy(x, h, &k3), u, p);
    rk4_combine(x, [&k1, &k2, &k3, &k4], h)
}

/// One RK4 step that also carries `Φ = ∂x/∂w` (`nx × nw`) forward by the chain rule:
/// with `A_i = ∂f/∂x`, `B_i = ∂f/∂u` at stage `i`, and `E = ∂u/∂w` (the move `m` selected),
/// `dk1 = A1 Φ + B1 E`, `dk2 = A2 (Φ + h/2 dk1) + B2 E`, `dk3 = A3 (Φ + h/2 dk2) + B3 E`,
/// `dk4 = A4 (Φ + h dk3) + B4 E`, `Φ⁺ = Φ + h/6 (dk1 + 2 dk2 + 2 dk3 + dk4)`.
#[allow(clippy::too_many_arguments)]
fn rk4_step_sens(
    ocp: &dyn ReferenceOcp,
    x: &[f64],
    phi: &DMatrix<f64>,
    u: &[f64],
    m: usize,
    p: &[f64],
    h: f64,
) -> (Vec<f64>, DMatrix<f64>) {
    let nu = u.len();
    let stage = |xs: &[f64], phis: &DMatrix<f64>| -> (Vec<f64>, DMatrix<f64>) {
        let k = ocp.dynamics(xs, u, p);
        let (a, b) = ocp.dynamics_jacobians(xs, u, p);
        let mut dk = &a * phis;
        let mut cols = dk.columns_mut(m * nu, nu);
        cols += &b;
        (k, dk)
    };
    let (k1, d1) = stage(x, phi);
    let (k2, d2) = stage(&axpy(x, 0.5 * h, &k1), &(phi + &d1 * (0.5 * h)));
    let (k3, d3) = stage(&axpy(x, 0.5 * h, &k2), &(phi + &d2 * (0.5 * h)));
    let (k4, d4) = stage(&axpy(x, h, &k3), &(phi + &d3 * h));
    let x_next = rk4_combine(x, [&k1, &k2, &k3, &k4], h);
    let phi_next = phi + (d1 + d2 * 2.0 + d3 * 2.0 + d4) * (h / 6.0);
    (x_next, phi_next)
}

/// The input `u_k` applied on interval `k`: move `min(k, Tc − 1)`.
fn move_index(k: usize, hz: &Horizon) -> usize {
    k.min(hz.tc - 1)
}

/// Violation `max(0, lo − h, h − hi)`.
fn violation(h: f64, b: &ConstraintBound) -> f64 {
    (b.lo - h).max(h - b.hi).max(0.0)
}

/// Penalty `l1 s + l2 s²` of a soft constraint at value `h` (0 for a hard one).
fn penalty(h: f64, b: &ConstraintBound) -> f64 {
    match b.soft {
        Some((l1, l2)) => {
            let s = violation(h, b);
            l1 * s + l2 * s * s
        }
        None => 0.0,
    }
}

/// Cost, cost parts, trajectory, outputs and constraint values of the control sequence `w`
/// from `x0` in `mode` (see the module documentation for the cost).
///
/// # Panics
/// If `x0.len() != nx` or `w.len() != nu · Tc` (the caller's misuse; [`solve`] checks first).
pub fn evaluate(
    ocp: &dyn ReferenceOcp,
    x0: &[f64],
    p: &[f64],
    mode: usize,
    w: &[f64],
) -> Evaluation {
    let hz = ocp.horizon();
    let (nx, nu) = (ocp.nx(), ocp.nu());
    assert_eq!(x0.len(), nx, "x0 has the wrong length");
    assert_eq!(w.len(), nu * hz.tc, "w has the wrong length");
    let wt = ocp.weights(mode, p);
    let bounds = ocp.constraint_bounds();
    let h = hz.dt / hz.substeps as f64;
    let mut trajectory = vec![x0.to_vec()];
    let mut x = x0.to_vec();
    for k in 0..hz.n {
        let m = move_index(k, &hz);
        let u = &w[m * nu..(m + 1) * nu];
        for _ in 0..hz.substeps {
            x = rk4_step(ocp, &x, u, p, h);
        }
        trajectory.push(x.clone());
    }
    let outputs: Vec<Vec<f64>> = trajectory.iter().map(|x| ocp.outputs(x, p)).collect();
    let constraints: Vec<Vec<f64>> = trajectory[1..]
        .iter()
        .map(|x| ocp.constraints(x, p))
        .collect();
    let violations: Vec<Vec<f64>> = constraints
        .iter()
        .map(|hk| {
            hk.iter()
                .zip(&bounds)
                .map(|(v, b)| violation(*v, b))
                .collect()
        })
        .collect();
    let mut parts = CostParts {
        outputs: vec![0.0; ocp.ny()],
        inputs: vec![0.0; nu],
        terminal: vec![0.0; ocp.ny()],
        soft: vec![0.0; ocp.nh()],
    };
    for y in &outputs[1..] {
        for (i, yi) in y.iter().enumerate() {
            parts.outputs[i] += wt.q[i] * yi * yi;
        }
    }
    for (i, yi) in outputs[hz.n].iter().enumerate() {
        parts.terminal[i] = wt.q_terminal[i] * yi * yi;
    }
    for k in 0..hz.n {
        let m = move_index(k, &hz);
        for j in 0..nu {
            let uj = w[m * nu + j];
            parts.inputs[j] += wt.r[j] * uj * uj;
        }
    }
    let mut hard_violation: f64 = 0.0;
    for hk in &constraints {
        for (c, b) in bounds.iter().enumerate() {
            parts.soft[c] += penalty(hk[c], b);
            if b.soft.is_none() {
                hard_violation = hard_violation.max(violation(hk[c], b));
            }
        }
    }
    Evaluation {
        cost: parts.total(),
        parts,
        trajectory,
        outputs,
        constraints,
        violations,
        hard_violation,
    }
}

/// Everything the QP needs at an iterate: the values, the Gauss–Newton model of the smooth
/// cost and the linearised constraints, all as functions of `w` (condensed).
pub(super) struct Linearization {
    /// The values at `w`.
    pub(super) eval: Evaluation,
    /// Gradient of the smooth part of `J` (outputs, inputs, terminal), `nw`.
    pub(super) gradient: DVector<f64>,
    /// Gauss–Newton Hessian of the smooth part, `2 Σ Jᵀ diag(q) J`, `nw × nw`.
    pub(super) hessian: DMatrix<f64>,
    /// `∂h(x_k)/∂w` for `k = 1..N`, each `nh × nw`.
    pub(super) constraint_jacobians: Vec<DMatrix<f64>>,
}

/// Condensing: integrates with sensitivities and assembles the Gauss–Newton model.
pub(super) fn linearize(
    ocp: &dyn ReferenceOcp,
    x0: &[f64],
    p: &[f64],
    wt: &Weights,
    mode: usize,
    w: &[f64],
) -> Linearization {
    let hz = ocp.horizon();
    let (nx, nu) = (ocp.nx(), ocp.nu());
    let nw = nu * hz.tc;
    let h = hz.dt / hz.substeps as f64;
    let mut x = x0.to_vec();
    let mut phi = DMatrix::<f64>::zeros(nx, nw);
    let mut gradient = DVector::<f64>::zeros(nw);
    let mut hessian = DMatrix::<f64>::zeros(nw, nw);
    let mut constraint_jacobians = Vec::with_capacity(hz.n);
    for k in 0..hz.n {
        let m = move_index(k, &hz);
        let u = &w[m * nu..(m + 1) * nu];
        // Input cost r_j u_{k,j}² at k (x-independent).
        for j in 0..nu {
            gradient[m * nu + j] += 2.0 * wt.r[j] * u[j];
            hessian[(m * nu + j, m * nu + j)] += 2.0 * wt.r[j];
        }
        for _ in 0..hz.substeps {
            let (xn, phin) = rk4_step_sens(ocp, &x, &phi, u, m, p, h);
            x = xn;
            phi = phin;
        }
        // Stage (and at k + 1 = N terminal) output cost at x_{k+1}.
        let y = ocp.outputs(&x, p);
        let jy = ocp.outputs_jacobian(&x, p) * &phi;
        for (i, yi) in y.iter().enumerate() {
            let mut qi = wt.q[i];
            if k + 1 == hz.n {
                qi += wt.q_terminal[i];
            }
            if qi == 0.0 {
                continue;
            }
            let row = jy.row(i);
            gradient += row.transpose() * (2.0 * qi * yi);
            hessian += row.transpose() * row * (2.0 * qi);
        }
        constraint_jacobians.push(ocp.constraints_jacobian(&x, p) * &phi);
    }
    Linearization {
        eval: evaluate(ocp, x0, p, mode, w),
        gradient,
        hessian,
        constraint_jacobians,
    }
}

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
    let sol = solve_qp(&qp, qp_tol, settings.qp_max_iterations).map_err(|_| ())?;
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
    mode: usize,
    w: &[f64],
    lin: &Linearization,
    multipliers: &[f64],
    w_lo: &[f64],
    w_hi: &[f64],
    settings: &ReferenceSettings,
) -> Option<DMatrix<f64>> {
    let nw = w.len();
    let nh = ocp.nh();
    let grad_l = |l: &Linearization| -> DVector<f64> {
        let mut g = l.gradient.clone();
        for (k, jac) in l.constraint_jacobians.iter().enumerate() {
            for c in 0..nh {
                let m = multipliers[k * nh + c];
                if m != 0.0 {
                    g += jac.row(c).transpose() * m;
                }
            }
        }
        g
    };
    let h = settings.hessian_fd_step;
    let mut wm = DMatrix::<f64>::zeros(nw, nw);
    for j in 0..nw {
        let mut wp = w.to_vec();
        let mut wn = w.to_vec();
        wp[j] += h;
        wn[j] -= h;
        let gp = grad_l(&linearize(ocp, x0, p, wt, mode, &wp));
        let gn = grad_l(&linearize(ocp, x0, p, wt, mode, &wn));
        wm.set_column(j, &((gp - gn) / (2.0 * h)));
    }
    let wm = (&wm + wm.transpose()) * 0.5;
    if wm.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let g0 = grad_l(lin);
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
/// 3. backtrack `α ← backtrack · α` from 1 until
///    `merit(w + αΔw) ≤ merit(w) + armijo · α · predicted`;
/// 4. stop with [`ReferenceStatus::Solved`] once `‖Δw‖∞ ≤ step_tol` (the tiny step is still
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
    let valid = x0.len() == ocp.nx()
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
        && inputs.iter().all(|c| {
            c.coeffs.len() == nu && c.lo <= c.hi && c.coeffs.iter().all(|a| a.is_finite())
        });
    let mut w = clamp(w_init);
    let fail = |w: Vec<f64>,
                status,
                iterations,
                counts: (usize, usize),
                last_step,
                e: Option<Evaluation>| {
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
            qp_iterations: counts.0,
            newton_iterations: counts.1,
            last_step,
            trajectory,
            outputs,
        }
    };
    if !valid {
        return fail(w, ReferenceStatus::InvalidInput, 0, (0, 0), f64::NAN, None);
    }
    let mut nu_merit = 0.0;
    let mut qp_iterations = 0;
    let mut newton = false;
    let mut newton_iterations = 0;
    let mut multipliers = vec![0.0; hz.n * bounds.len()];
    let mut last_step = f64::NAN;
    let mut escapes = 0;
    for iteration in 1..=settings.max_iterations {
        let lin = linearize(ocp, x0, p, &wt, mode, &w);
        if !finite(&lin.eval)
            || lin.gradient.iter().any(|v| !v.is_finite())
            || lin.hessian.iter().any(|v| !v.is_finite())
        {
            let e = lin.eval;
            return fail(
                w,
                ReferenceStatus::NonFinite,
                iteration,
                (qp_iterations, newton_iterations),
                last_step,
                Some(e),
            );
        }
        // The model Hessian: Gauss–Newton, or in the Newton phase the safeguarded exact
        // Lagrangian Hessian, with Gauss–Newton as the fallback when its QP fails.
        let exact = if newton {
            exact_hessian(
                ocp,
                x0,
                p,
                &wt,
                mode,
                &w,
                &lin,
                &multipliers,
                &w_lo,
                &w_hi,
                settings,
            )
        } else {
            None
        };
        let mut step = None;
        for (is_exact, hess) in exact
            .iter()
            .map(|h| (true, h))
            .chain(core::iter::once((false, &lin.hessian)))
        {
            // On a QP failure: raise the Levenberg term and relax clarabel's tolerance (×100
            // each, 3 times); the polishing of `qp::solve_qp` restores the accuracy whenever
            // the active set is identified.
            let mut mu = settings.levenberg;
            let mut qp_tol = settings.qp_tol;
            for _ in 0..4 {
                if let Ok(s) = qp_step(
                    &lin, hess, &bounds, &inputs, &w, &w_lo, &w_hi, mu, qp_tol, nu_merit, settings,
                ) {
                    step = Some(s);
                    break;
                }
                mu = (mu * 100.0).max(1e-8);
                qp_tol = (qp_tol * 100.0).min(1e-6);
            }
            if step.is_some() {
                newton_iterations += usize::from(is_exact);
                break;
            }
        }
        let Some(step) = step else {
            let e = lin.eval;
            return fail(
                w,
                ReferenceStatus::QpFailure,
                iteration,
                (qp_iterations, newton_iterations),
                last_step,
                Some(e),
            );
        };
        qp_iterations += step.qp_iterations;
        if step.hard_multiplier > 0.0 {
            nu_merit = f64::max(nu_merit, 2.0 * step.hard_multiplier);
        }
        let norm = step.dw.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        last_step = norm;
        let phi0 = merit(&lin.eval, &bounds, nu_merit);
        let trial = |alpha: f64| -> Vec<f64> {
            clamp(
                &(0..nw)
                    .map(|i| w[i] + alpha * step.dw[i])
                    .collect::<Vec<_>>(),
            )
        };
        // Converged: a step below `step_tol`, or a step below `1e4 · step_tol` whose predicted
        // decrease is below 10 ulp of the merit (ill-conditioned problems reach the rounding
        // floor of the gradient before `step_tol`; further iterations cannot lower J).
        let rounding = 10.0 * f64::EPSILON * (1.0 + phi0.abs());
        if norm <= settings.step_tol
            || (norm <= 1e4 * settings.step_tol && step.predicted.abs() <= rounding)
        {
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
                match second_order_test(
                    &pb,
                    &w,
                    &step.multipliers,
                    phi0,
                    nu_merit,
                    rows_active,
                    escape,
                    settings,
                ) {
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
            return ReferenceSolution {
                w: w_final,
                cost: e.cost,
                cost_parts: e.parts,
                status,
                iterations: iteration,
                qp_iterations,
                newton_iterations,
                last_step,
                trajectory: e.trajectory,
                outputs: e.outputs,
            };
        }
        let mut alpha = 1.0;
        let mut accepted = None;
        while alpha >= settings.min_step_length {
            let wn = trial(alpha);
            let en = evaluate(ocp, x0, p, mode, &wn);
            // Armijo, with a rounding allowance of 10 ulp of the merit: near the optimum the
            // decrease of a Gauss–Newton step (~H Δw², Δw ~ 1e-10) is far below the rounding
            // of J, and without the allowance the line search would reject the step forever.
            if finite(&en)
                && merit(&en, &bounds, nu_merit)
                    <= phi0
                        + settings.armijo * alpha * step.predicted.min(0.0)
                        + 10.0 * f64::EPSILON * (1.0 + phi0.abs())
            {
                accepted = Some(wn);
                break;
            }
            alpha *= settings.backtrack;
        }
        match accepted {
            Some(wn) => {
                w = wn;
                multipliers = step.multipliers;
                if norm <= settings.newton_switch || iteration >= settings.newton_after {
                    newton = true;
                }
            }
            None => {
                let e = lin.eval;
                return fail(
                    w,
                    ReferenceStatus::LineSearchFailure,
                    iteration,
                    (qp_iterations, newton_iterations),
                    last_step,
                    Some(e),
                );
            }
        }
    }
    let e = evaluate(ocp, x0, p, mode, &w);
    fail(
        w,
        ReferenceStatus::MaxIterations,
        settings.max_iterations,
        (qp_iterations, newton_iterations),
        last_step,
        Some(e),
    )
}
