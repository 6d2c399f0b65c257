//! Tests of the simplification rules, hash-consing and operation counts.

use super::*;

fn g() -> (ExprGraph, Id, Id) {
    let mut g = ExprGraph::new();
    let x = g.var(Var::State(0));
    let y = g.var(Var::State(1));
    (g, x, y)
}

#[test]
fn add_zero() {
    let (mut g, x, _) = g();
    let z = g.num(0.0);
    assert_eq!(g.add(x, z), x);
    assert_eq!(g.add(z, x), x);
}
#[test]
fn sub_zero() {
    let (mut g, x, _) = g();
    let z = g.num(0.0);
    assert_eq!(g.sub(x, z), x);
    let nx = g.neg(x);
    assert_eq!(g.sub(z, x), nx);
}
#[test]
fn sub_self_is_zero() {
    let (mut g, x, _) = g();
    let d = g.sub(x, x);
    assert!(g.is_zero(d));
}
#[test]
fn mul_one() {
    let (mut g, x, _) = g();
    let one = g.num(1.0);
    assert_eq!(g.mul(x, one), x);
    assert_eq!(g.mul(one, x), x);
}
#[test]
fn mul_zero_is_structural_zero() {
    let (mut g, x, _) = g();
    let z = g.num(0.0);
    let m = g.mul(x, z);
    assert!(g.is_zero(m));
}
#[test]
fn mul_minus_one() {
    let (mut g, x, _) = g();
    let m1 = g.num(-1.0);
    let nx = g.neg(x);
    assert_eq!(g.mul(m1, x), nx);
}
#[test]
fn sign_times_itself_is_abs() {
    let (mut g, x, y) = g();
    let s = g.call1(Func::Sign, x);
    let ax = g.call1(Func::Abs, x);
    assert_eq!(g.mul(s, x), ax);
    assert_eq!(g.mul(x, s), ax);
    // The drag's derivative term `(c·sign x)·x` becomes the value's `c·|x|`.
    let c = g.num(0.25);
    let cs = g.mul(c, s);
    let cax = g.mul(c, ax);
    assert_eq!(g.mul(cs, x), cax);
    let ys = g.mul(y, s);
    let yax = g.mul(y, ax);
    assert_eq!(g.mul(x, ys), yax);
    // Not for another variable's sign.
    let sy = g.call1(Func::Sign, y);
    let m = g.mul(sy, x);
    assert!(matches!(g.node(m), Node::Mul(..)));
}
#[test]
fn sign_times_itself_equals_abs_bitwise() {
    // The rewrite is exact: (c·sign x)·x and c·|x| round to the same double.
    let sign = |x: f64| {
        if x > 0.0 {
            1.0
        } else if x < 0.0 {
            -1.0
        } else {
            0.0
        }
    };
    let mut state = 0x5eed_0004_u64;
    for _ in 0..100_000 {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        let x = f64::from_bits(state);
        let c = f64::from_bits(state.rotate_left(29) & 0xbfff_ffff_ffff_ffff);
        let (a, b) = ((c * sign(x)) * x, c * x.abs());
        assert!(
            a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()) || (a == 0.0 && b == 0.0),
            "{c:e} {x:e}"
        );
    }
}
#[test]
fn double_negation() {
    let (mut g, x, _) = g();
    let n = g.neg(x);
    assert_eq!(g.neg(n), x);
}
#[test]
fn neg_of_sub_swaps() {
    let (mut g, x, y) = g();
    let d = g.sub(x, y);
    let e = g.sub(y, x);
    assert_eq!(g.neg(d), e);
}
#[test]
fn add_neg_is_sub() {
    let (mut g, x, y) = g();
    let ny = g.neg(y);
    let s = g.sub(x, y);
    assert_eq!(g.add(x, ny), s);
}
#[test]
fn sub_neg_is_add() {
    let (mut g, x, y) = g();
    let ny = g.neg(y);
    let s = g.add(x, y);
    assert_eq!(g.sub(x, ny), s);
}
#[test]
fn neg_times_neg() {
    let (mut g, x, y) = g();
    let (nx, ny) = (g.neg(x), g.neg(y));
    let m = g.mul(x, y);
    assert_eq!(g.mul(nx, ny), m);
}
#[test]
fn neg_pulled_out_of_mul() {
    let (mut g, x, y) = g();
    let nx = g.neg(x);
    let m = g.mul(x, y);
    let nm = g.neg(m);
    assert_eq!(g.mul(nx, y), nm);
}
#[test]
fn add_commutes() {
    let (mut g, x, y) = g();
    let a = g.add(y, x);
    assert_eq!(g.add(x, y), a);
}
#[test]
fn mul_commutes() {
    let (mut g, x, y) = g();
    let a = g.mul(y, x);
    assert_eq!(g.mul(x, y), a);
}
#[test]
fn hash_consing_shares() {
    let (mut g, x, y) = g();
    let a = g.call1(Func::Sin, x);
    let b = g.call1(Func::Sin, x);
    assert_eq!(a, b);
    let n = g.len();
    let _ = g.add(a, y);
    let _ = g.add(b, y);
    assert_eq!(g.len(), n + 1);
}
#[test]
fn fold_arithmetic() {
    let (mut g, _, _) = g();
    let (a, b) = (g.num(2.0), g.num(3.0));
    let s = g.add(a, b);
    let m = g.mul(s, b);
    assert_eq!(g.num_value(m), Some(15.0));
}
#[test]
fn fold_functions() {
    let (mut g, _, _) = g();
    let four = g.num(4.0);
    let s = g.call1(Func::Sqrt, four);
    assert_eq!(g.num_value(s), Some(2.0));
}
#[test]
fn fold_nested_literal_factor() {
    let (mut g, x, _) = g();
    let (two, three) = (g.num(2.0), g.num(3.0));
    let m = g.mul(three, x);
    let six = g.num(6.0);
    let expect = g.mul(six, x);
    assert_eq!(g.mul(two, m), expect);
}
#[test]
fn div_one() {
    let (mut g, x, _) = g();
    let one = g.num(1.0);
    assert_eq!(g.div(x, one), x);
}
#[test]
fn zero_div() {
    let (mut g, x, _) = g();
    let z = g.num(0.0);
    let d = g.div(z, x);
    assert!(g.is_zero(d));
}
#[test]
fn div_self() {
    let (mut g, x, _) = g();
    let d = g.div(x, x);
    assert_eq!(g.num_value(d), Some(1.0));
}
#[test]
fn x_times_x_is_square() {
    let (mut g, x, _) = g();
    let p = g.powi(x, 2);
    assert_eq!(g.mul(x, x), p);
}
#[test]
fn powi_times_x() {
    let (mut g, x, _) = g();
    let (p2, p3) = (g.powi(x, 2), g.powi(x, 3));
    assert_eq!(g.mul(p2, x), p3);
}
#[test]
fn powi_zero_one() {
    let (mut g, x, _) = g();
    let p0 = g.powi(x, 0);
    assert_eq!(g.num_value(p0), Some(1.0));
    assert_eq!(g.powi(x, 1), x);
}
#[test]
fn powi_of_powi() {
    let (mut g, x, _) = g();
    let (p2, p6) = (g.powi(x, 2), g.powi(x, 6));
    assert_eq!(g.powi(p2, 3), p6);
}
#[test]
fn powi_even_of_neg() {
    let (mut g, x, _) = g();
    let nx = g.neg(x);
    let p = g.powi(x, 2);
    assert_eq!(g.powi(nx, 2), p);
}
#[test]
fn powi_folds() {
    let (mut g, _, _) = g();
    let three = g.num(3.0);
    let p = g.powi(three, 2);
    assert_eq!(g.num_value(p), Some(9.0));
}
#[test]
fn abs_of_neg() {
    let (mut g, x, _) = g();
    let nx = g.neg(x);
    let a = g.call1(Func::Abs, x);
    assert_eq!(g.call1(Func::Abs, nx), a);
}
#[test]
fn abs_of_abs() {
    let (mut g, x, _) = g();
    let a = g.call1(Func::Abs, x);
    assert_eq!(g.call1(Func::Abs, a), a);
}
#[test]
fn min_self() {
    let (mut g, x, _) = g();
    assert_eq!(g.call2(Func::Min, x, x), x);
}
#[test]
fn select_equal_branches() {
    let (mut g, x, y) = g();
    let z = g.num(0.0);
    assert_eq!(g.select(x, y, z, z), z);
}
#[test]
fn select_literal_condition() {
    let (mut g, x, y) = g();
    let (one, two) = (g.num(1.0), g.num(2.0));
    assert_eq!(g.select(one, two, x, y), x);
    assert_eq!(g.select(two, one, x, y), y);
}
#[test]
fn safe_div_by_zero_literal() {
    let (mut g, x, _) = g();
    let z = g.num(0.0);
    let d = g.safe_div(x, z);
    assert!(g.is_zero(d));
}
#[test]
fn constant_zero_is_structural_and_nonzero_constant_stays_symbolic() {
    // Constants 0: a = 3, 1: b = 3, 2: c = 2, 3: z = 0 (the fish's M_x = M_y).
    let mut g = ExprGraph::with_consts(vec![3.0, 3.0, 2.0, 0.0]);
    let x = g.var(Var::State(0));
    let (a, b, c) = (
        g.var(Var::Const(0)),
        g.var(Var::Const(1)),
        g.var(Var::Const(2)),
    );
    let d = g.sub(b, a);
    assert!(g.is_zero(d), "b - a = 0 exactly");
    let q = g.div(d, c);
    let dx = g.mul(q, x);
    assert!(g.is_zero(dx), "its products vanish");
    let plus = g.add(dx, x);
    assert_eq!(plus, x, "and its sums are the other operand");
    // A zero-valued constant is itself a structural zero.
    let z = g.var(Var::Const(3));
    assert!(g.is_zero(z));
    // A non-zero constant subexpression keeps its symbols (c - a = -1, not `-1.0`).
    let e = g.sub(c, a);
    assert!(matches!(g.node(e), Node::Sub(l, r) if l == c && r == a));
    assert_eq!(g.constant(e), Some(-1.0));
    let ex = g.mul(e, x);
    assert!(matches!(g.node(ex), Node::Mul(l, r) if l == e && r == x));
    assert_eq!(g.constant(ex), None, "a state is not constant");
}
#[test]
fn constants_are_not_evaluated_without_values_or_in_a_raw_graph() {
    let mut g = ExprGraph::new();
    let (a, b) = (g.var(Var::Const(0)), g.var(Var::Const(1)));
    let d = g.sub(b, a);
    assert!(matches!(g.node(d), Node::Sub(..)));
    let mut r = ExprGraph::raw();
    let x = r.var(Var::State(0));
    let z = r.num(0.0);
    let zz = r.add(z, z);
    let m = r.mul(zz, x);
    assert!(matches!(r.node(zz), Node::Add(..)));
    assert!(matches!(r.node(m), Node::Mul(..)));
}
#[test]
fn parameters_are_never_constant() {
    // `p - p` folds by the `x - x` rule, but `p0 - p1` does not, whatever the values.
    let mut g = ExprGraph::with_consts(vec![1.0]);
    let (p0, p1) = (g.var(Var::Param(0)), g.var(Var::Param(1)));
    let d = g.sub(p0, p1);
    assert!(matches!(g.node(d), Node::Sub(..)));
    assert_eq!(g.constant(d), None);
}
#[test]
fn raw_graph_keeps_everything() {
    let mut g = ExprGraph::raw();
    let x = g.var(Var::State(0));
    let z = g.num(0.0);
    let m = g.mul(x, z);
    assert!(matches!(g.node(m), Node::Mul(..)));
}
#[test]
fn children_precede_parents() {
    let (mut g, x, y) = g();
    let a = g.add(x, y);
    let s = g.call1(Func::Sin, a);
    let _ = g.mul(s, a);
    for (i, n) in g.nodes().iter().enumerate() {
        assert!(n.children().iter().all(|c| c.index() < i));
    }
}
#[test]
fn counts_tree_and_dag() {
    let (mut g, x, y) = g();
    let a = g.add(x, y);
    let s = g.call1(Func::Sin, a);
    let m = g.mul(s, a);
    assert_eq!(g.tree_ops(&[m]), 4);
    assert_eq!(g.dag_ops(&[m]), 3);
}
