//! Unit tests of the reference solver on small hand-written problems with known answers.

use super::condense::{evaluate, linearize};
use super::fd::{central_gradient, central_jacobian};
use super::solver::solve;
use super::*;
use nalgebra::{DMatrix, DVector};

/// `ẋ = A x + B u` (2 states, 1 input), optionally plus a pendulum term `−sin(x1)` in `ẋ2`;
/// outputs `y = [x1 − p0, x2]`; one constraint `h = x1`.
struct TestOcp {
    a: DMatrix<f64>,
    b: DMatrix<f64>,
    u_lo: f64,
    u_hi: f64,
    cons: ConstraintBound,
    pendulum: bool,
    horizon: Horizon,
}

impl TestOcp {
    fn linear() -> Self {
        Self {
            a: DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -0.5, -0.2]),
            b: DMatrix::from_row_slice(2, 1, &[0.0, 1.0]),
            u_lo: -100.0,
            u_hi: 100.0,
            cons: ConstraintBound {
                lo: f64::NEG_INFINITY,
                hi: f64::INFINITY,
                soft: Some((0.0, 0.0)),
            },
            pendulum: false,
            horizon: Horizon {
                n: 8,
                tc: 3,
                dt: 0.5,
                substeps: 4,
            },
        }
    }
}

impl ReferenceOcp for TestOcp {
    fn nx(&self) -> usize {
        2
    }
    fn nu(&self) -> usize {
        1
    }
    fn ny(&self) -> usize {
        2
    }
    fn nh(&self) -> usize {
        1
    }
    fn horizon(&self) -> Horizon {
        self.horizon
    }
    fn u_bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (vec![self.u_lo], vec![self.u_hi])
    }
    fn constraint_bounds(&self) -> Vec<ConstraintBound> {
        vec![self.cons]
    }
    fn dynamics(&self, x: &[f64], u: &[f64], _p: &[f64]) -> Vec<f64> {
        let xv = DVector::from_column_slice(x);
        let mut f = &self.a * xv + &self.b * u[0];
        if self.pendulum {
            f[1] -= x[0].sin();
        }
        f.as_slice().to_vec()
    }
    fn dynamics_jacobians(
        &self,
        x: &[f64],
        _u: &[f64],
        _p: &[f64],
    ) -> (DMatrix<f64>, DMatrix<f64>) {
        let mut a = self.a.clone();
        if self.pendulum {
            a[(1, 0)] -= x[0].cos();
        }
        (a, self.b.clone())
    }
    fn outputs(&self, x: &[f64], p: &[f64]) -> Vec<f64> {
        vec![x[0] - p[0], x[1]]
    }
    fn outputs_jacobian(&self, _x: &[f64], _p: &[f64]) -> DMatrix<f64> {
        DMatrix::identity(2, 2)
    }
    fn constraints(&self, x: &[f64], _p: &[f64]) -> Vec<f64> {
        vec![x[0]]
    }
    fn constraints_jacobian(&self, _x: &[f64], _p: &[f64]) -> DMatrix<f64> {
        DMatrix::from_row_slice(1, 2, &[1.0, 0.0])
    }
    fn weights(&self, mode: usize, _p: &[f64]) -> Weights {
        Weights {
            q: vec![10.0, if mode == 0 { 1.0 } else { 0.0 }],
            r: vec![0.1],
            q_terminal: vec![5.0, 5.0],
        }
    }
}

/// The closed-form condensed quadratic of the linear test problem, `J(w) = ½ wᵀ H w + gᵀ w + c`,
/// from the exact RK4 map of a linear ODE:
/// `x⁺ = T x + S u`, `T = Σ_{i≤4} (hA)^i / i!`, `S = h Σ_{i≤3} (hA)^i / (i+1)! · B`.
fn closed_form(
    ocp: &TestOcp,
    x0: &[f64],
    target: f64,
    mode: usize,
) -> (DMatrix<f64>, DVector<f64>) {
    let hz = ocp.horizon;
    let h = hz.dt / hz.substeps as f64;
    let ha = &ocp.a * h;
    let i2 = DMatrix::<f64>::identity(2, 2);
    let ha2 = &ha * &ha;
    let ha3 = &ha2 * &ha;
    let ha4 = &ha3 * &ha;
    let t = &i2 + &ha + &ha2 / 2.0 + &ha3 / 6.0 + &ha4 / 24.0;
    let s = (&i2 + &ha / 2.0 + &ha2 / 6.0 + &ha3 / 24.0) * &ocp.b * h;
    let nw = hz.tc;
    let wt = ocp.weights(mode, &[target]);
    // x_k = m x0 + nmat w (affine in w).
    let mut m = DVector::from_column_slice(x0);
    let mut nmat = DMatrix::<f64>::zeros(2, nw);
    let mut hess = DMatrix::<f64>::zeros(nw, nw);
    let mut grad = DVector::<f64>::zeros(nw);
    let yref = DVector::from_column_slice(&[target, 0.0]);
    for k in 0..hz.n {
        let mv = k.min(hz.tc - 1);
        hess[(mv, mv)] += 2.0 * wt.r[0];
        for _ in 0..hz.substeps {
            m = &t * m;
            nmat = &t * nmat;
            let mut col = nmat.column_mut(mv);
            col += &s.column(0);
        }
        let mut q = DMatrix::from_diagonal(&DVector::from_column_slice(&wt.q));
        if k + 1 == hz.n {
            q += DMatrix::from_diagonal(&DVector::from_column_slice(&wt.q_terminal));
        }
        hess += nmat.transpose() * &q * &nmat * 2.0;
        grad += nmat.transpose() * &q * (&m - &yref) * 2.0;
    }
    (hess, grad)
}

fn tight() -> ReferenceSettings {
    ReferenceSettings::default()
}

#[test]
fn linear_quadratic_matches_closed_form() {
    let ocp = TestOcp::linear();
    let x0 = [0.3, -0.2];
    for mode in [0, 1] {
        let (hess, grad) = closed_form(&ocp, &x0, 1.0, mode);
        let w_star = -hess.clone().cholesky().expect("H > 0").solve(&grad);
        let sol = solve(&ocp, &x0, &[1.0], mode, &[0.0; 3], &tight());
        assert_eq!(sol.status, ReferenceStatus::Solved);
        // Gauss–Newton is exact on a linear least-squares problem: one step, one check.
        assert!(sol.iterations <= 3, "iterations {}", sol.iterations);
        for i in 0..3 {
            assert!(
                (sol.w[i] - w_star[i]).abs() < 1e-9,
                "w[{i}] = {} vs {}",
                sol.w[i],
                w_star[i]
            );
        }
        // Cost: J(w) − J(0) = ½ wᵀHw + gᵀw exactly for the quadratic.
        let j0 = evaluate(&ocp, &x0, &[1.0], mode, &[0.0; 3]).cost;
        let dj = 0.5 * (w_star.transpose() * &hess * &w_star)[(0, 0)] + grad.dot(&w_star);
        assert!(((sol.cost - j0) - dj).abs() < 1e-10 * (1.0 + j0.abs()));
        assert!((sol.cost - sol.cost_parts.total()).abs() < 1e-12);
        assert_eq!(sol.trajectory.len(), 9);
        assert_eq!(sol.outputs.len(), 9);
    }
}

#[test]
fn box_constrained_satisfies_box_qp_kkt() {
    let mut ocp = TestOcp::linear();
    ocp.u_lo = -0.1;
    ocp.u_hi = 0.25;
    let x0 = [0.0, 0.0];
    let (hess, grad) = closed_form(&ocp, &x0, 2.0, 0);
    let sol = solve(&ocp, &x0, &[2.0], 0, &[0.0; 3], &tight());
    assert_eq!(sol.status, ReferenceStatus::Solved);
    let w = DVector::from_column_slice(&sol.w);
    let g = &hess * &w + &grad;
    let mut at_bound = 0;
    for i in 0..3 {
        assert!(sol.w[i] >= -0.1 && sol.w[i] <= 0.25);
        if (sol.w[i] - 0.25).abs() < 1e-9 {
            at_bound += 1;
            assert!(g[i] <= 1e-8, "upper bound: gradient {} must be ≤ 0", g[i]);
        } else if (sol.w[i] + 0.1).abs() < 1e-9 {
            at_bound += 1;
            assert!(g[i] >= -1e-8, "lower bound: gradient {} must be ≥ 0", g[i]);
        } else {
            assert!(g[i].abs() < 1e-7, "free: gradient {}", g[i]);
        }
    }
    assert!(
        at_bound >= 1,
        "the test must exercise an active bound: {:?}",
        sol.w
    );
}

/// Perturbation test of a (convex, piecewise quadratic) soft-constrained problem: no nearby
/// point in the box is better.
#[test]
fn soft_constraint_is_a_minimum_and_is_violated_a_little() {
    let mut ocp = TestOcp::linear();
    ocp.cons = ConstraintBound {
        lo: f64::NEG_INFINITY,
        hi: 0.3,
        soft: Some((1.0, 100.0)),
    };
    let x0 = [0.0, 0.0];
    let sol = solve(&ocp, &x0, &[1.0], 0, &[0.0; 3], &tight());
    assert_eq!(sol.status, ReferenceStatus::Solved);
    let e = evaluate(&ocp, &x0, &[1.0], 0, &sol.w);
    let max_violation = e.violations.iter().flatten().fold(0.0f64, |a, v| a.max(*v));
    assert!(
        max_violation > 1e-4 && max_violation < 0.1,
        "{max_violation}"
    );
    assert!(e.parts.soft[0] > 0.0);
    for i in 0..3 {
        for d in [-1e-4, 1e-4, -1e-2, 1e-2] {
            let mut w = sol.w.clone();
            w[i] += d;
            let j = evaluate(&ocp, &x0, &[1.0], 0, &w).cost;
            assert!(j >= sol.cost - 1e-12, "J({w:?}) = {j} < {}", sol.cost);
        }
    }
}

#[test]
fn hard_constraint_is_active_and_satisfied() {
    let mut ocp = TestOcp::linear();
    ocp.cons = ConstraintBound {
        lo: f64::NEG_INFINITY,
        hi: 0.3,
        soft: None,
    };
    let x0 = [0.0, 0.0];
    let sol = solve(&ocp, &x0, &[1.0], 0, &[0.0; 3], &tight());
    assert_eq!(sol.status, ReferenceStatus::Solved);
    let e = evaluate(&ocp, &x0, &[1.0], 0, &sol.w);
    let max_h = e
        .constraints
        .iter()
        .flatten()
        .fold(f64::MIN, |a, v| a.max(*v));
    assert!(e.hard_violation < 1e-9, "{}", e.hard_violation);
    assert!(
        (max_h - 0.3).abs() < 1e-7,
        "the constraint must be active: {max_h}"
    );
}

/// The nonlinear case: the solution is stationary for the exact cost (central differences of
/// `evaluate`, free components only), and Gauss–Newton needs several iterations.
#[test]
fn pendulum_solution_is_stationary() {
    let mut ocp = TestOcp::linear();
    ocp.pendulum = true;
    ocp.a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, -0.1]);
    ocp.u_lo = -1.0;
    ocp.u_hi = 1.0;
    let x0 = [0.2, 0.0];
    let p = [2.5];
    let sol = solve(&ocp, &x0, &p, 0, &[0.0; 3], &tight());
    assert_eq!(sol.status, ReferenceStatus::Solved, "{sol:?}");
    assert!(sol.iterations > 2);
    let grad = central_gradient(&sol.w, 1e-6, |w| evaluate(&ocp, &x0, &p, 0, w).cost);
    for (i, &g) in grad.iter().enumerate() {
        if sol.w[i] >= 1.0 - 1e-9 {
            assert!(g <= 1e-6, "{g}");
        } else if sol.w[i] <= -1.0 + 1e-9 {
            assert!(g >= -1e-6, "{g}");
        } else {
            assert!(g.abs() < 1e-6, "component {i}: gradient {g}");
        }
    }
}

#[test]
fn invalid_input_is_reported() {
    let ocp = TestOcp::linear();
    let sol = solve(&ocp, &[0.0], &[1.0], 0, &[0.0; 3], &tight());
    assert_eq!(sol.status, ReferenceStatus::InvalidInput);
    let sol = solve(&ocp, &[0.0, f64::NAN], &[1.0], 0, &[0.0; 3], &tight());
    assert_eq!(sol.status, ReferenceStatus::InvalidInput);
    let sol = solve(&ocp, &[0.0, 0.0], &[1.0], 0, &[0.0; 2], &tight());
    assert_eq!(sol.status, ReferenceStatus::InvalidInput);
}

/// The condensed sensitivities: the gradient of the smooth cost and the constraint Jacobians
/// of `linearize` against central differences of `evaluate` (pendulum, nonlinear).
#[test]
fn condensed_derivatives_match_central_differences() {
    let mut ocp = TestOcp::linear();
    ocp.pendulum = true;
    ocp.cons = ConstraintBound {
        lo: -1.0,
        hi: 0.4,
        soft: Some((1.0, 10.0)),
    };
    let x0 = [0.2, 0.1];
    let p = [1.5];
    let w = [0.3, -0.2, 0.7];
    let wt = ocp.weights(0, &p);
    let lin = linearize(&ocp, &x0, &p, &wt, 0, &w);
    // Row 0: the smooth cost; rows 1..=8: the constraint at x_1..x_8.
    let fd = central_jacobian(&w, 1e-6, |w| {
        let e = evaluate(&ocp, &x0, &p, 0, w);
        let smooth = e.cost - e.parts.soft.iter().sum::<f64>();
        std::iter::once(smooth)
            .chain(e.constraints.iter().map(|c| c[0]))
            .collect()
    });
    for i in 0..3 {
        let g = fd[(0, i)];
        assert!(
            (g - lin.gradient[i]).abs() < 1e-6 * (1.0 + g.abs()),
            "{g} vs {}",
            lin.gradient[i]
        );
        for k in 0..8 {
            let d = fd[(1 + k, i)];
            let s = lin.constraint_jacobians[k][(0, i)];
            assert!((d - s).abs() < 1e-7, "stage {k}, w{i}: {d} vs {s}");
        }
    }
    // The values of the linearisation are those of `evaluate`.
    assert_eq!(lin.eval, evaluate(&ocp, &x0, &p, 0, &w));
}

/// Gauss–Newton alone and Gauss–Newton + exact Hessian reach the same point: the Hessian
/// changes the path, not the fixed point.
#[test]
fn gauss_newton_and_newton_agree() {
    let mut ocp = TestOcp::linear();
    ocp.pendulum = true;
    ocp.a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, -0.1]);
    ocp.u_lo = -1.0;
    ocp.u_hi = 1.0;
    ocp.cons = ConstraintBound {
        lo: f64::NEG_INFINITY,
        hi: 1.8,
        soft: Some((1.0, 100.0)),
    };
    let x0 = [0.2, 0.0];
    let p = [2.5];
    let newton = solve(&ocp, &x0, &p, 0, &[0.0; 3], &tight());
    let gn_settings = ReferenceSettings {
        tol_newton_switch: -1.0,
        max_iter_gauss_newton: usize::MAX,
        ..tight()
    };
    let gn = solve(&ocp, &x0, &p, 0, &[0.0; 3], &gn_settings);
    assert_eq!(newton.status, ReferenceStatus::Solved, "{newton:?}");
    assert_eq!(gn.status, ReferenceStatus::Solved, "{gn:?}");
    assert_eq!(gn.newton_iterations, 0);
    for i in 0..3 {
        assert!(
            (newton.w[i] - gn.w[i]).abs() < 1e-8,
            "{:?} vs {:?}",
            newton.w,
            gn.w
        );
    }
    assert!((newton.cost - gn.cost).abs() < 1e-10 * newton.cost);
}
