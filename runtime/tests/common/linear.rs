//! A hand-solvable test model: a double integrator with linear outputs, so Gauss–Newton is
//! exact and the SQP must converge in one step; plus a hard constraint to exercise the hard
//! path.

use tsov_runtime::{ConstraintInfo, ControllerInfo, Integrator, Model};

/// x = [position, velocity], u = [force], y = [position − p0, velocity], h = [velocity].
#[derive(Clone, Copy, Debug, Default)]
pub struct DoubleIntegrator;

/// N = 8, TC = 3, NH = 1: NW = 3, NZ = 11, NG = 8, NR = 66.
pub type DiController =
    tsov_runtime::Controller<DoubleIntegrator, 2, 1, 2, 2, 1, 8, 3, 3, 11, 8, 66>;

impl Model<2, 1, 2, 2, 1> for DoubleIntegrator {
    const NAME: &'static str = "double_integrator";
    const STATE_NAMES: [&'static str; 2] = ["pos", "vel"];
    const INPUT_NAMES: [&'static str; 1] = ["force"];
    const PARAM_NAMES: [&'static str; 2] = ["target", "vmax"];
    const OUTPUT_NAMES: [&'static str; 2] = ["pos_error", "vel"];
    const DEFAULT_PARAMS: [f64; 2] = [1.0, 10.0];
    const U_LO: [f64; 1] = [-1.0];
    const U_HI: [f64; 1] = [1.0];
    const CONSTRAINTS: [ConstraintInfo; 1] = [ConstraintInfo {
        name: "vel_limit",
        lo: f64::NEG_INFINITY,
        hi: 0.3,
        soft: None,
    }];
    const N: usize = 8;
    const TC: usize = 3;
    const DT: f64 = 0.5;
    const INTEGRATOR: Integrator = Integrator::Rk4;
    const SUBSTEPS: usize = 2;
    const MODE_NAMES: &'static [&'static str] = &["track"];
    const CONTROLLERS: &'static [ControllerInfo] = &[ControllerInfo {
        name: "main",
        initial_mode: 0,
    }];
    type Target = [f64; 0];
    const TARGET: &'static [usize] = &[];

    fn dynamics(&self, x: &[f64; 2], u: &[f64; 1], _p: &[f64; 2], xdot: &mut [f64; 2]) {
        xdot[0] = x[1];
        xdot[1] = u[0];
    }

    fn dynamics_jacobian(
        &self,
        x: &[f64; 2],
        u: &[f64; 1],
        p: &[f64; 2],
        xdot: &mut [f64; 2],
        jx: &mut [[f64; 2]; 2],
        ju: &mut [[f64; 1]; 2],
    ) {
        self.dynamics(x, u, p, xdot);
        jx[0][1] = 1.0;
        ju[1][0] = 1.0;
    }

    fn outputs(&self, x: &[f64; 2], p: &[f64; 2], y: &mut [f64; 2]) {
        *y = [x[0] - p[0], x[1]];
    }

    fn outputs_jacobian(
        &self,
        x: &[f64; 2],
        p: &[f64; 2],
        y: &mut [f64; 2],
        jy: &mut [[f64; 2]; 2],
    ) {
        self.outputs(x, p, y);
        jy[0][0] = 1.0;
        jy[1][1] = 1.0;
    }

    fn constraints(&self, x: &[f64; 2], _p: &[f64; 2], h: &mut [f64; 1]) {
        h[0] = x[1];
    }

    fn constraints_jacobian(
        &self,
        x: &[f64; 2],
        p: &[f64; 2],
        h: &mut [f64; 1],
        jh: &mut [[f64; 2]; 1],
    ) {
        self.constraints(x, p, h);
        jh[0][1] = 1.0;
    }

    fn weights(
        &self,
        _mode: usize,
        _p: &[f64; 2],
        q: &mut [f64; 2],
        r: &mut [f64; 1],
        q_terminal: &mut [f64; 2],
    ) {
        *q = [1.0, 0.1];
        *r = [0.05];
        *q_terminal = [10.0, 1.0];
    }

    fn next_mode(&self, _controller: usize, mode: usize, _x: &[f64; 2], _p: &[f64; 2]) -> usize {
        mode
    }
}
