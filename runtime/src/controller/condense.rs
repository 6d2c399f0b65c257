//! The condensed OCP at the current controls: the merit by a plain forward simulation, the
//! linearisation (RK4 with forward sensitivities, condensed onto the free moves: the
//! Gauss–Newton Hessian, the exact gradient of the smooth cost and the constraint rows), the
//! QP built from it, and the Lagrangian gradient the stopping tests and the Newton Hessians
//! use.
// Matrix code reads best with explicit row/column counters; every index is a loop counter
// over a const-length array or a move index `m < TC` into `w` with `NW = NU·TC` asserted at
// compile time in `Controller::from_model`.
#![allow(clippy::indexing_slicing)]
#![allow(clippy::needless_range_loop)]

use super::Controller;
use super::kernels::{condense, rank_update, weighted_row};
use crate::integrator::Rk4;
use crate::model::Model;
use crate::settings::CostParts;

/// Violation of `lo ≤ h ≤ hi` (0 when satisfied).
pub(super) fn violation(h: f64, lo: f64, hi: f64) -> f64 {
    if h < lo {
        lo - h
    } else if h > hi {
        h - hi
    } else {
        0.0
    }
}

/// `$f::<W, NX, NW>($args)` with `W` the const among the live column counts `$ncols` of the
/// fish's moves (2, 4, …, 10), else the full width: a fixed trip count is unrolled and
/// vectorised, where a runtime bound of `ncols` cost more in loop control than it saved in
/// multiplications. With `compact-solver` (the firmware) one full-width instance of each
/// kernel, whose per-width instances would take kilobytes of soft-float code on a Cortex-M4F;
/// the values are the same either way (the zero columns add `a · 0`).
#[cfg(feature = "compact-solver")]
macro_rules! by_width {
    ($ncols:expr, $f:ident($($arg:expr),*)) => {{
        let _ = $ncols;
        $f::<NW, NX, NW>($($arg),*)
    }};
}
#[cfg(not(feature = "compact-solver"))]
macro_rules! by_width {
    ($ncols:expr, $f:ident($($arg:expr),*)) => {
        if $ncols >= NW {
            $f::<NW, NX, NW>($($arg),*)
        } else {
            match $ncols {
                2 => $f::<2, NX, NW>($($arg),*),
                4 => $f::<4, NX, NW>($($arg),*),
                6 => $f::<6, NX, NW>($($arg),*),
                8 => $f::<8, NX, NW>($($arg),*),
                10 => $f::<10, NX, NW>($($arg),*),
                _ => $f::<NW, NX, NW>($($arg),*),
            }
        }
    };
}

/// The weighted outputs of one linearisation and the residual rows of its current stage.
struct Residuals<const NW: usize, const NY: usize> {
    /// The outputs with a stage or terminal weight (fixed over the linearisation), the first
    /// `nlive` entries: an output with both weights 0 adds `0 · y²` = +0 to each sum (finite
    /// `y`), and a sum that starts at +0 never becomes -0, so leaving it out changes no value.
    live: [usize; NY],
    /// Number of entries of `live`.
    nlive: usize,
    /// The stage's residual rows `J_i` (the first `nr`). Only rows written at that stage are
    /// read, so they are zeroed once per linearisation, not per stage.
    rows: [[f64; NW]; NY],
    /// `2 w_i J_i` of the same rows.
    scaled: [[f64; NW]; NY],
    /// Rows written at the current stage.
    nr: usize,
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
    /// Cost parts of the stored prediction's controls, recomputed from a forward simulation
    /// without sensitivities (used by the line search).
    pub(super) fn merit_of(&mut self, w: &[f64; NW]) -> (CostParts, f64) {
        let mut x = self.x0;
        let mut cost = CostParts::default();
        let mut hard = 0.0;
        let mut y = [0.0; NY];
        let mut h = [0.0; NH];
        for k in 0..N {
            let m = k.min(TC - 1);
            let mut u = [0.0; NU];
            u.copy_from_slice(&w[m * NU..(m + 1) * NU]);
            for j in 0..NU {
                cost.inputs += self.r[j] * u[j] * u[j];
            }
            Rk4::integrate(&self.model, &mut x, &u, &self.params, M::DT, M::SUBSTEPS);
            self.model.outputs(&x, &self.params, &mut y);
            for i in 0..NY {
                cost.outputs += self.q[i] * y[i] * y[i];
                if k == N - 1 {
                    cost.terminal += self.qt[i] * y[i] * y[i];
                }
            }
            self.model.constraints(&x, &self.params, &mut h);
            for (c, &hi) in M::CONSTRAINTS.iter().zip(h.iter()) {
                let s = violation(hi, c.lo, c.hi);
                match c.soft {
                    Some(p) => cost.soft += p.l1 * s + p.l2 * s * s,
                    None => hard += s,
                }
            }
        }
        cost.total = cost.outputs + cost.inputs + cost.soft + cost.terminal;
        (cost, hard)
    }

    /// Simulates `self.w` from `self.x0` with sensitivities and builds the Gauss–Newton
    /// Hessian, the exact gradient of the smooth cost, and `∂h/∂w`. Returns the cost parts and
    /// the total hard-constraint violation.
    pub(super) fn linearize(&mut self) -> (CostParts, f64) {
        let mut x = self.x0;
        // S and its successor, swapped each interval (instead of copying `S_{k+1}` into `S_k`).
        let mut s_bufs = ([[0.0; NW]; NX], [[0.0; NW]; NX]);
        let (mut s, mut sn) = (&mut s_bufs.0, &mut s_bufs.1);
        let mut cost = CostParts::default();
        let mut hard = 0.0;
        self.grad = [0.0; NW];
        self.qp.data.h = [[0.0; NW]; NW];
        let mut res = Residuals {
            live: [0usize; NY],
            nlive: 0,
            rows: [[0.0; NW]; NY],
            scaled: [[0.0; NW]; NY],
            nr: 0,
        };
        for i in (0..NY).filter(|&i| self.q[i] != 0.0 || self.qt[i] != 0.0) {
            if let Some(slot) = res.live.get_mut(res.nlive) {
                *slot = i;
                res.nlive += 1;
            }
        }
        for k in 0..N {
            let m = k.min(TC - 1);
            let off = m * NU;
            let mut u = [0.0; NU];
            u.copy_from_slice(&self.w[off..off + NU]);
            for j in 0..NU {
                cost.inputs += self.r[j] * u[j] * u[j];
                self.grad[off + j] += 2.0 * self.r[j] * u[j];
                self.qp.data.h[off + j][off + j] += 2.0 * self.r[j];
            }
            self.rk4.integrate_with_sensitivities(
                &self.model,
                &mut x,
                &u,
                &self.params,
                M::DT,
                M::SUBSTEPS,
                &mut self.sens,
            );
            // Columns beyond the moves used so far stay zero: the kernels run on the first
            // `ncols` only (see `by_width`).
            let ncols = (m + 1) * NU;
            self.propagate_sensitivities(ncols, off, s, sn);
            core::mem::swap(&mut s, &mut sn);
            self.xs[k] = x;
            self.stage_outputs(k, ncols, &x, s, &mut res, &mut cost);
            self.gauss_newton_update(ncols, &res);
            self.stage_constraints(k, &x, s, &mut cost, &mut hard);
            if self.prepared.track {
                // Preparation only: the sensitivities to the initial state (`realtime`).
                let (live, scaled) = (
                    res.live.get(..res.nlive).unwrap_or(&[]),
                    res.scaled.get(..res.nr).unwrap_or(&[]),
                );
                self.track_initial_state(k, ncols, &x, live, scaled);
            }
        }
        // Symmetrise (the lower triangle holds the accumulated values).
        for a in 0..NW {
            for b in 0..a {
                self.qp.data.h[b][a] = self.qp.data.h[a][b];
            }
        }
        cost.total = cost.outputs + cost.inputs + cost.soft + cost.terminal;
        (cost, hard)
    }

    /// `S_{k+1} = A_k S_k + B_k E_m` into `sn` from the interval's sensitivities, on the first
    /// `ncols` columns (`B E_m` added after `A S`; move `m` starts at column `off`).
    #[inline(always)]
    fn propagate_sensitivities(
        &self,
        ncols: usize,
        off: usize,
        s: &[[f64; NW]; NX],
        sn: &mut [[f64; NW]; NX],
    ) {
        #[cfg(not(feature = "compact-solver"))]
        let inert = &M::INERT_STATES;
        #[cfg(feature = "compact-solver")]
        let inert = &[false; NX];
        by_width!(ncols, condense(&self.sens.a, inert, s, sn));
        for i in 0..NX {
            for j in 0..NU {
                sn[i][off + j] += self.sens.b[i][j];
            }
        }
    }

    /// Stage `k`'s output cost at `x`, its residual rows `J_i = ∂y_i/∂w = jy_i S` into `res`,
    /// and their gradient terms. Only the outputs this mode weighs are computed (the rows of the
    /// others, weight 0, are skipped).
    #[inline(always)]
    fn stage_outputs(
        &mut self,
        k: usize,
        ncols: usize,
        x: &[f64; NX],
        s: &[[f64; NW]; NX],
        res: &mut Residuals<NW, NY>,
        cost: &mut CostParts,
    ) {
        let mut y = [0.0; NY];
        self.model
            .cost_outputs_jacobian(self.mode, x, &self.params, &mut y, &mut self.jy);
        let mut nr = 0;
        for &i in res.live.iter().take(res.nlive) {
            let terminal = if k == N - 1 { self.qt[i] } else { 0.0 };
            // A terminal-only output before the last stage (see `Residuals::live`).
            if self.q[i] == 0.0 && terminal == 0.0 {
                continue;
            }
            cost.outputs += self.q[i] * y[i] * y[i];
            cost.terminal += terminal * y[i] * y[i];
            let weight = self.q[i] + terminal;
            if weight == 0.0 {
                continue;
            }
            let two_w = 2.0 * weight;
            let gy = two_w * y[i];
            if let (Some(r), Some(sr)) = (res.rows.get_mut(nr), res.scaled.get_mut(nr)) {
                by_width!(
                    ncols,
                    weighted_row(&self.jy[i], s, two_w, gy, &mut self.grad, r, sr)
                );
                nr += 1;
            }
        }
        res.nr = nr;
    }

    /// `H += Σ_i 2 w_i J_iᵀ J_i` over the stage's residual rows, one row of `H` at a time
    /// (loaded once, updated by every weighted output in output order, so each entry sees the
    /// same additions in the same order as output-by-output rank-one updates). Rows
    /// `a >= ncols` of `J` are zero (moves not used yet). Row `a` needs only its lower triangle
    /// `b <= a`; it is updated on the prefix `b < 2 (a/2 + 1)` (whole xmm pairs), a const width
    /// per row so each update is unrolled and vectorised; the entries above the diagonal are
    /// overwritten by the symmetrisation at the end of the linearisation.
    #[inline(always)]
    fn gauss_newton_update(&mut self, ncols: usize, res: &Residuals<NW, NY>) {
        let (rows_k, scaled_k) = (
            res.rows.get(..res.nr).unwrap_or(&[]),
            res.scaled.get(..res.nr).unwrap_or(&[]),
        );
        let h = &mut self.qp.data.h;
        // The firmware (`compact-solver`): whole rows, one instance (see `by_width`).
        #[cfg(feature = "compact-solver")]
        for a in 0..ncols {
            if let Some(hrow) = h.get_mut(a) {
                rank_update(hrow, rows_k, scaled_k, a);
            }
        }
        #[cfg(not(feature = "compact-solver"))]
        macro_rules! pair {
            ($p:literal) => {
                for a in 2 * $p..2 * $p + 2 {
                    if a < ncols {
                        if let Some(hrow) = h.get_mut(a) {
                            match hrow.first_chunk_mut::<{ 2 * $p + 2 }>() {
                                Some(prefix) => rank_update(prefix, rows_k, scaled_k, a),
                                None => rank_update(hrow, rows_k, scaled_k, a),
                            }
                        }
                    }
                }
            };
        }
        #[cfg(not(feature = "compact-solver"))]
        {
            pair!(0);
            pair!(1);
            pair!(2);
            pair!(3);
            pair!(4);
            pair!(5);
            pair!(6);
            pair!(7);
            for a in 16..ncols {
                if let Some(hrow) = h.get_mut(a) {
                    rank_update(hrow, rows_k, scaled_k, a);
                }
            }
        }
    }

    /// Stage `k`'s constraint values at `x`, their rows `∂h/∂w` (into the QP's rows) and
    /// their soft penalty and hard violation.
    #[inline(always)]
    fn stage_constraints(
        &mut self,
        k: usize,
        x: &[f64; NX],
        s: &[[f64; NW]; NX],
        cost: &mut CostParts,
        hard: &mut f64,
    ) {
        let mut h = [0.0; NH];
        self.model
            .constraints_jacobian(x, &self.params, &mut h, &mut self.jh);
        self.hs[k] = h;
        for i in 0..NH {
            let mut row = [0.0; NW];
            for (l, &d) in self.jh[i].iter().enumerate() {
                if d != 0.0 {
                    for c in 0..NW {
                        row[c] += d * s[l][c];
                    }
                }
            }
            self.qp.data.a[k * NH + i] = row;
            if let Some(c) = M::CONSTRAINTS.get(i) {
                let v = violation(h[i], c.lo, c.hi);
                match c.soft {
                    Some(p) => cost.soft += p.l1 * v + p.l2 * v * v,
                    None => *hard += v,
                }
            }
        }
    }

    /// [`Controller::linearize`], counted for `SolveInfo::linearizations`.
    pub(super) fn relinearize(&mut self) -> (CostParts, f64) {
        self.lin_count += 1;
        let t = self.phase_clock();
        let r = self.linearize();
        self.phases.linearize += super::phases::elapsed(t, self.phase_clock());
        r
    }

    /// Fills the QP in `z = [dw, s]` at the stored linearisation: the dense block is `dw`
    /// (Gauss–Newton Hessian, `μ` on the diagonal), each slack is a separable variable with
    /// its own curvature, and each constraint and stage is one row
    /// `lo − s ≤ h + ∇h·dw ≤ hi + s` (the slack relaxes both sides; a hard constraint's row
    /// has no slack, and its slack variable is fixed at 0).
    pub(super) fn build_qp(&mut self) {
        let d = &mut self.qp.data;
        for a in 0..NW {
            d.d[a] = self.reg;
            d.g[a] = self.grad[a];
            let j = a % NU;
            d.lb[a] = M::U_LO[j] - self.w[a];
            d.ub[a] = M::U_HI[j] - self.w[a];
        }
        for k in 0..N {
            for (i, c) in M::CONSTRAINTS.iter().enumerate() {
                let sidx = NW + k * NH + i;
                let row = k * NH + i;
                let relax = match c.soft {
                    // The slack's own term l1 s + l2 s²; l2 = 0 gets a tiny curvature so H
                    // stays SPD (s is then still the exact violation: its objective increases).
                    Some(p) => {
                        d.d[sidx] = (2.0 * p.l2).max(1e-9);
                        d.g[sidx] = p.l1;
                        d.lb[sidx] = 0.0;
                        d.ub[sidx] = f64::INFINITY;
                        1.0
                    }
                    None => {
                        d.d[sidx] = 1.0;
                        d.g[sidx] = 0.0;
                        d.lb[sidx] = 0.0;
                        d.ub[sidx] = 0.0;
                        0.0
                    }
                };
                let h = self.hs[k][i];
                d.a_col[row] = sidx;
                d.a_val[row] = relax;
                d.al[row] = if c.lo == f64::NEG_INFINITY {
                    f64::NEG_INFINITY
                } else {
                    c.lo - h
                };
                d.au[row] = if c.hi == f64::INFINITY {
                    f64::INFINITY
                } else {
                    c.hi - h
                };
            }
        }
        // Hard linear input constraints, one plain row (no slack: `a_val = 0`) per free move
        // after the path rows: lo ≤ a·(w_m + dw_m) ≤ hi. Linear, so the QP enforces them
        // exactly at the step.
        let nc = M::INPUT_CONSTRAINTS.len();
        for m in 0..TC {
            for (c, ic) in M::INPUT_CONSTRAINTS.iter().enumerate() {
                let r = N * NH + m * nc + c;
                let (Some(row), Some(col), Some(val), Some(al), Some(au)) = (
                    d.a.get_mut(r),
                    d.a_col.get_mut(r),
                    d.a_val.get_mut(r),
                    d.al.get_mut(r),
                    d.au.get_mut(r),
                ) else {
                    continue;
                };
                *col = 0;
                *val = 0.0;
                *row = [0.0; NW];
                let mut value = 0.0;
                for (j, &a) in ic.coeffs.iter().enumerate() {
                    row[m * NU + j] = a;
                    value += a * self.w[m * NU + j];
                }
                *al = if ic.lo == f64::NEG_INFINITY {
                    f64::NEG_INFINITY
                } else {
                    ic.lo - value
                };
                *au = if ic.hi == f64::INFINITY {
                    f64::INFINITY
                } else {
                    ic.hi - value
                };
            }
        }
    }

    /// `∇_w L = ∇J − Σ λ_r ∇(h-row r)` at the stored linearisation for row multipliers `lam`
    /// (the box bounds are linear and carry no curvature).
    pub(super) fn lagrangian_gradient(&self, lam: &[f64; NG]) -> [f64; NW] {
        let mut g = self.grad;
        for k in 0..N {
            for i in 0..NH {
                let l = lam[k * NH + i];
                if l != 0.0 {
                    for a in 0..NW {
                        g[a] -= l * self.qp.data.a[k * NH + i][a];
                    }
                }
            }
        }
        let nc = M::INPUT_CONSTRAINTS.len();
        for m in 0..TC {
            for (c, ic) in M::INPUT_CONSTRAINTS.iter().enumerate() {
                let l = lam.get(N * NH + m * nc + c).copied().unwrap_or(0.0);
                if l != 0.0 {
                    for (j, &a) in ic.coeffs.iter().enumerate() {
                        g[m * NU + j] -= l * a;
                    }
                }
            }
        }
        g
    }
}
