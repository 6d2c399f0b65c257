//! The paper's fish spec (`fish/specs/robotic_fish.nmpc` and the files it includes) parses
//! into a spec with every invariant of `tsov_model_spec::spec`, and the interpreter agrees
//! with the paper's equations hand-coded here at seeded random points, with dual numbers
//! through it.

use std::ops::{Add, Div, Mul, Neg, Sub};
use std::path::Path;

use tsov_model_spec::spec::{Expr, ModelSpec, Weight};
use tsov_model_spec::{Evaluator, Real, parse_file};

fn fish() -> ModelSpec {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../fish/specs/robotic_fish.nmpc");
    match parse_file(&path) {
        Ok(s) => s,
        Err(e) => panic!("the fish spec does not parse:\n{e}"),
    }
}

/// xorshift64*, enough for test points.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let v = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D);
        (v >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

// Table 1 and the spec's own choices (tau, eps), typed in independently of the spec.
const MX: f64 = 3.0;
const MY: f64 = 3.0;
const LZ: f64 = 0.02;
const KX: f64 = 2.0;
const KY: f64 = 20.0;
const KTAU: f64 = 0.1;
const KT: f64 = 0.0053;
const KF: f64 = 40.0;
const KM: f64 = -10.0;
const RBT: f64 = -0.2;
const TAU: f64 = 50.0;
const EPS: f64 = 1e-3;

/// Eqs. (1), (4a)-(4c).
fn paper_f(x: &[f64; 6], u: &[f64; 2]) -> [f64; 6] {
    let [_, _, psi, su, sv, w] = *x;
    [
        psi.cos() * su - psi.sin() * sv,
        psi.sin() * su + psi.cos() * sv,
        w,
        sv * w - KX / MX * su.abs() * su + KF * KT / (2.0 * MX) * u[0],
        -su * w - KY / MY * sv.abs() * sv + KF * KT / (2.0 * MY) * u[1],
        -(MX - MY) / LZ * su * sv - KTAU / LZ * w.abs() * w - KM * KT * RBT / (2.0 * LZ) * u[1],
    ]
}

/// (V_e, alpha_h, alpha_v, X_e, Y_e, r_e) of the paper-faithful problem.
fn paper_y(x: &[f64; 6], xt: f64, yt: f64) -> [f64; 6] {
    let [px, py, psi, su, sv, _] = *x;
    let (xe, ye) = (xt - px, yt - py);
    let r = (xe * xe + ye * ye) / (xe * xe + ye * ye + EPS * EPS).sqrt();
    let vabs = (su * su + sv * sv) / (su * su + sv * sv + EPS * EPS).sqrt();
    let vmax = MX / (KX * TAU) * ((KX * r / MX).exp() - 1.0);
    let xb = psi.cos() * xe + psi.sin() * ye;
    let yb = -psi.sin() * xe + psi.cos() * ye;
    let ut = su + EPS;
    [
        vmax - vabs,
        yb.atan2(xb),
        (ut * yb - sv * xb).atan2(ut * xb + sv * yb),
        xe,
        ye,
        r,
    ]
}

fn close(what: &str, seed: u64, k: usize, got: f64, want: f64) {
    let tol = 1e-12 * (1.0 + want.abs());
    assert!(
        (got - want).abs() <= tol,
        "{what} at point {k} (seed {seed:#x}): interpreter {got:e}, paper {want:e}, tol {tol:e}"
    );
}

#[test]
fn fish_parses_with_expected_shape() {
    let s = fish();
    assert_eq!(s.name, "robotic_fish");
    let names = |v: Vec<&str>| v.join(",");
    assert_eq!(
        names(s.states.iter().map(|x| x.name.as_str()).collect()),
        "X,Y,psi,u,v,omega"
    );
    assert_eq!(
        names(s.inputs.iter().map(|x| x.name.as_str()).collect()),
        "u1,u2"
    );
    assert_eq!((s.inputs[0].lo, s.inputs[0].hi), (0.0, 0.5));
    assert_eq!((s.inputs[1].lo, s.inputs[1].hi), (-0.2, 0.2));
    assert_eq!(
        names(s.outputs.iter().map(|x| x.name.as_str()).collect()),
        "V_e,alpha_h,alpha_v,X_e,Y_e,r_e"
    );
    assert_eq!(
        names(s.controllers.iter().map(|x| x.name.as_str()).collect()),
        "tsov,hov,vov,pe,pcpe"
    );
    let h = &s.horizon;
    assert_eq!((h.n, h.dt, h.tc, h.substeps), (15, 1.0, 5, 10));
    assert_eq!(s.constraints.len(), 1);
    let c = &s.constraints[0];
    assert_eq!((c.lo, c.hi, c.soft), (0.0, f64::INFINITY, Some((1e3, 1e5))));
    let (xt, yt) = s.target.expect("target declared");
    assert_eq!(
        (s.params[xt].name.as_str(), s.params[yt].name.as_str()),
        ("X_T", "Y_T")
    );
    let c = |n: &str| s.consts.iter().find(|c| c.name == n).map(|c| c.value);
    assert_eq!(c("M_x"), Some(3.0));
    assert_eq!(c("M_y"), Some(3.0));
    assert_eq!(c("Lambda_z"), Some(0.02));
    // Every item carries a doc comment.
    assert!(s.consts.iter().all(|x| !x.doc.is_empty()));
    assert!(s.params.iter().all(|x| !x.doc.is_empty()));
    assert!(s.states.iter().all(|x| !x.doc.is_empty()));
    assert!(s.lets.iter().all(|x| !x.doc.is_empty()));
    assert!(s.outputs.iter().all(|x| !x.doc.is_empty()));
    assert!(s.modes.iter().all(|x| !x.doc.is_empty()));
    assert!(s.controllers.iter().all(|x| !x.doc.is_empty()));
    assert!(s.doc.contains("eqs. (1) and (4a)-(4c)"));
}

#[test]
fn interpreter_matches_paper_equations() {
    let s = fish();
    let ev = Evaluator::new(&s);
    let seed = 0x7505_f15e_u64;
    let mut rng = Rng(seed);
    let mut compared = 0;
    for k in 0..2000 {
        // Every fourth point near rest or near the target, where the regularisations act.
        let small = if k % 4 == 0 { 1e-3 } else { 1.0 };
        let x = [
            rng.range(-5.0, 5.0),
            rng.range(-5.0, 5.0),
            rng.range(-4.0, 4.0),
            small * rng.range(-1.0, 1.0),
            small * rng.range(-0.5, 0.5),
            rng.range(-1.0, 1.0),
        ];
        let u = [rng.range(0.0, 0.5), rng.range(-0.2, 0.2)];
        let (xt, yt) = if k % 8 == 1 {
            (
                x[0] + 1e-3 * rng.range(-1.0, 1.0),
                x[1] + 1e-3 * rng.range(-1.0, 1.0),
            )
        } else {
            (rng.range(-5.0, 5.0), rng.range(-5.0, 5.0))
        };
        let mut p = ev.default_params();
        let (ix, iy) = s.target.expect("target");
        p[ix] = xt;
        p[iy] = yt;
        let f = ev.dynamics(&x, &u, &p);
        for (i, (g, w)) in f.iter().zip(paper_f(&x, &u)).enumerate() {
            close(&format!("f[{}]", s.states[i].name), seed, k, *g, w);
            compared += 1;
        }
        let y = ev.outputs(&x, &p);
        for (i, (g, w)) in y.iter().zip(paper_y(&x, xt, yt)).enumerate() {
            close(&s.outputs[i].name, seed, k, *g, w);
            compared += 1;
        }
        let h = ev.constraints(&x, &p);
        close("h[ve_soft]", seed, k, h[0], y[0]);
    }
    assert_eq!(compared, 2000 * 12, "nothing compared");
}

#[test]
fn alpha_v_equals_alpha_h_at_rest_and_outputs_vanish_at_target() {
    let s = fish();
    let ev = Evaluator::new(&s);
    let p = ev.default_params();
    let x = [0.0, 0.0, 0.3, 0.0, 0.0, 0.0];
    let y = ev.outputs(&x, &p);
    assert!(
        (y[1] - y[2]).abs() < 1e-15,
        "alpha_h {} alpha_v {}",
        y[1],
        y[2]
    );
    assert!((y[1] - (-0.3)).abs() < 1e-15);
    let at = [4.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    let y = ev.outputs(&at, &p);
    assert_eq!(
        (y[0], y[5]),
        (0.0, 0.0),
        "V_e and r_e at rest on the target"
    );
}

#[test]
fn tsov_weights_and_switch() {
    let s = fish();
    let ev = Evaluator::new(&s);
    let mut p = ev.default_params();
    let mode = |n: &str| s.modes.iter().position(|m| m.name == n).expect("mode");
    let (q, r, qt) = ev.weights(mode("stage1"), &p);
    assert_eq!(q, vec![100.0, 100.0, 10.0, 0.0, 0.0, 0.0]);
    assert_eq!(r, vec![0.01, 0.01]);
    assert_eq!(qt, vec![0.0; 6]);
    let (q, _, _) = ev.weights(mode("stage2"), &p);
    assert_eq!(q, vec![100.0, 0.0, 10.0, 0.0, 0.0, 0.0]);
    assert_eq!(
        ev.weights(mode("pe"), &p).0,
        vec![0.0, 0.0, 0.0, 100.0, 100.0, 0.0]
    );
    assert_eq!(
        ev.weights(mode("pcpe"), &p).0,
        vec![0.0, 100.0, 0.0, 0.0, 0.0, 100.0]
    );
    assert_eq!(
        ev.weights(mode("hov"), &p).0,
        vec![100.0, 100.0, 0.0, 0.0, 0.0, 0.0]
    );
    assert_eq!(
        ev.weights(mode("vov"), &p).0,
        vec![100.0, 0.0, 10.0, 0.0, 0.0, 0.0]
    );
    // The stage-1 weights are runtime params.
    let w = s
        .params
        .iter()
        .position(|x| x.name == "q1_alpha_h")
        .expect("param");
    assert!(matches!(s.modes[mode("stage1")].output_weights[1].1, Weight::Param(i) if i == w));
    p[w] = 7.0;
    assert_eq!(ev.weights(mode("stage1"), &p).0[1], 7.0);

    // Algorithm 1: stage 1 until |alpha_h| < eta, then latched in stage 2.
    let p = ev.default_params();
    let tsov = 0;
    assert_eq!(s.controllers[tsov].initial, mode("stage1"));
    let facing_away = [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]; // alpha_h = -1 rad
    let facing = [0.0, 0.0, 0.05, 0.0, 0.0, 0.0]; // alpha_h = -0.05 rad
    let s1 = mode("stage1");
    let s2 = mode("stage2");
    assert_eq!(ev.next_mode(tsov, s1, &facing_away, &p), s1);
    assert_eq!(ev.next_mode(tsov, s1, &facing, &p), s2);
    assert_eq!(ev.next_mode(tsov, s2, &facing_away, &p), s2, "latched");
    assert_eq!(ev.next_mode(tsov, s2, &facing, &p), s2);
}

/// Every index in range and every let/output ordering invariant of `tsov_model_spec::spec`.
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
fn fish_satisfies_invariants() {
    check_invariants(&fish());
}

/// Every fish spec reads the Table-1 constants from the one shared physics file, so they
/// agree on every one of them.
#[test]
fn every_fish_spec_includes_the_shared_physics() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../fish/specs");
    let physics = tsov_model_spec::load_file(&dir.join("robotic_fish.nmpc"))
        .unwrap_or_else(|e| panic!("{e}"))
        .sources
        .into_iter()
        .find(|s| s.name.ends_with("include/fish_physics.nmpc"))
        .expect("the paper spec includes the physics");
    let table = |s: &ModelSpec| -> Vec<(String, f64)> {
        s.consts
            .iter()
            .take_while(|c| c.name != "tau" && c.name != "eps")
            .map(|c| (c.name.clone(), c.value))
            .collect()
    };
    let paper = table(&fish());
    assert_eq!(paper.len(), 17, "{paper:?}");
    for name in ["robotic_fish_default", "robotic_fish_beat"] {
        let loaded = tsov_model_spec::load_file(&dir.join(format!("{name}.nmpc")))
            .unwrap_or_else(|e| panic!("{e}"));
        assert!(
            loaded.sources.contains(&physics),
            "{name} includes the physics file"
        );
        assert_eq!(table(&loaded.spec), paper, "{name}");
    }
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
    let s = fish();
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
