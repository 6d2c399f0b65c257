//! A dense convex QP handed to `clarabel`:
//! `min ½ zᵀ P z + qᵀ z  s.t.  A_eq z = b_eq,  A_in z ≤ b_in`.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use nalgebra::{DMatrix, DVector};

/// One QP in dense form (rows stored densely; the problems are small).
pub(super) struct DenseQp {
    /// Symmetric Hessian (`n × n`); only its upper triangle is passed on.
    pub p: DMatrix<f64>,
    /// Linear term (`n`).
    pub q: Vec<f64>,
    /// Equality rows `(a, b)`: `aᵀ z = b`.
    pub eq: Vec<(Vec<f64>, f64)>,
    /// Inequality rows `(a, b)`: `aᵀ z ≤ b`.
    pub ineq: Vec<(Vec<f64>, f64)>,
}

/// A solved QP.
pub(super) struct QpSolution {
    /// Primal solution.
    pub z: Vec<f64>,
    /// Multipliers of the inequality rows (≥ 0), in order.
    pub y_ineq: Vec<f64>,
    /// Clarabel iterations.
    pub iterations: usize,
}

/// CSC of a dense matrix, dropping exact zeros; `upper` keeps only `i ≤ j`.
fn to_csc(m: &DMatrix<f64>, upper: bool) -> CscMatrix<f64> {
    let mut colptr = vec![0usize];
    let mut rowval = Vec::new();
    let mut nzval = Vec::new();
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            if upper && i > j {
                break;
            }
            let v = m[(i, j)];
            if v != 0.0 {
                rowval.push(i);
                nzval.push(v);
            }
        }
        colptr.push(rowval.len());
    }
    CscMatrix::new(m.nrows(), m.ncols(), colptr, rowval, nzval)
}

/// Solves `qp` with clarabel at tolerance `tol` (gap, feasibility); accepts `Solved` and
/// `AlmostSolved`, otherwise returns the clarabel status as text.
pub(super) fn solve_qp(qp: &DenseQp, tol: f64, max_iter: u32) -> Result<QpSolution, String> {
    let n = qp.q.len();
    let m_eq = qp.eq.len();
    let m = m_eq + qp.ineq.len();
    let mut a = DMatrix::<f64>::zeros(m, n);
    let mut b = vec![0.0; m];
    for (r, (row, rhs)) in qp.eq.iter().chain(qp.ineq.iter()).enumerate() {
        for (j, v) in row.iter().enumerate() {
            a[(r, j)] = *v;
        }
        b[r] = *rhs;
    }
    let mut cones = Vec::new();
    if m_eq > 0 {
        cones.push(SupportedConeT::ZeroConeT(m_eq));
    }
    if !qp.ineq.is_empty() {
        cones.push(SupportedConeT::NonnegativeConeT(qp.ineq.len()));
    }
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .max_iter(max_iter)
        .tol_gap_abs(tol)
        .tol_gap_rel(tol)
        .tol_feas(tol)
        .tol_ktratio(tol.sqrt())
        .build()
        .map_err(|e| format!("clarabel settings: {e:?}"))?;
    let p = to_csc(&qp.p, true);
    let a_csc = to_csc(&a, false);
    let mut solver = DefaultSolver::new(&p, &qp.q, &a_csc, &b, &cones, settings)
        .map_err(|e| format!("clarabel setup: {e:?}"))?;
    solver.solve();
    let sol = &solver.solution;
    match sol.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {}
        other => return Err(format!("clarabel: {other:?}")),
    }
    if sol.x.iter().any(|v| !v.is_finite()) {
        return Err(String::from("clarabel: non-finite solution"));
    }
    let (z, y_ineq) = polish(qp, &sol.x, &sol.z[m_eq..])
        .unwrap_or_else(|| (sol.x.clone(), sol.z[m_eq..].to_vec()));
    Ok(QpSolution {
        z,
        y_ineq,
        iterations: sol.iterations as usize,
    })
}

/// Active-set polishing of an interior-point solution. An interior-point method stops at a
/// small but non-zero barrier parameter, so its iterate sits ~`tol`-ish inside active bounds;
/// that noise would stop the SQP steps from ever dropping below `1e-10`. Guess the active
/// inequalities as the rows whose multiplier exceeds their slack, solve the equality-constrained
/// KKT system `[P Aᵀ; A 0] [z; y] = [−q; b]` exactly (LU), and accept the result only if it is
/// primal feasible and dual feasible (`y ≥ 0`) to `1e-10` relative; otherwise `None` and the
/// interior-point solution is used as it is.
fn polish(qp: &DenseQp, z_ip: &[f64], y_ip: &[f64]) -> Option<(Vec<f64>, Vec<f64>)> {
    let n = qp.q.len();
    let dot = |a: &[f64], z: &[f64]| a.iter().zip(z).map(|(x, y)| x * y).sum::<f64>();
    let active: Vec<usize> = (0..qp.ineq.len())
        .filter(|&i| {
            let (a, b) = &qp.ineq[i];
            y_ip[i] > b - dot(a, z_ip)
        })
        .collect();
    let rows: Vec<&(Vec<f64>, f64)> = qp
        .eq
        .iter()
        .chain(active.iter().map(|&i| &qp.ineq[i]))
        .collect();
    let m = rows.len();
    let mut k = DMatrix::<f64>::zeros(n + m, n + m);
    let mut rhs = DVector::<f64>::zeros(n + m);
    k.view_mut((0, 0), (n, n)).copy_from(&qp.p);
    for (r, (a, b)) in rows.iter().enumerate() {
        for j in 0..n {
            k[(n + r, j)] = a[j];
            k[(j, n + r)] = a[j];
        }
        rhs[n + r] = *b;
    }
    for j in 0..n {
        rhs[j] = -qp.q[j];
    }
    let sol = k.clone().lu().solve(&rhs)?;
    if sol.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let scale = 1.0 + rhs.amax() + qp.p.amax();
    if (&k * &sol - &rhs).amax() > 1e-10 * scale * (1.0 + sol.amax()) {
        return None;
    }
    let z: Vec<f64> = sol.as_slice()[..n].to_vec();
    let mut y_ineq = vec![0.0; qp.ineq.len()];
    for (r, &i) in active.iter().enumerate() {
        let y = sol[n + qp.eq.len() + r];
        if y < -1e-10 * scale {
            return None;
        }
        y_ineq[i] = y.max(0.0);
    }
    for (a, b) in &qp.ineq {
        if dot(a, &z) - b > 1e-10 * (1.0 + b.abs()) {
            return None;
        }
    }
    Some((z, y_ineq))
}
