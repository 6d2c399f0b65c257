//! Constant subexpressions that fold to nonsense: a value that is not finite (`ln(0.0)`,
//! `exp(1000.0)`, `x / 0.0`) or a product, quotient, power or exponential of nonzero
//! constants that underflows to zero. Each is an error at the operator or function that
//! produces it, instead of an `f64::NAN` or a silent `0.0` in the generated code.

use super::{Kind, Res, Validator};
use crate::eval::{Real, apply};
use crate::parse::AExpr;
use crate::spec::{BinOp, Func};
use crate::validate::expr::BUILTIN_PI;

impl Validator<'_> {
    /// Checks every constant subexpression of `e` (bottom-up, once per node) and returns the
    /// value of `e` when it is constant.
    pub(super) fn check_constants(&self, e: &AExpr) -> Res<Option<f64>> {
        Ok(match e {
            AExpr::Num(v, _, _) => Some(*v),
            AExpr::Name(n) => match self.names.get(&n.s) {
                Some(&(Kind::Const, i, _)) => self.consts.get(i).map(|c| c.value),
                Some(_) => None,
                None if n.s == BUILTIN_PI => Some(std::f64::consts::PI),
                None => None,
            },
            AExpr::Neg(a, _) => self.check_constants(a)?.map(|v| -v),
            AExpr::Bin(op, a, b, pos) => {
                let (a, b) = (self.check_constants(a)?, self.check_constants(b)?);
                if *op == BinOp::Div && b == Some(0.0) {
                    return Err(self.err(*pos, "division by a constant zero"));
                }
                let (Some(a), Some(b)) = (a, b) else {
                    return Ok(None);
                };
                let v = match op {
                    BinOp::Add => a + b,
                    BinOp::Sub => a - b,
                    BinOp::Mul => a * b,
                    BinOp::Div => a / b,
                };
                let underflow = matches!(op, BinOp::Mul | BinOp::Div) && a != 0.0 && b != 0.0;
                self.folded(v, underflow, *pos, "this constant operation")?;
                Some(v)
            }
            AExpr::Call(f, args) => {
                let mut vals = Vec::with_capacity(args.len());
                for a in args {
                    vals.push(self.check_constants(a)?);
                }
                let Some(func) = Func::ALL.iter().copied().find(|g| g.name() == f.s) else {
                    return Ok(None);
                };
                let Some(vals) = vals.into_iter().collect::<Option<Vec<f64>>>() else {
                    return Ok(None);
                };
                if vals.len() != func.arity() {
                    return Ok(None);
                }
                let (v, underflow) = match (func, vals.as_slice()) {
                    (Func::Powi, [a, n]) if n.abs() <= 64.0 => {
                        (Real::powi(*a, *n as i32), *a != 0.0 && *n > 0.0)
                    }
                    (Func::Powi, _) => return Ok(None),
                    (Func::Exp, _) => (apply(func, &vals), true),
                    _ => (apply(func, &vals), false),
                };
                self.folded(v, underflow, f.pos, &format!("`{}` of constants", f.s))?;
                Some(v)
            }
        })
    }

    fn folded(&self, v: f64, may_underflow: bool, pos: crate::spec::Pos, what: &str) -> Res<()> {
        if !v.is_finite() {
            return Err(self.err(
                pos,
                format!("{what} evaluates to {v:?}, which is not a finite number"),
            ));
        }
        if may_underflow && v == 0.0 {
            return Err(self.err(
                pos,
                format!("{what} underflows to 0.0 (its operands are not zero)"),
            ));
        }
        Ok(())
    }
}
