//! The built-in constant `pi`: its value in every kind of expression.

use tsov_model_spec::{Evaluator, parse_str};

const SPEC: &str = "\
model spin;
const half_turn = pi;
param theta_ref = pi / 2.0;
state theta;
input w in -pi..=pi;
der theta = w + 0.0 * half_turn;
output e = theta_ref - theta + 0.0 * pi;
constraint c: -2.0 * pi <= theta <= 2.0 * pi;
horizon { N = 5, dt = 0.1, Tc = 2, integrator = rk4, substeps = 1 }
mode track { outputs { e: 1.0 } inputs { w: 0.1 } }
controller main { modes track; }
";

#[test]
fn pi_is_the_f64_constant_everywhere() {
    let spec = parse_str(SPEC, "spin.nmpc").unwrap_or_else(|e| panic!("{e}"));
    let pi = std::f64::consts::PI;
    assert_eq!(spec.consts[0].value, pi);
    assert_eq!(spec.inputs[0].lo, -pi);
    assert_eq!(spec.inputs[0].hi, pi);
    let ev = Evaluator::new(&spec);
    let p = ev.default_params();
    assert_eq!(p, vec![pi / 2.0]);
    assert_eq!(ev.outputs(&[0.0], &p), vec![pi / 2.0]);
}
