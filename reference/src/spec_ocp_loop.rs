//! A closed loop for any spec: the spec's own dynamics as the plant, integrated finely
//! ([`SpecPlant`]), and the reference solver as a receding-horizon controller with the spec's
//! supervisor and a shifted warm start ([`SpecMpc`]).
//!
//! Both work on any [`SpecOcp`], whatever its dimensions: they exist so that a spec can be
//! tried in closed loop before it is compiled, and so that a generated controller's loop can be
//! compared with the interpreter's.

use crate::spec_ocp::SpecOcp;
use crate::{ReferenceOcp, ReferenceSettings, ReferenceSolution, Weights};

/// The spec's ODE `ẋ = f(x, u, p)` as a plant: classical RK4 with the input held over each
/// control period, `substeps` steps per period.
#[derive(Clone, Debug)]
pub struct SpecPlant<'a> {
    ocp: &'a SpecOcp,
    substeps: usize,
}

impl<'a> SpecPlant<'a> {
    /// How many times finer than the spec's own prediction the plant integrates by default.
    pub const REFINEMENT: usize = 10;

    /// The plant of `ocp` with [`Self::REFINEMENT`] times the spec's RK4 substeps per period.
    pub fn new(ocp: &'a SpecOcp) -> Self {
        let substeps = ocp.spec().horizon.substeps.max(1) * Self::REFINEMENT;
        Self { ocp, substeps }
    }

    /// The plant with `substeps` RK4 steps per control period (at least 1).
    pub fn with_substeps(ocp: &'a SpecOcp, substeps: usize) -> Self {
        Self {
            ocp,
            substeps: substeps.max(1),
        }
    }

    /// RK4 steps per control period.
    pub fn substeps(&self) -> usize {
        self.substeps
    }

    /// The state after `period` seconds from `x` with `u` held (`x`: `nx`, `u`: `nu`, `p`: the
    /// spec's parameters).
    pub fn step(&self, x: &[f64], u: &[f64], p: &[f64], period: f64) -> Vec<f64> {
        let h = period / self.substeps as f64;
        let mut x = x.to_vec();
        for _ in 0..self.substeps {
            x = crate::condense::rk4_step(self.ocp, &x, u, p, h);
        }
        x
    }
}

/// The reference solver as a receding-horizon controller of one of the spec's controllers.
///
/// Each [`SpecMpc::control`] runs the controller's supervisor at the measured state, solves the
/// OCP of the active mode from the previous solution shifted by one move (the last move
/// repeated), and returns the first move. The cold start is every move at the input nearest
/// zero within its bounds, as for the generated controller.
#[derive(Clone, Debug)]
pub struct SpecMpc<'a> {
    ocp: &'a SpecOcp,
    controller: usize,
    mode: usize,
    params: Vec<f64>,
    w: Vec<f64>,
    /// The settings of every solve.
    pub settings: ReferenceSettings,
}

impl<'a> SpecMpc<'a> {
    /// Controller `controller` (index into the spec's controllers) of `ocp` with parameters
    /// `params`, or `None` when there is no such controller.
    pub fn new(ocp: &'a SpecOcp, controller: usize, params: Vec<f64>) -> Option<Self> {
        let mode = ocp.spec().controllers.get(controller)?.initial;
        Some(Self {
            ocp,
            controller,
            mode,
            params,
            w: cold_start(ocp),
            settings: ReferenceSettings::default(),
        })
    }

    /// The current mode (index into the spec's modes).
    pub fn mode(&self) -> usize {
        self.mode
    }

    /// The parameters every solve uses.
    pub fn params(&self) -> &[f64] {
        &self.params
    }

    /// The warm start of the next solve.
    pub fn controls(&self) -> &[f64] {
        &self.w
    }

    /// The weights of the current mode.
    pub fn weights(&self) -> Weights {
        self.ocp.weights(self.mode, &self.params)
    }

    /// One control period from the measured state `x`: the supervisor, the solve, the shift.
    /// The input to apply is `solution.w[..nu]`.
    pub fn control(&mut self, x: &[f64]) -> ReferenceSolution {
        self.mode = self
            .ocp
            .evaluator()
            .next_mode(self.controller, self.mode, x, &self.params);
        let sol = crate::solve(
            self.ocp,
            x,
            &self.params,
            self.mode,
            &self.w,
            &self.settings,
        );
        let nu = self.ocp.nu();
        let mut w = sol.w.clone();
        if w.len() == self.w.len() && w.len() > nu {
            w.rotate_left(nu);
            let n = w.len();
            let last: Vec<f64> = w[n - 2 * nu..n - nu].to_vec();
            w[n - nu..].copy_from_slice(&last);
            self.w = w;
        }
        sol
    }
}

/// Every move at the input nearest zero within its bounds.
pub fn cold_start(ocp: &SpecOcp) -> Vec<f64> {
    let spec = ocp.spec();
    let tc = spec.horizon.tc;
    (0..tc)
        .flat_map(|_| spec.inputs.iter().map(|i| 0.0f64.clamp(i.lo, i.hi)))
        .collect()
}

/// The stage cost `Σ_i q_i y_i(x)² + Σ_j r_j u_j²` of one closed-loop period with weights `w`,
/// where `x` is the state reached at the end of the period under input `u`.
pub fn stage_cost(ocp: &SpecOcp, w: &Weights, x: &[f64], u: &[f64], p: &[f64]) -> f64 {
    let y = ocp.outputs(x, p);
    let out: f64 = w.q.iter().zip(&y).map(|(q, y)| q * y * y).sum();
    let inp: f64 = w.r.iter().zip(u).map(|(r, u)| r * u * u).sum();
    out + inp
}

#[cfg(test)]
mod tests {
    use super::*;

    const SPEC: &str = "model di;\nstate p;\nstate v;\ninput a in -1.0..=1.0;\n\
        param p_t = 1.0;\nder p = v;\nder v = a;\noutput e = p - p_t;\noutput ev = v;\n\
        horizon { N = 20, dt = 0.1, Tc = 5, integrator = rk4, substeps = 2 }\n\
        mode go { outputs { e: 10.0, ev: 1.0 } inputs { a: 0.01 } terminal { e: 100.0 } }\n\
        controller c { modes go; }\n";

    fn ocp() -> SpecOcp {
        SpecOcp::new(tsov_model_spec::parse_str(SPEC, "di.nmpc").expect("valid spec"))
    }

    #[test]
    fn plant_integrates_a_double_integrator_exactly() {
        let ocp = ocp();
        let plant = SpecPlant::new(&ocp);
        assert_eq!(plant.substeps(), 20);
        let x = plant.step(&[0.5, -0.25], &[0.8], &[1.0], 0.3);
        // p + v t + a t²/2, v + a t: RK4 is exact on this polynomial ODE.
        assert!((x[0] - (0.5 - 0.25 * 0.3 + 0.4 * 0.09)).abs() < 1e-14);
        assert!((x[1] - (-0.25 + 0.8 * 0.3)).abs() < 1e-14);
    }

    #[test]
    fn reference_loop_reaches_the_target() {
        let ocp = ocp();
        let plant = SpecPlant::new(&ocp);
        let p = ocp.default_params();
        let mut mpc = SpecMpc::new(&ocp, 0, p.clone()).expect("controller 0");
        let mut x = vec![0.0, 0.0];
        for _ in 0..60 {
            let sol = mpc.control(&x);
            assert_eq!(sol.status, crate::ReferenceStatus::Solved);
            assert!(sol.w[0].abs() <= 1.0);
            x = plant.step(&x, &sol.w[..1], &p, 0.1);
        }
        assert!((x[0] - 1.0).abs() < 1e-3, "{x:?}");
        assert!(x[1].abs() < 1e-3, "{x:?}");
        assert!(SpecMpc::new(&ocp, 1, p).is_none());
    }
}
