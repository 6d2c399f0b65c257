//! A first-order KKT checker for the condensed, move-blocked OCP of a spec that is neither
//! solver: a third code path for the differential tests of the generated controller against
//! [`solve`](crate::solve).
//!
//! It sees the problem only through the spec interpreter's *values*
//! (`tsov_model_spec::eval`): its own forward simulation (classical RK4, the spec's substeps),
//! central differences ([`crate::fd`]; second-order one-sided ones into the box for an input at
//! a bound) of the smooth cost `J_s(w)` and of the constraint values `h(x_k(w))`, and a small
//! non-negative least-squares fit of the multipliers. No Jacobian of the model, no
//! sensitivity, no condensing and no QP of either solver is used.
//!
//! # The problem checked
//!
//! With explicit slacks (one per soft constraint and stage `k = 1..N`):
//!
//! ```text
//! min_{w, s}  J_s(w) + Σ (l1 s + l2 s²)
//! s.t.  lo_w ≤ w ≤ hi_w,  s ≥ 0,
//!       soft:  h(x_k(w)) + s ≥ lo,   h(x_k(w)) − s ≤ hi   (finite sides),
//!       hard:  lo ≤ h(x_k(w)) ≤ hi,
//! ```
//!
//! where `J_s = Σ_{k=1..N} qᵀ y(x_k)² + Σ_{k=0..N−1} rᵀ u_k² + q_Tᵀ y(x_N)²`. For a candidate
//! `w` the slacks are the violations, `s = max(0, lo − h, h − hi)` (the optimal `s` for that
//! `w`), so the slack constraints hold by construction.
//!
//! # Multipliers
//!
//! With `L = J_s + Σ(l1 s + l2 s²) − Σ λ_lo (h + s − lo) − Σ λ_hi (hi − h + s) − Σ μ s
//! − Σ ν_lo (w − lo_w) − Σ ν_hi (hi_w − w)` (hard constraints: the same without `s`), every
//! multiplier `≥ 0` is fitted at once by non-negative least squares (Lawson–Hanson) on the
//! stacked residual `[∇_w L; ∇_s L; g_i · m_i]`: stationarity and complementarity (`g_i ≥ 0` the
//! value of the constraint of multiplier `m_i`) together, so a multiplier on a far-from-active
//! constraint is pushed to 0 and one on an active constraint is free.
use tsov_model_spec::Evaluator;
use tsov_model_spec::spec::ModelSpec;

use crate::fd::{self, Scheme};
use crate::{DMatrix, DVector};

/// Default central-difference step on `w` (absolute; inputs are `O(0.1–1)`).
///
/// Central differences err by `~h² |J'''| / 6` (truncation) plus `~ε_J / h` (rounding, with
/// `ε_J ~ 1e-13` the absolute rounding of a 150-step RK4 cost of size `~10²`). `h = 1e-5`
/// balances both at `~1e-8`, far below what a non-stationary point shows (a `1e-3` move off
/// the fish optimum gives a residual `> 1e-1`).
pub const DEFAULT_FD_STEP: f64 = 1e-5;

/// The first-order KKT residuals at a candidate `w` (all `≥ 0`; 0 at an exact KKT point).
#[derive(Clone, Debug, PartialEq)]
pub struct KktReport {
    /// `‖∇_{(w,s)} L‖∞` at the fitted multipliers (cost units per unit of `w` or `s`).
    pub stationarity: f64,
    /// `max_i |g_i · m_i|` over every inequality (cost units).
    pub complementarity: f64,
    /// Largest violation of the input box or of a hard constraint (the slack constraints hold
    /// by construction).
    pub feasibility: f64,
    /// `‖∇J_s‖∞`, for judging `stationarity` relative to the size of the gradient.
    pub gradient_norm: f64,
    /// The smooth cost `J_s(w)` plus the penalties: the total cost `J(w)`.
    pub cost: f64,
    /// The soft-constraint slacks `s` (violations), stage-major (`k = 1..N`, then constraint).
    pub slacks: Vec<f64>,
}

impl KktReport {
    /// The largest of stationarity, complementarity and feasibility: the multipliers are
    /// fitted to make stationarity and complementarity small together, so a non-KKT point may
    /// show up in either.
    pub fn residual(&self) -> f64 {
        self.stationarity
            .max(self.complementarity)
            .max(self.feasibility)
    }

    /// [`Self::residual`] relative to `max(1, ‖∇J_s‖∞)`: the number to compare with a
    /// tolerance (the tests use `1e-6`; the reference optima of the fish give `≤ 1e-9`).
    pub fn relative_residual(&self) -> f64 {
        self.residual() / self.gradient_norm.max(1.0)
    }
}

/// The problem as the checker sees it: the spec's interpreter and its data.
struct Problem<'a> {
    spec: &'a ModelSpec,
    ev: Evaluator<'a>,
    x0: &'a [f64],
    p: &'a [f64],
    q: Vec<f64>,
    r: Vec<f64>,
    qt: Vec<f64>,
}

impl Problem<'_> {
    /// `x_0..x_N` by classical RK4 (`substeps` steps of `dt / substeps` per interval, input
    /// `w[min(k, Tc − 1)]` held on interval `k`).
    fn simulate(&self, w: &[f64]) -> Vec<Vec<f64>> {
        let hz = &self.spec.horizon;
        let nu = self.spec.inputs.len();
        let h = hz.dt / hz.substeps as f64;
        let f = |x: &[f64], u: &[f64]| self.ev.dynamics(x, u, self.p);
        let mut xs = vec![self.x0.to_vec()];
        let mut x = self.x0.to_vec();
        for k in 0..hz.n {
            let m = k.min(hz.tc - 1);
            let u = &w[m * nu..(m + 1) * nu];
            for _ in 0..hz.substeps {
                let k1 = f(&x, u);
                let x2: Vec<f64> = (0..x.len()).map(|i| x[i] + 0.5 * h * k1[i]).collect();
                let k2 = f(&x2, u);
                let x3: Vec<f64> = (0..x.len()).map(|i| x[i] + 0.5 * h * k2[i]).collect();
                let k3 = f(&x3, u);
                let x4: Vec<f64> = (0..x.len()).map(|i| x[i] + h * k3[i]).collect();
                let k4 = f(&x4, u);
                for i in 0..x.len() {
                    x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
                }
            }
            xs.push(x.clone());
        }
        xs
    }

    /// `(J_s(w), h(x_1..x_N) stage-major)`.
    fn values(&self, w: &[f64]) -> (f64, Vec<f64>) {
        let hz = &self.spec.horizon;
        let nu = self.spec.inputs.len();
        let xs = self.simulate(w);
        let mut j = 0.0;
        let mut h = Vec::new();
        for (k, x) in xs.iter().enumerate().skip(1) {
            let y = self.ev.outputs(x, self.p);
            for (i, yi) in y.iter().enumerate() {
                j += self.q[i] * yi * yi;
                if k == hz.n {
                    j += self.qt[i] * yi * yi;
                }
            }
            h.extend(self.ev.constraints(x, self.p));
        }
        for k in 0..hz.n {
            let m = k.min(hz.tc - 1);
            for jdx in 0..nu {
                let u = w[m * nu + jdx];
                j += self.r[jdx] * u * u;
            }
        }
        (j, h)
    }
}

/// [`check_kkt_with_step`] with [`DEFAULT_FD_STEP`].
pub fn check_kkt(spec: &ModelSpec, x0: &[f64], p: &[f64], mode: usize, w: &[f64]) -> KktReport {
    check_kkt_with_step(spec, x0, p, mode, w, DEFAULT_FD_STEP)
}

/// Checks the first-order KKT conditions of the spec's condensed OCP (from `x0`, parameters
/// `p`, cost mode `mode`) at the flattened moves `w` (`nu · Tc` numbers), differentiating by
/// central differences (one-sided into the box for a move at a bound) with step `fd_step` on
/// each component of `w`.
///
/// # Panics
/// If `w.len() != nu · Tc` or `x0.len() != nx`.
pub fn check_kkt_with_step(
    spec: &ModelSpec,
    x0: &[f64],
    p: &[f64],
    mode: usize,
    w: &[f64],
    fd_step: f64,
) -> KktReport {
    let ev = Evaluator::new(spec);
    let (q, r, qt) = ev.weights(mode, p);
    let nu = spec.inputs.len();
    let nw = nu * spec.horizon.tc;
    assert_eq!(w.len(), nw, "w must have nu · Tc entries");
    assert_eq!(x0.len(), spec.states.len(), "x0 must have nx entries");
    let prob = Problem {
        spec,
        ev,
        x0,
        p,
        q,
        r,
        qt,
    };
    let (js, h) = prob.values(w);
    let nc = spec.constraints.len();
    let n_h = h.len();
    // Differences of J_s and of every h(x_k): central for an input inside its box; one-sided
    // into the box, second order, for an input at a bound. At a bound only the derivative into
    // the box matters, and the cost may have a kink there (e.g. an atan2 branch cut crossed
    // just outside), which a central difference would average into a meaningless slope.
    let lo_w: Vec<f64> = (0..nw).map(|i| spec.inputs[i % nu].lo).collect();
    let hi_w: Vec<f64> = (0..nw).map(|i| spec.inputs[i % nu].hi).collect();
    let scheme = |i: usize| {
        if w[i] <= lo_w[i] {
            Scheme::Forward
        } else if w[i] >= hi_w[i] {
            Scheme::Backward
        } else {
            Scheme::Central
        }
    };
    // Row 0: J_s; rows 1..: h(x_k), stage-major.
    let d = fd::jacobian(w, fd_step, scheme, |ws| {
        let (j, h) = prob.values(ws);
        std::iter::once(j).chain(h).collect()
    });
    let grad: Vec<f64> = d.row(0).iter().copied().collect();
    let jac = d.rows(1, n_h).into_owned();
    // Slacks and the total cost.
    let cons = |row: usize| &spec.constraints[row % nc];
    let mut slacks = Vec::new();
    let mut slack_of = vec![None; n_h];
    let mut cost = js;
    let mut feasibility: f64 = 0.0;
    for row in 0..n_h {
        let c = cons(row);
        let viol = (c.lo - h[row]).max(h[row] - c.hi).max(0.0);
        match c.soft {
            Some((l1, l2)) => {
                slack_of[row] = Some(slacks.len());
                slacks.push(viol);
                cost += l1 * viol + l2 * viol * viol;
            }
            None => feasibility = feasibility.max(viol),
        }
    }
    for i in 0..nw {
        feasibility = feasibility.max(lo_w[i] - w[i]).max(w[i] - hi_w[i]);
    }
    let ns = slacks.len();
    // Stationarity residual = b + A m, rows [w (nw); s (ns)]; one column per multiplier, with
    // the value g ≥ 0 of its constraint.
    let mut b = vec![0.0; nw + ns];
    b[..nw].copy_from_slice(&grad);
    for (row, slack) in slack_of.iter().enumerate() {
        if let (Some(si), Some((l1, l2))) = (*slack, cons(row).soft) {
            b[nw + si] = l1 + 2.0 * l2 * slacks[si];
        }
    }
    let mut columns: Vec<(Vec<f64>, f64)> = Vec::new();
    for i in 0..nw {
        if lo_w[i].is_finite() {
            let mut a = vec![0.0; nw + ns];
            a[i] = -1.0;
            columns.push((a, (w[i] - lo_w[i]).max(0.0)));
        }
        if hi_w[i].is_finite() {
            let mut a = vec![0.0; nw + ns];
            a[i] = 1.0;
            columns.push((a, (hi_w[i] - w[i]).max(0.0)));
        }
    }
    for row in 0..n_h {
        let c = cons(row);
        let s = slack_of[row].map_or(0.0, |si| slacks[si]);
        for (finite, sign, g) in [
            (c.lo.is_finite(), -1.0, h[row] + s - c.lo),
            (c.hi.is_finite(), 1.0, c.hi - h[row] + s),
        ] {
            if !finite {
                continue;
            }
            let mut a = vec![0.0; nw + ns];
            for i in 0..nw {
                a[i] = sign * jac[(row, i)];
            }
            if let Some(si) = slack_of[row] {
                a[nw + si] = -1.0;
            }
            columns.push((a, g.max(0.0)));
        }
        if let Some(si) = slack_of[row] {
            let mut a = vec![0.0; nw + ns];
            a[nw + si] = -1.0;
            columns.push((a, s));
        }
    }
    let (stationarity, complementarity) = fit_multipliers(&b, &columns);
    KktReport {
        stationarity,
        complementarity,
        feasibility,
        gradient_norm: grad.iter().fold(0.0, |a: f64, v| a.max(v.abs())),
        cost,
        slacks,
    }
}

/// Fits every multiplier `m ≥ 0` at once (module docs) to the stationarity residual
/// `b + A m` (rows `[w; s]`, `b.len()` of them) and the complementarity products `g · m`, with
/// one `(column of A, g)` per multiplier; returns `(‖b + A m‖∞, max |g · m|)` at the fit.
fn fit_multipliers(b: &[f64], columns: &[(Vec<f64>, f64)]) -> (f64, f64) {
    // NNLS: min ‖M m − t‖ with M = [A; diag(g)], t = [−b; 0].
    let nm = columns.len();
    let rows = b.len() + nm;
    let mut mat = DMatrix::<f64>::zeros(rows, nm);
    for (j, (a, g)) in columns.iter().enumerate() {
        for (i, v) in a.iter().enumerate() {
            mat[(i, j)] = *v;
        }
        mat[(b.len() + j, j)] = *g;
    }
    let mut t = DVector::<f64>::zeros(rows);
    for (ti, bi) in t.iter_mut().zip(b) {
        *ti = -bi;
    }
    let m = nnls(&mat, &t);
    let mut stationarity: f64 = 0.0;
    for (i, bi) in b.iter().enumerate() {
        let ri = bi + (0..nm).map(|j| mat[(i, j)] * m[j]).sum::<f64>();
        stationarity = stationarity.max(ri.abs());
    }
    let complementarity = columns
        .iter()
        .zip(m.iter())
        .map(|((_, g), mj)| (g * mj).abs())
        .fold(0.0, f64::max);
    (stationarity, complementarity)
}

/// Lawson–Hanson non-negative least squares: `argmin_{m ≥ 0} ‖A m − t‖₂`.
///
/// The columns are scaled to unit norm first (the multipliers of box rows and of constraint
/// rows differ by orders of magnitude); the passive-set least-squares problems are solved by
/// SVD with singular values below `1e-12 σ_max` dropped (a pseudo-inverse, so dependent
/// columns, e.g. a slack bound and its constraint both active, are handled). A column enters
/// when its gradient exceeds `1e-12 ‖t‖₂`.
pub fn nnls(a: &DMatrix<f64>, t: &DVector<f64>) -> Vec<f64> {
    let n = a.ncols();
    let norms: Vec<f64> = (0..n)
        .map(|j| {
            let c = a.column(j).norm();
            if c > 0.0 { c } else { 1.0 }
        })
        .collect();
    let mut a_s = a.clone();
    for (j, nj) in norms.iter().enumerate() {
        let mut col = a_s.column_mut(j);
        col /= *nj;
    }
    let mut x = vec![0.0; n];
    let mut passive = vec![false; n];
    let tol = 1e-12 * t.norm().max(f64::MIN_POSITIVE);
    let solve_passive = |passive: &[bool]| -> Vec<f64> {
        let idx: Vec<usize> = (0..n).filter(|&j| passive[j]).collect();
        let mut sub = DMatrix::<f64>::zeros(a_s.nrows(), idx.len());
        for (c, &j) in idx.iter().enumerate() {
            sub.set_column(c, &a_s.column(j));
        }
        let svd = sub.svd(true, true);
        let cutoff = 1e-12 * svd.singular_values.amax();
        let sol = svd
            .solve(t, cutoff)
            .unwrap_or_else(|_| DVector::zeros(idx.len()));
        let mut z = vec![0.0; n];
        for (c, &j) in idx.iter().enumerate() {
            z[j] = sol[c];
        }
        z
    };
    for _outer in 0..5 * n + 50 {
        let xv = DVector::from_column_slice(&x);
        let grad = a_s.transpose() * (t - &a_s * xv);
        let Some((j, gj)) = (0..n)
            .filter(|&j| !passive[j])
            .map(|j| (j, grad[j]))
            .max_by(|p, q| p.1.total_cmp(&q.1))
        else {
            break;
        };
        if gj <= tol {
            break;
        }
        passive[j] = true;
        for _inner in 0..5 * n + 50 {
            let z = solve_passive(&passive);
            if (0..n).filter(|&j| passive[j]).all(|j| z[j] > 0.0) {
                x = z;
                break;
            }
            let alpha = (0..n)
                .filter(|&j| passive[j] && z[j] <= 0.0)
                .map(|j| x[j] / (x[j] - z[j]))
                .fold(1.0, f64::min);
            for j in 0..n {
                x[j] += alpha * (z[j] - x[j]);
                if passive[j] && x[j] <= 0.0 {
                    passive[j] = false;
                    x[j] = 0.0;
                }
            }
            // The variable that set alpha reaches 0 up to rounding: drop it explicitly.
            if let Some(k) = (0..n)
                .filter(|&j| passive[j] && z[j] <= 0.0)
                .min_by(|&p, &q| (x[p].abs()).total_cmp(&x[q].abs()))
            {
                passive[k] = false;
                x[k] = 0.0;
            }
        }
    }
    x.iter().zip(&norms).map(|(xi, nj)| xi / nj).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nnls_solves_a_small_problem() {
        // (m0 − 1)² + (m1 + 1)² + (m0 + m1)² over m ≥ 0: m1 = 0 (its gradient there is 3 > 0)
        // and m0 = 1/2; checked against the known answer and NNLS's own KKT conditions.
        let a = DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 0.0, 1.0, 1.0, 1.0]);
        let t = DVector::from_column_slice(&[1.0, -1.0, 0.0]);
        let m = nnls(&a, &t);
        let g = a.transpose() * (&t - &a * DVector::from_column_slice(&m));
        for j in 0..2 {
            assert!(m[j] >= 0.0);
            assert!(g[j] <= 1e-12, "{g}");
            assert!((m[j] * g[j]).abs() < 1e-12);
        }
        assert!((m[0] - 0.5).abs() < 1e-12 && m[1] == 0.0, "{m:?}");
    }
}
