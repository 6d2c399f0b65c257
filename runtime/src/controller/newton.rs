//! The Newton iterations' Hessian: the Lagrangian Hessian `∇²_w L = H_GN + S` replacing
//! Gauss–Newton's where it stalls on large residuals, with its second-order correction `S`
//! either exact (the second-order adjoint of [`hessian`]) or from forward differences of the
//! exact gradient, stored in the controller and reused (shifted with the controls) while the
//! iterates contract.
// Matrix code reads best with explicit row/column counters; every index is a loop counter
// over a const-length array.
#![allow(clippy::indexing_slicing)]
#![allow(clippy::needless_range_loop)]

use super::Controller;
use crate::hessian;
use crate::model::Model;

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
    /// Replaces the Gauss–Newton Hessian by the Lagrangian Hessian from forward differences of
    /// the exact (sensitivity-based) gradient, then restores the linearisation at `self.w`, and
    /// stores the second-order correction `S = ∇²L − H_GN` in `soc` for reuse. Used only when
    /// Gauss–Newton stops contracting (large residuals), where its linear rate would need
    /// hundreds of iterations to reach `tol_step`, and again only when a reused correction stops
    /// contracting.
    ///
    /// Forward differences (one linearisation per free coordinate) rather than central ones
    /// (two): the Hessian only shapes the step, and with the contraction test of the reuse
    /// rules an O(δ) error costs at most a refresh.
    ///
    /// Coordinates held at a bound by the last QP (`lam_box ≠ 0`) are decoupled (see
    /// [`Controller::apply_soc`]), so their columns are not differenced at all: only entries
    /// with both coordinates free are ever used.
    pub(super) fn difference_hessian(&mut self, lam: &[f64; NG], lam_box: &[f64; NZ]) {
        let w0 = self.w;
        let gn = self.qp.data.h;
        let g0 = self.lagrangian_gradient(lam);
        // The linearisation at `w0`, restored by copy afterwards (a few hundred numbers
        // instead of one more simulation with sensitivities).
        let saved = (self.grad, self.qp.data.a, self.xs, self.hs);
        let mut hn = [[0.0; NW]; NW];
        for i in 0..NW {
            if lam_box[i] != 0.0 {
                continue;
            }
            // Well above √ε ≈ 1.5e-8, where the gradient's rounding (it sums hundreds of
            // terms) would dominate the difference.
            let delta = 5e-7 * (1.0 + w0[i].abs());
            self.w[i] = w0[i] + delta;
            self.relinearize();
            let gp = self.lagrangian_gradient(lam);
            self.w[i] = w0[i];
            for a in 0..NW {
                hn[a][i] = (gp[a] - g0[a]) / delta;
            }
        }
        (self.grad, self.qp.data.a, self.xs, self.hs) = saved;
        self.qp.data.h = gn;
        for a in 0..NW {
            for b in 0..=a {
                let fixed = lam_box[a] != 0.0 || lam_box[b] != 0.0;
                let s = if fixed {
                    0.0
                } else {
                    0.5 * (hn[a][b] + hn[b][a]) - gn[a][b]
                };
                self.soc[a][b] = s;
                self.soc[b][a] = s;
            }
        }
        self.soc_valid = true;
        self.soc_mode = self.mode;
        self.soc_params = self.params;
        self.apply_soc(lam_box);
    }

    /// The Newton iteration's fresh Hessian: the exact one (`Settings::newton_exact`, when
    /// the model's substeps fit [`hessian::MAX_SUBSTEPS`] and the result is finite), else the
    /// difference Hessian. Either way `soc` holds its second-order part afterwards.
    pub(super) fn newton_hessian(&mut self, lam: &[f64; NG], lam_box: &[f64; NZ]) {
        if !(self.settings.newton_exact && self.exact_hessian(lam, lam_box)) {
            self.difference_hessian(lam, lam_box);
        }
    }

    /// Replaces the Gauss–Newton Hessian by the exact Lagrangian Hessian at the stored
    /// linearisation (the second-order adjoint of [`hessian`], no extra linearisation) and
    /// stores its second-order part in `soc`, as [`Controller::difference_hessian`] does.
    /// `false` (nothing changed) when the exact Hessian is not available.
    pub(super) fn exact_hessian(&mut self, lam: &[f64; NG], lam_box: &[f64; NZ]) -> bool {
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
            return false;
        }
        for a in 0..NW {
            for b in 0..NW {
                let fixed = lam_box[a] != 0.0 || lam_box[b] != 0.0;
                self.soc[a][b] = if fixed { 0.0 } else { s[a][b] };
            }
        }
        self.soc_valid = true;
        self.soc_mode = self.mode;
        self.soc_params = self.params;
        self.apply_soc(lam_box);
        true
    }

    /// `H ← H_GN + S` with the stored correction, the coordinates held at a bound by the last
    /// QP (`lam_box ≠ 0`) decoupled: their rows and columns replaced by the Gauss–Newton
    /// diagonal. Second-order conditions only make the Hessian positive on the free
    /// coordinates, and the QP needs it positive definite; while the active set holds this
    /// leaves the step unchanged.
    pub(super) fn apply_soc(&mut self, lam_box: &[f64; NZ]) {
        for a in 0..NW {
            for b in 0..=a {
                let fixed = lam_box[a] != 0.0 || lam_box[b] != 0.0;
                let h = if a == b && fixed {
                    self.qp.data.h[a][a]
                } else if fixed {
                    0.0
                } else {
                    self.qp.data.h[a][b] + self.soc[a][b]
                };
                self.qp.data.h[a][b] = h;
                self.qp.data.h[b][a] = h;
            }
        }
    }

    /// Moves the stored second-order correction with the controls shifted by one move: new
    /// move `m` was old move `min(m + 1, TC − 1)`.
    pub(super) fn shift_soc(&mut self) {
        let old = self.soc;
        for a in 0..NW {
            let oa = (a + NU).min(NW - NU + a % NU);
            for b in 0..NW {
                let ob = (b + NU).min(NW - NU + b % NU);
                self.soc[a][b] = old[oa][ob];
            }
        }
    }
}
