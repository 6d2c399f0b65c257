//! Classical RK4 over one prediction interval with exact forward sensitivities.
//!
//! The sensitivities are the derivative of the *discrete* RK4 map (not of the ODE flow): each
//! stage `k_s = f(x_s, u)` is differentiated with the generated Jacobians,
//! `dk_s = f_x(x_s, u) dx_s + f_u(x_s, u) du`, and combined with the RK4 weights. They are
//! therefore exact (to rounding) for the map the cost is evaluated on, which is what Newton-type
//! convergence and the KKT test need. The sensitivity recursion runs in
//! [`Model::rk4_sensitivities`]: generated models emit it as one fused kernel, others use
//! [`rk4_sensitivities_generic`] (the same operations in the same order).
#![allow(clippy::indexing_slicing)]
// loop counters over const-length arrays
// Matrix code reads best with explicit row/column counters.
#![allow(clippy::needless_range_loop)]

use crate::model::Model;

/// RK4 over one interval, with or without sensitivities. It holds no state (every buffer is
/// on the stack of the call); it is a type so the dimensions are fixed once.
#[derive(Clone, Debug, Default)]
pub struct Rk4<const NX: usize, const NU: usize> {}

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
    /// The substeps run in [`Model::rk4_sensitivities`]: generated models fuse each one into
    /// straight-line code, others take [`rk4_sensitivities_generic`].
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
        model.rk4_sensitivities(x, u, p, h, n, &mut sens.a, &mut sens.b);
    }
}

/// `n` RK4 substeps of length `h` from `x` with `u` held, and `(a, b) ← (∂x⁺/∂x, ∂x⁺/∂u)` of
/// the whole map: the generic form of [`Model::rk4_sensitivities`] (its default), over
/// [`Model::dynamics_tangent`] with dense stage loops. Generated models replace it with a
/// fused kernel that must agree with it to rounding (the `kernels` test compares them).
#[allow(clippy::too_many_arguments)]
pub fn rk4_sensitivities_generic<
    const NX: usize,
    const NU: usize,
    const NP: usize,
    const NY: usize,
    const NH: usize,
    M: Model<NX, NU, NP, NY, NH> + ?Sized,
>(
    model: &M,
    x: &mut [f64; NX],
    u: &[f64; NU],
    p: &[f64; NP],
    h: f64,
    n: usize,
    a: &mut [[f64; NX]; NX],
    b: &mut [[f64; NU]; NX],
) {
    // S = [A | B] of the map from the interval start to the current substep.
    let mut sa = [[0.0; NX]; NX];
    for (i, row) in sa.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    let mut sb = [[0.0; NU]; NX];
    // Stage point and its sensitivities T_s; stage derivative k_s and its dk_s.
    let mut xs = [0.0; NX];
    let (mut ta, mut tb) = (sa, sb);
    let mut k = [0.0; NX];
    let (mut da, mut db) = ([[0.0; NX]; NX], [[0.0; NU]; NX]);
    const C: [f64; 4] = [0.0, 0.5, 0.5, 1.0];
    const W: [f64; 4] = [1.0, 2.0, 2.0, 1.0];
    for _ in 0..n {
        // Σ_s W_s k_s and Σ_s W_s dk_s, accumulated stage by stage in the order of
        // `k1 + 2 k2 + 2 k3 + k4` (bit-identical to summing at the end).
        let mut acc_x = [0.0; NX];
        let mut acc_a = [[0.0; NX]; NX];
        let mut acc_b = [[0.0; NU]; NX];
        for s in 0..4 {
            // Stage point x_s = x + c_s h k_{s-1}, T_s = S + c_s h dk_{s-1}.
            if s == 0 {
                xs = *x;
                ta = sa;
                tb = sb;
            } else {
                let c = C[s] * h;
                for i in 0..NX {
                    xs[i] = x[i] + c * k[i];
                    for j in 0..NX {
                        // Inert columns stay `e_j` (`da` is zero there); `M::INERT_STATES`
                        // is a constant, so the unrolled loop has no test left.
                        if M::INERT_STATES[j] {
                            continue;
                        }
                        ta[i][j] = sa[i][j] + c * da[i][j];
                    }
                    for j in 0..NU {
                        tb[i][j] = sb[i][j] + c * db[i][j];
                    }
                }
            }
            // k = f(x_s), dk = f_x T + [0 | f_u] (generated: structural non-zeros only).
            model.dynamics_tangent(&xs, u, p, &mut k, &ta, &tb, &mut da, &mut db);
            let wt = W[s];
            for i in 0..NX {
                acc_x[i] += wt * k[i];
                for j in 0..NX {
                    if M::INERT_STATES[j] {
                        continue;
                    }
                    acc_a[i][j] += wt * da[i][j];
                }
                for j in 0..NU {
                    acc_b[i][j] += wt * db[i][j];
                }
            }
        }
        let w = h / 6.0;
        for i in 0..NX {
            x[i] += w * acc_x[i];
            for j in 0..NX {
                if M::INERT_STATES[j] {
                    continue;
                }
                sa[i][j] += w * acc_a[i][j];
            }
            for j in 0..NU {
                sb[i][j] += w * acc_b[i][j];
            }
        }
    }
    *a = sa;
    *b = sb;
}
