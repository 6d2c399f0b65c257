//! The paper's fish spec parses, and the interpreter agrees with the paper's equations
//! (faithful-problem.md) hand-coded here at seeded random points.

use std::path::Path;

use tsov_model_spec::spec::{ModelSpec, Weight};
use tsov_model_spec::{Evaluator, parse_file};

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

// Table 1 and faithful-problem.md, typed in independently of the spec.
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

/// (V_e, alpha_h, alpha_v, X_e, Y_e, r_e) of faithful-problem.md.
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
