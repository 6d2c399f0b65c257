//! Symbolic differentiation on the [`ExprGraph`] (forward mode, one variable at a time,
//! memoised per `(node, variable)`).
//!
//! Forward mode suits every kernel here: the Jacobians are small (`NX + NU` columns) and
//! each column reuses the value nodes of the original expressions, so the hash-consed graph
//! shares them with `f` and with every other column.
//!
//! **Sparsity.** A node that does not depend on the variable has derivative `0` without
//! building anything, and the simplifier keeps zeros structural (`0 · a = 0`, `a + 0 = a`),
//! so a Jacobian entry that is identically zero is the literal `0` and is not emitted.
//!
//! **Non-smooth points.** The rules are chosen so that no derivative is NaN where the
//! function is finite:
//! - `|a|' = sign(a) a'` (0 at `a = 0`: `d(|u| u)/du = 2|u|` is exact and smooth at rest);
//! - `min(a, b)' = if a <= b { a' } else { b' }`, `max` likewise: the inactive branch's
//!   derivative is never multiplied by anything, so a NaN there cannot leak (no `0 · NaN`);
//! - `sqrt(a)' = a' / (2 sqrt a)`, `hypot(a, b)' = (a a' + b b') / hypot(a, b)` and
//!   `atan2(y, x)' = (x y' − y x') / (x² + y²)` divide with [`Node::SafeDiv`]: 0 where the
//!   denominator is 0 (a subgradient for `sqrt`, `hypot`; the conventional 0 for `atan2`
//!   at the origin);
//! - `sign' = 0`, `wrap(a)' = a'` (away from the wrap point, where the value jumps).
//!
//! With a raw graph ([`ExprGraph::raw`]) and `prune = false`, the same rules produce the
//! naive derivative (product rule with all its zero terms), the baseline of [`crate::Stats`].

use std::collections::HashMap;

use tsov_model_spec::spec::Func;

use crate::graph::{ExprGraph, Id, Node, Var};

/// Differentiates expressions of one graph, memoising every `(node, variable)` pair.
#[derive(Debug, Default)]
pub struct Differentiator {
    memo: HashMap<(Id, Var), Id>,
    depends: HashMap<(Id, Var), bool>,
    prune: bool,
}

impl Differentiator {
    /// A differentiator that skips subexpressions not depending on the variable.
    pub fn new() -> Self {
        Differentiator {
            prune: true,
            ..Default::default()
        }
    }

    /// A differentiator that applies the rules everywhere (naive baseline).
    pub fn naive() -> Self {
        Differentiator::default()
    }

    /// True when `id` depends on `var`.
    pub fn depends(&mut self, g: &ExprGraph, id: Id, var: Var) -> bool {
        if let Some(&d) = self.depends.get(&(id, var)) {
            return d;
        }
        let d = match g.node(id) {
            Node::Num(_) => false,
            Node::Var(v) => v == var,
            n => n.children().into_iter().any(|c| self.depends(g, c, var)),
        };
        self.depends.insert((id, var), d);
        d
    }

    /// `∂ id / ∂ var`.
    pub fn diff(&mut self, g: &mut ExprGraph, id: Id, var: Var) -> Id {
        if let Some(&d) = self.memo.get(&(id, var)) {
            return d;
        }
        if self.prune && !self.depends(g, id, var) {
            return g.num(0.0);
        }
        let d = match g.node(id) {
            Node::Num(_) => g.num(0.0),
            Node::Var(v) => g.num(if v == var { 1.0 } else { 0.0 }),
            Node::Neg(a) => {
                let da = self.diff(g, a, var);
                g.neg(da)
            }
            Node::Add(a, b) => {
                let (da, db) = (self.diff(g, a, var), self.diff(g, b, var));
                g.add(da, db)
            }
            Node::Sub(a, b) => {
                let (da, db) = (self.diff(g, a, var), self.diff(g, b, var));
                g.sub(da, db)
            }
            Node::Mul(a, b) => {
                let (da, db) = (self.diff(g, a, var), self.diff(g, b, var));
                let l = g.mul(da, b);
                let r = g.mul(a, db);
                g.add(l, r)
            }
            Node::Div(a, b) => {
                // (a/b)' = (a' − (a/b) b') / b, reusing the quotient node.
                let (da, db) = (self.diff(g, a, var), self.diff(g, b, var));
                let q = g.mul(id, db);
                let n = g.sub(da, q);
                g.div(n, b)
            }
            Node::SafeDiv(a, b) => {
                let (da, db) = (self.diff(g, a, var), self.diff(g, b, var));
                let q = g.mul(id, db);
                let n = g.sub(da, q);
                g.safe_div(n, b)
            }
            Node::Powi(a, n) => {
                let da = self.diff(g, a, var);
                let c = g.num(f64::from(n));
                let p = g.powi(a, n - 1);
                let cp = g.mul(c, p);
                g.mul(cp, da)
            }
            Node::Call1(f, a) => {
                let da = self.diff(g, a, var);
                self.call1(g, id, f, a, da)
            }
            Node::Call2(f, a, b) => {
                let (da, db) = (self.diff(g, a, var), self.diff(g, b, var));
                match f {
                    Func::Atan2 => {
                        // atan2(y = a, x = b)' = (x y' − y x') / (x² + y²)
                        let l = g.mul(b, da);
                        let r = g.mul(a, db);
                        let n = g.sub(l, r);
                        let (a2, b2) = (g.powi(a, 2), g.powi(b, 2));
                        let d = g.add(b2, a2);
                        g.safe_div(n, d)
                    }
                    Func::Hypot => {
                        let l = g.mul(a, da);
                        let r = g.mul(b, db);
                        let n = g.add(l, r);
                        g.safe_div(n, id)
                    }
                    Func::Min => g.select(a, b, da, db),
                    Func::Max => g.select(b, a, da, db),
                    _ => unreachable!("{f:?} is not a two-argument function node"),
                }
            }
            Node::Select { a, b, t, e } => {
                let (dt, de) = (self.diff(g, t, var), self.diff(g, e, var));
                g.select(a, b, dt, de)
            }
        };
        self.memo.insert((id, var), d);
        d
    }

    fn call1(&mut self, g: &mut ExprGraph, id: Id, f: Func, a: Id, da: Id) -> Id {
        match f {
            Func::Sqrt => {
                let two = g.num(2.0);
                let d = g.mul(two, id);
                g.safe_div(da, d)
            }
            Func::Exp => g.mul(id, da),
            Func::Ln => g.div(da, a),
            Func::Sin => {
                let c = g.call1(Func::Cos, a);
                g.mul(c, da)
            }
            Func::Cos => {
                let s = g.call1(Func::Sin, a);
                let m = g.mul(s, da);
                g.neg(m)
            }
            Func::Tan => {
                let one = g.num(1.0);
                let t2 = g.powi(id, 2);
                let s = g.add(one, t2);
                g.mul(s, da)
            }
            Func::Tanh => {
                let one = g.num(1.0);
                let t2 = g.powi(id, 2);
                let s = g.sub(one, t2);
                g.mul(s, da)
            }
            Func::Atan => {
                let one = g.num(1.0);
                let a2 = g.powi(a, 2);
                let s = g.add(one, a2);
                g.div(da, s)
            }
            Func::Abs => {
                let s = g.call1(Func::Sign, a);
                g.mul(s, da)
            }
            Func::Sign => g.num(0.0),
            Func::Wrap => da,
            _ => unreachable!("{f:?} is not a one-argument function node"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Checks `d/dx` of `build(x, y)` against a central difference at `(x0, y0)`.
    /// Step 1e-6 with tolerance 1e-6 (relative to max(1, |d|)): the truncation error is
    /// O(h² f''') ≈ 1e-12 and the rounding error O(ε |f| / h) ≈ 1e-10 for these O(1)
    /// functions.
    fn check(build: impl Fn(&mut ExprGraph, Id, Id) -> Id, x0: f64, y0: f64) {
        let mut g = ExprGraph::new();
        let x = g.var(Var::State(0));
        let y = g.var(Var::State(1));
        let e = build(&mut g, x, y);
        let mut d = Differentiator::new();
        let dx = d.diff(&mut g, e, Var::State(0));
        let at = |xv: f64| {
            move |v: Var| match v {
                Var::State(0) => xv,
                _ => y0,
            }
        };
        let exact = g.eval(dx, &at(x0));
        let h = 1e-6;
        let fd = (g.eval(e, &at(x0 + h)) - g.eval(e, &at(x0 - h))) / (2.0 * h);
        let tol = 1e-6 * exact.abs().max(1.0);
        assert!(
            (exact - fd).abs() <= tol,
            "symbolic {exact} vs central difference {fd}"
        );
    }

    #[test]
    fn product() {
        check(|g, x, y| g.mul(x, y), 0.7, -1.3);
    }
    #[test]
    fn quotient() {
        check(|g, x, y| g.div(y, x), 0.7, -1.3);
    }
    #[test]
    fn powi() {
        check(|g, x, _| g.powi(x, 3), 0.7, -1.3);
    }
    #[test]
    fn negative_powi() {
        check(|g, x, _| g.powi(x, -2), 0.7, -1.3);
    }
    #[test]
    fn sqrt() {
        check(
            |g, x, y| {
                let s = g.mul(x, y);
                let s2 = g.powi(s, 2);
                g.call1(Func::Sqrt, s2)
            },
            0.7,
            -1.3,
        );
    }
    #[test]
    fn exp_ln() {
        check(
            |g, x, _| {
                let e = g.call1(Func::Exp, x);
                g.call1(Func::Ln, e)
            },
            0.7,
            0.0,
        );
    }
    #[test]
    fn sin_cos() {
        check(
            |g, x, y| {
                let s = g.call1(Func::Sin, x);
                let c = g.call1(Func::Cos, y);
                let m = g.mul(x, c);
                g.sub(s, m)
            },
            0.7,
            -1.3,
        );
    }
    #[test]
    fn tan_tanh_atan() {
        check(
            |g, x, _| {
                let a = g.call1(Func::Tan, x);
                let b = g.call1(Func::Tanh, x);
                let c = g.call1(Func::Atan, x);
                let s = g.add(a, b);
                g.add(s, c)
            },
            0.7,
            0.0,
        );
    }
    #[test]
    fn atan2_both_arguments() {
        check(|g, x, y| g.call2(Func::Atan2, x, y), 0.7, -1.3);
        check(|g, x, y| g.call2(Func::Atan2, y, x), 0.7, -1.3);
    }
    #[test]
    fn hypot() {
        check(|g, x, y| g.call2(Func::Hypot, x, y), 0.7, -1.3);
    }
    #[test]
    fn abs_times_self() {
        check(
            |g, x, _| {
                let a = g.call1(Func::Abs, x);
                g.mul(a, x)
            },
            -0.7,
            0.0,
        );
    }
    #[test]
    fn min_max() {
        check(|g, x, y| g.call2(Func::Min, x, y), 0.7, -1.3);
        check(|g, x, y| g.call2(Func::Max, x, y), 0.7, -1.3);
        check(|g, x, y| g.call2(Func::Min, x, y), -1.7, -1.3);
    }
    #[test]
    fn wrap() {
        check(|g, x, _| g.call1(Func::Wrap, x), 0.7, 0.0);
    }

    fn derivative_at_origin(build: impl Fn(&mut ExprGraph, Id, Id) -> Id) -> f64 {
        let mut g = ExprGraph::new();
        let x = g.var(Var::State(0));
        let y = g.var(Var::State(1));
        let e = build(&mut g, x, y);
        let dx = Differentiator::new().diff(&mut g, e, Var::State(0));
        g.eval(dx, &|_| 0.0)
    }

    #[test]
    fn abs_squared_is_smooth_at_zero() {
        let d = derivative_at_origin(|g, x, _| {
            let a = g.call1(Func::Abs, x);
            g.mul(a, x)
        });
        assert_eq!(d, 0.0);
    }
    #[test]
    fn atan2_at_origin_is_zero_not_nan() {
        assert_eq!(
            derivative_at_origin(|g, x, y| g.call2(Func::Atan2, y, x)),
            0.0
        );
    }
    #[test]
    fn hypot_at_origin_is_zero_not_nan() {
        assert_eq!(
            derivative_at_origin(|g, x, y| g.call2(Func::Hypot, x, y)),
            0.0
        );
    }
    #[test]
    fn sqrt_at_zero_is_zero_not_nan() {
        assert_eq!(
            derivative_at_origin(|g, x, _| {
                let x2 = g.powi(x, 2);
                g.call1(Func::Sqrt, x2)
            }),
            0.0
        );
    }
    #[test]
    fn inactive_branch_nan_does_not_leak() {
        // max(x, ln y) at x = -1, y = 0: the ln branch (value -inf) is inactive and its
        // derivative 1/y = inf; a product-rule form [x > ln y]·0 + [x <= ln y]·inf is NaN.
        let mut g = ExprGraph::new();
        let x = g.var(Var::State(0));
        let y = g.var(Var::State(1));
        let l = g.call1(Func::Ln, y);
        let e = g.call2(Func::Max, x, l);
        let dy = Differentiator::new().diff(&mut g, e, Var::State(1));
        let v = g.eval(dy, &|v| if v == Var::State(0) { -1.0 } else { 0.0 });
        assert_eq!(v, 0.0);
    }
    #[test]
    fn independent_is_structural_zero() {
        let mut g = ExprGraph::new();
        let x = g.var(Var::State(0));
        let y = g.var(Var::State(1));
        let s = g.call1(Func::Sin, y);
        let e = g.mul(s, y);
        let dx = Differentiator::new().diff(&mut g, e, Var::State(0));
        assert!(g.is_zero(dx));
        let _ = x;
    }
    #[test]
    fn linear_term_is_constant() {
        let mut g = ExprGraph::new();
        let x = g.var(Var::State(0));
        let k = g.var(Var::Const(0));
        let e = g.mul(k, x);
        let dx = Differentiator::new().diff(&mut g, e, Var::State(0));
        assert_eq!(dx, k);
    }
}
