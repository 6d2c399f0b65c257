//! Expressions and guards: `syn::Expr` → [`AExpr`] / [`AGuard`], rejecting everything that
//! is not arithmetic, a name, a function call or (in a guard) a comparison.

use syn::parse::ParseStream;
use syn::spanned::Spanned;

use super::{AExpr, AGuard, Name, pos_of};
use crate::spec::{BinOp, CmpOp};

/// Parses one arithmetic expression.
pub(super) fn parse_expr(input: ParseStream) -> syn::Result<AExpr> {
    let e: syn::Expr = input.parse()?;
    convert_expr(&e)
}

fn bin_op_name(op: &syn::BinOp) -> &'static str {
    use syn::BinOp as B;
    match op {
        B::Rem(_) => "%",
        B::And(_) => "&&",
        B::Or(_) => "||",
        B::BitXor(_) => "^",
        B::BitAnd(_) => "&",
        B::BitOr(_) => "|",
        B::Shl(_) => "<<",
        B::Shr(_) => ">>",
        B::Eq(_) => "==",
        B::Ne(_) => "!=",
        B::Lt(_) => "<",
        B::Le(_) => "<=",
        B::Gt(_) => ">",
        B::Ge(_) => ">=",
        _ => "an assignment",
    }
}

pub(super) fn convert_expr(e: &syn::Expr) -> syn::Result<AExpr> {
    use syn::Expr as E;
    match e {
        E::Lit(l) => convert_lit(&l.lit),
        E::Path(p) if p.qself.is_none() => match p.path.get_ident() {
            Some(id) => Ok(AExpr::Name(Name {
                s: id.to_string(),
                pos: pos_of(id.span()),
            })),
            None => Err(syn::Error::new(
                p.span(),
                "paths are not supported; write a plain name",
            )),
        },
        E::Paren(p) => convert_expr(&p.expr),
        E::Group(g) => convert_expr(&g.expr),
        E::Unary(u) => match u.op {
            syn::UnOp::Neg(t) => Ok(AExpr::Neg(Box::new(convert_expr(&u.expr)?), pos_of(t.span))),
            syn::UnOp::Not(t) => Err(syn::Error::new(
                t.span,
                "`!` is only allowed in a switch guard",
            )),
            _ => Err(syn::Error::new(u.span(), "unsupported unary operator")),
        },
        E::Binary(b) => {
            let op = match b.op {
                syn::BinOp::Add(_) => BinOp::Add,
                syn::BinOp::Sub(_) => BinOp::Sub,
                syn::BinOp::Mul(_) => BinOp::Mul,
                syn::BinOp::Div(_) => BinOp::Div,
                syn::BinOp::BitXor(_) => {
                    return Err(syn::Error::new(
                        b.op.span(),
                        "`^` is not a power operator; write `powi(a, n)`",
                    ));
                }
                syn::BinOp::Lt(_) | syn::BinOp::Le(_) | syn::BinOp::Gt(_) | syn::BinOp::Ge(_) => {
                    return Err(syn::Error::new(
                        b.op.span(),
                        "a comparison is only allowed in a `constraint` or a switch guard",
                    ));
                }
                ref other => {
                    return Err(syn::Error::new(
                        other.span(),
                        format!(
                            "operator `{}` is not supported; expected `+`, `-`, `*` or `/`",
                            bin_op_name(other)
                        ),
                    ));
                }
            };
            Ok(AExpr::Bin(
                op,
                Box::new(convert_expr(&b.left)?),
                Box::new(convert_expr(&b.right)?),
                pos_of(b.op.span()),
            ))
        }
        E::Call(c) => {
            let name = match &*c.func {
                E::Path(p) if p.qself.is_none() && p.path.get_ident().is_some() => {
                    let id = p
                        .path
                        .get_ident()
                        .map(|i| i.to_string())
                        .unwrap_or_default();
                    Name {
                        s: id,
                        pos: pos_of(p.span()),
                    }
                }
                other => {
                    return Err(syn::Error::new(
                        other.span(),
                        "only built-in functions can be called, by name",
                    ));
                }
            };
            let args = c
                .args
                .iter()
                .map(convert_expr)
                .collect::<syn::Result<_>>()?;
            Ok(AExpr::Call(name, args))
        }
        E::MethodCall(m) => Err(syn::Error::new(
            m.method.span(),
            format!(
                "method calls are not supported; write `{}(x)` instead of `x.{}()`",
                m.method, m.method
            ),
        )),
        other => Err(syn::Error::new(
            other.span(),
            "unsupported expression; expected numbers, names, `+ - * /`, parentheses and function calls",
        )),
    }
}

fn convert_lit(l: &syn::Lit) -> syn::Result<AExpr> {
    let pos = pos_of(l.span());
    match l {
        syn::Lit::Float(f) => {
            if !f.suffix().is_empty() {
                return Err(syn::Error::new(f.span(), "number suffixes are not allowed"));
            }
            Ok(AExpr::Num(f.base10_parse::<f64>()?, false, pos))
        }
        syn::Lit::Int(i) => {
            if !i.suffix().is_empty() {
                return Err(syn::Error::new(i.span(), "number suffixes are not allowed"));
            }
            let v: f64 = i
                .base10_digits()
                .parse()
                .map_err(|_| syn::Error::new(i.span(), "invalid number"))?;
            Ok(AExpr::Num(v, true, pos))
        }
        other => Err(syn::Error::new(other.span(), "expected a number")),
    }
}

pub(super) fn convert_guard(e: &syn::Expr) -> syn::Result<AGuard> {
    use syn::Expr as E;
    match e {
        E::Paren(p) => convert_guard(&p.expr),
        E::Group(g) => convert_guard(&g.expr),
        E::Unary(u) if matches!(u.op, syn::UnOp::Not(_)) => {
            Ok(AGuard::Not(Box::new(convert_guard(&u.expr)?)))
        }
        E::Binary(b) => {
            let cmp = match b.op {
                syn::BinOp::Lt(_) => Some(CmpOp::Lt),
                syn::BinOp::Le(_) => Some(CmpOp::Le),
                syn::BinOp::Gt(_) => Some(CmpOp::Gt),
                syn::BinOp::Ge(_) => Some(CmpOp::Ge),
                _ => None,
            };
            if let Some(op) = cmp {
                return Ok(AGuard::Cmp(
                    op,
                    convert_expr(&b.left)?,
                    convert_expr(&b.right)?,
                ));
            }
            match b.op {
                syn::BinOp::And(_) => Ok(AGuard::And(
                    Box::new(convert_guard(&b.left)?),
                    Box::new(convert_guard(&b.right)?),
                )),
                syn::BinOp::Or(_) => Ok(AGuard::Or(
                    Box::new(convert_guard(&b.left)?),
                    Box::new(convert_guard(&b.right)?),
                )),
                ref other => Err(syn::Error::new(
                    other.span(),
                    format!(
                        "operator `{}` is not allowed in a guard; expected `<`, `<=`, `>`, `>=`, `&&`, `||` or `!`",
                        bin_op_name(other)
                    ),
                )),
            }
        }
        other => Err(syn::Error::new(
            other.span(),
            "a guard must be a comparison (`<`, `<=`, `>`, `>=`), possibly combined with `&&`, `||`, `!`",
        )),
    }
}
