//! The golden pendulum module compiles (it is `include!`d here, as `tsov-generated` does
//! with the real specs) and computes what the interpreter computes; its Jacobians agree
//! with central differences. This exercises the code paths the fish does not use: `wrap`,
//! `min`/`max` (select), `hypot`, a hard and a soft constraint, a non-latching switch.
//!
//! Tolerances: values `1e-12 (1 + |y|)` (same expressions; only libm vs std ulps differ);
//! central differences with step 1e-6 and tolerance `1e-6 (1 + |J|)`: truncation
//! `h² |f'''| / 6 ≤ 1e-12 · 1e3` (the sqrt regularisation 1e-6 of `speed` has curvature
//! scale 1e3 at ω ≈ 0) plus rounding `ε |f| / h ≈ 1e-10`; the saturation kinks of `rate`
//! (ω = ±1) are avoided by skipping points within 1e-5 of them.

include!("golden/pendulum.rs");
// Compiled (and so checked by `cargo clippy --all-targets -D warnings`) for its edge cases:
// no parameters, no constraints, an all-zero ∂f/∂x.
include!("golden/minimal.rs");
/// A cart-pole whose constants `M` and `m` (and outputs `E` and `e`) differ only in case.
#[allow(dead_code)]
mod case_names {
    include!("golden/cart_pole.rs");
}
/// The pendulum generated with `Options::COMPACT` (no fused RK4 kernel, no Hessian kernels),
/// in its own module since it defines the same `pendulum` module; only its kernels are used.
#[allow(dead_code)]
mod compact {
    include!("golden/pendulum_compact.rs");
}

use pendulum::{Model, NH, NU, NX, NY};
use tsov_runtime::model::Model as _;

fn spec() -> tsov_model_spec::ModelSpec {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/pendulum.nmpc");
    tsov_model_spec::parse_file(std::path::Path::new(path)).unwrap_or_else(|e| panic!("{e}"))
}

/// A small deterministic generator (xorshift64*), enough for test points.
struct Rng(u64);
impl Rng {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let r = (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64;
        lo + (hi - lo) * r
    }
}

#[test]
fn golden_pendulum_matches_interpreter() {
    let spec = spec();
    let ev = tsov_model_spec::Evaluator::new(&spec);
    let seed = 0x9e37_79b9_7f4a_7c15;
    let mut rng = Rng(seed);
    let mut compared = 0usize;
    for k in 0..500 {
        let x = [
            rng.uniform(-7.0, 7.0),
            if k % 5 == 0 {
                0.0
            } else {
                rng.uniform(-3.0, 3.0)
            },
        ];
        let u = [rng.uniform(-2.0, 2.0)];
        let p = [rng.uniform(-3.0, 3.0), 50.0];
        let close = |what: &str, a: f64, b: f64, tol: f64| {
            assert!(
                (a - b).abs() <= tol,
                "seed {seed:#x} point #{k} x = {x:?} u = {u:?} p = {p:?}: {what}: generated {a:e} vs oracle {b:e} (tol {tol:e})"
            );
        };
        let (mut f, mut jx, mut ju) = ([0.0; NX], [[0.0; NX]; NX], [[0.0; NU]; NX]);
        Model.dynamics_jacobian(&x, &u, &p, &mut f, &mut jx, &mut ju);
        let (mut y, mut jy) = ([0.0; NY], [[0.0; NX]; NY]);
        Model.outputs_jacobian(&x, &p, &mut y, &mut jy);
        let (mut h, mut jh) = ([0.0; NH], [[0.0; NX]; NH]);
        Model.constraints_jacobian(&x, &p, &mut h, &mut jh);
        let (fi, yi, hi) = (
            ev.dynamics(&x, &u, &p),
            ev.outputs(&x, &p),
            ev.constraints(&x, &p),
        );
        for i in 0..NX {
            close(&format!("f[{i}]"), f[i], fi[i], 1e-12 * (1.0 + fi[i].abs()));
        }
        for i in 0..NY {
            close(&format!("y[{i}]"), y[i], yi[i], 1e-12 * (1.0 + yi[i].abs()));
        }
        for i in 0..NH {
            close(&format!("h[{i}]"), h[i], hi[i], 1e-12 * (1.0 + hi[i].abs()));
        }
        let step = 1e-6;
        let near_kink = (x[1].abs() - 1.0).abs() < 1e-5;
        let at_wrap = |th: f64| ((th - p[0]) / std::f64::consts::PI).rem_euclid(2.0) - 1.0;
        for j in 0..NX {
            let (mut xp, mut xm) = (x, x);
            xp[j] += step;
            xm[j] -= step;
            let (fp, fm) = (ev.dynamics(&xp, &u, &p), ev.dynamics(&xm, &u, &p));
            for i in 0..NX {
                let fd = (fp[i] - fm[i]) / (2.0 * step);
                close(
                    &format!("jx[{i}][{j}]"),
                    jx[i][j],
                    fd,
                    1e-6 * (1.0 + fd.abs()),
                );
            }
            let (yp, ym) = (ev.outputs(&xp, &p), ev.outputs(&xm, &p));
            for i in 0..NY {
                if (i == pendulum::output::RATE && near_kink)
                    || (i == pendulum::output::E_THETA && at_wrap(x[0]).abs() < 1e-5)
                {
                    continue;
                }
                let fd = (yp[i] - ym[i]) / (2.0 * step);
                close(
                    &format!("jy[{i}][{j}]"),
                    jy[i][j],
                    fd,
                    1e-6 * (1.0 + fd.abs()),
                );
                compared += 1;
            }
            let (hp, hm) = (ev.constraints(&xp, &p), ev.constraints(&xm, &p));
            for i in 0..NH {
                let fd = (hp[i] - hm[i]) / (2.0 * step);
                close(
                    &format!("jh[{i}][{j}]"),
                    jh[i][j],
                    fd,
                    1e-6 * (1.0 + fd.abs()),
                );
            }
        }
        let fd = {
            let (fp, fm) = (
                ev.dynamics(&x, &[u[0] + step], &p),
                ev.dynamics(&x, &[u[0] - step], &p),
            );
            (fp[1] - fm[1]) / (2.0 * step)
        };
        close("ju[1][0]", ju[1][0], fd, 1e-6 * (1.0 + fd.abs()));
        for mode in 0..2 {
            assert_eq!(
                Model.next_mode(0, mode, &x, &p),
                ev.next_mode(0, mode, &x, &p),
                "next_mode at point #{k}"
            );
        }
        compared += 1;
    }
    assert!(compared >= 500 * NX * NY, "only {compared} comparisons");
}

#[test]
fn minimal_module_runs() {
    let (mut f, mut jx, mut ju) = ([9.0; 1], [[9.0; 1]; 1], [[9.0; 1]; 1]);
    minimal::Model.dynamics_jacobian(&[0.5], &[0.25], &[], &mut f, &mut jx, &mut ju);
    assert_eq!(
        (f, jx, ju),
        ([0.25], [[9.0]], [[1.0]]),
        "structural zeros are left untouched"
    );
}

#[test]
fn non_latching_switch_returns() {
    let p = Model::DEFAULT_PARAMS;
    let up = [p[0], 0.0];
    let away = [p[0] + 1.0, 0.0];
    assert_eq!(
        Model.next_mode(0, pendulum::mode::SWING, &up, &p),
        pendulum::mode::HOLD
    );
    assert_eq!(
        Model.next_mode(0, pendulum::mode::HOLD, &up, &p),
        pendulum::mode::HOLD
    );
    assert_eq!(
        Model.next_mode(0, pendulum::mode::HOLD, &away, &p),
        pendulum::mode::SWING
    );
    assert_eq!(
        Model.next_mode(7, pendulum::mode::HOLD, &away, &p),
        pendulum::mode::HOLD,
        "unknown controller"
    );
}

/// The input constraint `0.75 tau - 0.1 <= 1.1` is emitted as one constant row (offset moved
/// into the bound), counted in `NG`, and every input the controller returns satisfies it.
#[test]
fn pendulum_input_constraint_is_emitted_and_enforced() {
    assert_eq!(pendulum::NC, 1);
    assert_eq!(pendulum::NG, pendulum::N * NH + pendulum::TC * pendulum::NC);
    let c = Model::INPUT_CONSTRAINTS[0];
    assert_eq!(
        (c.name, c.coeffs, c.lo),
        ("torque_budget", [0.75], f64::NEG_INFINITY)
    );
    assert_eq!(c.hi, 1.1 - (-0.1));
    let mut ctl = pendulum::Controller::new();
    let mut x = [0.0; NX];
    for _ in 0..20 {
        let s = ctl.step(&x).unwrap_or_else(|e| panic!("{e:?}"));
        assert!(0.75 * s.u[0] <= c.hi, "{:?}", s.u);
        let p = ctl.params().to_owned();
        tsov_runtime::integrator::Rk4::integrate(&Model, &mut x, &s.u, &p, pendulum::DT, 1);
    }
}

/// The golden modules' fused `rk4_sensitivities` agree with the generic recursion over
/// their `dynamics_tangent` (the fish is compared in `tsov-tests`' `kernels`): the pendulum
/// has no inert state, the minimal model an all-zero `∂f/∂x`.
#[test]
fn fused_rk4_kernels_equal_the_generic_recursion() {
    use tsov_runtime::integrator::rk4_sensitivities_generic;
    let mut rng = Rng(0x5EED_F05E);
    for _ in 0..100 {
        let x0: [f64; NX] = core::array::from_fn(|_| rng.uniform(-3.0, 3.0));
        let u: [f64; NU] = core::array::from_fn(|_| rng.uniform(-1.0, 1.0));
        let p = Model::DEFAULT_PARAMS;
        for n in [1, 3] {
            let h = 0.7 / n as f64;
            let (mut xf, mut xg) = (x0, x0);
            let (mut af, mut bf) = ([[f64::NAN; NX]; NX], [[f64::NAN; NU]; NX]);
            let (mut ag, mut bg) = ([[0.0; NX]; NX], [[0.0; NU]; NX]);
            Model.rk4_sensitivities(&mut xf, &u, &p, h, n, &mut af, &mut bf);
            rk4_sensitivities_generic(&Model, &mut xg, &u, &p, h, n, &mut ag, &mut bg);
            assert_eq!(
                (xf, af, bf),
                (xg, ag, bg),
                "pendulum, x0 {x0:?}, u {u:?}, n {n}"
            );

            let (mut mf, mut mg) = ([x0[0]], [x0[0]]);
            let (mut af, mut bf) = ([[f64::NAN; 1]; 1], [[f64::NAN; 1]; 1]);
            let (mut ag, mut bg) = ([[0.0; 1]; 1], [[0.0; 1]; 1]);
            minimal::Model.rk4_sensitivities(&mut mf, &[u[0]], &[], h, n, &mut af, &mut bf);
            rk4_sensitivities_generic(
                &minimal::Model,
                &mut mg,
                &[u[0]],
                &[],
                h,
                n,
                &mut ag,
                &mut bg,
            );
            assert_eq!(
                (mf, af, bf),
                (mg, ag, bg),
                "minimal, x0 {x0:?}, u {u:?}, n {n}"
            );
        }
    }
}

/// The compact pendulum (`Options::COMPACT`) computes what the full one does: its sensitivities
/// (the trait's generic recursion) equal the fused kernel's bit for bit, and its Hessians (the
/// trait's central differences of the Jacobian kernels) the symbolic kernels' to the
/// differences' accuracy: truncation `δ² |∂⁴| / 6` with `δ = 1e-5 (1 + |z|)` plus rounding
/// `ε |J| / δ ≈ 1e-11 |J|`, checked at `1e-6 (1 + |H| + |muᵀJ|)` (as `tsov-tests`' `hessian`).
/// Points within `1e-3` of the saturation kinks of `rate` (|ω| = 1) and `|ω| < 0.1` (the
/// `1e-6` regularisation of `speed` has a fourth derivative of order `l / |ω|⁵` there) are
/// not compared.
#[test]
fn compact_pendulum_equals_the_full_kernels() {
    use compact::pendulum::Model as Compact;
    let mut rng = Rng(0xC0_4AC7_5EED);
    let p = Model::DEFAULT_PARAMS;
    let mut compared = 0usize;
    for k in 0..300 {
        let x: [f64; NX] = [rng.uniform(-7.0, 7.0), rng.uniform(-3.0, 3.0)];
        let u: [f64; NU] = [rng.uniform(-2.0, 2.0)];
        for n in [1, 3] {
            let h = 0.7 / n as f64;
            let (mut xf, mut xc) = (x, x);
            let (mut af, mut bf) = ([[f64::NAN; NX]; NX], [[f64::NAN; NU]; NX]);
            let (mut ac, mut bc) = ([[f64::NAN; NX]; NX], [[f64::NAN; NU]; NX]);
            Model.rk4_sensitivities(&mut xf, &u, &p, h, n, &mut af, &mut bf);
            Compact.rk4_sensitivities(&mut xc, &u, &p, h, n, &mut ac, &mut bc);
            assert_eq!(
                (xf, af, bf),
                (xc, ac, bc),
                "point #{k}, x {x:?}, u {u:?}, n {n}"
            );
        }
        if (x[1].abs() - 1.0).abs() < 1e-3 || x[1].abs() < 0.1 {
            continue;
        }
        let mu: [f64; NX] = core::array::from_fn(|_| rng.uniform(-2.0, 2.0));
        let cy: [f64; NY] = core::array::from_fn(|_| rng.uniform(-2.0, 2.0));
        let ch: [f64; NH] = core::array::from_fn(|_| rng.uniform(-2.0, 2.0));
        let close = |what: &str, ex: f64, fd: f64, scale: f64| {
            assert!(
                (ex - fd).abs() <= 1e-6 * (1.0 + ex.abs() + scale),
                "point #{k} x {x:?} u {u:?}: {what}: symbolic {ex:e} vs compact {fd:e}"
            );
        };
        let (mut f, mut jx, mut ju) = ([0.0; NX], [[0.0; NX]; NX], [[0.0; NU]; NX]);
        Model.dynamics_jacobian(&x, &u, &p, &mut f, &mut jx, &mut ju);
        let gscale = (0..NX)
            .map(|a| (0..NX).map(|i| (mu[i] * jx[i][a]).abs()).sum::<f64>())
            .chain((0..NU).map(|a| (0..NX).map(|i| (mu[i] * ju[i][a]).abs()).sum::<f64>()))
            .fold(0.0, f64::max);
        let full = {
            let mut hs = ([[0.0; NX]; NX], [[0.0; NU]; NX], [[0.0; NU]; NU]);
            Model.dynamics_hessian(&x, &u, &p, &mu, &mut hs.0, &mut hs.1, &mut hs.2);
            hs
        };
        let comp = {
            let mut hs = ([[0.0; NX]; NX], [[0.0; NU]; NX], [[0.0; NU]; NU]);
            Compact.dynamics_hessian(&x, &u, &p, &mu, &mut hs.0, &mut hs.1, &mut hs.2);
            hs
        };
        for a in 0..NX {
            for b in 0..NX {
                close(
                    &format!("hxx[{a}][{b}]"),
                    full.0[a][b],
                    comp.0[a][b],
                    gscale,
                );
            }
            for b in 0..NU {
                close(
                    &format!("hxu[{a}][{b}]"),
                    full.1[a][b],
                    comp.1[a][b],
                    gscale,
                );
            }
        }
        for a in 0..NU {
            for b in 0..NU {
                close(
                    &format!("huu[{a}][{b}]"),
                    full.2[a][b],
                    comp.2[a][b],
                    gscale,
                );
            }
        }
        let (mut y, mut jy) = ([0.0; NY], [[0.0; NX]; NY]);
        Model.outputs_jacobian(&x, &p, &mut y, &mut jy);
        let (mut hc, mut jh) = ([0.0; NH], [[0.0; NX]; NH]);
        Model.constraints_jacobian(&x, &p, &mut hc, &mut jh);
        let row_scale = |c: &[f64], j: &[[f64; NX]]| {
            (0..NX)
                .map(|a| c.iter().zip(j).map(|(c, r)| (c * r[a]).abs()).sum::<f64>())
                .fold(0.0, f64::max)
        };
        let (sy, sh) = (row_scale(&cy, &jy), row_scale(&ch, &jh));
        let (mut hyf, mut hyc) = ([[0.0; NX]; NX], [[0.0; NX]; NX]);
        Model.outputs_hessian(&x, &p, &cy, &mut hyf);
        Compact.outputs_hessian(&x, &p, &cy, &mut hyc);
        let (mut hhf, mut hhc) = ([[0.0; NX]; NX], [[0.0; NX]; NX]);
        Model.constraints_hessian(&x, &p, &ch, &mut hhf);
        Compact.constraints_hessian(&x, &p, &ch, &mut hhc);
        for a in 0..NX {
            for b in 0..NX {
                close(&format!("outputs hxx[{a}][{b}]"), hyf[a][b], hyc[a][b], sy);
                close(
                    &format!("constraints hxx[{a}][{b}]"),
                    hhf[a][b],
                    hhc[a][b],
                    sh,
                );
            }
        }
        compared += 1;
    }
    assert!(compared >= 200, "only {compared} Hessian points compared");
}

/// Names that differ only in case stay apart (`M` is `M`, `m` is `M_1`; output `E` is
/// `output::E`, `e` is `output::E_1`), and the module computes what the interpreter computes,
/// with the built-in `pi`.
#[test]
fn names_differing_in_case_are_kept_apart() {
    use case_names::cart_pole as cp;
    assert_eq!((cp::M, cp::M_1), (1.0, 0.1));
    assert_eq!((cp::output::E, cp::output::E_1), (0, 1));
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/cart_pole.nmpc");
    let spec =
        tsov_model_spec::parse_file(std::path::Path::new(path)).unwrap_or_else(|e| panic!("{e}"));
    let ev = tsov_model_spec::Evaluator::new(&spec);
    let seed = 0x5eed_ca5e_u64;
    let mut rng = Rng(seed);
    for k in 0..50 {
        let x = [0.0; 4].map(|_| rng.uniform(-3.0, 3.0));
        let u = [rng.uniform(-80.0, 80.0)];
        let (mut f, mut y) = ([0.0; 4], [0.0; 3]);
        cp::Model.dynamics(&x, &u, &[], &mut f);
        cp::Model.outputs(&x, &[], &mut y);
        let (fi, yi) = (ev.dynamics(&x, &u, &[]), ev.outputs(&x, &[]));
        for (a, b) in f.iter().chain(&y).zip(fi.iter().chain(&yi)) {
            assert!(
                (a - b).abs() <= 1e-12 * (1.0 + b.abs()),
                "seed {seed:#x} point #{k} x = {x:?} u = {u:?}: generated {a:e} vs oracle {b:e}"
            );
        }
    }
}
