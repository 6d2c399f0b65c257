//! Expressions and guards: `syn::Expr` → [`AExpr`] / [`AGuard`], rejecting everything that
//! is not arithmetic, a name, a function call or (in a guard) a comparison.

use syn::parse::ParseStream;
use syn::spanned::Spanned;

use super::{AExpr, AGuard, Name, pos_of};
use crate::spec::{BinOp, CmpOp};

/// Parses one arithmetic expression.
pub(super) fn parse_expr(input: ParseStream) -> syn::Result<AExpr> {
    let e: syn::Expr = input.parse()?;
    let r = convert_expr(&e);
    drop_spine(e);
    r
}

/// Drops a `syn` expression without recursing along its left operands: a sum of thousands
/// of terms is a left-nested chain as deep as it is long.
pub(super) fn drop_spine(mut e: syn::Expr) {
    while let syn::Expr::Binary(b) = e {
        let syn::ExprBinary { left, .. } = b;
        e = *left;
    }
}

/// Chains of `+` and `-` longer than this many terms are lowered as a balanced tree of sums
/// (terms in order, `a - b` as `a + (-b)`, which is exact), so the expression is `log2`
/// deep instead of as deep as it is long. Shorter chains keep Rust's left-to-right order.
pub const BALANCE_TERMS: usize = 64;

/// Most factors in one chain of `*` and `/` (these are not reassociated).
pub const MAX_FACTORS: usize = 64;

/// The precedence class of an operator of a chain: `+ -` (0) or `* /` (1).
fn class(op: &syn::BinOp) -> Option<u8> {
    match op {
        syn::BinOp::Add(_) | syn::BinOp::Sub(_) => Some(0),
        syn::BinOp::Mul(_) | syn::BinOp::Div(_) => Some(1),
        _ => None,
    }
}

/// A chain of binary operators of one class, walked down its left spine without recursion.
fn convert_chain(b: &syn::ExprBinary) -> syn::Result<AExpr> {
    let Some(cls) = class(&b.op) else {
        return convert_binary(b);
    };
    let mut spine: Vec<&syn::ExprBinary> = vec![b];
    let mut leftmost = &*b.left;
    while let syn::Expr::Binary(l) = leftmost {
        if class(&l.op) != Some(cls) {
            break;
        }
        spine.push(l);
        leftmost = &*l.left;
    }
    spine.reverse();
    if cls == 1 && spine.len() + 1 > MAX_FACTORS {
        return Err(syn::Error::new(
            spine[MAX_FACTORS - 1].op.span(),
            format!(
                "a product of more than the limit of {MAX_FACTORS} factors; split it into `let`s"
            ),
        ));
    }
    let first = convert_expr(leftmost)?;
    if cls == 0 && spine.len() + 1 > BALANCE_TERMS {
        let mut terms = Vec::with_capacity(spine.len() + 1);
        terms.push(first);
        for l in &spine {
            let pos = pos_of(l.op.span());
            let r = convert_expr(&l.right)?;
            terms.push(match l.op {
                syn::BinOp::Sub(_) => AExpr::Neg(Box::new(r), pos),
                _ => r,
            });
        }
        let pos: Vec<_> = spine.iter().map(|l| pos_of(l.op.span())).collect();
        return Ok(balanced(terms, &pos));
    }
    let mut acc = first;
    for l in &spine {
        acc = AExpr::Bin(
            bin_op(&l.op)?,
            Box::new(acc),
            Box::new(convert_expr(&l.right)?),
            pos_of(l.op.span()),
        );
    }
    Ok(acc)
}

/// The balanced sum of `terms` (at least one); `pos[i]` is the operator between terms `i`
/// and `i + 1`.
fn balanced(mut terms: Vec<AExpr>, pos: &[crate::spec::Pos]) -> AExpr {
    // Pair neighbours level by level: depth `ceil(log2(n))`, terms kept in order.
    let mut ops: Vec<crate::spec::Pos> = pos.to_vec();
    while terms.len() > 1 {
        let mut next = Vec::with_capacity(terms.len().div_ceil(2));
        let mut next_ops = Vec::with_capacity(ops.len() / 2);
        let mut it = terms.into_iter();
        let mut i = 0;
        while let Some(a) = it.next() {
            match it.next() {
                Some(b) => {
                    let p = ops.get(i).copied().unwrap_or_default();
                    next.push(AExpr::Bin(BinOp::Add, Box::new(a), Box::new(b), p));
                    if let Some(q) = ops.get(i + 1) {
                        next_ops.push(*q);
                    }
                    i += 2;
                }
                None => next.push(a),
            }
        }
        terms = next;
        ops = next_ops;
    }
    terms
        .pop()
        .unwrap_or(AExpr::Num(0.0, false, Default::default()))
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
        E::Binary(b) => convert_chain(b),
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
            let v = f.base10_parse::<f64>()?;
            check_literal(v, f.base10_digits(), f.span())?;
            Ok(AExpr::Num(v, false, pos))
        }
        syn::Lit::Int(i) => {
            if !i.suffix().is_empty() {
                return Err(syn::Error::new(i.span(), "number suffixes are not allowed"));
            }
            let v: f64 = i
                .base10_digits()
                .parse()
                .map_err(|_| syn::Error::new(i.span(), "invalid number"))?;
            check_literal(v, i.base10_digits(), i.span())?;
            Ok(AExpr::Num(v, true, pos))
        }
        other => Err(syn::Error::new(other.span(), "expected a number")),
    }
}

/// Rejects a literal outside the range of `f64`: one that rounds to infinity, or a nonzero
/// literal that rounds to zero (`1e-400`).
fn check_literal(v: f64, digits: &str, span: proc_macro2::Span) -> syn::Result<()> {
    if v.is_infinite() {
        return Err(syn::Error::new(
            span,
            format!("the number `{digits}` is too large for an f64 (it would be infinite)"),
        ));
    }
    let mantissa = digits.split(['e', 'E']).next().unwrap_or("");
    if v == 0.0 && mantissa.chars().any(|c| ('1'..='9').contains(&c)) {
        return Err(syn::Error::new(
            span,
            format!("the number `{digits}` is too small for an f64 (it would be 0.0)"),
        ));
    }
    Ok(())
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

/// The AST operator of an arithmetic `syn` operator, or the error for any other.
fn bin_op(op: &syn::BinOp) -> syn::Result<BinOp> {
    Ok(match op {
        syn::BinOp::Add(_) => BinOp::Add,
        syn::BinOp::Sub(_) => BinOp::Sub,
        syn::BinOp::Mul(_) => BinOp::Mul,
        syn::BinOp::Div(_) => BinOp::Div,
        syn::BinOp::BitXor(_) => {
            return Err(syn::Error::new(
                op.span(),
                "`^` is not a power operator; write `powi(a, n)`",
            ));
        }
        syn::BinOp::Lt(_) | syn::BinOp::Le(_) | syn::BinOp::Gt(_) | syn::BinOp::Ge(_) => {
            return Err(syn::Error::new(
                op.span(),
                "a comparison is only allowed in a `constraint` or a switch guard",
            ));
        }
        other => {
            return Err(syn::Error::new(
                other.span(),
                format!(
                    "operator `{}` is not supported; expected `+`, `-`, `*` or `/`",
                    bin_op_name(other)
                ),
            ));
        }
    })
}

/// A binary expression whose operator is not arithmetic (an error), or a lone one.
fn convert_binary(b: &syn::ExprBinary) -> syn::Result<AExpr> {
    let op = bin_op(&b.op)?;
    Ok(AExpr::Bin(
        op,
        Box::new(convert_expr(&b.left)?),
        Box::new(convert_expr(&b.right)?),
        pos_of(b.op.span()),
    ))
}
