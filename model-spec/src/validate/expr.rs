//! Expressions: resolving names against the scope an expression appears in, folding
//! constant expressions, and tracking which lets use inputs.

use super::{Kind, Res, Scope, Validator};
use crate::error::suggestion;
use crate::eval::{Real, apply};
use crate::parse::{AExpr, Name};
use crate::spec::{BinOp, Expr, Func, UnOp};

/// The name of the built-in constant π, usable in every expression and not declarable.
pub(crate) const BUILTIN_PI: &str = "pi";

impl Validator<'_> {
    /// Resolves and folds a constant expression.
    pub(super) fn const_value(&self, e: &AExpr, what: &str) -> Res<f64> {
        let r = self.resolve(e, Scope::ConstExpr(what))?;
        let v = self.fold(&r);
        if !v.is_finite() {
            return Err(self.err(
                e.pos(),
                format!("{what} is not finite (it evaluates to {v:?})"),
            ));
        }
        Ok(v)
    }

    /// Folds an expression of numbers and constants.
    pub(super) fn fold(&self, e: &Expr) -> f64 {
        match e {
            Expr::Num(v) => *v,
            Expr::Const(i) => self.consts.get(*i).map_or(f64::NAN, |c| c.value),
            Expr::Unary(UnOp::Neg, a) => -self.fold(a),
            Expr::Binary(op, a, b) => {
                let (a, b) = (self.fold(a), self.fold(b));
                match op {
                    BinOp::Add => a + b,
                    BinOp::Sub => a - b,
                    BinOp::Mul => a * b,
                    BinOp::Div => a / b,
                }
            }
            Expr::Powi(a, n) => Real::powi(self.fold(a), *n),
            Expr::Call(f, args) => {
                let vals: Vec<f64> = args.iter().map(|a| self.fold(a)).collect();
                apply(*f, &vals)
            }
            _ => f64::NAN,
        }
    }

    /// Resolves the names of `e` in `scope`, after checking its constant subexpressions.
    pub(super) fn resolve(&self, e: &AExpr, scope: Scope) -> Res<Expr> {
        self.check_constants(e)?;
        self.resolve_tree(e, scope)
    }

    fn resolve_tree(&self, e: &AExpr, scope: Scope) -> Res<Expr> {
        Ok(match e {
            AExpr::Num(v, _, _) => Expr::Num(*v),
            AExpr::Neg(a, _) => Expr::Unary(UnOp::Neg, Box::new(self.resolve_tree(a, scope)?)),
            AExpr::Bin(op, a, b, _) => Expr::Binary(
                *op,
                Box::new(self.resolve_tree(a, scope)?),
                Box::new(self.resolve_tree(b, scope)?),
            ),
            AExpr::Call(f, args) => self.call(f, args, scope)?,
            AExpr::Name(n) => self.name(n, scope)?,
        })
    }

    fn call(&self, f: &Name, args: &[AExpr], scope: Scope) -> Res<Expr> {
        let Some(func) = Func::ALL.iter().copied().find(|g| g.name() == f.s) else {
            return Err(self.err(
                f.pos,
                format!(
                    "unknown function `{}`{}",
                    f.s,
                    suggestion(&f.s, Func::ALL.iter().map(|g| g.name()))
                ),
            ));
        };
        if args.len() != func.arity() {
            let n = func.arity();
            return Err(self.err(
                f.pos,
                format!(
                    "`{}` takes {n} argument{}, found {}",
                    f.s,
                    if n == 1 { "" } else { "s" },
                    args.len()
                ),
            ));
        }
        if func == Func::Powi {
            let n = match &args[1] {
                AExpr::Num(v, true, _) => Some(*v),
                AExpr::Neg(a, _) => match &**a {
                    AExpr::Num(v, true, _) => Some(-*v),
                    _ => None,
                },
                _ => None,
            };
            let n = match n {
                Some(v) if v.abs() <= 64.0 => v as i32,
                Some(_) => {
                    return Err(self.err(
                        args[1].pos(),
                        "the exponent of `powi` must be between -64 and 64",
                    ));
                }
                None => {
                    return Err(self.err(
                        args[1].pos(),
                        "the exponent of `powi` must be an integer literal, e.g. `powi(x, 2)`",
                    ));
                }
            };
            return Ok(Expr::Powi(Box::new(self.resolve_tree(&args[0], scope)?), n));
        }
        let args = args
            .iter()
            .map(|a| self.resolve_tree(a, scope))
            .collect::<Res<Vec<_>>>()?;
        Ok(Expr::Call(func, args))
    }

    fn name(&self, n: &Name, scope: Scope) -> Res<Expr> {
        let Some(&(kind, i, decl)) = self.names.get(&n.s) else {
            if n.s == BUILTIN_PI {
                return Ok(Expr::Num(std::f64::consts::PI));
            }
            return Err(self.unknown_name(n));
        };
        let expr = match kind {
            Kind::Const => Expr::Const(i),
            Kind::Param => Expr::Param(i),
            Kind::State => Expr::State(i),
            Kind::Input => Expr::Input(i),
            Kind::Let => Expr::Let(i),
            Kind::Output => Expr::Output(i),
        };
        let bad = |msg: String| Err(self.err(n.pos, msg));
        match scope {
            Scope::ConstDef(c, what) => match kind {
                Kind::Const if i < c => {}
                Kind::Const if i == c => return bad(format!("{what} refers to itself")),
                Kind::Const => {
                    return bad(format!(
                        "{what} uses `{}` before its definition ({}); constants may use only earlier constants",
                        n.s,
                        self.line_ref(decl, n.pos)
                    ));
                }
                k => {
                    return bad(format!(
                        "{what} refers to {} `{}`; constants may use only numbers and earlier constants",
                        k.word(),
                        n.s
                    ));
                }
            },
            Scope::ConstExpr(what) => {
                if kind != Kind::Const {
                    return bad(format!(
                        "{what} must be a constant expression, but `{}` is {}",
                        n.s,
                        kind.a()
                    ));
                }
            }
            Scope::LetDef(j, what) => match kind {
                Kind::Let if i == j => return bad(format!("{what} refers to itself")),
                Kind::Let if i > j => {
                    return bad(format!(
                        "{what} uses `{}` before its definition ({}); a let may use only earlier lets",
                        n.s,
                        self.line_ref(decl, n.pos)
                    ));
                }
                Kind::Output => {
                    return bad(format!(
                        "{what} uses output `{}`; lets cannot use outputs",
                        n.s
                    ));
                }
                _ => {}
            },
            Scope::Der(what) => {
                if kind == Kind::Output {
                    return bad(format!(
                        "{what} uses output `{}`; derivatives cannot use outputs (use a `let`)",
                        n.s
                    ));
                }
            }
            Scope::Measure(what) => {
                if kind == Kind::Input
                    || kind == Kind::Let && matches!(self.let_input.get(i), Some(Some(_)))
                {
                    return bad(format!(
                        "{what} uses {} `{}`, which is or uses an input; a measurement is a function of states and params only",
                        kind.word(),
                        n.s
                    ));
                }
            }
            Scope::NoInput(what) => {
                if kind == Kind::Input {
                    return bad(format!(
                        "{what} uses input `{}`; outputs, constraints and guards must be functions of states and params only",
                        n.s
                    ));
                }
                if kind == Kind::Let
                    && let Some(Some((input, chain))) = self.let_input.get(i)
                {
                    return bad(format!(
                        "{what} uses input `{input}` through let {}; outputs, constraints and guards must be functions of states and params only",
                        chain
                            .split(" -> ")
                            .map(|s| format!("`{s}`"))
                            .collect::<Vec<_>>()
                            .join(" -> ")
                    ));
                }
            }
        }
        Ok(expr)
    }

    /// The first input an expression uses, directly (`via = None`) or through a let chain.
    pub(super) fn input_use(&self, e: &Expr) -> Option<(String, Option<String>)> {
        match e {
            Expr::Input(i) => Some((self.name_of(Kind::Input, *i), None)),
            Expr::Let(i) => self
                .let_input
                .get(*i)
                .cloned()
                .flatten()
                .map(|(inp, chain)| (inp, Some(chain))),
            Expr::Unary(_, a) | Expr::Powi(a, _) => self.input_use(a),
            Expr::Binary(_, a, b) => self.input_use(a).or_else(|| self.input_use(b)),
            Expr::Call(_, args) => args.iter().find_map(|a| self.input_use(a)),
            _ => None,
        }
    }
}
