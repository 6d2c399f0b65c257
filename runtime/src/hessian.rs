//! The exact second-order part of the condensed Lagrangian's Hessian, by a second-order
//! adjoint (forward over reverse) of the discrete RK4 scheme.
//!
//! The condensed Lagrangian is `L(w) = Σ_k Σ_i c_ki y_i(x_k)² + Σ r u² − Σ_k Σ_i λ_ki h_i(x_k)`
//! with `x_k = x_k(w)` the single-shooting states (`c_ki` the stage plus terminal weight,
//! `λ` the QP's row multipliers; the input terms and input rows are quadratic or linear in `w`
//! and their curvature is already in the Gauss–Newton Hessian). Its Hessian is
//! `H = H_GN + S` with the second-order part
//!
//! `S = Σ_k S_kᵀ G_k S_k + Σ_k Z_kᵀ ∇²_{(x,u)}(λ̄_{k+1}ᵀ Φ)(x_k, u_k) Z_k`,
//!
//! where `G_k = Σ_i 2 c_ki y_i ∇²y_i − Σ_i λ_ki ∇²h_i` is the state curvature at `x_k`,
//! `S_k = ∂x_k/∂w`, `Z_k = ∂(x_k, u_k)/∂w`, `Φ` the RK4 map of one interval and `λ̄_k` the
//! adjoint of `x_k` (`λ̄_N = g_N`, `λ̄_k = g_k + A_kᵀ λ̄_{k+1}` with the seed
//! `g_k = Σ_i 2 c_ki y_i ∇y_i − Σ_i λ_ki ∇h_i`). Inside one interval the map is a chain of
//! stage evaluations `k_s = f(z_s)` joined by linear combinations, which add no curvature, so
//! `∇²(pᵀ Φ) = Σ_stages T_sᵀ ∇²_z(μ_sᵀ f)(z_s) T_s`, with `μ_s` the adjoint of the stage
//! derivative `k_s` (one reverse sweep) and `T_s` the stage point's tangent (one forward sweep
//! with the same recursion as the integrator's sensitivities).
//!
//! Nothing is stored across calls, so the controller's workspace does not grow. Within a
//! call, the reverse sweep keeps one interval's stage points and stage adjoints and, per
//! interval, the interval Hessian and sensitivities `(∇²(pᵀΦ), A, B)`: `N (2 NX² + 2 NX NU +
//! NU²)` numbers on the stack (16 000 B for the default fish spec, 12 000 B for the paper's),
//! so the forward sweep only contracts them with `Z_k` instead of repeating each interval's
//! reverse sweep.
//!
//! Cost: one reverse sweep over the horizon (each interval: a re-simulation keeping the stage
//! points, the stage adjoints by the generated [`Model::dynamics_vjp`], then per stage one
//! generated kernel for the tangent and the congruence `Tᵀ ∇²(μᵀ f) T`,
//! [`Model::dynamics_tangent_congruence`], over the non-inert columns and the structural
//! non-zeros of `T`), a few linearisations' worth of instructions, against one
//! linearisation per free coordinate for the forward-difference Hessian it replaces. The
//! firmware's build (`compact-solver`) keeps the separate tangent and congruence kernels and
//! the Jacobian-based reverse sweep, which take less flash and more instructions.
#![allow(clippy::indexing_slicing)]
// Matrix code reads best with explicit row/column counters; every index is a loop counter
// over a const-length array, a substep `j < MAX_SUBSTEPS`, or a move offset `< NW`.
#![allow(clippy::needless_range_loop)]

#[cfg(feature = "compact-solver")]
use crate::integrator::Rk4;
use crate::model::Model;

/// Most RK4 substeps per interval the exact Hessian handles (its reverse sweep keeps the
/// substep states and stage adjoints of one interval on the stack); models with more use the
/// difference Hessian.
pub const MAX_SUBSTEPS: usize = 16;

/// RK4 stage offsets `c_s` and weights `b_s · 6`.
const C: [f64; 4] = [0.0, 0.5, 0.5, 1.0];
const W: [f64; 4] = [1.0, 2.0, 2.0, 1.0];

/// What one interval's reverse sweep leaves for its forward sweep.
struct IntervalAdjoint<const NX: usize> {
    /// Stage adjoints `μ_{j,s}` (adjoint of `k_s` of substep `j`).
    mu: [[[f64; NX]; 4]; MAX_SUBSTEPS],
    /// The adjoint of the interval's initial state, `A_kᵀ p_end`.
    p_start: [f64; NX],
    /// Scratch: the stage points `z_{j,s}` of the interval (kept here, zeroed once per
    /// exact Hessian rather than once per interval).
    #[cfg(not(feature = "compact-solver"))]
    z: [[[f64; NX]; 4]; MAX_SUBSTEPS],
}

/// The reverse sweep of one interval from `x` with input `u`: stage adjoints and `Aᵀ p_end`.
///
/// The re-simulation keeps every stage point (the integrator's operations, so the points
/// of [`Rk4::integrate`](crate::integrator::Rk4::integrate); the last substep's too), and the reverse pass takes each stage's
/// `(∂f/∂x)ᵀ μ` from [`Model::dynamics_vjp`] at the stored point: no Jacobian evaluated
/// twice per stage, none stored.
#[cfg(not(feature = "compact-solver"))]
#[allow(clippy::too_many_arguments)]
fn interval_adjoint<
    const NX: usize,
    const NU: usize,
    const NP: usize,
    const NY: usize,
    const NH: usize,
    M: Model<NX, NU, NP, NY, NH>,
>(
    model: &M,
    x: &[f64; NX],
    u: &[f64; NU],
    p: &[f64; NP],
    h: f64,
    n: usize,
    p_end: &[f64; NX],
    out: &mut IntervalAdjoint<NX>,
) {
    let mut xc = *x;
    let (mut k1, mut k2, mut k3, mut k4) = ([0.0; NX], [0.0; NX], [0.0; NX], [0.0; NX]);
    let axpy = |x: &[f64; NX], a: f64, k: &[f64; NX], out: &mut [f64; NX]| {
        for i in 0..NX {
            out[i] = x[i] + a * k[i];
        }
    };
    for j in 0..n {
        let z = &mut out.z[j];
        z[0] = xc;
        model.dynamics(&xc, u, p, &mut k1);
        axpy(&xc, 0.5 * h, &k1, &mut z[1]);
        model.dynamics(&z[1], u, p, &mut k2);
        axpy(&xc, 0.5 * h, &k2, &mut z[2]);
        model.dynamics(&z[2], u, p, &mut k3);
        axpy(&xc, h, &k3, &mut z[3]);
        // The last substep's end is the next interval's start, not needed here.
        if j + 1 < n {
            model.dynamics(&z[3], u, p, &mut k4);
            for i in 0..NX {
                xc[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
        }
    }
    let mut pbar = *p_end;
    let mut kd = [0.0; NX];
    for j in (0..n).rev() {
        // x⁺ = x + h/6 Σ W_s k_s, z_s = x + C_s h k_{s−1}: k̄_s = h/6 W_s x̄⁺ + C_{s+1} h z̄_{s+1}.
        let mut zbar_next = [0.0; NX];
        let mut xbar = pbar;
        for s in (0..4).rev() {
            let mut mu = [0.0; NX];
            for i in 0..NX {
                let from_next = if s < 3 {
                    C[s + 1] * h * zbar_next[i]
                } else {
                    0.0
                };
                mu[i] = h / 6.0 * W[s] * pbar[i] + from_next;
            }
            let mut zbar = [0.0; NX];
            model.dynamics_vjp(&out.z[j][s], u, p, &mu, &mut kd, &mut zbar);
            for i in 0..NX {
                xbar[i] += zbar[i];
            }
            out.mu[j][s] = mu;
            zbar_next = zbar;
        }
        pbar = xbar;
    }
    out.p_start = pbar;
}

/// The reverse sweep of one interval from `x` with input `u`: stage adjoints and `Aᵀ p_end`
/// (the firmware's: the stage Jacobians of one substep at a time, in less code).
#[cfg(feature = "compact-solver")]
#[allow(clippy::too_many_arguments)]
fn interval_adjoint<
    const NX: usize,
    const NU: usize,
    const NP: usize,
    const NY: usize,
    const NH: usize,
    M: Model<NX, NU, NP, NY, NH>,
>(
    model: &M,
    x: &[f64; NX],
    u: &[f64; NU],
    p: &[f64; NP],
    h: f64,
    n: usize,
    p_end: &[f64; NX],
    out: &mut IntervalAdjoint<NX>,
) {
    // Substep start states.
    let mut xs = [[0.0; NX]; MAX_SUBSTEPS];
    let mut xc = *x;
    let mut zs = [0.0; NX];
    xs[0] = xc;
    for j in 1..n {
        // One substep of length `h`: the same operations as the linearisation's integrator.
        // (The last substep's end is the next interval's start, not needed here.)
        Rk4::<NX, NU>::integrate(model, &mut xc, u, p, h, 1);
        xs[j] = xc;
    }
    let mut pbar = *p_end;
    let mut jx = [[[0.0; NX]; NX]; 4];
    let mut ju = [[0.0; NU]; NX];
    let mut kd = [0.0; NX];
    for j in (0..n).rev() {
        // Stage points and `∂f/∂x` there.
        let xj = xs[j];
        for s in 0..4 {
            for i in 0..NX {
                zs[i] = if s == 0 {
                    xj[i]
                } else {
                    xj[i] + C[s] * h * kd[i]
                };
            }
            model.dynamics_jacobian(&zs, u, p, &mut kd, &mut jx[s], &mut ju);
        }
        // x⁺ = x + h/6 Σ W_s k_s, z_s = x + C_s h k_{s−1}: k̄_s = h/6 W_s x̄⁺ + C_{s+1} h z̄_{s+1}.
        let mut zbar_next = [0.0; NX];
        let mut xbar = pbar;
        for s in (0..4).rev() {
            let mut mu = [0.0; NX];
            for i in 0..NX {
                let from_next = if s < 3 {
                    C[s + 1] * h * zbar_next[i]
                } else {
                    0.0
                };
                mu[i] = h / 6.0 * W[s] * pbar[i] + from_next;
            }
            let mut zbar = [0.0; NX];
            for i in 0..NX {
                let m = mu[i];
                if m != 0.0 {
                    for l in 0..NX {
                        // No derivative depends on an inert state: its column of `jx` is
                        // zero and its `zbar` stays +0.
                        if M::INERT_STATES[l] {
                            continue;
                        }
                        zbar[l] += jx[s][i][l] * m;
                    }
                }
            }
            for i in 0..NX {
                xbar[i] += zbar[i];
            }
            out.mu[j][s] = mu;
            zbar_next = zbar;
        }
        pbar = xbar;
    }
    out.p_start = pbar;
}

/// `acc += Tᵀ H T` for the stage tangent `T = [[ta, tb], [0, I]]` of `z = (x, u)` and the
/// stage Hessian `H = [[hxx, hxu], [hxuᵀ, huu]]` (symmetric blocks both triangles), `acc`
/// in the same block form (both triangles): the default of
/// [`Model::dynamics_hessian_congruence`]. A state row with curvature is never inert (no
/// derivative depends on an inert state), and such a row's tangent is zero along the inert
/// directions, so the inert rows of `axx` get nothing and are not visited.
///
/// Per stage only the rows of `H` with a non-zero are formed, `(H T)_a` once per such row:
/// the upper triangle of `axx` only would be a variable trip count that does not vectorise,
/// and dense rows with branch-free zero tests do more work.
#[allow(clippy::too_many_arguments)]
pub(crate) fn add_congruence<const NX: usize, const NU: usize>(
    ta: &[[f64; NX]; NX],
    tb: &[[f64; NU]; NX],
    hxx: &[[f64; NX]; NX],
    hxu: &[[f64; NU]; NX],
    huu: &[[f64; NU]; NU],
    inert: &[bool; NX],
    axx: &mut [[f64; NX]; NX],
    axu: &mut [[f64; NU]; NX],
    auu: &mut [[f64; NU]; NU],
) {
    // The input rows of H T contribute `hxuᵀ tb + huu` to the uu block (their x-columns feed
    // the block below the diagonal, which symmetry gives); the fish has `hxu = huu = 0`
    // structurally.
    let mut input_curvature = false;
    for a in 0..NX {
        // (H T)_a = Σ_b hxx[a][b] T_b + Σ_l hxu[a][l] e_l; a zero `hxx[a][b]` is skipped (the
        // stage Hessian is mostly structural zeros), the row itself is over all columns (a
        // fixed trip count; inert columns of `ta` are zero in the rows that have curvature).
        let mut vx = [0.0; NX];
        let mut vu = [0.0; NU];
        let mut live = false;
        for b in 0..NX {
            let v = hxx[a][b];
            if v != 0.0 {
                live = true;
                for c in 0..NX {
                    vx[c] += v * ta[b][c];
                }
                for c in 0..NU {
                    vu[c] += v * tb[b][c];
                }
            }
        }
        for c in 0..NU {
            if hxu[a][c] != 0.0 {
                live = true;
                input_curvature = true;
                vu[c] += hxu[a][c];
            }
        }
        if !live {
            continue;
        }
        for r in 0..NX {
            if inert[r] {
                continue;
            }
            let t = ta[a][r];
            if t != 0.0 {
                for c in 0..NX {
                    axx[r][c] += t * vx[c];
                }
                for c in 0..NU {
                    axu[r][c] += t * vu[c];
                }
            }
        }
        for r in 0..NU {
            let t = tb[a][r];
            if t != 0.0 {
                for c in 0..NU {
                    auu[r][c] += t * vu[c];
                }
            }
        }
    }
    if input_curvature || huu.iter().any(|r| r.iter().any(|&v| v != 0.0)) {
        for l in 0..NU {
            for c in 0..NU {
                let mut v = huu[l][c];
                for b in 0..NX {
                    v += hxu[b][l] * tb[b][c];
                }
                auu[l][c] += v;
            }
        }
    }
}

/// The interval's forward sweep: `∇²_{(x,u)}(p_endᵀ Φ)` from the stage adjoints, with the
/// tangents propagated by the integrator's recursion. Returns `(hxx, hxu, huu, A, B)`.
#[allow(clippy::type_complexity, clippy::too_many_arguments)]
fn interval_hessian<
    const NX: usize,
    const NU: usize,
    const NP: usize,
    const NY: usize,
    const NH: usize,
    M: Model<NX, NU, NP, NY, NH>,
>(
    model: &M,
    x: &[f64; NX],
    u: &[f64; NU],
    p: &[f64; NP],
    h: f64,
    n: usize,
    adj: &IntervalAdjoint<NX>,
) -> (
    [[f64; NX]; NX],
    [[f64; NU]; NX],
    [[f64; NU]; NU],
    [[f64; NX]; NX],
    [[f64; NU]; NX],
) {
    let mut xc = *x;
    let mut sa = [[0.0; NX]; NX];
    for (i, row) in sa.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    let mut sb = [[0.0; NU]; NX];
    let (mut axx, mut axu, mut auu) = ([[0.0; NX]; NX], [[0.0; NU]; NX], [[0.0; NU]; NU]);
    let mut xs = [0.0; NX];
    let (mut ta, mut tb) = (sa, sb);
    let mut k = [0.0; NX];
    let (mut da, mut db) = ([[0.0; NX]; NX], [[0.0; NU]; NX]);
    for j in 0..n {
        let mut acc_x = [0.0; NX];
        let mut acc_a = [[0.0; NX]; NX];
        let mut acc_b = [[0.0; NU]; NX];
        for s in 0..4 {
            // The first stage is at the substep's start, with its sensitivities as tangent.
            let (zx, za, zb) = if s == 0 {
                (&xc, &sa, &sb)
            } else {
                let c = C[s] * h;
                for i in 0..NX {
                    xs[i] = xc[i] + c * k[i];
                    for l in 0..NX {
                        // Inert columns stay the `e_l` of the initial copy of `sa`.
                        if M::INERT_STATES[l] {
                            continue;
                        }
                        ta[i][l] = sa[i][l] + c * da[i][l];
                    }
                    for l in 0..NU {
                        tb[i][l] = sb[i][l] + c * db[i][l];
                    }
                }
                (&xs, &ta, &tb)
            };
            // One kernel for both (a shared tape); the firmware (`compact-solver`) calls the
            // two it has anyway, so that the fused one costs it no flash.
            #[cfg(not(feature = "compact-solver"))]
            model.dynamics_tangent_congruence(
                zx,
                u,
                p,
                &adj.mu[j][s],
                za,
                zb,
                &mut k,
                &mut da,
                &mut db,
                &mut axx,
                &mut axu,
                &mut auu,
            );
            #[cfg(feature = "compact-solver")]
            {
                model.dynamics_hessian_congruence(
                    zx,
                    u,
                    p,
                    &adj.mu[j][s],
                    za,
                    zb,
                    &mut axx,
                    &mut axu,
                    &mut auu,
                );
                model.dynamics_tangent(zx, u, p, &mut k, za, zb, &mut da, &mut db);
            }
            // Inert columns of `ta` stay `e_j`: the tangent kernel may leave their `da` as
            // zero without reading them, which is what the recursion gives.
            let wt = W[s];
            for i in 0..NX {
                acc_x[i] += wt * k[i];
                for l in 0..NX {
                    if M::INERT_STATES[l] {
                        continue;
                    }
                    acc_a[i][l] += wt * da[i][l];
                }
                for l in 0..NU {
                    acc_b[i][l] += wt * db[i][l];
                }
            }
        }
        let w = h / 6.0;
        for i in 0..NX {
            xc[i] += w * acc_x[i];
            for l in 0..NX {
                if M::INERT_STATES[l] {
                    continue;
                }
                sa[i][l] += w * acc_a[i][l];
            }
            for l in 0..NU {
                sb[i][l] += w * acc_b[i][l];
            }
        }
    }
    (axx, axu, auu, sa, sb)
}

/// The state seed `g = Σ_i 2 c_i y_i ∇y_i − Σ_i λ_i ∇h_i` at `x` and the output multipliers
/// `2 c_i y_i` (zero for unweighted outputs, whose rows the cost kernel may leave unwritten).
#[allow(clippy::too_many_arguments)]
fn state_seed<
    const NX: usize,
    const NU: usize,
    const NP: usize,
    const NY: usize,
    const NH: usize,
    M: Model<NX, NU, NP, NY, NH>,
>(
    model: &M,
    mode: usize,
    x: &[f64; NX],
    p: &[f64; NP],
    weight: &[f64; NY],
    lam: &[f64; NH],
    cy: &mut [f64; NY],
) -> [f64; NX] {
    let mut g = [0.0; NX];
    let mut y = [0.0; NY];
    let mut jy = [[0.0; NX]; NY];
    model.cost_outputs_jacobian(mode, x, p, &mut y, &mut jy);
    for i in 0..NY {
        cy[i] = if weight[i] == 0.0 {
            0.0
        } else {
            2.0 * weight[i] * y[i]
        };
        if cy[i] != 0.0 {
            for l in 0..NX {
                g[l] += cy[i] * jy[i][l];
            }
        }
    }
    if lam.iter().any(|&l| l != 0.0) {
        let mut hv = [0.0; NH];
        let mut jh = [[0.0; NX]; NH];
        model.constraints_jacobian(x, p, &mut hv, &mut jh);
        for i in 0..NH {
            if lam[i] != 0.0 {
                for l in 0..NX {
                    g[l] -= lam[i] * jh[i][l];
                }
            }
        }
    }
    g
}

/// The inputs of one exact-Hessian evaluation: the stored linearisation's point, weights and
/// the QP's path-row multipliers.
pub(crate) struct Point<
    'a,
    const NX: usize,
    const NP: usize,
    const NY: usize,
    const N: usize,
    const NW: usize,
> {
    /// Mode (selects the cost-output kernel).
    pub mode: usize,
    /// Parameters.
    pub p: &'a [f64; NP],
    /// Initial state.
    pub x0: &'a [f64; NX],
    /// Predicted states `x_1 … x_N` of `w` (the linearisation's).
    pub xs: &'a [[f64; NX]; N],
    /// Controls.
    pub w: &'a [f64; NW],
    /// Stage output weights.
    pub q: &'a [f64; NY],
    /// Terminal output weights (added at `k = N`).
    pub qt: &'a [f64; NY],
    /// Multipliers of the path rows, `lam[k·NH + i]` for `h_i(x_{k+1})`.
    pub lam: &'a [f64],
}

/// `soc ← S`, the exact second-order part of the Lagrangian Hessian at `pt` (symmetric, both
/// triangles). Returns `false` (and leaves `soc` unspecified) when the model has more than
/// [`MAX_SUBSTEPS`] substeps or the result is not finite; the caller then uses another
/// Hessian.
pub(crate) fn second_order_part<
    const NX: usize,
    const NU: usize,
    const NP: usize,
    const NY: usize,
    const NH: usize,
    const N: usize,
    const TC: usize,
    const NW: usize,
    M: Model<NX, NU, NP, NY, NH>,
>(
    model: &M,
    pt: &Point<'_, NX, NP, NY, N, NW>,
    soc: &mut [[f64; NW]; NW],
) -> bool {
    let n = M::SUBSTEPS.max(1);
    if n > MAX_SUBSTEPS || N == 0 {
        return false;
    }
    let h = M::DT / n as f64;
    let move_of = |k: usize| -> [f64; NU] {
        let m = k.min(TC - 1);
        let mut u = [0.0; NU];
        u.copy_from_slice(&pt.w[m * NU..(m + 1) * NU]);
        u
    };
    let weight = |k: usize| -> [f64; NY] {
        let mut c = *pt.q;
        if k == N - 1 {
            for i in 0..NY {
                c[i] += pt.qt[i];
            }
        }
        c
    };
    let lam_at = |k: usize| -> [f64; NH] {
        let mut l = [0.0; NH];
        for i in 0..NH {
            l[i] = pt.lam.get(k * NH + i).copied().unwrap_or(0.0);
        }
        l
    };
    let state = |k: usize| -> &[f64; NX] { if k == 0 { pt.x0 } else { &pt.xs[k - 1] } };

    // Reverse sweep: `lbar[k] = λ̄_{k+1}` (the adjoint of x_{k+1}), the output multipliers at
    // x_{k+1}, and interval k's Hessian and sensitivities (its stage adjoints need λ̄_{k+1},
    // its contraction needs S_k from the forward sweep).
    let mut lbar = [[0.0; NX]; N];
    let mut cys = [[0.0; NY]; N];
    let mut adj = IntervalAdjoint {
        mu: [[[0.0; NX]; 4]; MAX_SUBSTEPS],
        p_start: [0.0; NX],
        #[cfg(not(feature = "compact-solver"))]
        z: [[[0.0; NX]; 4]; MAX_SUBSTEPS],
    };
    let mut carry = [0.0; NX];
    #[allow(clippy::type_complexity)]
    let mut store: [(
        [[f64; NX]; NX],
        [[f64; NU]; NX],
        [[f64; NU]; NU],
        [[f64; NX]; NX],
        [[f64; NU]; NX],
    ); N] = [(
        [[0.0; NX]; NX],
        [[0.0; NU]; NX],
        [[0.0; NU]; NU],
        [[0.0; NX]; NX],
        [[0.0; NU]; NX],
    ); N];
    for k in (0..N).rev() {
        let g = state_seed(
            model,
            pt.mode,
            &pt.xs[k],
            pt.p,
            &weight(k),
            &lam_at(k),
            &mut cys[k],
        );
        for i in 0..NX {
            lbar[k][i] = g[i] + carry[i];
        }
        let u = move_of(k);
        interval_adjoint(model, state(k), &u, pt.p, h, n, &lbar[k], &mut adj);
        // λ̄_k = g_k + A_kᵀ λ̄_{k+1}: interval k maps x_k → x_{k+1}.
        carry = adj.p_start;
        store[k] = interval_hessian(model, state(k), &u, pt.p, h, n, &adj);
    }

    // Forward sweep. The state curvature at x_{k+1} (outputs and constraint rows) is
    // contracted with S_{k+1}, as is interval k+1's `hxx`: the two are added first, so each
    // sample costs one `Sᵀ G S` instead of two.
    *soc = [[0.0; NW]; NW];
    let mut s = [[0.0; NW]; NX];
    // The state curvature at x_k (none at the fixed x_0).
    let mut g_at = [[0.0; NX]; NX];
    for k in 0..N {
        let m = k.min(TC - 1);
        let off = m * NU;
        let (hxx, hxu, huu, a, b) = &store[k];
        // Z_kᵀ H Z_k with Z_k = [S_k; E_m]: S_kᵀ hxx S_k + (S_kᵀ hxu E_m + transpose) + E_mᵀ huu E_m.
        for i in 0..NX {
            for l in 0..NX {
                g_at[i][l] += hxx[i][l];
            }
        }
        add_state_curvature(&g_at, &s, soc);
        add_input_curvature(hxu, huu, &s, off, soc);
        s = propagate(a, b, &s, off);
        // The state curvature at x_{k+1}: outputs with their multipliers, constraint rows
        // with theirs.
        g_at = state_curvature(model, &pt.xs[k], pt.p, &cys[k], &lam_at(k));
    }
    add_state_curvature(&g_at, &s, soc);
    soc.iter().all(|r| r.iter().all(|v| v.is_finite()))
}

/// `soc += (S_kᵀ hxu E_m + transpose) + E_mᵀ huu E_m`: the input part of interval `k`'s
/// `Z_kᵀ H Z_k` with `Z_k = [S_k; E_m]`, move `m` at column `off`.
fn add_input_curvature<const NX: usize, const NU: usize, const NW: usize>(
    hxu: &[[f64; NU]; NX],
    huu: &[[f64; NU]; NU],
    s: &[[f64; NW]; NX],
    off: usize,
    soc: &mut [[f64; NW]; NW],
) {
    if hxu.iter().any(|r| r.iter().any(|&v| v != 0.0)) {
        // (S_kᵀ hxu)_{c,l} over contiguous rows of S (each sum still in the order
        // i = 0, 1, …, so the values are those of the column-wise dot products).
        let mut shu = [[0.0; NW]; NU];
        for i in 0..NX {
            for l in 0..NU {
                let hv = hxu[i][l];
                for c in 0..NW {
                    shu[l][c] += s[i][c] * hv;
                }
            }
        }
        for c in 0..NW {
            for l in 0..NU {
                let v = shu[l][c];
                soc[c][off + l] += v;
                soc[off + l][c] += v;
            }
        }
    }
    for l in 0..NU {
        for j in 0..NU {
            soc[off + l][off + j] += huu[l][j];
        }
    }
}

/// `S_{k+1} = A S_k + B E_m`, move `m` at column `off`.
fn propagate<const NX: usize, const NU: usize, const NW: usize>(
    a: &[[f64; NX]; NX],
    b: &[[f64; NU]; NX],
    s: &[[f64; NW]; NX],
    off: usize,
) -> [[f64; NW]; NX] {
    let mut sn = [[0.0; NW]; NX];
    for i in 0..NX {
        for (l, &av) in a[i].iter().enumerate() {
            if av != 0.0 {
                for c in 0..NW {
                    sn[i][c] += av * s[l][c];
                }
            }
        }
        for j in 0..NU {
            sn[i][off + j] += b[i][j];
        }
    }
    sn
}

/// The state curvature `G = Σ_i cy_i ∇²y_i − Σ_i λ_i ∇²h_i` at `x`, from the output
/// multipliers `cy` and the constraint rows' multipliers `lam`.
fn state_curvature<
    const NX: usize,
    const NU: usize,
    const NP: usize,
    const NY: usize,
    const NH: usize,
    M: Model<NX, NU, NP, NY, NH>,
>(
    model: &M,
    x: &[f64; NX],
    p: &[f64; NP],
    cy: &[f64; NY],
    lam: &[f64; NH],
) -> [[f64; NX]; NX] {
    let mut g = [[0.0; NX]; NX];
    if cy.iter().any(|&c| c != 0.0) {
        model.outputs_hessian(x, p, cy, &mut g);
    }
    if lam.iter().any(|&l| l != 0.0) {
        let mut gh = [[0.0; NX]; NX];
        model.constraints_hessian(x, p, lam, &mut gh);
        for i in 0..NX {
            for l in 0..NX {
                g[i][l] -= gh[i][l];
            }
        }
    }
    g
}

/// `soc += Sᵀ G S` for a symmetric state curvature `G` (sparse rows skipped).
///
/// Row by row of `soc`: each row is loaded once and gets the live rows' contributions in
/// the order `i = 0, 1, …` (the values of one rank-one update per live row, with a row of
/// `soc` read and written once instead of once per live row).
#[cfg(not(feature = "compact-solver"))]
fn add_state_curvature<const NX: usize, const NW: usize>(
    g: &[[f64; NX]; NX],
    s: &[[f64; NW]; NX],
    soc: &mut [[f64; NW]; NW],
) {
    let mut gs = [[0.0; NW]; NX];
    let mut live = [false; NX];
    let mut any = false;
    for i in 0..NX {
        for l in 0..NX {
            let v = g[i][l];
            if v != 0.0 {
                live[i] = true;
                for c in 0..NW {
                    gs[i][c] += v * s[l][c];
                }
            }
        }
        any |= live[i];
    }
    if !any {
        return;
    }
    for r in 0..NW {
        let mut row = soc[r];
        for i in 0..NX {
            let t = s[i][r];
            if live[i] && t != 0.0 {
                for c in 0..NW {
                    row[c] += t * gs[i][c];
                }
            }
        }
        soc[r] = row;
    }
}

/// `soc += Sᵀ G S` as one rank-one update per live row of `G`: the same additions in the same
/// order as the row-by-row version above, in less code (feature `compact-solver`) and more
/// loads and stores of `soc`.
#[cfg(feature = "compact-solver")]
fn add_state_curvature<const NX: usize, const NW: usize>(
    g: &[[f64; NX]; NX],
    s: &[[f64; NW]; NX],
    soc: &mut [[f64; NW]; NW],
) {
    for i in 0..NX {
        let mut gs = [0.0; NW];
        let mut live = false;
        for l in 0..NX {
            let v = g[i][l];
            if v != 0.0 {
                live = true;
                for c in 0..NW {
                    gs[c] += v * s[l][c];
                }
            }
        }
        if !live {
            continue;
        }
        for r in 0..NW {
            let t = s[i][r];
            if t != 0.0 {
                for c in 0..NW {
                    soc[r][c] += t * gs[c];
                }
            }
        }
    }
}
