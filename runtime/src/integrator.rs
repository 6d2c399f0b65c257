//! Classical RK4 over one prediction interval with exact forward sensitivities.
//!
//! The sensitivities are the derivative of the *discrete* RK4 map (not of the ODE flow): each
//! stage `k_s = f(x_s, u)` is differentiated with the generated Jacobians,
//! `dk_s = f_x(x_s, u) dx_s + f_u(x_s, u) du`, and combined with the RK4 weights. They are
//! therefore exact (to rounding) for the map the cost is evaluated on, which is what Newton-type
//! convergence and the KKT test need.
#![allow(clippy::indexing_slicing)]
// loop counters over const-length arrays
// Matrix code reads best with explicit row/column counters.
#![allow(clippy::needless_range_loop)]

use crate::model::Model;

/// Scratch space for [`Rk4`]: the Jacobian buffers keep the kernels' sparsity (they are
/// written only at structural non-zeros, so they start at zero and are reused).
#[derive(Clone, Debug)]
pub struct Rk4<const NX: usize, const NU: usize> {
    jx: [[f64; NX]; NX],
    ju: [[f64; NU]; NX],
}

impl<const NX: usize, const NU: usize> Default for Rk4<NX, NU> {
    fn default() -> Self {
        Self {
            jx: [[0.0; NX]; NX],
            ju: [[0.0; NU]; NX],
        }
    }
}

/// `A = ∂x⁺/∂x` and `B = ∂x⁺/∂u` of one interval (acados' naming).
#[derive(Clone, Debug)]
pub struct Sensitivities<const NX: usize, const NU: usize> {
    /// `∂x⁺/∂x`, row-major.
    pub a: [[f64; NX]; NX],
    /// `∂x⁺/∂u`, row-major.
    pub b: [[f64; NU]; NX],
}

impl<const NX: usize, const NU: usize> Default for Sensitivities<NX, NU> {
    fn default() -> Self {
        Self {
            a: [[0.0; NX]; NX],
            b: [[0.0; NU]; NX],
        }
    }
}

#[inline]
fn axpy_into<const NX: usize>(x: &[f64; NX], alpha: f64, k: &[f64; NX], out: &mut [f64; NX]) {
    for i in 0..NX {
        out[i] = x[i] + alpha * k[i];
    }
}

impl<const NX: usize, const NU: usize> Rk4<NX, NU> {
    /// `x ← Φ(x)`: `substeps` RK4 steps of length `dt / substeps` with `u` held.
    pub fn integrate<
        const NP: usize,
        const NY: usize,
        const NH: usize,
        M: Model<NX, NU, NP, NY, NH>,
    >(
        model: &M,
        x: &mut [f64; NX],
        u: &[f64; NU],
        p: &[f64; NP],
        dt: f64,
        substeps: usize,
    ) {
        let n = substeps.max(1);
        let h = dt / n as f64;
        let (mut k1, mut k2, mut k3, mut k4, mut xs) =
            ([0.0; NX], [0.0; NX], [0.0; NX], [0.0; NX], [0.0; NX]);
        for _ in 0..n {
            model.dynamics(x, u, p, &mut k1);
            axpy_into(x, 0.5 * h, &k1, &mut xs);
            model.dynamics(&xs, u, p, &mut k2);
            axpy_into(x, 0.5 * h, &k2, &mut xs);
            model.dynamics(&xs, u, p, &mut k3);
            axpy_into(x, h, &k3, &mut xs);
            model.dynamics(&xs, u, p, &mut k4);
            for i in 0..NX {
                x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
        }
    }

    /// `x ← Φ(x)` as [`Rk4::integrate`], and `sens ← (∂Φ/∂x, ∂Φ/∂u)` at the initial `x`.
    #[allow(clippy::too_many_arguments)]
    pub fn integrate_with_sensitivities<
        const NP: usize,
        const NY: usize,
        const NH: usize,
        M: Model<NX, NU, NP, NY, NH>,
    >(
        &mut self,
        model: &M,
        x: &mut [f64; NX],
        u: &[f64; NU],
        p: &[f64; NP],
        dt: f64,
        substeps: usize,
        sens: &mut Sensitivities<NX, NU>,
    ) {
        let n = substeps.max(1);
        let h = dt / n as f64;
        // S = [A | B] of the map from the interval start to the current substep.
        let mut sa = [[0.0; NX]; NX];
        for (i, row) in sa.iter_mut().enumerate() {
            row[i] = 1.0;
        }
        let mut sb = [[0.0; NU]; NX];
        let mut xs = [0.0; NX];
        let mut k = [[0.0; NX]; 4];
        // Stage sensitivities dk_s = ∂k_s/∂(x0, u).
        let mut dka = [[[0.0; NX]; NX]; 4];
        let mut dkb = [[[0.0; NU]; NX]; 4];
        // Stage-state sensitivities.
        let mut ta = [[0.0; NX]; NX];
        let mut tb = [[0.0; NU]; NX];
        const C: [f64; 4] = [0.0, 0.5, 0.5, 1.0];
        for _ in 0..n {
            for s in 0..4 {
                // Stage point x_s = x + c_s h k_{s-1}, T_s = S + c_s h dk_{s-1}.
                if s == 0 {
                    xs = *x;
                    ta = sa;
                    tb = sb;
                } else {
                    let c = C[s] * h;
                    for i in 0..NX {
                        xs[i] = x[i] + c * k[s - 1][i];
                        for j in 0..NX {
                            ta[i][j] = sa[i][j] + c * dka[s - 1][i][j];
                        }
                        for j in 0..NU {
                            tb[i][j] = sb[i][j] + c * dkb[s - 1][i][j];
                        }
                    }
                }
                let mut ks = [0.0; NX];
                model.dynamics_jacobian(&xs, u, p, &mut ks, &mut self.jx, &mut self.ju);
                k[s] = ks;
                // dk = f_x T + [0 | f_u].
                for i in 0..NX {
                    let mut ra = [0.0; NX];
                    let mut rb = self.ju[i];
                    for (m, &fx) in self.jx[i].iter().enumerate() {
                        if fx != 0.0 {
                            for j in 0..NX {
                                ra[j] += fx * ta[m][j];
                            }
                            for j in 0..NU {
                                rb[j] += fx * tb[m][j];
                            }
                        }
                    }
                    dka[s][i] = ra;
                    dkb[s][i] = rb;
                }
            }
            let w = h / 6.0;
            for i in 0..NX {
                x[i] += w * (k[0][i] + 2.0 * k[1][i] + 2.0 * k[2][i] + k[3][i]);
                for j in 0..NX {
                    sa[i][j] +=
                        w * (dka[0][i][j] + 2.0 * dka[1][i][j] + 2.0 * dka[2][i][j] + dka[3][i][j]);
                }
                for j in 0..NU {
                    sb[i][j] +=
                        w * (dkb[0][i][j] + 2.0 * dkb[1][i][j] + 2.0 * dkb[2][i][j] + dkb[3][i][j]);
                }
            }
        }
        sens.a = sa;
        sens.b = sb;
    }
}
