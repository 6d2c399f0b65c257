//! Interpreter semantics on small specs: switch rules, lets and outputs that use outputs,
//! guards, weights, dimension checks.

use tsov_model_spec::eval::DimError;
use tsov_model_spec::spec::ModelSpec;
use tsov_model_spec::{Evaluator, parse_str};

fn spec(src: &str) -> ModelSpec {
    parse_str(src, "test.nmpc").unwrap_or_else(|e| panic!("{e}"))
}

/// Three modes; `a -> b` does not latch, `b -> c` and `a -> c` latch; `a -> c` is listed
/// after `a -> b` so it loses when both guards hold.
const SWITCHES: &str = "
model sw;
param th = 1.0;
state x;
input w in -1.0..=1.0;
der x = w;
output y = x;
output y2 = 2.0 * y;
horizon { N = 2, dt = 1.0, Tc = 1, integrator = rk4, substeps = 1 }
mode a { outputs { y: 1.0 } }
mode b { outputs { y2: 2.0 } terminal { y: th } }
mode c { inputs { w: 3.0 } }
controller k {
    modes a, b, c;
    initial a;
    switch a -> b when y > th;
    switch b -> c when y2 > 10.0 && !(x > 100.0), latch;
    switch a -> c when y > 0.5 * th || x < -5.0, latch;
}
";

#[test]
fn switch_semantics() {
    let s = spec(SWITCHES);
    let ev = Evaluator::new(&s);
    let p = ev.default_params();
    let (a, b, c) = (0, 1, 2);
    // In `a`: the first switch whose guard holds wins.
    assert_eq!(ev.next_mode(0, a, &[0.0], &p), a);
    assert_eq!(ev.next_mode(0, a, &[2.0], &p), b, "a -> b listed first");
    assert_eq!(ev.next_mode(0, a, &[0.7], &p), c, "only a -> c holds");
    assert_eq!(ev.next_mode(0, a, &[-6.0], &p), c, "|| guard");
    // Non-latching a -> b: back to `a` once `y > th` stops holding.
    assert_eq!(ev.next_mode(0, b, &[2.0], &p), b);
    assert_eq!(ev.next_mode(0, b, &[0.5], &p), a);
    // b -> c (guard y2 > 10 and not x > 100) takes precedence over the return.
    assert_eq!(ev.next_mode(0, b, &[6.0], &p), c);
    assert_eq!(ev.next_mode(0, b, &[200.0], &p), b, "`!` blocks b -> c");
    // Latched in `c` whatever happens.
    for x in [-10.0, 0.0, 0.7, 2.0, 6.0, 200.0] {
        assert_eq!(ev.next_mode(0, c, &[x], &p), c, "x = {x}");
    }
    // A parameter moves the threshold.
    assert_eq!(ev.next_mode(0, a, &[2.0], &[5.0]), a);
    // An unknown controller keeps the mode.
    assert_eq!(ev.next_mode(7, a, &[2.0], &p), a);
}

#[test]
fn weights_are_dense_with_params() {
    let s = spec(SWITCHES);
    let ev = Evaluator::new(&s);
    assert_eq!(
        ev.weights(1, &[4.0]),
        (vec![0.0, 2.0], vec![0.0], vec![4.0, 0.0])
    );
    assert_eq!(
        ev.weights(2, &[4.0]),
        (vec![0.0, 0.0], vec![3.0], vec![0.0, 0.0])
    );
    assert_eq!(
        ev.weights(9, &[4.0]),
        (vec![0.0, 0.0], vec![0.0], vec![0.0, 0.0])
    );
}

#[test]
fn lets_outputs_constraints_and_functions() {
    let s = spec(
        "
model f;
const c = powi(2.0, -2) + max(1.0, 3.0);
param p = 0.5;
state x;
state z;
input w in 0.0..=1.0;
let a = x * c;
let b = a + w;
der x = b;
der z = min(x, z) - sign(z) + hypot(x, z) + wrap(7.0) + tanh(p) + tan(x) + atan(z);
output o1 = o2 + 1.0;
output o2 = a * p;
constraint g: 0.0 <= o1 - x <= 1.0;
constraint h: 2.0 >= z;
horizon { N = 1, dt = 0.1, Tc = 1, integrator = rk4, substeps = 1 }
mode m { outputs { o1: 1.0 } }
controller k { modes m; }
",
    );
    assert_eq!(s.consts[0].value, 3.25);
    let ev = Evaluator::new(&s);
    let (x, z, w, p) = (0.3, -0.4, 0.25, 0.5);
    assert_eq!(ev.lets(&[x, z], &[w], &[p]), vec![x * 3.25, x * 3.25 + w]);
    let f = ev.dynamics(&[x, z], &[w], &[p]);
    assert_eq!(f[0], x * 3.25 + w);
    let want = z
        + 1.0
        + f64::hypot(x, z)
        + (7.0f64.sin()).atan2(7.0f64.cos())
        + p.tanh()
        + x.tan()
        + z.atan();
    assert!((f[1] - want).abs() < 1e-15, "{} vs {want}", f[1]);
    let y = ev.outputs(&[x, z], &[p]);
    assert_eq!(y, vec![x * 3.25 * p + 1.0, x * 3.25 * p]);
    assert_eq!(ev.constraints(&[x, z], &[p]), vec![y[0] - x, z]);
    assert_eq!((s.constraints[0].lo, s.constraints[0].hi), (0.0, 1.0));
    assert_eq!(
        (s.constraints[1].lo, s.constraints[1].hi),
        (f64::NEG_INFINITY, 2.0)
    );
}

#[test]
fn wrong_lengths_are_reported_and_never_panic() {
    let s = spec(SWITCHES);
    let ev = Evaluator::new(&s);
    assert_eq!(ev.check_dims(1, Some(1), 1), Ok(()));
    let e = ev.check_dims(2, Some(1), 1).unwrap_err();
    assert_eq!(
        e,
        DimError {
            what: "x",
            expected: 1,
            got: 2
        }
    );
    assert_eq!(e.to_string(), "`x` has length 2, the spec needs 1");
    assert!(ev.check_dims(1, Some(0), 1).is_err());
    assert!(ev.check_dims(1, None, 0).is_err());
    // Missing entries read as NaN.
    assert!(ev.dynamics::<f64>(&[1.0], &[], &[1.0])[0].is_nan());
    assert!(ev.outputs::<f64>(&[], &[])[0].is_nan());
    assert!(!ev.guard(&s.controllers[0].switches[0].guard, &[], &[]));
}
