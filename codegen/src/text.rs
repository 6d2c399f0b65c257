//! Spec expressions printed back in spec syntax, for the doc text of generated items.

use tsov_model_spec::spec::{BinOp, CmpOp, Expr, Guard, ModelSpec, UnOp};

/// `e` in spec syntax, with the minimal parentheses.
pub fn expr_text(spec: &ModelSpec, e: &Expr) -> String {
    text(spec, e).0
}

/// Precedence: 1 additive, 2 multiplicative, 3 unary, 4 atom.
fn text(spec: &ModelSpec, e: &Expr) -> (String, u8) {
    let paren = |(s, p): (String, u8), min: u8| if p < min { format!("({s})") } else { s };
    match e {
        Expr::Num(v) => {
            let s = if v.fract() == 0.0 && v.abs() < 1e15 {
                format!("{v:.1}")
            } else {
                format!("{v}")
            };
            let p = if *v < 0.0 { 3 } else { 4 };
            (s, p)
        }
        Expr::Const(i) => (spec.consts[*i].name.clone(), 4),
        Expr::Param(i) => (spec.params[*i].name.clone(), 4),
        Expr::State(i) => (spec.states[*i].name.clone(), 4),
        Expr::Input(i) => (spec.inputs[*i].name.clone(), 4),
        Expr::Let(i) => (spec.lets[*i].name.clone(), 4),
        Expr::Output(i) => (spec.outputs[*i].name.clone(), 4),
        Expr::Unary(UnOp::Neg, a) => (format!("-{}", paren(text(spec, a), 4)), 3),
        Expr::Binary(op, a, b) => {
            let (sym, p) = match op {
                BinOp::Add => ("+", 1),
                BinOp::Sub => ("-", 1),
                BinOp::Mul => ("*", 2),
                BinOp::Div => ("/", 2),
            };
            let l = paren(text(spec, a), p);
            let r = paren(text(spec, b), p + 1);
            (format!("{l} {sym} {r}"), p)
        }
        Expr::Call(f, args) => {
            let args: Vec<String> = args.iter().map(|a| text(spec, a).0).collect();
            (format!("{}({})", f.name(), args.join(", ")), 4)
        }
        Expr::Powi(a, n) => (format!("powi({}, {n})", text(spec, a).0), 4),
    }
}

/// A guard in spec syntax.
pub fn guard_text(spec: &ModelSpec, g: &Guard) -> String {
    match g {
        Guard::Cmp(op, a, b) => {
            let sym = match op {
                CmpOp::Lt => "<",
                CmpOp::Le => "<=",
                CmpOp::Gt => ">",
                CmpOp::Ge => ">=",
            };
            format!("{} {sym} {}", expr_text(spec, a), expr_text(spec, b))
        }
        Guard::And(a, b) => format!("({}) && ({})", guard_text(spec, a), guard_text(spec, b)),
        Guard::Or(a, b) => format!("({}) || ({})", guard_text(spec, a), guard_text(spec, b)),
        Guard::Not(a) => format!("!({})", guard_text(spec, a)),
    }
}
