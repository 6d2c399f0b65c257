//! The best open-loop time to arrive: a minimum-time optimal control problem solved
//! offline per sweep case, so that the controller's time to arrive is a ratio against what
//! the fish could do, not an impression.
//!
//! # The problem
//!
//! The averaged fish ([`AveragedPlant::rhs`], eqs. (1) + (4a)–(4c), no current) starts at rest
//! at the origin facing +x; the target is `d` metres away at relative bearing `b`. Find the
//! smallest `T` and inputs `0 ≤ u1 ≤ 0.5`, `|u2| ≤ 0.2` such that at `T` the fish is within
//! [`crate::success::DISTANCE_M`] of the target and slower than [`crate::success::SPEED_MPS`] — the arrival set
//! of the sweep's "time to arrive" (the closed loop's first 0.1 s sample inside both).
//!
//! # How it is solved
//!
//! Direct single shooting: the inputs are piecewise constant on `N` equal intervals of
//! `T / N` ([`MinTimeSettings::intervals`]), integrated by classical RK4 with steps of at most
//! [`MinTimeSettings::max_step_s`]. For a fixed `T` the *feasibility* problem
//!
//! ```text
//! min_w  max(0, r(T)/r_in − 1)² + max(0, s(T)/s_in − 1)²     (r: distance, s: speed)
//! ```
//!
//! over the input box (plus small centring terms, `PULL`) is solved by a box-constrained
//! Levenberg–Marquardt method with exact Jacobians (the discrete adjoint of the RK4 steps); the
//! hinges vanish exactly when the shooting trajectory ends inside the slightly shrunk set
//! `r ≤ r_in`, `s ≤ s_in` (the margin absorbs the difference between the shooting integrator
//! and the plant's), and the solve stops there. The smallest feasible `T` is found by bisection,
//! each solve warm-started from the last feasible inputs (the same vector: the intervals are
//! fractions of `T`), from several starts (a turn toward the target's side, both sides when it
//! is nearly behind, and in the sweep the closed loop's own inputs: a local optimiser finds a
//! local optimum, and the turning side is the main source of them). Every feasible
//! candidate is then *replayed on the plant itself* ([`AveragedPlant`], RK4 at 0.01 s) and
//! its first 0.1 s sample inside the true arrival set is the time reported.
//!
//! # What the number is, and is not
//!
//! It is the **best open-loop time found**: the arrival time, on the same plant and by the
//! same definition as the closed loop's, of an input sequence computed with perfect knowledge
//! of the model, the target and the whole future. It is *achievable* — so it is an **upper**
//! bound on the true minimum time — and by construction close to a local minimum of it; it
//! is **not** a proof that no faster input exists (the optimiser is local, the inputs are
//! piecewise constant on `N` intervals, and the bisection stops at
//! [`MinTimeSettings::time_tol_s`]). A controller ratio below 1 against it would show that the
//! optimiser missed a better solution. The provable *lower* bound stays
//! [`crate::sweep::time_lower_bound`] (energy and top speed, ignoring turning and stopping);
//! the true minimum lies between the two.

use crate::closed_loop::FINE_SAMPLE_S;
use crate::fish::{
    K_FORCE, K_MOMENT, K_T, K_TAU, K_X, K_Y, LAMBDA_Z, M_X, M_Y, R_BT, U1_MAX, U1_MIN, U2_MAX,
};
use crate::plant::{AveragedPlant, Plant, WaterCurrent, rk4_step};
use crate::success::{DISTANCE_M as ARRIVE_DISTANCE_M, SPEED_MPS as ARRIVE_SPEED_MPS};

/// Settings of [`min_time`]: a flat struct of documented fields with a [`Default`].
#[derive(Clone, Debug, PartialEq)]
pub struct MinTimeSettings {
    /// Number of piecewise-constant input intervals `N` over `[0, T]`. Default 40.
    pub intervals: usize,
    /// Largest RK4 step of the shooting integrator (s). Default 0.25 s: the fastest time
    /// constant of the fish (yaw rate at full steering) is about 1 s.
    pub max_step_s: f64,
    /// The arrival set's distance (m): default [`crate::success::DISTANCE_M`], the sweep's.
    pub arrive_distance_m: f64,
    /// The arrival set's speed (m/s): default [`crate::success::SPEED_MPS`], the sweep's.
    pub arrive_speed_mps: f64,
    /// Distance the shooting trajectory must end within (m): a little inside
    /// [`crate::success::DISTANCE_M`], so that the plant replay lands inside the true set. Default 0.048.
    pub r_in_m: f64,
    /// Speed the shooting trajectory must end below (m/s), inside [`crate::success::SPEED_MPS`].
    /// Default 0.0095.
    pub s_in_mps: f64,
    /// Levenberg–Marquardt stops when a step is below this in every input (input units).
    /// Default 1e-9.
    pub tol: f64,
    /// Levenberg–Marquardt iteration limit per feasibility solve. Default 200.
    pub max_iterations: usize,
    /// The bisection stops when the feasible and infeasible horizons are this close (s).
    /// Default 0.5 s.
    pub time_tol_s: f64,
}

impl Default for MinTimeSettings {
    fn default() -> Self {
        Self {
            intervals: 40,
            arrive_distance_m: ARRIVE_DISTANCE_M,
            arrive_speed_mps: ARRIVE_SPEED_MPS,
            max_step_s: 0.25,
            r_in_m: 0.048,
            s_in_mps: 0.0095,
            tol: 1e-9,
            max_iterations: 200,
            time_tol_s: 0.5,
        }
    }
}

/// The result of [`min_time`].
#[derive(Clone, Debug, PartialEq)]
pub struct MinTimeSolution {
    /// The best open-loop time to arrive (s): the first 0.1 s sample at which the plant,
    /// driven by [`MinTimeSolution::inputs`], is inside the arrival set.
    pub time_s: f64,
    /// The horizon `T` of the shooting problem whose solution this is (s).
    pub horizon_s: f64,
    /// The inputs `[u1, u2]`, one per interval of `horizon_s / N` (0 after the horizon).
    pub inputs: Vec<[f64; 2]>,
    /// Which start won: `+1` or `−1`, the sign of `u2` in the generic initial guess; `0`,
    /// an [`InputSeed`].
    pub start: i8,
    /// Feasibility solves (Levenberg–Marquardt runs) spent over all starts.
    pub solves: usize,
    /// Levenberg–Marquardt iterations spent over all starts.
    pub iterations: usize,
}

/// Residuals of the feasibility problem: two hinges and four centring terms.
const R: usize = 6;
/// Weight `ε` of the centring residuals. The hinges alone give a Gauss–Newton model of rank
/// 2 on `2N` inputs, blind to anything that changes the end point only to second order (a
/// wiggle of the steering); the centring terms raise the rank to 6 and pull the solution
/// into the set rather than onto its edge, which makes it a better warm start for the next,
/// shorter horizon. Small, so that the hinges dominate outside the set.
const PULL: f64 = 0.1;

/// `u̇`'s thrust gain, `K_force K_t / (2 M_x)`.
const B_U: f64 = K_FORCE * K_T / (2.0 * M_X);
/// `v̇`'s steering gain, `K_force K_t / (2 M_y)`.
const B_V: f64 = K_FORCE * K_T / (2.0 * M_Y);
/// `ω̇`'s steering gain, `−K_moment K_t r_bt / (2 Λ_z)`.
const B_W: f64 = -K_MOMENT * K_T * R_BT / (2.0 * LAMBDA_Z);

/// The right-hand side of the averaged model without a current.
fn rhs(x: &[f64; 6], u: [f64; 2]) -> [f64; 6] {
    AveragedPlant::rhs(x, u, WaterCurrent::default())
}

/// `(∂f/∂x)ᵀ λ` and `(∂f/∂u)ᵀ λ` of [`rhs`] at `x` (the input enters linearly, so neither
/// depends on `u`).
fn rhs_vjp(x: &[f64; 6], l: &[f64; 6]) -> ([f64; 6], [f64; 2]) {
    let [_, _, psi, u, v, w] = *x;
    let (s, c) = psi.sin_cos();
    let (ax, ay, aw) = (K_X / M_X, K_Y / M_Y, K_TAU / LAMBDA_Z);
    let cm = (M_X - M_Y) / LAMBDA_Z;
    let gx = [
        0.0,
        0.0,
        (-s * u - c * v) * l[0] + (c * u - s * v) * l[1],
        c * l[0] + s * l[1] - 2.0 * ax * u.abs() * l[3] - w * l[4] - cm * v * l[5],
        -s * l[0] + c * l[1] + w * l[3] - 2.0 * ay * v.abs() * l[4] - cm * u * l[5],
        l[2] + v * l[3] - u * l[4] - 2.0 * aw * w.abs() * l[5],
    ];
    (gx, [B_U * l[3], B_V * l[4] + B_W * l[5]])
}

/// `x + a k`.
fn axpy(x: &[f64; 6], a: f64, k: &[f64; 6]) -> [f64; 6] {
    std::array::from_fn(|i| x[i] + a * k[i])
}

/// Single shooting of one horizon: `N` intervals of `T / N`, `m` RK4 steps each.
struct Shooting {
    target: [f64; 2],
    n: usize,
    m: usize,
    h: f64,
    r_in: f64,
    s_in: f64,
}

impl Shooting {
    fn new(target: [f64; 2], horizon_s: f64, st: &MinTimeSettings) -> Self {
        let dt = horizon_s / st.intervals as f64;
        let m = (dt / st.max_step_s).ceil().max(1.0) as usize;
        Self {
            target,
            n: st.intervals,
            m,
            h: dt / m as f64,
            r_in: st.r_in_m,
            s_in: st.s_in_mps,
        }
    }

    fn input(w: &[f64], k: usize) -> [f64; 2] {
        [w[2 * k], w[2 * k + 1]]
    }

    /// One RK4 step of the shooting integrator: the plant's ([`rk4_step`]), so the forward
    /// pass is the scheme the adjoint of [`Shooting::vjp`] differentiates.
    fn step(&self, x: &[f64; 6], u: [f64; 2]) -> [f64; 6] {
        rk4_step(|_, x| rhs(x, u), 0.0, x, self.h)
    }

    /// The residuals at `x` and their gradients with respect to `x`: the two hinges
    /// `max(0, r/r_in − 1)`, `max(0, s/s_in − 1)` (zero where inactive), then the centring
    /// pull `ε (ΔX, ΔY)/r_in`, `ε (u, v)/s_in` ([`PULL`]).
    fn residuals(&self, x: &[f64; 6]) -> ([f64; R], [[f64; 6]; R]) {
        let (ex, ey) = (x[0] - self.target[0], x[1] - self.target[1]);
        let r = ex.hypot(ey);
        let s = x[3].hypot(x[4]);
        let mut rho = [0.0; R];
        let mut d = [[0.0; 6]; R];
        if r > self.r_in {
            rho[0] = r / self.r_in - 1.0;
            d[0][0] = ex / (r * self.r_in);
            d[0][1] = ey / (r * self.r_in);
        }
        if s > self.s_in {
            rho[1] = s / self.s_in - 1.0;
            d[1][3] = x[3] / (s * self.s_in);
            d[1][4] = x[4] / (s * self.s_in);
        }
        for (k, (i, e, scale)) in [
            (0, ex, self.r_in),
            (1, ey, self.r_in),
            (3, x[3], self.s_in),
            (4, x[4], self.s_in),
        ]
        .into_iter()
        .enumerate()
        {
            rho[2 + k] = PULL * e / scale;
            d[2 + k][i] = PULL / scale;
        }
        (rho, d)
    }

    /// Whether `x` is inside the shrunk set (both hinges inactive).
    fn inside(&self, x: &[f64; 6]) -> bool {
        let r = (x[0] - self.target[0]).hypot(x[1] - self.target[1]);
        r <= self.r_in && x[3].hypot(x[4]) <= self.s_in
    }

    /// The feasibility cost `|ρ|²` of the inputs `w` (module docs).
    #[cfg(test)]
    fn cost(&self, w: &[f64]) -> f64 {
        let xs = self.forward(w);
        let (rho, _) = self.residuals(&xs[xs.len() - 1]);
        rho.iter().map(|v| v * v).sum()
    }

    /// The states at the start of every RK4 step and the final one (`N m + 1` states).
    fn forward(&self, w: &[f64]) -> Vec<[f64; 6]> {
        let mut xs = Vec::with_capacity(self.n * self.m + 1);
        let mut x = [0.0; 6];
        xs.push(x);
        for k in 0..self.n {
            let u = Self::input(w, k);
            for _ in 0..self.m {
                x = self.step(&x, u);
                xs.push(x);
            }
        }
        xs
    }

    /// The cost's gradient by the discrete adjoint of every RK4 step, into `g`.
    #[cfg(test)]
    fn gradient(&self, w: &[f64], g: &mut [f64]) {
        let xs = self.forward(w);
        let x = xs[xs.len() - 1];
        let (rho, d) = self.residuals(&x);
        let l = std::array::from_fn(|i| 2.0 * (0..R).map(|r| rho[r] * d[r][i]).sum::<f64>());
        self.vjp(w, &xs, l, g);
    }

    /// `(∂x_N/∂w)ᵀ λ_N` by the discrete adjoint of every RK4 step, into `g`; `xs` from
    /// [`Shooting::forward`] at the same `w`.
    fn vjp(&self, w: &[f64], xs: &[[f64; 6]], lambda_n: [f64; 6], g: &mut [f64]) {
        let mut l = lambda_n;
        g.fill(0.0);
        let h = self.h;
        for k in (0..self.n).rev() {
            let u = Self::input(w, k);
            let mut gu = [0.0; 2];
            for j in (0..self.m).rev() {
                // Recompute the stages of step (k, j), then run them backwards:
                // x⁺ = x + h/6 (k1 + 2 k2 + 2 k3 + k4), k_i = f(x_i), x_2 = x + h/2 k1,
                // x_3 = x + h/2 k2, x_4 = x + h k3.
                let x1 = xs[k * self.m + j];
                let k1 = rhs(&x1, u);
                let x2 = axpy(&x1, 0.5 * h, &k1);
                let k2 = rhs(&x2, u);
                let x3 = axpy(&x1, 0.5 * h, &k2);
                let k3 = rhs(&x3, u);
                let x4 = axpy(&x1, h, &k3);
                let mut lx = l;
                let mut bk: [[f64; 6]; 4] = [
                    std::array::from_fn(|i| h / 6.0 * l[i]),
                    std::array::from_fn(|i| h / 3.0 * l[i]),
                    std::array::from_fn(|i| h / 3.0 * l[i]),
                    std::array::from_fn(|i| h / 6.0 * l[i]),
                ];
                // Stage 4 feeds from x_4 = x + h k3.
                let (a4, b4) = rhs_vjp(&x4, &bk[3]);
                for i in 0..6 {
                    lx[i] += a4[i];
                    bk[2][i] += h * a4[i];
                }
                let (a3, b3) = rhs_vjp(&x3, &bk[2]);
                for i in 0..6 {
                    lx[i] += a3[i];
                    bk[1][i] += 0.5 * h * a3[i];
                }
                let (a2, b2) = rhs_vjp(&x2, &bk[1]);
                for i in 0..6 {
                    lx[i] += a2[i];
                    bk[0][i] += 0.5 * h * a2[i];
                }
                let (a1, b1) = rhs_vjp(&x1, &bk[0]);
                for i in 0..6 {
                    lx[i] += a1[i];
                }
                for i in 0..2 {
                    gu[i] += b1[i] + b2[i] + b3[i] + b4[i];
                }
                l = lx;
            }
            g[2 * k] = gu[0];
            g[2 * k + 1] = gu[1];
        }
    }
}

/// The first 0.1 s sample at which the plant, from rest, driven by `inputs` (one per interval
/// of `horizon_s / N`, then 0 for one more second), is within `st.arrive_distance_m` of
/// `target` and below `st.arrive_speed_mps` — the closed loop's definition of arrival.
pub fn replay_arrival(
    target: [f64; 2],
    horizon_s: f64,
    inputs: &[[f64; 2]],
    st: &MinTimeSettings,
) -> Option<f64> {
    let n = inputs.len();
    if n == 0 {
        return None;
    }
    let dt = horizon_s / n as f64;
    let mut plant = AveragedPlant::new();
    let samples = ((horizon_s + 1.0) / FINE_SAMPLE_S).ceil() as usize;
    let mut t = 0.0;
    for k in 1..=samples {
        let t_next = k as f64 * FINE_SAMPLE_S;
        // Hold each interval's input exactly over its part of [t, t_next].
        while t < t_next - 1e-12 {
            let i = ((t + 1e-12) / dt).floor() as usize;
            let end = if i < n {
                ((i + 1) as f64 * dt).min(t_next)
            } else {
                t_next
            };
            let u = inputs.get(i).copied().unwrap_or([0.0, 0.0]);
            plant.advance(u, end - t);
            t = end;
        }
        let s = plant.state();
        let r = (s[0] - target[0]).hypot(s[1] - target[1]);
        if r < st.arrive_distance_m && s[3].hypot(s[4]) < st.arrive_speed_mps {
            return Some(t_next);
        }
    }
    None
}

/// Solves the `R × R` symmetric positive definite system `g y = b` (Cholesky).
fn spd_solve(mut g: [[f64; R]; R], mut b: [f64; R]) -> [f64; R] {
    // In place: the lower triangle of `g` becomes the Cholesky factor `L`, `g = L Lᵀ`.
    let dot = |a: &[f64], c: &[f64]| a.iter().zip(c).map(|(x, y)| x * y).sum::<f64>();
    for j in 0..R {
        let d = (g[j][j] - dot(&g[j][..j], &g[j][..j])).max(1e-300).sqrt();
        g[j][j] = d;
        for i in (j + 1)..R {
            let v = g[i][j] - dot(&g[i][..j], &g[j][..j]);
            g[i][j] = v / d;
        }
    }
    // L y = b, then Lᵀ x = y.
    for i in 0..R {
        b[i] = (b[i] - dot(&g[i][..i], &b[..i])) / g[i][i];
    }
    for i in (0..R).rev() {
        let s: f64 = ((i + 1)..R).map(|k| g[k][i] * b[k]).sum();
        b[i] = (b[i] - s) / g[i][i];
    }
    b
}

/// The box-constrained Levenberg–Marquardt step: `argmin ½ Δᵀ(JᵀJ + μ I)Δ + (Jᵀρ)ᵀΔ` over
/// `lo ≤ Δ ≤ hi`, by an active-set method that exploits the rank-`R` `JᵀJ`: on the free
/// variables `F` the Newton system is solved by the Woodbury identity with an `R × R`
/// Cholesky factorisation. Variables that leave the box are fixed at their bound; fixed
/// variables whose multiplier has the wrong sign are released. A few passes suffice in
/// practice; the caller's gain test only needs a descent step, not the exact minimiser.
fn lm_step(jac: &[Vec<f64>; R], rho: [f64; R], mu: f64, lo: &[f64], hi: &[f64]) -> Vec<f64> {
    let n = lo.len();
    let q: Vec<f64> = (0..n)
        .map(|i| (0..R).map(|r| jac[r][i] * rho[r]).sum())
        .collect();
    let jv = |d: &[f64], r: usize, fixed_only: Option<&[bool]>| -> f64 {
        (0..n)
            .filter(|&i| fixed_only.is_none_or(|f| f[i]))
            .map(|i| jac[r][i] * d[i])
            .sum()
    };
    let mut fixed = vec![false; n];
    let mut d = vec![0.0; n];
    for _ in 0..(n + 4) {
        // b = −(q + Jᵀ J_A Δ_A) on F.
        let ja: [f64; R] = std::array::from_fn(|r| jv(&d, r, Some(&fixed)));
        let b: Vec<f64> = (0..n)
            .map(|i| -(q[i] + (0..R).map(|r| jac[r][i] * ja[r]).sum::<f64>()))
            .collect();
        // (μ I + J_Fᵀ J_F)⁻¹ b = (b − J_Fᵀ (μ I + J_F J_Fᵀ)⁻¹ J_F b) / μ.
        let mut g = [[0.0; R]; R];
        let mut jb = [0.0; R];
        for (r, row) in g.iter_mut().enumerate() {
            row[r] = mu;
        }
        for i in (0..n).filter(|&i| !fixed[i]) {
            for r in 0..R {
                jb[r] += jac[r][i] * b[i];
                for c in 0..R {
                    g[r][c] += jac[r][i] * jac[c][i];
                }
            }
        }
        let y = spd_solve(g, jb);
        let mut changed = false;
        let free: Vec<usize> = (0..n).filter(|&i| !fixed[i]).collect();
        for i in free {
            let v = (b[i] - (0..R).map(|r| jac[r][i] * y[r]).sum::<f64>()) / mu;
            d[i] = v;
            if v < lo[i] || v > hi[i] {
                d[i] = v.clamp(lo[i], hi[i]);
                fixed[i] = true;
                changed = true;
            }
        }
        if changed {
            continue;
        }
        // Release fixed variables whose gradient points back into the box.
        let jd: [f64; R] = std::array::from_fn(|r| jv(&d, r, None));
        let held: Vec<usize> = (0..n).filter(|&i| fixed[i]).collect();
        for i in held {
            let grad = mu * d[i] + q[i] + (0..R).map(|r| jac[r][i] * jd[r]).sum::<f64>();
            let at_lo = d[i] <= lo[i];
            if (at_lo && grad < 0.0) || (!at_lo && grad > 0.0) {
                fixed[i] = false;
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
    d
}

/// One feasibility solve at `horizon_s` from `w` (overwritten with the solution) by
/// Levenberg–Marquardt on the residuals of [`Shooting::residuals`], stopped as soon as the
/// shooting trajectory ends inside the shrunk set; returns whether it does and the iterations.
fn solve_feasibility(
    target: [f64; 2],
    horizon_s: f64,
    w: &mut [f64],
    st: &MinTimeSettings,
) -> (bool, usize) {
    let sh = Shooting::new(target, horizon_s, st);
    let nw = w.len();
    let w_lo = |i: usize| [U1_MIN, -U2_MAX][i % 2];
    let w_hi = |i: usize| [U1_MAX, U2_MAX][i % 2];
    let mut xs = sh.forward(w);
    let (mut rho, mut d) = sh.residuals(&xs[xs.len() - 1]);
    let sq = |rho: &[f64; R]| rho.iter().map(|v| v * v).sum::<f64>();
    let mut cost = sq(&rho);
    let mut mu: Option<f64> = None;
    let mut nu = 2.0;
    let mut jac: [Vec<f64>; R] = std::array::from_fn(|_| vec![0.0; nw]);
    let mut fresh = false;
    for it in 0..st.max_iterations {
        if sh.inside(&xs[xs.len() - 1]) {
            return (true, it);
        }
        if !fresh {
            for r in 0..R {
                sh.vjp(w, &xs, d[r], &mut jac[r]);
            }
            fresh = true;
        }
        let diag = (0..nw)
            .map(|i| (0..R).map(|r| jac[r][i].powi(2)).sum::<f64>())
            .fold(0.0, f64::max);
        let m = *mu.get_or_insert(1e-3 * diag.max(1e-12));
        let lo: Vec<f64> = (0..nw).map(|i| w_lo(i) - w[i]).collect();
        let hi: Vec<f64> = (0..nw).map(|i| w_hi(i) - w[i]).collect();
        let step = lm_step(&jac, rho, m, &lo, &hi);
        let lin: [f64; R] = std::array::from_fn(|r| {
            rho[r] + jac[r].iter().zip(&step).map(|(j, s)| j * s).sum::<f64>()
        });
        let predicted = cost - sq(&lin);
        let trial: Vec<f64> = w.iter().zip(&step).map(|(a, b)| a + b).collect();
        let xs_t = sh.forward(&trial);
        let (rho_t, d_t) = sh.residuals(&xs_t[xs_t.len() - 1]);
        let cost_t = sq(&rho_t);
        let gain = if predicted > 0.0 {
            (cost - cost_t) / predicted
        } else {
            -1.0
        };
        let step_norm = step.iter().fold(0.0_f64, |a, b| a.max(b.abs()));
        if gain > 1e-4 {
            w.copy_from_slice(&trial);
            (xs, rho, d, cost) = (xs_t, rho_t, d_t, cost_t);
            fresh = false;
            // Nielsen's update of the damping.
            mu = Some(m * (1.0 / 3.0_f64).max(1.0 - (2.0 * gain - 1.0).powi(3)));
            nu = 2.0;
        } else {
            mu = Some(m * nu);
            nu *= 2.0;
        }
        if step_norm < st.tol || m > 1e12 * diag.max(1e-12) {
            return (sh.inside(&xs[xs.len() - 1]), it + 1);
        }
    }
    (sh.inside(&xs[xs.len() - 1]), st.max_iterations)
}

/// A verified candidate: the plant arrival time of `w` solved at `horizon_s`.
struct Candidate {
    time_s: f64,
    horizon_s: f64,
    w: Vec<f64>,
}

fn to_inputs(w: &[f64]) -> Vec<[f64; 2]> {
    w.chunks_exact(2).map(|c| [c[0], c[1]]).collect()
}

/// The initial guess of start `sign`: steer `sign · 0.2` over the fraction of the horizon a
/// turn through the bearing needs, full thrust for the first three quarters.
fn initial_guess(n: usize, bearing: f64, sign: f64) -> Vec<f64> {
    let turn = (bearing.abs() / std::f64::consts::PI * 0.4).max(0.02);
    (0..n)
        .flat_map(|k| {
            let tau = (k as f64 + 0.5) / n as f64;
            [
                if tau < 0.75 { U1_MAX } else { 0.0 },
                if tau < turn { sign * U2_MAX } else { 0.0 },
            ]
        })
        .collect()
}

/// An extra start for [`min_time`]: inputs held over equal intervals of a horizon (for
/// instance a closed loop's inputs up to its arrival), resampled onto the `N` intervals.
#[derive(Clone, Debug, PartialEq)]
pub struct InputSeed {
    /// The horizon the inputs cover (s).
    pub horizon_s: f64,
    /// The inputs, one per interval of `horizon_s / inputs.len()`.
    pub inputs: Vec<[f64; 2]>,
}

impl InputSeed {
    /// The seed's input at the middle of each of `n` intervals, flattened.
    fn resample(&self, n: usize) -> Vec<f64> {
        let m = self.inputs.len().max(1);
        (0..n)
            .flat_map(|k| {
                let i = ((k as f64 + 0.5) / n as f64 * m as f64).floor() as usize;
                let u = self.inputs.get(i.min(m - 1)).copied().unwrap_or([0.0; 2]);
                [u[0].clamp(U1_MIN, U1_MAX), u[1].clamp(-U2_MAX, U2_MAX)]
            })
            .collect()
    }
}

/// The best open-loop time to arrive (module docs) at a target `distance_m` away at
/// `relative_bearing` (rad, from the start heading), from rest, over the generic starts
/// (the turn toward the target's side, both sides for a target nearly behind) and the
/// extra `seeds`; `None` if no start found a feasible
/// horizon up to 1000 s.
pub fn min_time(
    distance_m: f64,
    relative_bearing: f64,
    seeds: &[InputSeed],
    st: &MinTimeSettings,
) -> Option<MinTimeSolution> {
    let target = [
        distance_m * relative_bearing.cos(),
        distance_m * relative_bearing.sin(),
    ];
    // The provable bound is for the sweep's distance; for another arrival distance, the same
    // bound of the distance to cover.
    let lower = crate::sweep::time_lower_bound(
        distance_m - st.arrive_distance_m + crate::success::DISTANCE_M,
        0.0,
    );
    let (mut solves, mut iterations) = (0, 0);
    let mut best: Option<(Candidate, i8)> = None;
    let generic = (1.5 * lower).max(lower + 40.0);
    // u2 > 0 turns the fish clockwise (ω̇ < 0 by (4c) with K_moment r_bt > 0), toward a
    // target on its right: that side is the natural start; a target nearly behind gets
    // both sides (the short way round is not always the fast one there).
    let near_side: i8 = if relative_bearing > 0.0 { -1 } else { 1 };
    let sides: &[i8] = if relative_bearing.abs() > 0.8 * std::f64::consts::PI {
        &[1, -1]
    } else {
        std::slice::from_ref(&near_side)
    };
    let starts: Vec<(i8, Vec<f64>, f64)> = sides
        .iter()
        .copied()
        .map(|s| {
            (
                s,
                initial_guess(st.intervals, relative_bearing, f64::from(s)),
                generic,
            )
        })
        .chain(
            seeds
                .iter()
                .map(|sd| (0, sd.resample(st.intervals), sd.horizon_s.max(lower))),
        )
        .collect();
    for (start, w0, t0) in starts {
        // A first feasible horizon: `t0`, then longer until feasible.
        let mut w = w0;
        let mut t_hi = t0;
        let mut feasible: Option<Candidate> = None;
        while t_hi < 1000.0 {
            let (inside, it) = solve_feasibility(target, t_hi, &mut w, st);
            solves += 1;
            iterations += it;
            if inside && let Some(t) = replay_arrival(target, t_hi, &to_inputs(&w), st) {
                feasible = Some(Candidate {
                    time_s: t,
                    horizon_s: t_hi,
                    w: w.clone(),
                });
                break;
            }
            t_hi *= 1.4;
        }
        let Some(mut found) = feasible else {
            continue;
        };
        // Bisection between the provable lower bound and the feasible horizon, each solve
        // warm-started from the last feasible inputs.
        let mut t_lo = lower;
        while t_hi - t_lo > st.time_tol_s {
            let t_mid = 0.5 * (t_lo + t_hi);
            let mut w = found.w.clone();
            let (inside, it) = solve_feasibility(target, t_mid, &mut w, st);
            solves += 1;
            iterations += it;
            let arrival = if inside {
                replay_arrival(target, t_mid, &to_inputs(&w), st)
            } else {
                None
            };
            match arrival {
                Some(t) => {
                    t_hi = t_mid;
                    if t <= found.time_s {
                        found = Candidate {
                            time_s: t,
                            horizon_s: t_mid,
                            w,
                        };
                    }
                }
                None => t_lo = t_mid,
            }
        }
        if best.as_ref().is_none_or(|(b, _)| found.time_s < b.time_s) {
            best = Some((found, start));
        }
    }
    best.map(|(c, start)| MinTimeSolution {
        time_s: c.time_s,
        horizon_s: c.horizon_s,
        inputs: to_inputs(&c.w),
        start,
        solves,
        iterations,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A case with a known answer: reach 5 cm of a target straight ahead at any speed. Full
    /// thrust straight on is then optimal, and `u̇ = b − c u²` from rest gives
    /// `x(t) = ln cosh(√(bc) t) / c`: the solver must match that time (to its 0.1 s sampling
    /// and 0.5 s bisection) and stay above the provable energy bound.
    #[test]
    fn straight_ahead_without_stopping_matches_the_analytic_time() {
        let st = MinTimeSettings {
            arrive_speed_mps: 1.0,
            s_in_mps: 0.95,
            ..MinTimeSettings::default()
        };
        let (b, c) = (B_U * U1_MAX, K_X / M_X);
        for d in [1.0, 4.0] {
            let x = d - st.arrive_distance_m;
            let analytic = (c * x).exp().acosh() / (b * c).sqrt();
            let sol = min_time(d, 0.0, &[], &st).expect("a straight run is feasible");
            let lower = crate::sweep::time_lower_bound(d, 0.0);
            assert!(
                sol.time_s >= lower,
                "d = {d}: best open-loop time {} below the provable bound {lower}",
                sol.time_s
            );
            assert!(
                sol.time_s >= analytic - 0.1 && sol.time_s <= analytic + 0.6,
                "d = {d}: best open-loop time {} vs analytic {analytic} (tolerance −0.1/+0.6 s)",
                sol.time_s
            );
        }
    }

    #[test]
    fn adjoint_gradient_matches_finite_differences() {
        let st = MinTimeSettings {
            intervals: 8,
            ..MinTimeSettings::default()
        };
        // Far from feasible, so both hinge terms are active.
        let sh = Shooting::new([1.0, 0.5], 20.0, &st);
        let w: Vec<f64> = (0..16)
            .map(|i| {
                if i % 2 == 0 {
                    0.3 + 0.01 * i as f64
                } else {
                    0.1 - 0.02 * i as f64
                }
            })
            .collect();
        let mut g = vec![0.0; 16];
        sh.gradient(&w, &mut g);
        let cd = tsov_reference::fd::central_gradient(&w, 1e-6, |w| sh.cost(w));
        for (i, &fd) in cd.iter().enumerate() {
            assert!(
                (fd - g[i]).abs() <= 1e-6 * (1.0 + fd.abs()),
                "∂J/∂w[{i}]: adjoint {} vs central difference {fd}",
                g[i]
            );
        }
    }
}
