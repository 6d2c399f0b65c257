//! Second-order termination and the negative-curvature escape.
//!
//! A KKT point of the condensed OCP is only a candidate: the zero plan of a symmetric problem
//! (a unicycle parking sideways, a pendulum hanging straight down, a mirror-symmetric fish
//! OCP) is stationary and can be a saddle. At every candidate the exact Lagrangian Hessian
//! `∇²_w L = H_GN + S` (the second-order adjoint of [`crate::hessian`]) is formed on the free
//! coordinates (strictly inside the input box, so that the escape stays feasible; a move at a
//! bound with a zero multiplier counts as held):
//!
//! - a Cholesky factor of `∇²L_F − τ I` (`τ = tol_curvature · max(1, max |∇²L_F|)`) exists:
//!   a strict local minimum (second-order sufficient conditions), status `Solved`;
//! - otherwise the cyclic Jacobi method gives the smallest eigenvalue `λ_min` and its
//!   eigenvector `d`. With `λ_min < −τ` the point is a saddle and the escape runs; with
//!   `|λ_min| ≤ τ` the second-order test cannot decide (`FirstOrderOnly`).
//!
//! Active rows (path or input constraints with a non-zero multiplier) restrict the critical
//! cone further and their soft penalties add positive curvature, so a definite free block
//! still certifies a minimum, but a negative eigenvalue there is not a proof of a saddle: if
//! the escape finds no descent the status is `FirstOrderOnly`, not `Saddle`.
//!
//! **The escape** is the curvilinear search of Moré and Sorensen (1979) along
//! `w(α) = w + α² s + α d`, with `s` the Newton step. At a KKT point `s = 0`, so the path is
//! the ray along `d` and the test is the second-order Armijo condition
//! `merit(w(α)) ≤ merit(w) + ½ η α² λ_min` (`η = ls_armijo`, `‖d‖₂ = 1`), backtracking by
//! `ls_backtrack` from `α₀` with `α₀ ‖d‖∞ = escape_radius ·` the widest finite input range. The curvilinear
//! search is chosen over a Moré–Sorensen trust-region step because it needs only the
//! eigenvector the test already computed, reuses the merit and the backtracking of the line
//! search, and needs no secular equation. The direction is deterministic: `d` points away from
//! the gradient, and where the gradient does not decide (a symmetric saddle) its entry of
//! largest magnitude is positive; the opposite sign is tried when that one finds no descent.
//! An accepted escape restarts the SQP iterations (Gauss–Newton first) from the new point.
// Matrix code over const-length arrays; every index is a loop counter below `NW`.
#![allow(clippy::indexing_slicing)]
#![allow(clippy::needless_range_loop)]

use super::Controller;
use super::feasible::clamp_moves;
use crate::hessian;
use crate::model::Model;

/// What the second-order test found at a KKT point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Curvature {
    /// The reduced Hessian is positive definite: a strict local minimum.
    Minimum,
    /// Negative curvature, and the escape moved the controls to a lower merit.
    Escaped,
    /// Negative curvature on the free coordinates, no active rows, and no descent along it
    /// (or the escape budget is spent): a saddle.
    Saddle,
    /// The test cannot decide (a singular reduced Hessian, no exact Hessian, or negative
    /// curvature under active rows without descent).
    Undecided,
}

/// The eigen decomposition of the symmetric leading `n × n` block of `a` by the cyclic
/// Jacobi method (deterministic, no allocation): the eigenvalues on the diagonal of the
/// returned matrix, the unit eigenvectors in the columns of the second.
fn jacobi_eigen<const NW: usize>(
    mut a: [[f64; NW]; NW],
    n: usize,
) -> ([[f64; NW]; NW], [[f64; NW]; NW]) {
    let mut v = [[0.0; NW]; NW];
    for i in 0..n {
        v[i][i] = 1.0;
    }
    let frob: f64 = (0..n)
        .flat_map(|i| (0..n).map(move |j| (i, j)))
        .map(|(i, j)| a[i][j] * a[i][j])
        .sum();
    for _sweep in 0..60 {
        let off: f64 = (0..n)
            .flat_map(|i| (0..n).map(move |j| (i, j)))
            .filter(|(i, j)| i != j)
            .map(|(i, j)| a[i][j] * a[i][j])
            .sum();
        if off <= 1e-30 * frob || off == 0.0 {
            break;
        }
        for p in 0..n {
            for q in (p + 1)..n {
                let apq = a[p][q];
                if apq == 0.0 {
                    continue;
                }
                let theta = (a[q][q] - a[p][p]) / (2.0 * apq);
                let t = theta.signum() / (theta.abs() + libm::sqrt(theta * theta + 1.0));
                let c = 1.0 / libm::sqrt(t * t + 1.0);
                let s = t * c;
                for k in 0..n {
                    let akp = a[k][p];
                    let akq = a[k][q];
                    a[k][p] = c * akp - s * akq;
                    a[k][q] = s * akp + c * akq;
                }
                for k in 0..n {
                    let apk = a[p][k];
                    let aqk = a[q][k];
                    a[p][k] = c * apk - s * aqk;
                    a[q][k] = s * apk + c * aqk;
                }
                for k in 0..n {
                    let vkp = v[k][p];
                    let vkq = v[k][q];
                    v[k][p] = c * vkp - s * vkq;
                    v[k][q] = s * vkp + c * vkq;
                }
            }
        }
    }
    (a, v)
}

/// The smallest eigenpair of the symmetric leading `n × n` block of `a` by the cyclic Jacobi
/// method (deterministic, no allocation); the eigenvector has unit 2-norm.
pub(super) fn smallest_eigenpair<const NW: usize>(
    a: [[f64; NW]; NW],
    n: usize,
) -> (f64, [f64; NW]) {
    let (a, v) = jacobi_eigen(a, n);
    let mut best = 0;
    for i in 1..n {
        if a[i][i] < a[best][best] {
            best = i;
        }
    }
    let mut d = [0.0; NW];
    for k in 0..n {
        d[k] = v[k][best];
    }
    (
        a.get(best)
            .and_then(|r| r.get(best))
            .copied()
            .unwrap_or(0.0),
        d,
    )
}

/// Replaces the symmetric `h` by its eigenvalue-modified version `V max(Λ, δ) Vᵀ`,
/// `δ = 1e-8 · max(1, max |λ|)`: the nearest positive definite matrix with the same
/// eigenvectors (the modified Newton Hessian of the reference solver). `false` when an
/// entry is not finite (then `h` is unchanged).
pub(super) fn clip_definite<const NW: usize>(h: &mut [[f64; NW]; NW]) -> bool {
    if !h.iter().flatten().all(|v| v.is_finite()) {
        return false;
    }
    let (a, v) = jacobi_eigen(*h, NW);
    let big = (0..NW).fold(1.0f64, |m, i| m.max(a[i][i].abs()));
    let floor = 1e-8 * big;
    let mut lam = [0.0; NW];
    for i in 0..NW {
        lam[i] = a[i][i].max(floor);
    }
    for r in 0..NW {
        for c in 0..NW {
            h[r][c] = (0..NW).map(|k| v[r][k] * lam[k] * v[c][k]).sum();
        }
    }
    true
}

/// `true` when the leading `n × n` block of `a` minus `shift · I` has a Cholesky factor.
pub(super) fn definite_above<const NW: usize>(a: &[[f64; NW]; NW], n: usize, shift: f64) -> bool {
    let mut l = [[0.0; NW]; NW];
    for j in 0..n {
        let mut d = a[j][j] - shift;
        for k in 0..j {
            d -= l[j][k] * l[j][k];
        }
        if !(d > 0.0 && d.is_finite()) {
            return false;
        }
        let djj = libm::sqrt(d);
        l[j][j] = djj;
        for i in (j + 1)..n {
            let mut s = a[i][j];
            for k in 0..j {
                s -= l[i][k] * l[j][k];
            }
            l[i][j] = s / djj;
        }
    }
    true
}

/// The deterministic orientation of a negative-curvature direction: against the gradient
/// where it decides (`|g·d|` above rounding), else with its largest entry positive.
pub(super) fn orient(d: &mut [f64], g: &[f64]) {
    let gd: f64 = d.iter().zip(g).map(|(a, b)| a * b).sum();
    let gn = g.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let sign = if gd.abs() > 1e-6 * (gn + 1e-12) && gn > 1e-6 {
        -gd.signum()
    } else {
        let mut big = 0.0f64;
        let mut s = 1.0;
        for &v in d.iter() {
            // Ties (to rounding) go to the first index, so both solvers agree.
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
    /// The second-order test at a KKT candidate `self.w` (whose linearisation is the stored
    /// one, with Gauss–Newton Hessian `gn` and row multipliers `lam`), and the escape when it
    /// finds negative curvature and `escape` allows one. On `Escaped`, `self.w` is the new
    /// point, relinearised by the caller.
    pub(super) fn second_order_test(
        &mut self,
        gn: &[[f64; NW]; NW],
        lam: &[f64; NG],
        merit: f64,
        escape: bool,
    ) -> Curvature {
        let mut s = [[0.0; NW]; NW];
        let pt = hessian::Point {
            mode: self.mode,
            p: &self.params,
            x0: &self.x0,
            xs: &self.xs,
            w: &self.w,
            q: &self.q,
            qt: &self.qt,
            lam: lam.as_slice(),
        };
        if !hessian::second_order_part::<NX, NU, NP, NY, NH, N, TC, NW, M>(&self.model, &pt, &mut s)
        {
            return Curvature::Undecided;
        }
        // The free coordinates and the reduced Hessian on them.
        let mut idx = [0usize; NW];
        let mut n = 0;
        for a in 0..NW {
            let j = a % NU;
            let inside = self.w[a] > M::U_LO[j] && self.w[a] < M::U_HI[j];
            if self.qp.lam_box[a] == 0.0 && inside {
                idx[n] = a;
                n += 1;
            }
        }
        if n == 0 {
            // Every coordinate held at a bound with a positive multiplier: a vertex minimum.
            return Curvature::Minimum;
        }
        let mut hf = [[0.0; NW]; NW];
        let mut scale = 1.0f64;
        for i in 0..n {
            for j in 0..n {
                let (a, b) = (idx[i], idx[j]);
                let h = gn[a][b] + 0.5 * (s[a][b] + s[b][a]);
                hf[i][j] = h;
                scale = scale.max(h.abs());
            }
        }
        if !hf.iter().flatten().all(|v| v.is_finite()) {
            return Curvature::Undecided;
        }
        let tau = self.settings.tol_curvature * scale;
        if definite_above(&hf, n, tau) {
            return Curvature::Minimum;
        }
        let (lmin, df) = smallest_eigenpair(hf, n);
        let rows_active = lam.iter().any(|&l| l != 0.0);
        if lmin >= -tau {
            return Curvature::Undecided;
        }
        if escape {
            let g = self.lagrangian_gradient(lam);
            let mut d = [0.0; NW];
            let mut gf = [0.0; NW];
            for i in 0..n {
                d[idx[i]] = df[i];
                gf[idx[i]] = g[idx[i]];
            }
            orient(&mut d, &gf);
            for sign in [1.0, -1.0] {
                let mut ds = d;
                for v in ds.iter_mut() {
                    *v *= sign;
                }
                if let Some(w) = self.escape_search(&ds, lmin, merit) {
                    self.w = w;
                    return Curvature::Escaped;
                }
            }
        }
        if rows_active {
            Curvature::Undecided
        } else {
            Curvature::Saddle
        }
    }

    /// The curvilinear (at a KKT point: straight) backtracking search along the unit
    /// negative-curvature direction `d` with curvature `lmin < 0`, from `merit`. The accepted
    /// controls, or `None` when no step down to `tol_min_step · α₀` decreases the merit
    /// sufficiently.
    fn escape_search(&mut self, d: &[f64; NW], lmin: f64, merit: f64) -> Option<[f64; NW]> {
        let dmax = d.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if dmax <= 0.0 {
            return None;
        }
        let range = M::U_LO
            .iter()
            .zip(&M::U_HI)
            .map(|(lo, hi)| hi - lo)
            .filter(|r| r.is_finite() && *r > 0.0)
            .fold(0.0f64, f64::max);
        let range = if range > 0.0 { range } else { 1.0 };
        let alpha0 = self.settings.escape_radius * range / dmax;
        let mut alpha = alpha0;
        let noise = 1e-13 * (1.0 + merit.abs());
        for _ in 0..self.settings.max_iter_ls {
            let mut w = self.w;
            for a in 0..NW {
                w[a] += alpha * d[a];
            }
            clamp_moves(&mut w, &M::U_LO, &M::U_HI);
            let (c, h) = self.merit_of(&w);
            let m = c.total + self.hard_penalty * h;
            let target = merit + 0.5 * self.settings.ls_armijo * alpha * alpha * lmin;
            if m.is_finite() && m <= target && m < merit - noise {
                return Some(w);
            }
            alpha *= self.settings.ls_backtrack;
            if alpha < self.settings.tol_min_step * alpha0 {
                break;
            }
        }
        None
    }
}
