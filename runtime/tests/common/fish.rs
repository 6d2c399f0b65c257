//! Hand-written robotic fish (the paper-faithful model of docs/faithful-limits.md) implementing `Model`, so the solver can be
//! tested before and independently of the generated code.

use tsov_runtime::{ConstraintInfo, ControllerInfo, Integrator, Model, SoftPenalty};

/// Dimensions: NX = 6, NU = 2, NP = 2 (X_T, Y_T), NY = 3 (V_e, alpha_h, alpha_v), NH = 1.
#[derive(Clone, Copy, Debug, Default)]
pub struct Fish;

/// The controller over the fish with the generated crate's dimension list.
pub type FishController = tsov_runtime::Controller<Fish, 6, 2, 2, 3, 1, 15, 5, 10, 25, 15, 325>;

pub const M_X: f64 = 3.0;
pub const M_Y: f64 = 3.0;
pub const LAMBDA_Z: f64 = 0.02;
pub const K_X: f64 = 2.0;
pub const K_Y: f64 = 20.0;
pub const K_TAU: f64 = 0.1;
pub const K_T: f64 = 0.0053;
pub const K_FORCE: f64 = 40.0;
pub const K_MOMENT: f64 = -10.0;
pub const R_BT: f64 = -0.2;
pub const TAU: f64 = 50.0;
pub const EPS: f64 = 1e-3;
pub const ETA: f64 = 0.1;

const A1: f64 = K_FORCE * K_T / (2.0 * M_X);
const A2: f64 = K_FORCE * K_T / (2.0 * M_Y);
const A3: f64 = -(K_MOMENT * K_T * R_BT / (2.0 * LAMBDA_Z));
const DM: f64 = (M_X - M_Y) / LAMBDA_Z;

/// `s²/sqrt(s² + ε²)` of `s2 = s²` and its derivative w.r.t. `s2`.
fn smooth_norm(s2: f64) -> (f64, f64) {
    let d = s2 + EPS * EPS;
    let sq = d.sqrt();
    (s2 / sq, (s2 + 2.0 * EPS * EPS) / (2.0 * d * sq))
}

impl Fish {
    /// Outputs and their Jacobian.
    pub fn outputs_full(x: &[f64; 6], p: &[f64; 2]) -> ([f64; 3], [[f64; 6]; 3]) {
        let [px, py, psi, u, v, _w] = *x;
        let (xe, ye) = (p[0] - px, p[1] - py);
        let (r, dr) = smooth_norm(xe * xe + ye * ye);
        let (vn, dvn) = smooth_norm(u * u + v * v);
        let ex = (K_X * r / M_X).exp();
        let vmax = M_X / (K_X * TAU) * (ex - 1.0);
        let dvmax = ex / TAU;
        let ve = vmax - vn;
        let (s, c) = psi.sin_cos();
        let xb = c * xe + s * ye;
        let yb = -s * xe + c * ye;
        // d(xb), d(yb) w.r.t. (X, Y, psi).
        let dxb = [-c, -s, yb];
        let dyb = [s, -c, -xb];
        let ah = yb.atan2(xb);
        let nb = xb * xb + yb * yb;
        let ut = u + EPS;
        let a = ut * yb - v * xb;
        let b = ut * xb + v * yb;
        let av = a.atan2(b);
        let nab = a * a + b * b;
        let mut j = [[0.0; 6]; 3];
        // V_e.
        j[0][0] = dvmax * dr * (-2.0 * xe);
        j[0][1] = dvmax * dr * (-2.0 * ye);
        j[0][3] = -dvn * 2.0 * u;
        j[0][4] = -dvn * 2.0 * v;
        for k in 0..3 {
            j[1][k] = (xb * dyb[k] - yb * dxb[k]) / nb;
            let da = ut * dyb[k] - v * dxb[k];
            let db = ut * dxb[k] + v * dyb[k];
            j[2][k] = (b * da - a * db) / nab;
        }
        // alpha_v w.r.t. u, v.
        let (da_du, db_du) = (yb, xb);
        let (da_dv, db_dv) = (-xb, yb);
        j[2][3] = (b * da_du - a * db_du) / nab;
        j[2][4] = (b * da_dv - a * db_dv) / nab;
        ([ve, ah, av], j)
    }
}

impl Model<6, 2, 2, 3, 1> for Fish {
    const NAME: &'static str = "robotic_fish_hand";
    const STATE_NAMES: [&'static str; 6] = ["X", "Y", "psi", "u", "v", "omega"];
    const INPUT_NAMES: [&'static str; 2] = ["u1", "u2"];
    const PARAM_NAMES: [&'static str; 2] = ["X_T", "Y_T"];
    const OUTPUT_NAMES: [&'static str; 3] = ["V_e", "alpha_h", "alpha_v"];
    const DEFAULT_PARAMS: [f64; 2] = [4.0, 0.0];
    const U_LO: [f64; 2] = [0.0, -0.2];
    const U_HI: [f64; 2] = [0.5, 0.2];
    const CONSTRAINTS: [ConstraintInfo; 1] = [ConstraintInfo {
        name: "speed_envelope",
        lo: 0.0,
        hi: f64::INFINITY,
        soft: Some(SoftPenalty { l1: 1e3, l2: 1e5 }),
    }];
    const N: usize = 15;
    const TC: usize = 5;
    const DT: f64 = 1.0;
    const INTEGRATOR: Integrator = Integrator::Rk4;
    const SUBSTEPS: usize = 10;
    const MODE_NAMES: &'static [&'static str] = &["stage1", "stage2"];
    const CONTROLLERS: &'static [ControllerInfo] = &[ControllerInfo {
        name: "tsov",
        initial_mode: 0,
    }];
    const TARGET: Option<(usize, usize)> = Some((0, 1));

    fn dynamics(&self, x: &[f64; 6], u: &[f64; 2], _p: &[f64; 2], xdot: &mut [f64; 6]) {
        let [_, _, psi, su, sv, w] = *x;
        let (s, c) = psi.sin_cos();
        xdot[0] = c * su - s * sv;
        xdot[1] = s * su + c * sv;
        xdot[2] = w;
        xdot[3] = sv * w - (K_X / M_X) * su.abs() * su + A1 * u[0];
        xdot[4] = -su * w - (K_Y / M_Y) * sv.abs() * sv + A2 * u[1];
        xdot[5] = -DM * su * sv - (K_TAU / LAMBDA_Z) * w.abs() * w + A3 * u[1];
    }

    fn dynamics_jacobian(
        &self,
        x: &[f64; 6],
        u: &[f64; 2],
        p: &[f64; 2],
        xdot: &mut [f64; 6],
        jx: &mut [[f64; 6]; 6],
        ju: &mut [[f64; 2]; 6],
    ) {
        self.dynamics(x, u, p, xdot);
        let [_, _, psi, su, sv, w] = *x;
        let (s, c) = psi.sin_cos();
        jx[0][2] = -s * su - c * sv;
        jx[0][3] = c;
        jx[0][4] = -s;
        jx[1][2] = c * su - s * sv;
        jx[1][3] = s;
        jx[1][4] = c;
        jx[2][5] = 1.0;
        jx[3][3] = -2.0 * (K_X / M_X) * su.abs();
        jx[3][4] = w;
        jx[3][5] = sv;
        jx[4][3] = -w;
        jx[4][4] = -2.0 * (K_Y / M_Y) * sv.abs();
        jx[4][5] = -su;
        jx[5][3] = -DM * sv;
        jx[5][4] = -DM * su;
        jx[5][5] = -2.0 * (K_TAU / LAMBDA_Z) * w.abs();
        ju[3][0] = A1;
        ju[4][1] = A2;
        ju[5][1] = A3;
    }

    fn outputs(&self, x: &[f64; 6], p: &[f64; 2], y: &mut [f64; 3]) {
        *y = Fish::outputs_full(x, p).0;
    }

    fn outputs_jacobian(
        &self,
        x: &[f64; 6],
        p: &[f64; 2],
        y: &mut [f64; 3],
        jy: &mut [[f64; 6]; 3],
    ) {
        (*y, *jy) = Fish::outputs_full(x, p);
    }

    fn constraints(&self, x: &[f64; 6], p: &[f64; 2], h: &mut [f64; 1]) {
        h[0] = Fish::outputs_full(x, p).0[0];
    }

    fn constraints_jacobian(
        &self,
        x: &[f64; 6],
        p: &[f64; 2],
        h: &mut [f64; 1],
        jh: &mut [[f64; 6]; 1],
    ) {
        let (y, j) = Fish::outputs_full(x, p);
        h[0] = y[0];
        jh[0] = j[0];
    }

    fn weights(
        &self,
        mode: usize,
        _p: &[f64; 2],
        q: &mut [f64; 3],
        r: &mut [f64; 2],
        q_terminal: &mut [f64; 3],
    ) {
        *q = match mode {
            0 => [100.0, 100.0, 10.0],
            1 => [100.0, 0.0, 10.0],
            _ => [0.0; 3],
        };
        *r = if mode < 2 { [0.01, 0.01] } else { [0.0; 2] };
        *q_terminal = [0.0; 3];
    }

    fn next_mode(&self, controller: usize, mode: usize, x: &[f64; 6], p: &[f64; 2]) -> usize {
        if controller != 0 || mode > 1 {
            return mode;
        }
        // Latched: stage 2 once |alpha_h| < eta.
        if mode == 0 && Fish::outputs_full(x, p).0[1].abs() < ETA {
            1
        } else {
            mode
        }
    }
}
