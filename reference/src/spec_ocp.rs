//! The spec interpreter as a [`ReferenceOcp`]: values from `tsov_model_spec::eval`, Jacobians
//! from forward-mode dual numbers pushed through the same generic interpreter.
//!
//! This is the model side of the reference path of DESIGN.md: it never touches generated code
//! or the compiler's symbolic derivatives. A Jacobian with `n` columns is computed in
//! `⌈n / DUAL_WIDTH⌉` passes of the interpreter over [`Dual`] numbers, each pass seeding
//! `DUAL_WIDTH` unit directions (so the fish's `∂f/∂(x, u)`, 6 + 2 columns, is one pass).
//! Derivatives are exact up to rounding (no step size), with the interpreter's conventions at
//! non-smooth points (`abs'(0) = 0`, `min`/`max` take the selected argument's derivative).

use std::fmt;
use std::ops::{Add, Div, Mul, Neg, Sub};
use std::path::Path;

use crate::{ConstraintBound, DMatrix, Horizon, InputConstraintRow, ReferenceOcp, Weights};
use tsov_model_spec::{Evaluator, ModelSpec, Real, SpecError};

/// Directions carried by one [`Dual`] pass.
pub const DUAL_WIDTH: usize = 8;

/// A forward-mode dual number: value `v` and the derivatives `d` along `K` directions.
///
/// Rules: the usual chain rule, except that a direction whose incoming derivative is exactly
/// 0 stays exactly 0 (`0 · ∞` and `0 · NaN` are never formed, so an infinite local derivative,
/// e.g. `sqrt` at 0, does not poison directions that do not move the argument).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dual<const K: usize> {
    /// The value.
    pub v: f64,
    /// `∂v/∂(direction i)`.
    pub d: [f64; K],
}

impl<const K: usize> Dual<K> {
    /// A constant (all derivatives 0).
    pub fn constant(v: f64) -> Self {
        Self { v, d: [0.0; K] }
    }

    /// The `i`-th seed: value `v`, derivative 1 along direction `i` (none if `i >= K`).
    pub fn seed(v: f64, i: usize) -> Self {
        let mut d = [0.0; K];
        if let Some(slot) = d.get_mut(i) {
            *slot = 1.0;
        }
        Self { v, d }
    }

    /// `value` with derivatives `self.d · slope` (structural zeros kept).
    fn chain(self, value: f64, slope: f64) -> Self {
        Self {
            v: value,
            d: self.d.map(|di| if di == 0.0 { 0.0 } else { di * slope }),
        }
    }

    /// `value` with derivatives `a.d · sa + b.d · sb` (structural zeros kept per term).
    fn chain2(value: f64, a: Self, sa: f64, b: Self, sb: f64) -> Self {
        let mut d = [0.0; K];
        for (i, di) in d.iter_mut().enumerate() {
            let ta = if a.d[i] == 0.0 { 0.0 } else { a.d[i] * sa };
            let tb = if b.d[i] == 0.0 { 0.0 } else { b.d[i] * sb };
            *di = ta + tb;
        }
        Self { v: value, d }
    }
}

impl<const K: usize> Add for Dual<K> {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        Self::chain2(self.v + o.v, self, 1.0, o, 1.0)
    }
}

impl<const K: usize> Sub for Dual<K> {
    type Output = Self;
    fn sub(self, o: Self) -> Self {
        Self::chain2(self.v - o.v, self, 1.0, o, -1.0)
    }
}

impl<const K: usize> Mul for Dual<K> {
    type Output = Self;
    fn mul(self, o: Self) -> Self {
        Self::chain2(self.v * o.v, self, o.v, o, self.v)
    }
}

impl<const K: usize> Div for Dual<K> {
    type Output = Self;
    fn div(self, o: Self) -> Self {
        let q = self.v / o.v;
        Self::chain2(q, self, 1.0 / o.v, o, -q / o.v)
    }
}

impl<const K: usize> Neg for Dual<K> {
    type Output = Self;
    fn neg(self) -> Self {
        self.chain(-self.v, -1.0)
    }
}

impl<const K: usize> Real for Dual<K> {
    fn from_f64(v: f64) -> Self {
        Self::constant(v)
    }
    fn value(self) -> f64 {
        self.v
    }
    fn sqrt(self) -> Self {
        let s = self.v.sqrt();
        self.chain(s, 0.5 / s)
    }
    fn exp(self) -> Self {
        let e = self.v.exp();
        self.chain(e, e)
    }
    fn ln(self) -> Self {
        self.chain(self.v.ln(), 1.0 / self.v)
    }
    fn sin(self) -> Self {
        self.chain(self.v.sin(), self.v.cos())
    }
    fn cos(self) -> Self {
        self.chain(self.v.cos(), -self.v.sin())
    }
    fn tan(self) -> Self {
        let t = self.v.tan();
        self.chain(t, 1.0 + t * t)
    }
    fn tanh(self) -> Self {
        let t = self.v.tanh();
        self.chain(t, 1.0 - t * t)
    }
    fn atan(self) -> Self {
        self.chain(self.v.atan(), 1.0 / (1.0 + self.v * self.v))
    }
    /// `∂atan2(y, x) = (x dy − y dx) / (x² + y²)`; at `(0, 0)` (value 0 or ±π by `f64::atan2`)
    /// the derivative is taken as 0.
    fn atan2(self, x: Self) -> Self {
        let r2 = x.v * x.v + self.v * self.v;
        let value = self.v.atan2(x.v);
        if r2 == 0.0 {
            return Self::constant(value);
        }
        Self::chain2(value, self, x.v / r2, x, -self.v / r2)
    }
    /// `∂|a| = sign(a) da`, 0 at `a = 0` (the interpreter's convention).
    fn abs(self) -> Self {
        let s = if self.v > 0.0 {
            1.0
        } else if self.v < 0.0 {
            -1.0
        } else if self.v == 0.0 {
            0.0
        } else {
            f64::NAN
        };
        self.chain(self.v.abs(), s)
    }
    /// `∂hypot(a, b) = (a da + b db) / hypot`; 0 at the origin.
    fn hypot(self, o: Self) -> Self {
        let h = self.v.hypot(o.v);
        if h == 0.0 {
            return Self::constant(0.0);
        }
        Self::chain2(h, self, self.v / h, o, o.v / h)
    }
    /// `∂aⁿ = n aⁿ⁻¹ da` (`powi(a, 0)` is the constant 1).
    fn powi(self, n: i32) -> Self {
        if n == 0 {
            return Self::constant(1.0);
        }
        self.chain(self.v.powi(n), f64::from(n) * self.v.powi(n - 1))
    }
}

/// `∂f/∂z` (`n_out × z.len()`) of `f` at `z` by forward-mode duals, `DUAL_WIDTH` columns a pass.
pub fn dual_jacobian(
    z: &[f64],
    n_out: usize,
    f: impl Fn(&[Dual<DUAL_WIDTH>]) -> Vec<Dual<DUAL_WIDTH>>,
) -> DMatrix<f64> {
    let mut jac = DMatrix::zeros(n_out, z.len());
    for start in (0..z.len()).step_by(DUAL_WIDTH) {
        let seeded: Vec<Dual<DUAL_WIDTH>> = z
            .iter()
            .enumerate()
            .map(|(i, &v)| match i.checked_sub(start) {
                Some(dir) if dir < DUAL_WIDTH => Dual::seed(v, dir),
                _ => Dual::constant(v),
            })
            .collect();
        let out = f(&seeded);
        for (r, o) in out.iter().enumerate().take(n_out) {
            for dir in 0..DUAL_WIDTH.min(z.len() - start) {
                jac[(r, start + dir)] = o.d[dir];
            }
        }
    }
    jac
}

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

    /// A spec exercising every function, built directly (independent of the parser).
    fn test_spec() -> ModelSpec {
        let pos = Pos::default();
        let state = |name: &str, der: Expr| State {
            name: name.into(),
            der,
            doc: String::new(),
            pos,
        };
        let u = |i| Expr::Input(i);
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
            states: vec![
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
                                        call(
                                            Func::Wrap,
                                            vec![bin(BinOp::Mul, Expr::Num(3.0), s(2))],
                                        ),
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
            ],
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
        }
    }

    /// Central differences of `f` at `z`, step `h` (truncation ~h², rounding ~ε/h).
    fn central(z: &[f64], h: f64, f: impl Fn(&[f64]) -> Vec<f64>) -> DMatrix<f64> {
        let n_out = f(z).len();
        let mut jac = DMatrix::zeros(n_out, z.len());
        for j in 0..z.len() {
            let mut zp = z.to_vec();
            let mut zm = z.to_vec();
            zp[j] += h;
            zm[j] -= h;
            let (fp, fm) = (f(&zp), f(&zm));
            for r in 0..n_out {
                jac[(r, j)] = (fp[r] - fm[r]) / (2.0 * h);
            }
        }
        jac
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
            let fd = central(&z, h, |zz| ocp.dynamics(&zz[..3], &zz[3..], &p));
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
            let fdy = central(x, h, |xx| ocp.outputs(xx, &p));
            assert!((&jy - &fdy).amax() < 1e-7, "outputs at {z:?}");
            let jh = ocp.constraints_jacobian(x, &p);
            let fdh = central(x, h, |xx| ocp.constraints(xx, &p));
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

    /// The fish spec: duals against central differences at rest (u = v = ω = 0, where |u|u
    /// and the regularised |V| and α_v are delicate), near rest and at a generic state.
    #[test]
    fn fish_duals_match_central_differences() {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../fish/specs/robotic_fish.nmpc"
        );
        let ocp = SpecOcp::load(path).expect("the fish spec parses");
        let p = ocp.params_with_target(4.0, -1.0);
        let points: [[f64; 8]; 4] = [
            [0.0; 8],
            [0.1, -0.2, 0.3, 1e-4, -2e-4, 3e-4, 0.25, 0.05],
            [1.0, 2.0, -2.5, 0.12, 0.03, -0.2, 0.4, -0.15],
            [3.9, -0.9, 0.7, 0.01, -0.004, 0.05, 0.0, 0.2],
        ];
        for z in points {
            let (x, u) = (&z[..6], &z[6..]);
            let (ja, jb) = ocp.dynamics_jacobians(x, u, &p);
            // h = 1e-7 at rest: the |u|u terms have a second-derivative jump at 0, so the
            // central difference there errs by ~h (exact for the odd |u|u: 0).
            let fd = central(&z, 1e-7, |zz| ocp.dynamics(&zz[..6], &zz[6..], &p));
            assert!((&ja - fd.columns(0, 6)).amax() < 1e-6, "∂f/∂x at {z:?}");
            assert!((&jb - fd.columns(6, 2)).amax() < 1e-6, "∂f/∂u at {z:?}");
            let jy = ocp.outputs_jacobian(x, &p);
            let fdy = central(x, 1e-7, |xx| ocp.outputs(xx, &p));
            let scale = 1.0 + fdy.amax();
            assert!(
                (&jy - &fdy).amax() < 1e-5 * scale,
                "∂y/∂x at {z:?}:\n{jy}\n{fdy}"
            );
            let jh = ocp.constraints_jacobian(x, &p);
            let fdh = central(x, 1e-7, |xx| ocp.constraints(xx, &p));
            assert!(
                (&jh - &fdh).amax() < 1e-5 * (1.0 + fdh.amax()),
                "∂h/∂x at {z:?}"
            );
            assert!(
                ja.iter()
                    .chain(jb.iter())
                    .chain(jy.iter())
                    .all(|v| v.is_finite())
            );
        }
    }

    #[test]
    fn chunked_jacobian_matches_single_pass() {
        // 11 inputs: two passes of 8; f_i = z_i · z_{(i+1) % 11} + sin(z_i).
        let z: Vec<f64> = (0..11).map(|i| 0.1 * i as f64 - 0.4).collect();
        let jac = dual_jacobian(&z, 11, |zd| {
            (0..11)
                .map(|i| zd[i] * zd[(i + 1) % 11] + zd[i].sin())
                .collect()
        });
        let fd = central(&z, 1e-6, |zz| {
            (0..11)
                .map(|i| zz[i] * zz[(i + 1) % 11] + zz[i].sin())
                .collect()
        });
        assert!((&jac - &fd).amax() < 1e-8);
    }

    #[test]
    fn non_smooth_points_give_finite_conventional_derivatives() {
        type D = Dual<2>;
        let zero = D::seed(0.0, 0);
        let other = D::seed(0.0, 1);
        // abs'(0) = 0; sqrt(0) only poisons the moving direction; hypot and atan2 at 0 are 0.
        assert_eq!(zero.abs().d, [0.0, 0.0]);
        let c = D::constant(0.0).sqrt();
        assert_eq!(c.d, [0.0, 0.0]);
        assert_eq!(zero.hypot(other).d, [0.0, 0.0]);
        assert_eq!(zero.atan2(other).d, [0.0, 0.0]);
        // min/max take the selected argument's derivative (ties: the first).
        let a = D::seed(1.0, 0);
        let b = D::seed(1.0, 1);
        assert_eq!(a.min(b).d, [1.0, 0.0]);
        assert_eq!(a.max(b).d, [1.0, 0.0]);
        // |u|·u at u = 0 has derivative 0, not NaN.
        assert_eq!((zero.abs() * zero).d, [0.0, 0.0]);
        // A NaN in an unselected branch does not leak.
        let nan = D {
            v: 5.0,
            d: [f64::NAN, f64::NAN],
        };
        assert_eq!(a.min(nan).d, [1.0, 0.0]);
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
