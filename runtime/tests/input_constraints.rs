//! Hard linear input constraints (`Model::INPUT_CONSTRAINTS`): the QP imposes them on every
//! free move, and every input `step` returns satisfies them exactly (in floating point), also
//! from infeasible warm starts, after early stops and on solver failures. The model is the
//! hand-written fish with the tail coupling `u1 ≥ |u2| / 2` of the default spec added.

mod common;

use common::Rng;
use common::fish::Fish;
use tsov_runtime::{
    ConstraintInfo, ControllerInfo, InputConstraintInfo, Integrator, Model, Settings,
};

/// [`Fish`] plus the coupling rows `u1 − u2/2 ≥ 0` and `u1 + u2/2 ≥ 0`.
#[derive(Clone, Copy, Debug, Default)]
struct CoupledFish;

/// `NG = N·NH + TC·NC = 15 + 10`, `NR = NZ (NZ + 1) / 2 = 325`.
type CoupledController =
    tsov_runtime::Controller<CoupledFish, 6, 2, 2, 3, 1, 15, 5, 10, 25, 25, 325>;
type FreeController = common::fish::FishController;

const ROWS: [InputConstraintInfo<2>; 2] = [
    InputConstraintInfo {
        name: "steer_cw",
        coeffs: [1.0, -0.5],
        lo: 0.0,
        hi: f64::INFINITY,
    },
    InputConstraintInfo {
        name: "steer_ccw",
        coeffs: [1.0, 0.5],
        lo: 0.0,
        hi: f64::INFINITY,
    },
];

impl Model<6, 2, 2, 3, 1> for CoupledFish {
    const NAME: &'static str = "robotic_fish_coupled_hand";
    const STATE_NAMES: [&'static str; 6] = Fish::STATE_NAMES;
    const INPUT_NAMES: [&'static str; 2] = Fish::INPUT_NAMES;
    const PARAM_NAMES: [&'static str; 2] = Fish::PARAM_NAMES;
    const OUTPUT_NAMES: [&'static str; 3] = Fish::OUTPUT_NAMES;
    const DEFAULT_PARAMS: [f64; 2] = Fish::DEFAULT_PARAMS;
    const U_LO: [f64; 2] = Fish::U_LO;
    const U_HI: [f64; 2] = Fish::U_HI;
    const CONSTRAINTS: [ConstraintInfo; 1] = Fish::CONSTRAINTS;
    const INPUT_CONSTRAINTS: &'static [InputConstraintInfo<2>] = &ROWS;
    const N: usize = Fish::N;
    const TC: usize = Fish::TC;
    const DT: f64 = Fish::DT;
    const INTEGRATOR: Integrator = Fish::INTEGRATOR;
    const SUBSTEPS: usize = Fish::SUBSTEPS;
    const MODE_NAMES: &'static [&'static str] = Fish::MODE_NAMES;
    const CONTROLLERS: &'static [ControllerInfo] = Fish::CONTROLLERS;
    const TARGET: Option<(usize, usize)> = Fish::TARGET;

    fn dynamics(&self, x: &[f64; 6], u: &[f64; 2], p: &[f64; 2], xdot: &mut [f64; 6]) {
        Fish.dynamics(x, u, p, xdot);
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
        Fish.dynamics_jacobian(x, u, p, xdot, jx, ju);
    }
    fn outputs(&self, x: &[f64; 6], p: &[f64; 2], y: &mut [f64; 3]) {
        Fish.outputs(x, p, y);
    }
    fn outputs_jacobian(
        &self,
        x: &[f64; 6],
        p: &[f64; 2],
        y: &mut [f64; 3],
        jy: &mut [[f64; 6]; 3],
    ) {
        Fish.outputs_jacobian(x, p, y, jy);
    }
    fn constraints(&self, x: &[f64; 6], p: &[f64; 2], h: &mut [f64; 1]) {
        Fish.constraints(x, p, h);
    }
    fn constraints_jacobian(
        &self,
        x: &[f64; 6],
        p: &[f64; 2],
        h: &mut [f64; 1],
        jh: &mut [[f64; 6]; 1],
    ) {
        Fish.constraints_jacobian(x, p, h, jh);
    }
    fn weights(
        &self,
        mode: usize,
        p: &[f64; 2],
        q: &mut [f64; 3],
        r: &mut [f64; 2],
        qt: &mut [f64; 3],
    ) {
        Fish.weights(mode, p, q, r, qt);
    }
    fn next_mode(&self, controller: usize, mode: usize, x: &[f64; 6], p: &[f64; 2]) -> usize {
        Fish.next_mode(controller, mode, x, p)
    }
}

/// Exactly feasible (no tolerance): both rows and the box, evaluated as the runtime does.
fn feasible(u: &[f64; 2]) -> bool {
    ROWS.iter().all(|c| {
        let v = c.coeffs[0] * u[0] + c.coeffs[1] * u[1];
        c.lo <= v && v <= c.hi
    }) && (0..2).all(|j| Fish::U_LO[j] <= u[j] && u[j] <= Fish::U_HI[j])
}

/// The averaged fish advanced one control period with `u` held (the model's own dynamics).
fn advance(x: &mut [f64; 6], u: &[f64; 2]) {
    let p = Fish::DEFAULT_PARAMS;
    tsov_runtime::integrator::Rk4::integrate(&Fish, x, u, &p, Fish::DT, Fish::SUBSTEPS);
}

/// Closed loops toward targets all around (where the uncoupled controller turns in place with
/// `u1 = 0`): every returned input and every stored move is feasible, and the coupling binds.
#[test]
fn every_returned_input_satisfies_the_coupling() {
    let mut coupled_active = 0;
    let mut free_violations = 0;
    for (i, target) in [
        (0.0, 4.0),
        (-4.0, 4.0),
        (-4.0, -1.0),
        (0.0, -4.0),
        (4.0, 4.0),
    ]
    .into_iter()
    .enumerate()
    {
        let mut ctl = CoupledController::new();
        let mut free = FreeController::new();
        ctl.set_target(target.0, target.1).unwrap();
        free.set_target(target.0, target.1).unwrap();
        // Start turning in place (infeasible for the coupled model) to stress the warm start.
        let (mut x, mut xf) = ([0.0; 6], [0.0; 6]);
        x[5] = 0.05 * (i as f64 - 2.0);
        xf[5] = x[5];
        for k in 0..25 {
            let s = ctl.step(&x).unwrap();
            assert!(
                feasible(&s.u),
                "target {target:?} step {k}: {:?} ({:?})",
                s.u,
                s.status
            );
            for m in 0..5 {
                let w = [
                    ctl.inspect().controls()[2 * m],
                    ctl.inspect().controls()[2 * m + 1],
                ];
                assert!(
                    feasible(&w),
                    "target {target:?} step {k}: stored move {m} {w:?}"
                );
            }
            if s.u[1].abs() > 1e-3 && (s.u[0] - 0.5 * s.u[1].abs()).abs() < 1e-9 {
                coupled_active += 1;
            }
            advance(&mut x, &s.u);
            let sf = free.step(&xf).unwrap();
            if !feasible(&sf.u) {
                free_violations += 1;
            }
            advance(&mut xf, &sf.u);
        }
    }
    println!(
        "coupling active on {coupled_active} steps; uncoupled controller violates it on {free_violations}"
    );
    assert!(
        coupled_active > 0,
        "the coupling never binds: the test proves nothing"
    );
    assert!(
        free_violations > 0,
        "the uncoupled controller never violates the coupling"
    );
}

/// Infeasible warm starts, one-iteration solves (stopped before the SQP converges), RTI and
/// overflowing predictions (the solver fails): the returned input is still feasible.
#[test]
fn returned_input_is_feasible_whatever_the_solver_does() {
    let mut rng = Rng(0x1217_c0de);
    let mut cases = 0;
    for trial in 0..60 {
        let mut settings = Settings::default();
        match trial % 3 {
            0 => settings.max_iter = 1,
            1 => settings.rti = true,
            _ => {}
        }
        let mut ctl = CoupledController::new().with_settings(settings).unwrap();
        ctl.set_target(rng.range(-5.0, 5.0), rng.range(-5.0, 5.0))
            .unwrap();
        let mut w = [0.0; 10];
        for (a, v) in w.iter_mut().enumerate() {
            // Mostly steering without thrust: violates the coupling.
            *v = if a % 2 == 0 {
                rng.range(0.0, 0.05)
            } else {
                rng.range(-0.2, 0.2)
            };
        }
        ctl.inspect_mut().set_controls(&w);
        let mut x = [
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
            rng.range(-3.0, 3.0),
            rng.range(0.0, 0.15),
            rng.range(-0.05, 0.05),
            rng.range(-0.2, 0.2),
        ];
        if trial % 10 == 9 {
            // A state whose prediction overflows: the solve fails immediately.
            x[3] = 1e200;
        }
        let s = ctl.step(&x).unwrap();
        assert!(feasible(&s.u), "trial {trial}: {:?} ({:?})", s.u, s.status);
        cases += 1;
    }
    assert_eq!(cases, 60);
}
