//! Second-order termination and the negative-curvature escape of the reference solver: the
//! same test and the same curvilinear search as the generated solver's (see the runtime's
//! `controller::second_order`), on the central-difference Lagrangian Hessian.
//!
//! At a KKT candidate the Lagrangian Hessian on the free coordinates (strictly inside the
//! input box) is tested: positive definite above
//! `τ = tol_curvature · max(1, max |∇²L_F|)` is a strict local minimum; an eigenvalue below
//! `−τ` starts the search along its unit eigenvector `d` (oriented against the gradient, or,
//! where the gradient does not decide, with its largest entry positive; the opposite sign
//! next), backtracking from `α₀ ‖d‖∞ = escape_radius ·` the widest finite input range until
//! `merit(w + α d) ≤ merit(w) + ½ armijo α² λ_min`.

use super::condense::{evaluate, linearize};
use super::{ConstraintBound, ReferenceOcp, ReferenceSettings, Weights};
use nalgebra::{DMatrix, DVector};

/// What the second-order test found at a KKT point.
#[derive(Clone, Debug, PartialEq)]
pub(super) enum Curvature {
    /// Positive definite reduced Hessian.
    Minimum,
    /// Negative curvature; the escape's controls.
    Escaped(Vec<f64>),
    /// Negative curvature, no active rows, no descent: a saddle.
    Saddle,
    /// Singular to tolerance, or negative curvature under active rows without descent.
    Undecided,
}

/// The problem data the test needs, borrowed from the solve.
pub(super) struct Problem<'a> {
    /// The model.
    pub ocp: &'a dyn ReferenceOcp,
    /// Initial state.
    pub x0: &'a [f64],
    /// Parameters.
    pub p: &'a [f64],
    /// Weights of `mode`.
    pub wt: &'a Weights,
    /// Mode.
    pub mode: usize,
    /// Input bounds on `w`.
    pub w_lo: &'a [f64],
    /// Input bounds on `w`.
    pub w_hi: &'a [f64],
    /// Path constraint bounds.
    pub bounds: &'a [ConstraintBound],
}

/// `∇_w L` at `w` for path multipliers `multipliers` (stage-major), from a linearisation.
fn lagrangian_gradient(pb: &Problem<'_>, w: &[f64], multipliers: &[f64]) -> DVector<f64> {
    let lin = linearize(pb.ocp, pb.x0, pb.p, pb.wt, pb.mode, w);
    let nh = pb.ocp.nh();
    let mut g = lin.gradient.clone();
    for (k, jac) in lin.constraint_jacobians.iter().enumerate() {
        for c in 0..nh {
            let m = multipliers[k * nh + c];
            if m != 0.0 {
                g += jac.row(c).transpose() * m;
            }
        }
    }
    g
}

/// The Lagrangian Hessian by central differences of the exact gradient (step `fd`),
/// symmetrised, with the gradient at `w`; `None` when a value is not finite.
pub(super) fn lagrangian_hessian(
    pb: &Problem<'_>,
    w: &[f64],
    multipliers: &[f64],
    fd: f64,
) -> Option<(DMatrix<f64>, DVector<f64>)> {
    let nw = w.len();
    let mut wm = DMatrix::<f64>::zeros(nw, nw);
    for j in 0..nw {
        let mut wp = w.to_vec();
        let mut wn = w.to_vec();
        wp[j] += fd;
        wn[j] -= fd;
        let gp = lagrangian_gradient(pb, &wp, multipliers);
        let gn = lagrangian_gradient(pb, &wn, multipliers);
        wm.set_column(j, &((gp - gn) / (2.0 * fd)));
    }
    let wm = (&wm + wm.transpose()) * 0.5;
    if wm.iter().any(|v| !v.is_finite()) {
        return None;
    }
    Some((wm, lagrangian_gradient(pb, w, multipliers)))
}

/// Distance to a bound, relative to the input's range, under which a coordinate counts as
/// held: the interior-point QP approaches an active bound without reaching it, so its
/// iterates stop a small distance inside (the generated solver's active-set QP lands on it).
const HELD_AT_BOUND: f64 = 1e-7;

/// The free coordinates: inside the input box by more than [`HELD_AT_BOUND`] of the range
/// (the generated solver's rule, strictly inside, for an interior-point iterate).
pub(super) fn free_set(w: &[f64], w_lo: &[f64], w_hi: &[f64]) -> Vec<usize> {
    (0..w.len())
        .filter(|&i| {
            let range = w_hi[i] - w_lo[i];
            let tol = if range.is_finite() {
                HELD_AT_BOUND * range
            } else {
                0.0
            };
            w[i] > w_lo[i] + tol && w[i] < w_hi[i] - tol
        })
        .collect()
}

/// The test at the KKT candidate `w` with merit `phi0` (penalty `nu_merit`), escaping when
/// `escape`; `rows_active` when a path or input row holds with a non-zero multiplier.
pub(super) fn second_order_test(
    pb: &Problem<'_>,
    w: &[f64],
    multipliers: &[f64],
    (phi0, nu_merit): (f64, f64),
    rows_active: bool,
    escape: bool,
    settings: &ReferenceSettings,
) -> Curvature {
    let Some((hess, g0)) = lagrangian_hessian(pb, w, multipliers, settings.hessian_fd_step) else {
        return Curvature::Undecided;
    };
    let free = free_set(w, pb.w_lo, pb.w_hi);
    if free.is_empty() {
        return Curvature::Minimum;
    }
    let n = free.len();
    let sub = DMatrix::from_fn(n, n, |a, b| hess[(free[a], free[b])]);
    let scale = sub.amax().max(1.0);
    let tau = settings.tol_curvature * scale;
    let shifted = &sub - DMatrix::<f64>::identity(n, n) * tau;
    if shifted.cholesky().is_some() {
        return Curvature::Minimum;
    }
    let eig = sub.symmetric_eigen();
    let (imin, lmin) = eig
        .eigenvalues
        .iter()
        .enumerate()
        .fold(
            (0, f64::INFINITY),
            |b, (i, &l)| if l < b.1 { (i, l) } else { b },
        );
    if lmin >= -tau {
        return Curvature::Undecided;
    }
    if escape {
        let mut d = vec![0.0; w.len()];
        let mut gf = vec![0.0; w.len()];
        for (a, &i) in free.iter().enumerate() {
            d[i] = eig.eigenvectors[(a, imin)];
            gf[i] = g0[i];
        }
        orient(&mut d, &gf);
        for sign in [1.0, -1.0] {
            let ds: Vec<f64> = d.iter().map(|v| v * sign).collect();
            if let Some(wn) = escape_search(pb, w, &ds, lmin, phi0, nu_merit, settings) {
                return Curvature::Escaped(wn);
            }
        }
    }
    if rows_active {
        Curvature::Undecided
    } else {
        Curvature::Saddle
    }
}

/// Against the gradient where it decides, else with the largest entry positive (the
/// runtime's rule).
fn orient(d: &mut [f64], g: &[f64]) {
    let gd: f64 = d.iter().zip(g).map(|(a, b)| a * b).sum();
    let gn = g.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let sign = if gd.abs() > 1e-6 * (gn + 1e-12) && gn > 1e-6 {
        -gd.signum()
    } else {
        let mut big = 0.0f64;
        let mut s = 1.0;
        for &v in d.iter() {
            if v.abs() > big * (1.0 + 1e-9) {
                big = v.abs();
                s = v.signum();
            }
        }
        s
    };
    for v in d.iter_mut() {
        *v *= sign;
    }
}

/// The backtracking search along `d` (unit 2-norm, curvature `lmin < 0`).
fn escape_search(
    pb: &Problem<'_>,
    w: &[f64],
    d: &[f64],
    lmin: f64,
    phi0: f64,
    nu_merit: f64,
    settings: &ReferenceSettings,
) -> Option<Vec<f64>> {
    let dmax = d.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if dmax <= 0.0 {
        return None;
    }
    let range = pb
        .w_lo
        .iter()
        .zip(pb.w_hi)
        .map(|(lo, hi)| hi - lo)
        .filter(|r| r.is_finite() && *r > 0.0)
        .fold(0.0f64, f64::max);
    let range = if range > 0.0 { range } else { 1.0 };
    let alpha0 = settings.escape_radius * range / dmax;
    let mut alpha = alpha0;
    let noise = 1e-13 * (1.0 + phi0.abs());
    // The runtime's bound: 34 halvings from `α₀`.
    while alpha >= 1e-10 * alpha0 {
        let wn: Vec<f64> = (0..w.len())
            .map(|i| (w[i] + alpha * d[i]).clamp(pb.w_lo[i], pb.w_hi[i]))
            .collect();
        let e = evaluate(pb.ocp, pb.x0, pb.p, pb.mode, &wn);
        let m = super::solver::merit(&e, pb.bounds, nu_merit);
        if m.is_finite()
            && m <= phi0 + 0.5 * settings.ls_armijo * alpha * alpha * lmin
            && m < phi0 - noise
        {
            return Some(wn);
        }
        alpha *= settings.ls_backtrack;
    }
    None
}
