//! Constraints: path constraints on states and params, and hard linear constraints on the
//! inputs (a `constraint` whose expression uses an input), which share one namespace.

use super::{Kind, Res, Scope, Validator, is_finite_nonneg};
use crate::eval::{Real, apply};
use crate::parse::{AExpr, AstFile, Item, Name};
use crate::spec::{BinOp, CmpOp, Constraint, Expr, Input, InputConstraint, Let, Pos, UnOp};

/// A validated `constraint` item: a path constraint on states and params, or a linear
/// constraint on the inputs.
enum Checked {
    Path(Constraint),
    Input(InputConstraint),
}

impl Validator<'_> {
    /// The path constraints and the input constraints, in file order.
    pub(super) fn constraints(
        &self,
        ast: &AstFile,
        lets: &[Let],
        inputs: &[Input],
    ) -> Res<(Vec<Constraint>, Vec<InputConstraint>)> {
        let mut constraints: Vec<Constraint> = Vec::new();
        let mut input_constraints: Vec<InputConstraint> = Vec::new();
        for it in &ast.items {
            // A bounded state `state x in lo..=hi [, soft(l1, l2)];` is the path constraint
            // `constraint x: lo <= x <= hi [, soft(l1, l2)];`.
            let bound;
            let (name, parts, ops, soft, doc) = match &it.item {
                Item::Constraint {
                    name,
                    parts,
                    ops,
                    soft,
                } => (name, &parts[..], &ops[..], soft, it.doc.clone()),
                Item::State(name, Some(b)) => {
                    bound = (
                        [b.lo.clone(), AExpr::Name(name.clone()), b.hi.clone()],
                        [(CmpOp::Le, name.pos), (CmpOp::Le, name.pos)],
                    );
                    let doc = format!("The bounds of state `{}`.", name.s);
                    (name, &bound.0[..], &bound.1[..], &b.soft, doc)
                }
                _ => continue,
            };
            {
                let first = constraints
                    .iter()
                    .map(|c| (&c.name, c.pos))
                    .chain(input_constraints.iter().map(|c| (&c.name, c.pos)))
                    .find(|(n, _)| **n == name.s);
                if let Some((_, pos)) = first {
                    return Err(self.err(
                        name.pos,
                        format!(
                            "duplicate constraint `{}` (first at {})",
                            name.s,
                            self.loc(pos, name.pos)
                        ),
                    ));
                }
                match self.constraint(name, parts, ops, soft, &doc, lets, inputs)? {
                    Checked::Path(c) => constraints.push(c),
                    Checked::Input(c) => input_constraints.push(c),
                }
            }
        }
        Ok((constraints, input_constraints))
    }

    #[allow(clippy::too_many_arguments)]
    fn constraint(
        &self,
        name: &Name,
        parts: &[AExpr],
        ops: &[(CmpOp, Pos)],
        soft: &Option<(AExpr, AExpr)>,
        doc: &str,
        lets: &[Let],
        inputs: &[Input],
    ) -> Res<Checked> {
        for (op, pos) in ops {
            if matches!(op, CmpOp::Lt | CmpOp::Gt) {
                return Err(self.err(
                    *pos,
                    format!(
                        "constraint `{}`: use `<=` or `>=` (strict comparisons are not supported)",
                        name.s
                    ),
                ));
            }
        }
        let what = format!("constraint `{}`", name.s);
        let bound_what = format!("a bound of constraint `{}`", name.s);
        let is_const = |e: &AExpr| self.resolve(e, Scope::ConstExpr("")).is_ok();
        let (expr_a, lo, hi) = match (parts, ops) {
            ([a, b], [(op, _)]) => {
                // One side is the bound; prefer the right.
                let (e, bound, op) = if is_const(b) || !is_const(a) {
                    (a, b, *op)
                } else {
                    (
                        b,
                        a,
                        if *op == CmpOp::Le {
                            CmpOp::Ge
                        } else {
                            CmpOp::Le
                        },
                    )
                };
                let v = self.const_value(bound, &bound_what)?;
                if op == CmpOp::Ge {
                    (e, v, f64::INFINITY)
                } else {
                    (e, f64::NEG_INFINITY, v)
                }
            }
            ([a, e, b], [(o1, p1), (o2, _)]) => {
                if o1 != o2 {
                    return Err(self.err(
                        *p1,
                        format!(
                            "constraint `{}`: a two-sided constraint reads `lo <= expr <= hi` or `hi >= expr >= lo`",
                            name.s
                        ),
                    ));
                }
                let va = self.const_value(a, &bound_what)?;
                let vb = self.const_value(b, &bound_what)?;
                if *o1 == CmpOp::Le {
                    (e, va, vb)
                } else {
                    (e, vb, va)
                }
            }
            _ => {
                return Err(self.err(name.pos, format!("malformed constraint `{}`", name.s)));
            }
        };
        if lo > hi {
            return Err(self.err(
                expr_a.pos(),
                format!(
                    "constraint `{}` has lower bound {lo:?} above its upper bound {hi:?}",
                    name.s
                ),
            ));
        }
        if self.mentions_input(expr_a) {
            return self
                .input_constraint(name, expr_a, lo, hi, soft, doc, lets, inputs)
                .map(Checked::Input);
        }
        let expr = self.resolve(expr_a, Scope::NoInput(&what))?;
        let soft = match soft {
            None => None,
            Some((l1, l2)) => {
                let pw = format!("the penalty of constraint `{}`", name.s);
                let a = self.const_value(l1, &pw)?;
                let b = self.const_value(l2, &pw)?;
                for (v, e) in [(a, l1), (b, l2)] {
                    if !is_finite_nonneg(v) {
                        return Err(
                            self.err(e.pos(), format!("{pw} must be non-negative, found {v:?}"))
                        );
                    }
                }
                Some((a, b))
            }
        };
        Ok(Checked::Path(Constraint {
            name: name.s.clone(),
            expr,
            lo,
            hi,
            soft,
            doc: doc.to_string(),
            pos: name.pos,
        }))
    }

    /// Whether an expression uses an input, directly or through a let (before resolution, so
    /// that the constraint is classified before its names are checked against a scope).
    fn mentions_input(&self, e: &AExpr) -> bool {
        match e {
            AExpr::Num(..) => false,
            AExpr::Name(n) => match self.names.get(&n.s) {
                Some((Kind::Input, _, _)) => true,
                Some((Kind::Let, i, _)) => matches!(self.let_input.get(*i), Some(Some(_))),
                _ => false,
            },
            AExpr::Neg(a, _) => self.mentions_input(a),
            AExpr::Bin(_, a, b, _) => self.mentions_input(a) || self.mentions_input(b),
            AExpr::Call(_, args) => args.iter().any(|a| self.mentions_input(a)),
        }
    }

    /// A constraint whose expression uses inputs: it must be hard and linear in the inputs
    /// with constant coefficients (`lo <= a · u + c <= hi`), because the solvers enforce it as
    /// a constant row of the QP on every free move; and the safe input must satisfy it,
    /// because the controller falls back to the safe input.
    #[allow(clippy::too_many_arguments)]
    fn input_constraint(
        &self,
        name: &Name,
        e: &AExpr,
        lo: f64,
        hi: f64,
        soft: &Option<(AExpr, AExpr)>,
        doc: &str,
        lets: &[Let],
        inputs: &[Input],
    ) -> Res<InputConstraint> {
        let what = format!("input constraint `{}`", name.s);
        if let Some((l1, _)) = soft {
            return Err(self.err(
                l1.pos(),
                format!(
                    "{what} cannot be soft: a constraint on inputs is enforced exactly on every move (remove `soft(...)`)"
                ),
            ));
        }
        let (coeffs, offset) = self.linear_form(e, lets, inputs.len(), &what)?;
        if coeffs.iter().all(|a| *a == 0.0) {
            return Err(self.err(
                e.pos(),
                format!("{what}: its inputs cancel (every coefficient is 0)"),
            ));
        }
        if let Some(a) = coeffs.iter().chain([&offset]).find(|a| !a.is_finite()) {
            return Err(self.err(
                e.pos(),
                format!("{what} has a non-finite coefficient {a:?}"),
            ));
        }
        let (lo, hi) = (lo - offset, hi - offset);
        // The safe input (the point of the box nearest zero) is what the controller returns
        // when it has nothing better, so it must be feasible; this also proves the feasible
        // set of the inputs non-empty.
        let safe: Vec<f64> = inputs.iter().map(|i| 0.0f64.max(i.lo).min(i.hi)).collect();
        let value: f64 = coeffs.iter().zip(&safe).map(|(a, u)| a * u).sum();
        if !(lo <= value && value <= hi) {
            return Err(self.err(
                name.pos,
                format!(
                    "{what} excludes the safe input {safe:?} (the point of the input box nearest zero, which the controller falls back to): {value:?} is outside [{lo:?}, {hi:?}]"
                ),
            ));
        }
        Ok(InputConstraint {
            name: name.s.clone(),
            coeffs,
            lo,
            hi,
            doc: doc.to_string(),
            pos: name.pos,
        })
    }

    /// `(a, c)` with `e = a · u + c`, or an error at the first part of `e` that is not linear
    /// in the inputs with constant coefficients.
    fn linear_form(&self, e: &AExpr, lets: &[Let], nu: usize, what: &str) -> Res<(Vec<f64>, f64)> {
        let zero = || vec![0.0; nu];
        if !self.mentions_input(e) {
            return self.input_free_value(e, lets, what).map(|v| (zero(), v));
        }
        let nonlinear = |pos: Pos, why: &str| {
            Err(self.err(
                pos,
                format!(
                    "{what} is not linear in the inputs: {why}; a constraint on inputs must read `lo <= a1 * u1 + a2 * u2 + ... <= hi` with constant coefficients"
                ),
            ))
        };
        match e {
            AExpr::Name(n) => match self.names.get(&n.s) {
                Some(&(Kind::Input, i, _)) => {
                    let mut a = zero();
                    if let Some(v) = a.get_mut(i) {
                        *v = 1.0;
                    }
                    Ok((a, 0.0))
                }
                Some(&(Kind::Let, i, _)) => {
                    let Some(l) = lets.get(i) else {
                        return Err(self.err(n.pos, format!("{what}: unknown let `{}`", n.s)));
                    };
                    match self.linear_expr(&l.expr, lets, nu) {
                        Some(form) => Ok(form),
                        None => match self.first_variable_in(&l.expr, lets) {
                            Some((kind, var)) => Err(self.err(
                                n.pos,
                                format!(
                                    "{what} uses {} `{var}` through let `{}`; a constraint on inputs may use only inputs and constants (constraints mixing inputs with states or params are not supported)",
                                    kind.word(),
                                    n.s
                                ),
                            )),
                            None => nonlinear(
                                n.pos,
                                &format!("let `{}` is not an affine function of the inputs", n.s),
                            ),
                        },
                    }
                }
                _ => Err(self.unknown_name(n)),
            },
            AExpr::Neg(a, _) => {
                let (a, c) = self.linear_form(a, lets, nu, what)?;
                Ok((a.iter().map(|v| -v).collect(), -c))
            }
            AExpr::Bin(op, l, r, pos) => {
                let (la, lc) = self.linear_form(l, lets, nu, what)?;
                let (ra, rc) = self.linear_form(r, lets, nu, what)?;
                let l_const = !self.mentions_input(l);
                let r_const = !self.mentions_input(r);
                match op {
                    BinOp::Add => Ok((la.iter().zip(&ra).map(|(a, b)| a + b).collect(), lc + rc)),
                    BinOp::Sub => Ok((la.iter().zip(&ra).map(|(a, b)| a - b).collect(), lc - rc)),
                    BinOp::Mul if l_const => Ok((ra.iter().map(|a| lc * a).collect(), lc * rc)),
                    BinOp::Mul if r_const => Ok((la.iter().map(|a| a * rc).collect(), lc * rc)),
                    BinOp::Mul => nonlinear(*pos, "a product of two expressions of the inputs"),
                    BinOp::Div if r_const && rc != 0.0 => {
                        Ok((la.iter().map(|a| a / rc).collect(), lc / rc))
                    }
                    BinOp::Div if r_const => Err(self.err(*pos, format!("{what} divides by zero"))),
                    BinOp::Div => nonlinear(*pos, "a division by an expression of the inputs"),
                }
            }
            AExpr::Call(f, _) => nonlinear(f.pos, &format!("`{}` of an input", f.s)),
            AExpr::Num(..) => self.input_free_value(e, lets, what).map(|v| (zero(), v)),
        }
    }

    /// The value of an input-free part of an input constraint: it must be constant.
    fn input_free_value(&self, e: &AExpr, lets: &[Let], what: &str) -> Res<f64> {
        // Find the first name that is not a constant (or a let of constants).
        fn first_variable<'a>(
            v: &Validator,
            e: &'a AExpr,
            lets: &[Let],
        ) -> Option<(&'a Name, Kind)> {
            match e {
                AExpr::Num(..) => None,
                AExpr::Name(n) => match v.names.get(&n.s) {
                    Some(&(Kind::Const, _, _)) => None,
                    Some(&(Kind::Let, i, _))
                        if lets
                            .get(i)
                            .is_some_and(|l| v.fold_with_lets(&l.expr, lets).is_some()) =>
                    {
                        None
                    }
                    Some(&(k, _, _)) => Some((n, k)),
                    None => None,
                },
                AExpr::Neg(a, _) => first_variable(v, a, lets),
                AExpr::Bin(_, a, b, _) => {
                    first_variable(v, a, lets).or_else(|| first_variable(v, b, lets))
                }
                AExpr::Call(_, args) => args.iter().find_map(|a| first_variable(v, a, lets)),
            }
        }
        if let Some((n, k)) = first_variable(self, e, lets) {
            return Err(self.err(
                n.pos,
                format!(
                    "{what} uses {} `{}`; a constraint on inputs may use only inputs and constants (constraints mixing inputs with states or params are not supported)",
                    k.word(),
                    n.s
                ),
            ));
        }
        let r = self.resolve(e, Scope::Der(what))?;
        match self.fold_with_lets(&r, lets) {
            Some(v) if v.is_finite() => Ok(v),
            _ => Err(self.err(e.pos(), format!("{what}: this part is not finite"))),
        }
    }

    /// Folds an expression of numbers, constants and lets of those; `None` if it uses
    /// anything else.
    fn fold_with_lets(&self, e: &Expr, lets: &[Let]) -> Option<f64> {
        Some(match e {
            Expr::Num(v) => *v,
            Expr::Const(i) => self.consts.get(*i)?.value,
            Expr::Let(i) => self.fold_with_lets(&lets.get(*i)?.expr, lets)?,
            Expr::Unary(UnOp::Neg, a) => -self.fold_with_lets(a, lets)?,
            Expr::Binary(op, a, b) => {
                let (a, b) = (self.fold_with_lets(a, lets)?, self.fold_with_lets(b, lets)?);
                match op {
                    BinOp::Add => a + b,
                    BinOp::Sub => a - b,
                    BinOp::Mul => a * b,
                    BinOp::Div => a / b,
                }
            }
            Expr::Powi(a, n) => Real::powi(self.fold_with_lets(a, lets)?, *n),
            Expr::Call(f, args) => {
                let vals = args
                    .iter()
                    .map(|a| self.fold_with_lets(a, lets))
                    .collect::<Option<Vec<f64>>>()?;
                apply(*f, &vals)
            }
            Expr::Param(_) | Expr::State(_) | Expr::Input(_) | Expr::Output(_) => return None,
        })
    }

    /// The first state or param a resolved expression uses (through lets too), for messages.
    fn first_variable_in(&self, e: &Expr, lets: &[Let]) -> Option<(Kind, String)> {
        match e {
            Expr::State(i) => Some((Kind::State, self.name_of(Kind::State, *i))),
            Expr::Param(i) => Some((Kind::Param, self.name_of(Kind::Param, *i))),
            Expr::Let(i) => self.first_variable_in(&lets.get(*i)?.expr, lets),
            Expr::Unary(_, a) | Expr::Powi(a, _) => self.first_variable_in(a, lets),
            Expr::Binary(_, a, b) => self
                .first_variable_in(a, lets)
                .or_else(|| self.first_variable_in(b, lets)),
            Expr::Call(_, args) => args.iter().find_map(|a| self.first_variable_in(a, lets)),
            _ => None,
        }
    }

    /// `(a, c)` with `e = a · u + c` for a resolved (let) expression, `None` if `e` is not
    /// affine in the inputs with constant coefficients.
    fn linear_expr(&self, e: &Expr, lets: &[Let], nu: usize) -> Option<(Vec<f64>, f64)> {
        if let Some(v) = self.fold_with_lets(e, lets) {
            return Some((vec![0.0; nu], v));
        }
        match e {
            Expr::Input(i) => {
                let mut a = vec![0.0; nu];
                *a.get_mut(*i)? = 1.0;
                Some((a, 0.0))
            }
            Expr::Let(i) => self.linear_expr(&lets.get(*i)?.expr, lets, nu),
            Expr::Unary(UnOp::Neg, a) => {
                let (a, c) = self.linear_expr(a, lets, nu)?;
                Some((a.iter().map(|v| -v).collect(), -c))
            }
            Expr::Binary(op, l, r) => {
                let lf = self.fold_with_lets(l, lets);
                let rf = self.fold_with_lets(r, lets);
                match op {
                    BinOp::Add | BinOp::Sub => {
                        let (la, lc) = self.linear_expr(l, lets, nu)?;
                        let (ra, rc) = self.linear_expr(r, lets, nu)?;
                        let s = if *op == BinOp::Add { 1.0 } else { -1.0 };
                        Some((
                            la.iter().zip(&ra).map(|(a, b)| a + s * b).collect(),
                            lc + s * rc,
                        ))
                    }
                    BinOp::Mul => match (lf, rf) {
                        (Some(k), _) => {
                            let (a, c) = self.linear_expr(r, lets, nu)?;
                            Some((a.iter().map(|v| k * v).collect(), k * c))
                        }
                        (_, Some(k)) => {
                            let (a, c) = self.linear_expr(l, lets, nu)?;
                            Some((a.iter().map(|v| v * k).collect(), c * k))
                        }
                        _ => None,
                    },
                    BinOp::Div => match rf {
                        Some(k) if k != 0.0 => {
                            let (a, c) = self.linear_expr(l, lets, nu)?;
                            Some((a.iter().map(|v| v / k).collect(), c / k))
                        }
                        _ => None,
                    },
                }
            }
            _ => None,
        }
    }
}
