//! The model side of the reference solver: RK4 with forward sensitivities, the cost of a
//! control sequence, and condensing into the Gauss–Newton model of the QP.

use super::{ConstraintBound, CostParts, Evaluation, Horizon, ReferenceOcp, Weights};
use nalgebra::{DMatrix, DVector};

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
pub(crate) fn rk4_step(
    ocp: &dyn ReferenceOcp,
    x: &[f64],
    u: &[f64],
    p: &[f64],
    h: f64,
) -> Vec<f64> {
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
pub(super) fn penalty(h: f64, b: &ConstraintBound) -> f64 {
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
/// If `x0.len() != nx` or `w.len() != nu · Tc` (the caller's misuse; [`solve`](crate::solve)
/// checks first).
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
    let (gradient, hessian, constraint_jacobians) = condense(ocp, x0, p, wt, w, true);
    Linearization {
        eval: evaluate(ocp, x0, p, mode, w),
        gradient,
        hessian,
        constraint_jacobians,
    }
}

/// The gradient `∇J(w)` and the constraint Jacobians `∂h(x_k)/∂w` of [`linearize`], without
/// the Gauss–Newton Hessian and the cost evaluation: what the finite-difference exact Hessian
/// differentiates (`2 nw` of these per Newton iteration), the same numbers as `linearize`'s.
pub(super) fn gradient_and_jacobians(
    ocp: &dyn ReferenceOcp,
    x0: &[f64],
    p: &[f64],
    wt: &Weights,
    w: &[f64],
) -> (DVector<f64>, Vec<DMatrix<f64>>) {
    let (gradient, _, constraint_jacobians) = condense(ocp, x0, p, wt, w, false);
    (gradient, constraint_jacobians)
}

/// The gradient, the Gauss–Newton Hessian (only with `gauss_newton`; zeros otherwise) and the
/// constraint Jacobians, from one integration with sensitivities.
fn condense(
    ocp: &dyn ReferenceOcp,
    x0: &[f64],
    p: &[f64],
    wt: &Weights,
    w: &[f64],
    gauss_newton: bool,
) -> (DVector<f64>, DMatrix<f64>, Vec<DMatrix<f64>>) {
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
            if gauss_newton {
                hessian += row.transpose() * row * (2.0 * qi);
            }
        }
        constraint_jacobians.push(ocp.constraints_jacobian(&x, p) * &phi);
    }
    (gradient, hessian, constraint_jacobians)
}
