//! The spec interpreter as a [`ReferenceOcp`]: values from `tsov_model_spec::eval`, Jacobians
//! from forward-mode dual numbers ([`crate::dual`]) pushed through the same generic interpreter.
//!
//! This is the model side of the reference path: it never touches generated code or the
//! compiler's symbolic derivatives. A Jacobian with `n` columns is computed in
//! `⌈n / DUAL_WIDTH⌉` passes of the interpreter over [`Dual`] numbers, each pass seeding
//! `DUAL_WIDTH` unit directions (so the fish's `∂f/∂(x, u)`, 6 + 2 columns, is one pass).
//! Derivatives are exact up to rounding (no step size), with the interpreter's conventions at
//! non-smooth points (`abs'(0) = 0`, `min`/`max` take the selected argument's derivative).

use std::fmt;
use std::path::Path;

use crate::dual::{DUAL_WIDTH, Dual, dual_jacobian};
use crate::{ConstraintBound, DMatrix, Horizon, InputConstraintRow, ReferenceOcp, Weights};
use tsov_model_spec::{Evaluator, ModelSpec, SpecError};

/// Constants for the parameters (no derivative is taken with respect to them).
fn consts(p: &[f64]) -> Vec<Dual<DUAL_WIDTH>> {
    p.iter().map(|&v| Dual::constant(v)).collect()
}

/// Why [`SpecOcp::load`] failed.
#[derive(Debug)]
pub enum SpecOcpError {
    /// The spec did not parse or validate.
    Spec(SpecError),
}

impl fmt::Display for SpecOcpError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SpecOcpError::Spec(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for SpecOcpError {}

/// A validated spec seen as a [`ReferenceOcp`] through the interpreter and dual numbers.
#[derive(Clone, Debug)]
pub struct SpecOcp {
    spec: ModelSpec,
}

impl SpecOcp {
    /// Wraps a validated spec.
    pub fn new(spec: ModelSpec) -> Self {
        Self { spec }
    }

    /// Parses and validates the spec file at `path`.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, SpecOcpError> {
        tsov_model_spec::parse_file(path.as_ref())
            .map(Self::new)
            .map_err(SpecOcpError::Spec)
    }

    /// The spec.
    pub fn spec(&self) -> &ModelSpec {
        &self.spec
    }

    /// The interpreter over the spec.
    pub fn evaluator(&self) -> Evaluator<'_> {
        Evaluator::new(&self.spec)
    }

    /// The parameter defaults of the spec.
    pub fn default_params(&self) -> Vec<f64> {
        self.evaluator().default_params()
    }

    /// Index of the mode called `name`.
    pub fn mode_index(&self, name: &str) -> Option<usize> {
        self.spec.modes.iter().position(|m| m.name == name)
    }

    /// The parameter defaults with the target parameters (when the spec declares
    /// `target X_T, Y_T;`) set to `(xt, yt)`.
    pub fn params_with_target(&self, xt: f64, yt: f64) -> Vec<f64> {
        let mut p = self.default_params();
        if let Some((ix, iy)) = self.spec.target {
            if let Some(v) = p.get_mut(ix) {
                *v = xt;
            }
            if let Some(v) = p.get_mut(iy) {
                *v = yt;
            }
        }
        p
    }
}

impl ReferenceOcp for SpecOcp {
    fn nx(&self) -> usize {
        self.spec.states.len()
    }
    fn nu(&self) -> usize {
        self.spec.inputs.len()
    }
    fn ny(&self) -> usize {
        self.spec.outputs.len()
    }
    fn nh(&self) -> usize {
        self.spec.constraints.len()
    }
    fn horizon(&self) -> Horizon {
        let h = &self.spec.horizon;
        Horizon {
            n: h.n,
            tc: h.tc,
            dt: h.dt,
            substeps: h.substeps,
        }
    }
    fn u_bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (
            self.spec.inputs.iter().map(|i| i.lo).collect(),
            self.spec.inputs.iter().map(|i| i.hi).collect(),
        )
    }
    fn constraint_bounds(&self) -> Vec<ConstraintBound> {
        self.spec
            .constraints
            .iter()
            .map(|c| ConstraintBound {
                lo: c.lo,
                hi: c.hi,
                soft: c.soft,
            })
            .collect()
    }
    fn input_constraints(&self) -> Vec<InputConstraintRow> {
        self.spec
            .input_constraints
            .iter()
            .map(|c| InputConstraintRow {
                coeffs: c.coeffs.clone(),
                lo: c.lo,
                hi: c.hi,
            })
            .collect()
    }
    fn dynamics(&self, x: &[f64], u: &[f64], p: &[f64]) -> Vec<f64> {
        self.evaluator().dynamics(x, u, p)
    }
    fn dynamics_jacobians(&self, x: &[f64], u: &[f64], p: &[f64]) -> (DMatrix<f64>, DMatrix<f64>) {
        let (nx, nu) = (x.len(), u.len());
        let z: Vec<f64> = x.iter().chain(u).copied().collect();
        let pd = consts(p);
        let ev = self.evaluator();
        let jac = dual_jacobian(&z, self.nx(), |zd| ev.dynamics(&zd[..nx], &zd[nx..], &pd));
        (
            jac.columns(0, nx).into_owned(),
            jac.columns(nx, nu).into_owned(),
        )
    }
    fn outputs(&self, x: &[f64], p: &[f64]) -> Vec<f64> {
        self.evaluator().outputs(x, p)
    }
    fn outputs_jacobian(&self, x: &[f64], p: &[f64]) -> DMatrix<f64> {
        let pd = consts(p);
        let ev = self.evaluator();
        dual_jacobian(x, self.ny(), |xd| ev.outputs(xd, &pd))
    }
    fn constraints(&self, x: &[f64], p: &[f64]) -> Vec<f64> {
        self.evaluator().constraints(x, p)
    }
    fn constraints_jacobian(&self, x: &[f64], p: &[f64]) -> DMatrix<f64> {
        let pd = consts(p);
        let ev = self.evaluator();
        dual_jacobian(x, self.nh(), |xd| ev.constraints(xd, &pd))
    }
    fn weights(&self, mode: usize, p: &[f64]) -> Weights {
        let (q, r, q_terminal) = self.evaluator().weights(mode, p);
        Weights { q, r, q_terminal }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fd::central_jacobian;
    use tsov_model_spec::spec::{
        BinOp, Constraint, ControllerSpec, Expr, Func, Horizon as SpecHorizon, Input,
        IntegratorKind, Let, Mode, Output, Param, Pos, State, Weight,
    };

    fn s(i: usize) -> Expr {
        Expr::State(i)
    }
    fn call(f: Func, args: Vec<Expr>) -> Expr {
        Expr::Call(f, args)
    }
    fn bin(op: BinOp, a: Expr, b: Expr) -> Expr {
        Expr::Binary(op, Box::new(a), Box::new(b))
    }

    /// The states of [`test_spec`]: every function of the language in their derivatives.
    fn test_states() -> Vec<State> {
        let pos = Pos::default();
        let state = |name: &str, der: Expr| State {
            name: name.into(),
            der,
            doc: String::new(),
            pos,
        };
        let u = |i| Expr::Input(i);
        vec![
            // abs·x, sqrt, atan2, hypot, exp
            state(
                "a",
                bin(
                    BinOp::Add,
                    bin(BinOp::Mul, call(Func::Abs, vec![s(1)]), s(1)),
                    bin(
                        BinOp::Mul,
                        call(Func::Atan2, vec![s(2), s(0)]),
                        call(
                            Func::Sqrt,
                            vec![bin(BinOp::Add, Expr::Let(0), Expr::Num(0.1))],
                        ),
                    ),
                ),
            ),
            state(
                "b",
                bin(
                    BinOp::Sub,
                    bin(BinOp::Mul, call(Func::Hypot, vec![s(0), s(2)]), u(0)),
                    bin(
                        BinOp::Div,
                        call(Func::Exp, vec![bin(BinOp::Mul, Expr::Param(0), s(1))]),
                        bin(BinOp::Add, Expr::Num(2.0), call(Func::Cos, vec![s(2)])),
                    ),
                ),
            ),
            state(
                "c",
                bin(
                    BinOp::Add,
                    bin(
                        BinOp::Add,
                        call(Func::Min, vec![s(0), u(1)]),
                        call(Func::Max, vec![s(1), call(Func::Sin, vec![u(0)])]),
                    ),
                    bin(
                        BinOp::Add,
                        Expr::Powi(Box::new(s(2)), 3),
                        bin(
                            BinOp::Add,
                            call(Func::Tanh, vec![s(0)]),
                            bin(
                                BinOp::Add,
                                call(Func::Atan, vec![s(1)]),
                                bin(
                                    BinOp::Add,
                                    call(Func::Wrap, vec![bin(BinOp::Mul, Expr::Num(3.0), s(2))]),
                                    call(
                                        Func::Ln,
                                        vec![bin(
                                            BinOp::Add,
                                            Expr::Num(2.0),
                                            call(Func::Tan, vec![s(0)]),
                                        )],
                                    ),
                                ),
                            ),
                        ),
                    ),
                ),
            ),
        ]
    }

    /// A spec exercising every function, built directly (independent of the parser).
    fn test_spec() -> ModelSpec {
        let pos = Pos::default();
        ModelSpec {
            name: "duals".into(),
            doc: String::new(),
            consts: vec![],
            params: vec![Param {
                name: "k".into(),
                default: 0.7,
                doc: String::new(),
                pos,
            }],
            states: test_states(),
            inputs: vec![
                Input {
                    name: "u1".into(),
                    lo: -1.0,
                    hi: 1.0,
                    doc: String::new(),
                    pos,
                },
                Input {
                    name: "u2".into(),
                    lo: -1.0,
                    hi: 1.0,
                    doc: String::new(),
                    pos,
                },
            ],
            lets: vec![Let {
                name: "sq".into(),
                expr: bin(BinOp::Mul, s(1), s(1)),
                doc: String::new(),
                pos,
            }],
            outputs: vec![
                Output {
                    name: "y0".into(),
                    expr: call(
                        Func::Atan2,
                        vec![s(1), bin(BinOp::Add, s(0), Expr::Num(1e-3))],
                    ),
                    doc: String::new(),
                    pos,
                },
                Output {
                    name: "y1".into(),
                    expr: bin(
                        BinOp::Mul,
                        Expr::Output(0),
                        call(Func::Hypot, vec![s(0), s(1)]),
                    ),
                    doc: String::new(),
                    pos,
                },
            ],
            constraints: vec![Constraint {
                name: "c".into(),
                expr: bin(BinOp::Sub, Expr::Output(1), call(Func::Abs, vec![s(2)])),
                lo: 0.0,
                hi: f64::INFINITY,
                soft: Some((1.0, 10.0)),
                doc: String::new(),
                pos,
            }],
            input_constraints: vec![],
            horizon: SpecHorizon {
                n: 4,
                dt: 0.1,
                tc: 2,
                integrator: IntegratorKind::Rk4,
                substeps: 2,
            },
            modes: vec![Mode {
                name: "m".into(),
                output_weights: vec![(0, Weight::Value(1.0)), (1, Weight::Param(0))],
                input_weights: vec![(0, Weight::Value(0.1)), (1, Weight::Value(0.1))],
                terminal_weights: vec![],
                doc: String::new(),
                pos,
            }],
            controllers: vec![ControllerSpec {
                name: "c".into(),
                modes: vec![0],
                initial: 0,
                switches: vec![],
                doc: String::new(),
                pos,
            }],
            target: None,
            estimation: None,
        }
    }

    fn points() -> Vec<[f64; 5]> {
        // (x0, x1, x2, u0, u1), away from the kinks of abs/min/max/the wrap cut.
        vec![
            [0.3, -0.4, 0.2, 0.5, -0.1],
            [-0.7, 0.9, -0.3, -0.2, 0.6],
            [1.1, 0.25, 0.6, 0.9, 0.4],
            [0.05, -1.3, -0.45, -0.8, -0.9],
        ]
    }

    #[test]
    fn duals_match_central_differences() {
        let ocp = SpecOcp::new(test_spec());
        let p = ocp.default_params();
        // h = 1e-6: truncation ~1e-12·|f'''|, rounding ~1e-16/1e-6 = 1e-10; tolerance 1e-7.
        let h = 1e-6;
        for z in points() {
            let (x, u) = (&z[..3], &z[3..]);
            let (ja, jb) = ocp.dynamics_jacobians(x, u, &p);
            let fd = central_jacobian(&z, h, |zz| ocp.dynamics(&zz[..3], &zz[3..], &p));
            let dual = {
                let mut m = DMatrix::zeros(3, 5);
                m.columns_mut(0, 3).copy_from(&ja);
                m.columns_mut(3, 2).copy_from(&jb);
                m
            };
            assert!(
                (&dual - &fd).amax() < 1e-7,
                "dynamics at {z:?}:\n{dual}\n{fd}"
            );
            let jy = ocp.outputs_jacobian(x, &p);
            let fdy = central_jacobian(x, h, |xx| ocp.outputs(xx, &p));
            assert!((&jy - &fdy).amax() < 1e-7, "outputs at {z:?}");
            let jh = ocp.constraints_jacobian(x, &p);
            let fdh = central_jacobian(x, h, |xx| ocp.constraints(xx, &p));
            assert!((&jh - &fdh).amax() < 1e-7, "constraints at {z:?}");
            // The dual values are the interpreter's values.
            let fx = ocp.dynamics(x, u, &p);
            let zd: Vec<Dual<8>> = z.iter().map(|&v| Dual::constant(v)).collect();
            let fd_vals = ocp.evaluator().dynamics(&zd[..3], &zd[3..], &consts(&p));
            for (a, b) in fx.iter().zip(&fd_vals) {
                assert_eq!(*a, b.v);
            }
        }
    }

    #[test]
    fn reference_solve_on_the_test_spec() {
        use crate::{ReferenceSettings, ReferenceStatus, solve};
        // The dual test spec has min/max kinks in its dynamics, where Gauss–Newton may cycle;
        // make the third state smooth: ċ = −c + tanh(u2) + 0.2 sin(a).
        let mut spec = test_spec();
        spec.states[2].der = bin(
            BinOp::Add,
            bin(BinOp::Sub, call(Func::Tanh, vec![Expr::Input(1)]), s(2)),
            bin(BinOp::Mul, Expr::Num(0.2), call(Func::Sin, vec![s(0)])),
        );
        // … and its constraint (|c| has a kink at the optimum's c = 0): y1 − 0.1 c ≥ 0.
        spec.constraints[0].expr = bin(
            BinOp::Sub,
            Expr::Output(1),
            bin(BinOp::Mul, Expr::Num(0.1), s(2)),
        );
        let ocp = SpecOcp::new(spec);
        let p = ocp.default_params();
        let sol = solve(
            &ocp,
            &[0.3, -0.2, 0.1],
            &p,
            0,
            &[0.0; 4],
            &ReferenceSettings::default(),
        );
        assert_eq!(sol.status, ReferenceStatus::Solved, "{sol:?}");
    }
}
