//! Unit tests of validation on small specs.

use crate::parse_str;
use crate::spec::{BinOp, CmpOp, Expr, Guard, ModelSpec, UnOp, Weight};

fn ok(src: &str) -> ModelSpec {
    parse_str(src, "t.nmpc").unwrap_or_else(|e| panic!("{e}"))
}

/// A spec around one `der`, `output` and `constraint` line.
fn wrap(der: &str, output: &str, constraint: &str, mode: &str) -> String {
    format!(
        "/// Line one.\n///\n/// Line three.\nmodel t;\nconst k = 2.0;\nparam p = 1.0;\nparam w = 3.0;\n\
         state x;\nstate y;\ninput u in -1.0..=1.0;\n{der}\nder y = x;\n{output}\n{constraint}\n\
         horizon {{ N = 3, dt = 0.5, Tc = 2, integrator = rk4, substeps = 4 }}\n{mode}\n\
         controller c {{ modes m; }}\n"
    )
}

fn base(line: &str) -> ModelSpec {
    ok(&wrap(
        line,
        "output o = x;",
        "constraint g: o <= 1.0;",
        "mode m { outputs { o: 1.0 } }",
    ))
}

/// Every index in range and every let/output ordering invariant of `spec.rs`.
fn check_invariants(s: &ModelSpec) {
    fn walk(e: &Expr, f: &mut dyn FnMut(&Expr)) {
        f(e);
        match e {
            Expr::Unary(_, a) | Expr::Powi(a, _) => walk(a, f),
            Expr::Binary(_, a, b) => {
                walk(a, f);
                walk(b, f);
            }
            Expr::Call(_, args) => args.iter().for_each(|a| walk(a, f)),
            _ => {}
        }
    }
    let in_range = |e: &Expr| match *e {
        Expr::Const(i) => assert!(i < s.consts.len()),
        Expr::Param(i) => assert!(i < s.params.len()),
        Expr::State(i) => assert!(i < s.states.len()),
        Expr::Input(i) => assert!(i < s.inputs.len()),
        Expr::Let(i) => assert!(i < s.lets.len()),
        Expr::Output(i) => assert!(i < s.outputs.len()),
        _ => {}
    };
    for (j, l) in s.lets.iter().enumerate() {
        walk(&l.expr, &mut |e| {
            in_range(e);
            assert!(!matches!(e, Expr::Output(_)), "let uses an output");
            if let Expr::Let(i) = e {
                assert!(*i < j, "let order");
            }
        });
    }
    for c in &s.consts {
        assert!(c.value.is_finite());
    }
    for i in &s.inputs {
        assert!(i.lo <= i.hi);
    }
    for c in &s.constraints {
        assert!(c.lo <= c.hi);
    }
    for st in &s.states {
        walk(&st.der, &mut |e| in_range(e));
    }
    for m in &s.modes {
        for w in [&m.output_weights, &m.input_weights, &m.terminal_weights] {
            assert!(w.windows(2).all(|p| p[0].0 < p[1].0), "weights sorted");
        }
    }
}

#[test]
fn precedence_and_unary_minus() {
    let s = base("der x = -y * 2.0 + k / p;");
    check_invariants(&s);
    let want = Expr::Binary(
        BinOp::Add,
        Box::new(Expr::Binary(
            BinOp::Mul,
            Box::new(Expr::Unary(UnOp::Neg, Box::new(Expr::State(1)))),
            Box::new(Expr::Num(2.0)),
        )),
        Box::new(Expr::Binary(
            BinOp::Div,
            Box::new(Expr::Const(0)),
            Box::new(Expr::Param(0)),
        )),
    );
    assert_eq!(s.states[0].der, want);
}

#[test]
fn powi_with_negative_exponent() {
    let s = base("der x = powi(y + u, -2);");
    assert_eq!(
        s.states[0].der,
        Expr::Powi(
            Box::new(Expr::Binary(
                BinOp::Add,
                Box::new(Expr::State(1)),
                Box::new(Expr::Input(0))
            )),
            -2
        )
    );
}

#[test]
fn constraint_forms() {
    let bounds = |c: &str| {
        let s = ok(&wrap("der x = u;", "output o = x;", c, "mode m { }"));
        (
            s.constraints[0].lo,
            s.constraints[0].hi,
            s.constraints[0].soft,
        )
    };
    let inf = f64::INFINITY;
    assert_eq!(bounds("constraint g: o >= 1.0;"), (1.0, inf, None));
    assert_eq!(bounds("constraint g: o <= k;"), (-inf, 2.0, None));
    assert_eq!(bounds("constraint g: 0.5 <= o;"), (0.5, inf, None));
    assert_eq!(bounds("constraint g: 0.5 >= o;"), (-inf, 0.5, None));
    assert_eq!(bounds("constraint g: -1.0 <= o <= k;"), (-1.0, 2.0, None));
    assert_eq!(
        bounds("constraint g: 3.0 >= x + y >= -3.0;"),
        (-3.0, 3.0, None)
    );
    assert_eq!(
        bounds("constraint g: o >= 0.0, soft(k, 1e5);"),
        (0.0, inf, Some((2.0, 1e5)))
    );
}

#[test]
fn docs_weights_and_guards() {
    let s = ok(&wrap(
        "der x = u;",
        "output o = x;\noutput q = 2.0 * o;",
        "constraint g: q <= 1.0;",
        "mode m { terminal { q: k } outputs { q: w, o: 1.0 } inputs { u: 0.5 } }",
    )
    .replace(
        "controller c { modes m; }",
        "mode n { }\ncontroller c { modes m, n; initial n; switch n -> m when !(q < p) && x >= 0.0 || y > k; }",
    ));
    check_invariants(&s);
    assert_eq!(s.doc, "Line one.\n\nLine three.");
    let m = &s.modes[0];
    assert_eq!(
        m.output_weights,
        vec![(0, Weight::Value(1.0)), (1, Weight::Param(1))]
    );
    assert_eq!(m.terminal_weights, vec![(1, Weight::Value(2.0))]);
    assert_eq!(m.input_weights, vec![(0, Weight::Value(0.5))]);
    let c = &s.controllers[0];
    assert_eq!((c.modes.clone(), c.initial), (vec![0, 1], 1));
    let sw = &c.switches[0];
    assert_eq!((sw.from, sw.to, sw.latch), (1, 0, false));
    // `&&` binds tighter than `||`.
    let Guard::Or(l, r) = &sw.guard else {
        panic!("{:?}", sw.guard)
    };
    assert!(matches!(&**l, Guard::And(a, _) if matches!(&**a, Guard::Not(_))));
    assert_eq!(**r, Guard::Cmp(CmpOp::Gt, Expr::State(1), Expr::Const(0)));
}

#[test]
fn comments_and_block_comments_are_ignored() {
    let s = base("der x = /* a (comment */ y; // trailing (");
    assert_eq!(s.states[0].der, Expr::State(1));
}
