//! The interpreter: evaluates a validated [`ModelSpec`] at a point.
//!
//! This is the oracle that the compiler's tests and the reference solver hold the generated
//! code against, so it is deliberately simple: a recursive walk over the resolved [`Expr`]
//! trees with a memo for lets and outputs, no simplification, no cleverness.
//!
//! Every evaluation is generic over [`Real`], so dual numbers (or any other number type with
//! the same elementary functions) can be pushed through the same code to get derivatives.
//!
//! # Conventions at non-smooth points
//! - `sign(0) = 0`, and `sign` is piecewise constant (derivative 0 everywhere).
//! - `abs(a) = a · sign(a)`, so `abs'(0) = 0`.
//! - `min(a, b)` is `a` when `a <= b`, else `b`; `max(a, b)` is `a` when `a >= b`, else `b`
//!   (ties take the first argument, and its derivative).
//! - `wrap(a) = atan2(sin a, cos a)`, in (−π, π]; its derivative is 1 away from the cut.
//!
//! # Dimensions
//! The slices `x`, `u`, `p` must have lengths `nx = states.len()`, `nu = inputs.len()`,
//! `np = params.len()`. The evaluator never panics on a wrong length: a missing entry reads
//! as NaN (so the result is visibly wrong) and extra entries are ignored. Call
//! [`Evaluator::check_dims`] first to turn a mismatch into an error.

use std::fmt;
use std::ops::{Add, Div, Mul, Neg, Sub};

use crate::spec::{BinOp, CmpOp, Expr, Func, Guard, ModelSpec, UnOp, Weight};

/// A number type the interpreter can evaluate with: `f64`, or dual numbers for derivatives.
///
/// The required methods are the elementary functions; the others have default
/// implementations in terms of them whose derivative conventions are documented in the
/// module docs (implementers of dual numbers can keep the defaults for `abs`, `sign`,
/// `min`, `max`, `wrap`, `hypot`, `tan` and `powi`).
pub trait Real:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// A constant.
    fn from_f64(v: f64) -> Self;
    /// The primal (value) part.
    fn value(self) -> f64;
    /// Square root.
    fn sqrt(self) -> Self;
    /// Exponential.
    fn exp(self) -> Self;
    /// Natural logarithm.
    fn ln(self) -> Self;
    /// Sine.
    fn sin(self) -> Self;
    /// Cosine.
    fn cos(self) -> Self;
    /// Hyperbolic tangent.
    fn tanh(self) -> Self;
    /// Arctangent.
    fn atan(self) -> Self;
    /// Four-quadrant arctangent of `self / x` (`self` is y).
    fn atan2(self, x: Self) -> Self;

    /// Tangent, `sin / cos`.
    fn tan(self) -> Self {
        self.sin() / self.cos()
    }
    /// `-1`, `0` or `1` as a constant (derivative 0).
    fn sign(self) -> Self {
        let v = self.value();
        Self::from_f64(if v > 0.0 {
            1.0
        } else if v < 0.0 {
            -1.0
        } else if v == 0.0 {
            0.0
        } else {
            f64::NAN
        })
    }
    /// Absolute value, `self · sign(self)` (so the derivative at 0 is 0).
    fn abs(self) -> Self {
        self * self.sign()
    }
    /// `self` when `self <= other`, else `other`.
    fn min(self, other: Self) -> Self {
        if self.value() <= other.value() {
            self
        } else {
            other
        }
    }
    /// `self` when `self >= other`, else `other`.
    fn max(self, other: Self) -> Self {
        if self.value() >= other.value() {
            self
        } else {
            other
        }
    }
    /// `sqrt(self² + other²)`.
    fn hypot(self, other: Self) -> Self {
        (self * self + other * other).sqrt()
    }
    /// Integer power by repeated multiplication (`powi(a, 0) = 1`, negative `n` divides).
    fn powi(self, n: i32) -> Self {
        let mut acc = Self::from_f64(1.0);
        let mut base = self;
        let mut k = n.unsigned_abs();
        while k > 0 {
            if k & 1 == 1 {
                acc = acc * base;
            }
            base = base * base;
            k >>= 1;
        }
        if n < 0 {
            Self::from_f64(1.0) / acc
        } else {
            acc
        }
    }
    /// Angle wrapped to (−π, π]: `atan2(sin a, cos a)`.
    fn wrap(self) -> Self {
        self.sin().atan2(self.cos())
    }
}

impl Real for f64 {
    fn from_f64(v: f64) -> Self {
        v
    }
    fn value(self) -> f64 {
        self
    }
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    fn exp(self) -> Self {
        f64::exp(self)
    }
    fn ln(self) -> Self {
        f64::ln(self)
    }
    fn sin(self) -> Self {
        f64::sin(self)
    }
    fn cos(self) -> Self {
        f64::cos(self)
    }
    fn tanh(self) -> Self {
        f64::tanh(self)
    }
    fn atan(self) -> Self {
        f64::atan(self)
    }
    fn atan2(self, x: Self) -> Self {
        f64::atan2(self, x)
    }
    fn tan(self) -> Self {
        f64::tan(self)
    }
    fn hypot(self, other: Self) -> Self {
        f64::hypot(self, other)
    }
    fn powi(self, n: i32) -> Self {
        f64::powi(self, n)
    }
    fn abs(self) -> Self {
        f64::abs(self)
    }
}

/// A slice of the wrong length passed to the evaluator.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DimError {
    /// Which slice: `"x"`, `"u"` or `"p"`.
    pub what: &'static str,
    /// The length the spec needs.
    pub expected: usize,
    /// The length given.
    pub got: usize,
}

impl fmt::Display for DimError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "`{}` has length {}, the spec needs {}",
            self.what, self.got, self.expected
        )
    }
}

impl std::error::Error for DimError {}

/// Evaluates a validated spec at points `(x, u, p)`.
#[derive(Clone, Copy, Debug)]
pub struct Evaluator<'a> {
    spec: &'a ModelSpec,
}

impl<'a> Evaluator<'a> {
    /// An evaluator over `spec` (which must come from [`crate::parse_str`] or satisfy the
    /// invariants of [`crate::spec`]).
    pub fn new(spec: &'a ModelSpec) -> Self {
        Evaluator { spec }
    }

    /// The spec evaluated.
    pub fn spec(&self) -> &'a ModelSpec {
        self.spec
    }

    /// Checks slice lengths: `x` has `nx` entries, `u` (when given) `nu`, `p` `np`.
    pub fn check_dims(&self, x: usize, u: Option<usize>, p: usize) -> Result<(), DimError> {
        let s = self.spec;
        let check = |what, expected, got| {
            if expected == got {
                Ok(())
            } else {
                Err(DimError {
                    what,
                    expected,
                    got,
                })
            }
        };
        check("x", s.states.len(), x)?;
        if let Some(u) = u {
            check("u", s.inputs.len(), u)?;
        }
        check("p", s.params.len(), p)
    }

    /// The parameter defaults, in declaration order.
    pub fn default_params(&self) -> Vec<f64> {
        self.spec.params.iter().map(|p| p.default).collect()
    }

    /// The ODE right-hand side `f(x, u, p)`, one entry per state.
    pub fn dynamics<T: Real>(&self, x: &[T], u: &[T], p: &[T]) -> Vec<T> {
        let mut cx = Ctx::new(self.spec, x, Some(u), p);
        self.spec.states.iter().map(|s| cx.eval(&s.der)).collect()
    }

    /// Every let at `(x, u, p)`, in declaration (dependency) order.
    pub fn lets<T: Real>(&self, x: &[T], u: &[T], p: &[T]) -> Vec<T> {
        let mut cx = Ctx::new(self.spec, x, Some(u), p);
        (0..self.spec.lets.len()).map(|i| cx.let_value(i)).collect()
    }

    /// The outputs `y(x, p)`, one entry per output.
    pub fn outputs<T: Real>(&self, x: &[T], p: &[T]) -> Vec<T> {
        let mut cx = Ctx::new(self.spec, x, None, p);
        (0..self.spec.outputs.len())
            .map(|i| cx.output_value(i))
            .collect()
    }

    /// The constraint expressions `h(x, p)` (not the violations), one per constraint; the
    /// bounds are `spec.constraints[i].lo/hi`.
    pub fn constraints<T: Real>(&self, x: &[T], p: &[T]) -> Vec<T> {
        let mut cx = Ctx::new(self.spec, x, None, p);
        self.spec
            .constraints
            .iter()
            .map(|c| cx.eval(&c.expr))
            .collect()
    }

    /// The measurements `z(x, p)` of the spec's estimation model, one per `measure` item
    /// (empty without one).
    pub fn measurements<T: Real>(&self, x: &[T], p: &[T]) -> Vec<T> {
        let mut cx = Ctx::new(self.spec, x, None, p);
        self.spec.estimation.as_ref().map_or_else(Vec::new, |e| {
            e.measurements.iter().map(|m| cx.eval(&m.expr)).collect()
        })
    }

    /// The measurement-noise standard deviations at the params `p`, one per `measure` item.
    pub fn measurement_noise(&self, p: &[f64]) -> Vec<f64> {
        let x = vec![0.0; self.spec.states.len()];
        let mut cx = Ctx::new(self.spec, &x, None, p);
        self.spec.estimation.as_ref().map_or_else(Vec::new, |e| {
            e.measurements.iter().map(|m| cx.eval(&m.noise)).collect()
        })
    }

    /// The process-noise intensities at the params `p`, one per state (zeros without an
    /// estimation model).
    pub fn process_noise(&self, p: &[f64]) -> Vec<f64> {
        let x = vec![0.0; self.spec.states.len()];
        let mut cx = Ctx::new(self.spec, &x, None, p);
        match self.spec.estimation.as_ref() {
            Some(e) => e.process_noise.iter().map(|q| cx.eval(q)).collect(),
            None => x.clone(),
        }
    }

    /// Whether `guard` holds at `(x, p)`. A comparison involving NaN is false.
    pub fn guard(&self, guard: &Guard, x: &[f64], p: &[f64]) -> bool {
        let mut cx = Ctx::new(self.spec, x, None, p);
        cx.guard(guard)
    }

    /// The mode after measuring `(x, p)` while in `mode` (an index into `spec.modes`) under
    /// `controller` (an index into `spec.controllers`).
    ///
    /// The switches are scanned in order: the first with `from == mode` whose guard holds
    /// gives `to`. Otherwise the first non-latching switch with `to == mode` whose guard no
    /// longer holds returns to its `from` (validation guarantees that a mode entered by a
    /// non-latching switch is entered by no other switch, so the return is unambiguous).
    /// Otherwise the mode is kept. An out-of-range controller keeps the mode.
    pub fn next_mode(&self, controller: usize, mode: usize, x: &[f64], p: &[f64]) -> usize {
        let Some(ctl) = self.spec.controllers.get(controller) else {
            return mode;
        };
        if let Some(s) = ctl
            .switches
            .iter()
            .find(|s| s.from == mode && self.guard(&s.guard, x, p))
        {
            return s.to;
        }
        if let Some(s) = ctl
            .switches
            .iter()
            .find(|s| !s.latch && s.to == mode && !self.guard(&s.guard, x, p))
        {
            return s.from;
        }
        mode
    }

    /// The dense weights of `mode` with parameters `p`: `(q, r, q_terminal)` with one entry
    /// per output, per input and per output; unnamed entries are 0. An out-of-range mode
    /// gives all zeros; a parameter missing from `p` reads as NaN.
    pub fn weights(&self, mode: usize, p: &[f64]) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let s = self.spec;
        let mut q = vec![0.0; s.outputs.len()];
        let mut r = vec![0.0; s.inputs.len()];
        let mut qt = vec![0.0; s.outputs.len()];
        if let Some(m) = s.modes.get(mode) {
            let value = |w: &Weight| match *w {
                Weight::Value(v) => v,
                Weight::Param(i) => p.get(i).copied().unwrap_or(f64::NAN),
            };
            for (dst, src) in [
                (&mut q, &m.output_weights),
                (&mut r, &m.input_weights),
                (&mut qt, &m.terminal_weights),
            ] {
                for (i, w) in src {
                    if let Some(d) = dst.get_mut(*i) {
                        *d = value(w);
                    }
                }
            }
        }
        (q, r, qt)
    }
}

/// Memo slot for a let or an output.
#[derive(Clone, Copy)]
enum Slot<T> {
    Empty,
    /// Being evaluated: reached again only through a cycle (impossible in a validated spec).
    Busy,
    Done(T),
}

/// One evaluation point with memos.
struct Ctx<'s, 'v, T> {
    spec: &'s ModelSpec,
    x: &'v [T],
    u: Option<&'v [T]>,
    p: &'v [T],
    lets: Vec<Slot<T>>,
    outputs: Vec<Slot<T>>,
}

impl<'s, 'v, T: Real> Ctx<'s, 'v, T> {
    fn new(spec: &'s ModelSpec, x: &'v [T], u: Option<&'v [T]>, p: &'v [T]) -> Self {
        Ctx {
            spec,
            x,
            u,
            p,
            lets: vec![Slot::Empty; spec.lets.len()],
            outputs: vec![Slot::Empty; spec.outputs.len()],
        }
    }

    fn nan() -> T {
        T::from_f64(f64::NAN)
    }

    fn let_value(&mut self, i: usize) -> T {
        match self.lets.get(i).copied() {
            Some(Slot::Done(v)) => v,
            Some(Slot::Empty) => {
                self.lets[i] = Slot::Busy;
                let spec = self.spec;
                let v = self.eval(&spec.lets[i].expr);
                self.lets[i] = Slot::Done(v);
                v
            }
            Some(Slot::Busy) | None => Self::nan(),
        }
    }

    fn output_value(&mut self, i: usize) -> T {
        match self.outputs.get(i).copied() {
            Some(Slot::Done(v)) => v,
            Some(Slot::Empty) => {
                self.outputs[i] = Slot::Busy;
                let spec = self.spec;
                let v = self.eval(&spec.outputs[i].expr);
                self.outputs[i] = Slot::Done(v);
                v
            }
            Some(Slot::Busy) | None => Self::nan(),
        }
    }

    fn eval(&mut self, e: &Expr) -> T {
        let get = |s: &[T], i: usize| s.get(i).copied().unwrap_or_else(Self::nan);
        match e {
            Expr::Num(v) => T::from_f64(*v),
            Expr::Const(i) => self
                .spec
                .consts
                .get(*i)
                .map_or_else(Self::nan, |c| T::from_f64(c.value)),
            Expr::Param(i) => get(self.p, *i),
            Expr::State(i) => get(self.x, *i),
            Expr::Input(i) => self.u.map_or_else(Self::nan, |u| get(u, *i)),
            Expr::Let(i) => self.let_value(*i),
            Expr::Output(i) => self.output_value(*i),
            Expr::Unary(UnOp::Neg, a) => -self.eval(a),
            Expr::Binary(op, a, b) => {
                let a = self.eval(a);
                let b = self.eval(b);
                match op {
                    BinOp::Add => a + b,
                    BinOp::Sub => a - b,
                    BinOp::Mul => a * b,
                    BinOp::Div => a / b,
                }
            }
            Expr::Powi(a, n) => self.eval(a).powi(*n),
            Expr::Call(f, args) => {
                let vals: Vec<T> = args.iter().map(|a| self.eval(a)).collect();
                apply(*f, &vals)
            }
        }
    }

    fn guard(&mut self, g: &Guard) -> bool {
        match g {
            Guard::Cmp(op, a, b) => {
                let a = self.eval(a).value();
                let b = self.eval(b).value();
                match op {
                    CmpOp::Lt => a < b,
                    CmpOp::Le => a <= b,
                    CmpOp::Gt => a > b,
                    CmpOp::Ge => a >= b,
                }
            }
            Guard::And(a, b) => self.guard(a) && self.guard(b),
            Guard::Or(a, b) => self.guard(a) || self.guard(b),
            Guard::Not(a) => !self.guard(a),
        }
    }
}

/// Applies a built-in function to evaluated arguments (NaN on a wrong argument count, which
/// validation rules out).
pub fn apply<T: Real>(f: Func, args: &[T]) -> T {
    match (f, args) {
        (Func::Sqrt, [a]) => a.sqrt(),
        (Func::Exp, [a]) => a.exp(),
        (Func::Ln, [a]) => a.ln(),
        (Func::Sin, [a]) => a.sin(),
        (Func::Cos, [a]) => a.cos(),
        (Func::Tan, [a]) => a.tan(),
        (Func::Tanh, [a]) => a.tanh(),
        (Func::Atan, [a]) => a.atan(),
        (Func::Atan2, [y, x]) => y.atan2(*x),
        (Func::Hypot, [a, b]) => a.hypot(*b),
        (Func::Abs, [a]) => a.abs(),
        (Func::Min, [a, b]) => a.min(*b),
        (Func::Max, [a, b]) => a.max(*b),
        (Func::Powi, [a, n]) => {
            let n = n.value();
            if n.fract() == 0.0 && n.abs() <= f64::from(i32::MAX) {
                a.powi(n as i32)
            } else {
                T::from_f64(f64::NAN)
            }
        }
        (Func::Sign, [a]) => a.sign(),
        (Func::Wrap, [a]) => a.wrap(),
        _ => T::from_f64(f64::NAN),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A minimal forward-mode dual number, to check that the defaults differentiate as
    /// documented.
    #[derive(Clone, Copy, Debug)]
    struct D(f64, f64);
    impl Add for D {
        type Output = D;
        fn add(self, o: D) -> D {
            D(self.0 + o.0, self.1 + o.1)
        }
    }
    impl Sub for D {
        type Output = D;
        fn sub(self, o: D) -> D {
            D(self.0 - o.0, self.1 - o.1)
        }
    }
    impl Mul for D {
        type Output = D;
        fn mul(self, o: D) -> D {
            D(self.0 * o.0, self.0 * o.1 + self.1 * o.0)
        }
    }
    impl Div for D {
        type Output = D;
        fn div(self, o: D) -> D {
            D(self.0 / o.0, (self.1 * o.0 - self.0 * o.1) / (o.0 * o.0))
        }
    }
    impl Neg for D {
        type Output = D;
        fn neg(self) -> D {
            D(-self.0, -self.1)
        }
    }
    impl Real for D {
        fn from_f64(v: f64) -> Self {
            D(v, 0.0)
        }
        fn value(self) -> f64 {
            self.0
        }
        fn sqrt(self) -> Self {
            let s = self.0.sqrt();
            D(s, self.1 / (2.0 * s))
        }
        fn exp(self) -> Self {
            let e = self.0.exp();
            D(e, e * self.1)
        }
        fn ln(self) -> Self {
            D(self.0.ln(), self.1 / self.0)
        }
        fn sin(self) -> Self {
            D(self.0.sin(), self.0.cos() * self.1)
        }
        fn cos(self) -> Self {
            D(self.0.cos(), -self.0.sin() * self.1)
        }
        fn tanh(self) -> Self {
            let t = self.0.tanh();
            D(t, (1.0 - t * t) * self.1)
        }
        fn atan(self) -> Self {
            D(self.0.atan(), self.1 / (1.0 + self.0 * self.0))
        }
        fn atan2(self, x: Self) -> Self {
            let r2 = self.0 * self.0 + x.0 * x.0;
            D(self.0.atan2(x.0), (x.0 * self.1 - self.0 * x.1) / r2)
        }
    }

    #[test]
    fn default_abs_has_zero_derivative_at_zero() {
        assert_eq!(D(0.0, 1.0).abs().1, 0.0);
        assert_eq!(D(-2.0, 1.0).abs().1, -1.0);
        assert_eq!(D(3.0, 1.0).abs().1, 1.0);
    }

    #[test]
    fn default_powi_matches_f64() {
        for n in -4..=5 {
            let d = D(1.3, 1.0).powi(n);
            assert!((d.0 - 1.3f64.powi(n)).abs() < 1e-12, "n = {n}");
            let want = f64::from(n) * 1.3f64.powi(n - 1);
            assert!((d.1 - want).abs() < 1e-12, "n = {n}: {} vs {want}", d.1);
        }
    }

    #[test]
    fn default_wrap_is_in_range_with_unit_slope() {
        for k in -20..=20 {
            let a = f64::from(k) * 0.7;
            let w = D(a, 1.0).wrap();
            assert!(w.0 > -std::f64::consts::PI && w.0 <= std::f64::consts::PI);
            assert!((w.0.sin() - a.sin()).abs() < 1e-12 && (w.0.cos() - a.cos()).abs() < 1e-12);
            assert!((w.1 - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn min_max_ties_take_first() {
        assert_eq!(D(1.0, 2.0).min(D(1.0, 3.0)).1, 2.0);
        assert_eq!(D(1.0, 2.0).max(D(1.0, 3.0)).1, 2.0);
        assert_eq!(D(0.0, 2.0).max(D(1.0, 3.0)).1, 3.0);
        assert_eq!(Real::min(2.0, 1.0), 1.0);
    }

    #[test]
    fn sign_values() {
        assert_eq!(Real::sign(-3.0), -1.0);
        assert_eq!(Real::sign(0.0), 0.0);
        assert_eq!(Real::sign(2.0), 1.0);
        assert!(Real::sign(f64::NAN).is_nan());
    }

    #[test]
    fn apply_rejects_wrong_arity() {
        assert!(apply::<f64>(Func::Sin, &[1.0, 2.0]).is_nan());
        assert!(apply::<f64>(Func::Powi, &[2.0, 0.5]).is_nan());
        assert_eq!(apply::<f64>(Func::Powi, &[2.0, 3.0]), 8.0);
    }
}
