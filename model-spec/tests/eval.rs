//! Interpreter semantics on small specs: switch rules, lets and outputs that use outputs,
//! guards, weights, dimension checks, and dual numbers through the fish.

use std::ops::{Add, Div, Mul, Neg, Sub};
use std::path::Path;

use tsov_model_spec::eval::DimError;
use tsov_model_spec::spec::ModelSpec;
use tsov_model_spec::{Evaluator, Real, parse_file, parse_str};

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

/// Forward-mode dual number `a + b ε`.
#[derive(Clone, Copy, Debug)]
struct Dual(f64, f64);
impl Add for Dual {
    type Output = Dual;
    fn add(self, o: Dual) -> Dual {
        Dual(self.0 + o.0, self.1 + o.1)
    }
}
impl Sub for Dual {
    type Output = Dual;
    fn sub(self, o: Dual) -> Dual {
        Dual(self.0 - o.0, self.1 - o.1)
    }
}
impl Mul for Dual {
    type Output = Dual;
    fn mul(self, o: Dual) -> Dual {
        Dual(self.0 * o.0, self.0 * o.1 + self.1 * o.0)
    }
}
impl Div for Dual {
    type Output = Dual;
    fn div(self, o: Dual) -> Dual {
        Dual(self.0 / o.0, (self.1 * o.0 - self.0 * o.1) / (o.0 * o.0))
    }
}
impl Neg for Dual {
    type Output = Dual;
    fn neg(self) -> Dual {
        Dual(-self.0, -self.1)
    }
}
impl Real for Dual {
    fn from_f64(v: f64) -> Self {
        Dual(v, 0.0)
    }
    fn value(self) -> f64 {
        self.0
    }
    fn sqrt(self) -> Self {
        let s = self.0.sqrt();
        Dual(s, self.1 / (2.0 * s))
    }
    fn exp(self) -> Self {
        let e = self.0.exp();
        Dual(e, e * self.1)
    }
    fn ln(self) -> Self {
        Dual(self.0.ln(), self.1 / self.0)
    }
    fn sin(self) -> Self {
        Dual(self.0.sin(), self.0.cos() * self.1)
    }
    fn cos(self) -> Self {
        Dual(self.0.cos(), -self.0.sin() * self.1)
    }
    fn tanh(self) -> Self {
        let t = self.0.tanh();
        Dual(t, (1.0 - t * t) * self.1)
    }
    fn atan(self) -> Self {
        Dual(self.0.atan(), self.1 / (1.0 + self.0 * self.0))
    }
    fn atan2(self, x: Self) -> Self {
        let r2 = self.0 * self.0 + x.0 * x.0;
        Dual(self.0.atan2(x.0), (x.0 * self.1 - self.0 * x.1) / r2)
    }
}

/// Dual numbers through the fish agree with central differences of the f64 evaluation.
#[test]
fn fish_dual_derivatives_match_central_differences() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../fish/specs/robotic_fish.nmpc");
    let s = parse_file(&path).unwrap_or_else(|e| panic!("{e}"));
    let ev = Evaluator::new(&s);
    let p = ev.default_params();
    let pd: Vec<Dual> = p.iter().map(|v| Dual(*v, 0.0)).collect();
    let x = [0.7, -0.4, 0.9, 0.3, -0.1, 0.2];
    let u = [0.3, -0.1];
    let ud: Vec<Dual> = u.iter().map(|v| Dual(*v, 0.0)).collect();
    let mut compared = 0;
    for j in 0..6 {
        let xd: Vec<Dual> = (0..6)
            .map(|i| Dual(x[i], f64::from(u8::from(i == j))))
            .collect();
        let fd = ev.dynamics(&xd, &ud, &pd);
        let yd = ev.outputs(&xd, &pd);
        let h = 1e-6;
        let (mut xp, mut xm) = (x, x);
        xp[j] += h;
        xm[j] -= h;
        let fc: Vec<f64> = ev
            .dynamics(&xp, &u, &p)
            .iter()
            .zip(ev.dynamics(&xm, &u, &p))
            .map(|(a, b)| (a - b) / (2.0 * h))
            .collect();
        let yc: Vec<f64> = ev
            .outputs(&xp, &p)
            .iter()
            .zip(ev.outputs(&xm, &p))
            .map(|(a, b)| (a - b) / (2.0 * h))
            .collect();
        for (i, (d, c)) in fd.iter().zip(&fc).chain(yd.iter().zip(&yc)).enumerate() {
            assert!(
                (d.1 - c).abs() < 1e-6 * (1.0 + c.abs()),
                "d(row {i})/dx{j}: dual {} vs central {c}",
                d.1
            );
            compared += 1;
        }
    }
    assert_eq!(compared, 6 * 12);
}
