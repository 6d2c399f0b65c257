//! Differential test of the generated kernels: at seeded random points, the generated
//! `f`, outputs, constraints and every Jacobian agree with the spec interpreter
//! (`tsov_model_spec::eval`) and with two independent derivatives of the interpreter:
//! forward-mode dual numbers (exact up to rounding) and central differences.
//!
//! Points: a quarter anywhere in a wide box, a quarter near rest (|u|, |v|, |ω| ≤ 1e-3,
//! some exactly 0), a quarter near the target (distance log-uniform in [1e-4, 1e-1], some
//! exactly at it) and a quarter near rest *and* near the target, which is where the
//! regularisation of r, |V| and α_v matters.
//!
//! Set `TSOV_SEED` to replay a failure; every failure message prints the seed and point.
//!
//! Tolerances (`|a − b| <= tol · (1 + scale)`):
//! - generated vs interpreter values, and generated Jacobians vs dual numbers: `1e-9`,
//!   relative to the magnitude of the value (`scale = |a| + |b|`). Both sides evaluate the
//!   same expressions; they differ only by the `libm` crate (generated) vs the platform
//!   libm (`std`, interpreter) in `sin/cos/exp/atan2/sqrt`, ≤ 1 ulp each, amplified by the
//!   conditioning of the few dozen operations (V_e subtracts two O(1..1e6) terms), so 1e-9
//!   leaves a wide margin while any wrong term is off by O(1) (the worst ratio seen is
//!   printed).
//! - generated Jacobians vs central differences: step
//!   `h = max(1e-9, 1e-6 · min(1, 100 d, 100 s, 100 k))` with `d` the distance to the
//!   target, `s = hypot(u + ε, v)` the scale of the regularised velocity angle, and `k` the
//!   smallest of |u|, |v|, |ω| (the kinks of `|u| u`; 0.01 when one is exactly 0), and
//!   tolerance `1e-5` relative to `1 + |J| + |f|` (`f` the value of the differenced
//!   function). Truncation error is `h² |f'''| / 6`: away from the singular points
//!   `|f'''| = O(1e6)` at worst (the ε = 1e-3 regularisation of |V| has curvature scale
//!   1/ε), giving ≤ 2e-7; near the target α_h, α_v have `|f'''| ~ 1/d³` (and α_v
//!   `~ 1/s³` near ũ = v = 0), and the step shrinking with `d` and `s` keeps the error
//!   ≤ 1e-8 relative to `|J| ~ 1/d`. Across a kink of `|v| v` the central difference is
//!   off by at most `h K_y / M_y ≤ 6.7 h`, which `h ≤ 1e-4 k` (or 1e-8 at k = 0) keeps
//!   ≤ 7e-8. Rounding error is `ε |f| / h ≤ 2.2e-16 |f| / 1e-9 ≈ 2.2e-7 |f|`. So 1e-5 bounds
//!   every error term by a wide margin (the worst ratio seen is printed) while a wrong
//!   derivative is off by O(|J|).
//!   Rows of α_h and α_v exactly at the target (where atan2(0, 0) is not differentiable and
//!   the generated code returns the conventional 0) are compared with the dual numbers
//!   only, which follow the same convention.

// Index loops over (row, column) read as the matrix formulas they check.
#![allow(clippy::needless_range_loop)]

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tsov_generated::robotic_fish as fish;
use tsov_model_spec::eval::Evaluator;
use tsov_model_spec::spec::ModelSpec;
use tsov_reference::dual::{DUAL_WIDTH, Dual, dual_jacobian};
use tsov_reference::fd::{central_jacobian, central_jacobian_by};
use tsov_runtime::model::Model;

/// Which region a point was drawn from (for messages and for skipping the central
/// difference of non-differentiable rows).
#[derive(Clone, Copy, Debug, PartialEq)]
enum Region {
    Wide,
    NearRest,
    NearTarget,
    NearRestAndTarget,
}

struct Point {
    x: [f64; fish::NX],
    u: [f64; fish::NU],
    p: [f64; fish::NP],
    region: Region,
    /// Distance to the target.
    d: f64,
    /// Length scale of the regularised velocity, `hypot(u + ε, v)`.
    s: f64,
}

fn sample(rng: &mut ChaCha8Rng, k: usize) -> Point {
    use std::f64::consts::PI;
    let region = match k % 4 {
        0 => Region::Wide,
        1 => Region::NearRest,
        2 => Region::NearTarget,
        _ => Region::NearRestAndTarget,
    };
    let exact = (k / 4).is_multiple_of(4);
    let mut p = fish::Model::DEFAULT_PARAMS;
    let (xt, yt) = (rng.random_range(-10.0..10.0), rng.random_range(-10.0..10.0));
    p[fish::param::X_T] = xt;
    p[fish::param::Y_T] = yt;
    let mut x = [
        rng.random_range(-10.0..10.0),
        rng.random_range(-10.0..10.0),
        rng.random_range(-PI..PI),
        rng.random_range(-1.0..1.0),
        rng.random_range(-0.5..0.5),
        rng.random_range(-2.0..2.0),
    ];
    if matches!(region, Region::NearRest | Region::NearRestAndTarget) {
        for i in [fish::state::U, fish::state::V, fish::state::OMEGA] {
            x[i] = if exact {
                0.0
            } else {
                rng.random_range(-1e-3..1e-3)
            };
        }
    }
    if matches!(region, Region::NearTarget | Region::NearRestAndTarget) {
        if exact {
            x[fish::state::X] = xt;
            x[fish::state::Y] = yt;
        } else {
            let d = 10f64.powf(rng.random_range(-4.0..-1.0));
            let theta = rng.random_range(-PI..PI);
            x[fish::state::X] = xt - d * theta.cos();
            x[fish::state::Y] = yt - d * theta.sin();
        }
    }
    let lo = fish::Model::U_LO;
    let hi = fish::Model::U_HI;
    let u = [
        rng.random_range(lo[0]..=hi[0]),
        rng.random_range(lo[1]..=hi[1]),
    ];
    let d = (xt - x[fish::state::X]).hypot(yt - x[fish::state::Y]);
    let s = (x[fish::state::U] + fish::EPS).hypot(x[fish::state::V]);
    Point {
        x,
        u,
        p,
        region,
        d,
        s,
    }
}

struct Checker {
    seed: u64,
    compared: usize,
    /// Largest `|diff| / bound` seen per tolerance class, with what it was.
    worst: std::collections::BTreeMap<String, (f64, String)>,
}

impl Checker {
    /// Fails unless `|a - b| <= tol * (1 + scale)`, naming the quantity, both values, the
    /// tolerance, the seed and the point.
    #[allow(clippy::too_many_arguments)]
    fn close(&mut self, what: &str, k: usize, pt: &Point, a: f64, b: f64, tol: f64, scale: f64) {
        self.compared += 1;
        let err = (a - b).abs();
        let bound = tol * (1.0 + scale);
        let class = format!("tol {tol:e}");
        let ratio = err / bound;
        let entry = self.worst.entry(class).or_insert((0.0, String::new()));
        if ratio > entry.0 {
            *entry = (ratio, format!("{what} at point #{k} ({:?})", pt.region));
        }
        assert!(
            a.is_finite() && err <= bound,
            "seed {} point #{k} ({:?}, d = {:e}): {what}: generated {a:e} vs oracle {b:e}, \
             |diff| = {err:e} > {bound:e} (tol {tol:e})\n  x = {:?}\n  u = {:?}\n  p = {:?}",
            self.seed,
            pt.region,
            pt.d,
            pt.x,
            pt.u,
            pt.p
        );
    }
}

const TOL_VALUE: f64 = 1e-9;
const TOL_FD: f64 = 1e-5;
const POINTS: usize = 2000;

fn is_angle(name: &str) -> bool {
    name.starts_with("alpha")
}

fn wrap(a: f64) -> f64 {
    a.sin().atan2(a.cos())
}

fn seed() -> u64 {
    std::env::var("TSOV_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0x7507_f15e)
}

fn fish_spec() -> ModelSpec {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../",
        "fish/specs/robotic_fish.nmpc"
    );
    tsov_model_spec::parse_file(std::path::Path::new(path)).unwrap_or_else(|e| panic!("{e}"))
}

/// The generated kernels at one point: values and Jacobians.
struct Generated {
    f: [f64; fish::NX],
    jx: [[f64; fish::NX]; fish::NX],
    ju: [[f64; fish::NU]; fish::NX],
    y: [f64; fish::NY],
    jy: [[f64; fish::NX]; fish::NY],
    h: [f64; fish::NH],
    jh: [[f64; fish::NX]; fish::NH],
}

/// Evaluates every generated kernel at `pt`; each value kernel must equal the value its
/// Jacobian kernel returns.
fn generated(seed: u64, k: usize, pt: &Point) -> Generated {
    let model = fish::Model;
    let (x, u, p) = (&pt.x, &pt.u, &pt.p);
    let mut g = Generated {
        f: [0.0; fish::NX],
        jx: [[0.0; fish::NX]; fish::NX],
        ju: [[0.0; fish::NU]; fish::NX],
        y: [0.0; fish::NY],
        jy: [[0.0; fish::NX]; fish::NY],
        h: [0.0; fish::NH],
        jh: [[0.0; fish::NX]; fish::NH],
    };
    let (mut f2, mut y2, mut h2) = ([0.0; fish::NX], [0.0; fish::NY], [0.0; fish::NH]);
    model.dynamics(x, u, p, &mut g.f);
    model.dynamics_jacobian(x, u, p, &mut f2, &mut g.jx, &mut g.ju);
    model.outputs(x, p, &mut g.y);
    model.outputs_jacobian(x, p, &mut y2, &mut g.jy);
    model.constraints(x, p, &mut g.h);
    model.constraints_jacobian(x, p, &mut h2, &mut g.jh);
    let why = |what: &str| format!("seed {seed} point #{k}: {what} and {what}_jacobian disagree");
    assert_eq!(g.f, f2, "{}", why("dynamics"));
    assert_eq!(g.y, y2, "{}", why("outputs"));
    assert_eq!(g.h, h2, "{}", why("constraints"));
    g
}

/// Values: generated vs interpreter.
fn check_values(c: &mut Checker, ev: &Evaluator, k: usize, pt: &Point, g: &Generated) {
    let names = fish::Model::OUTPUT_NAMES;
    let (x, u, p) = (&pt.x, &pt.u, &pt.p);
    let rows = [
        ("f", ev.dynamics(x, u, p), g.f.to_vec()),
        ("y", ev.outputs(x, p), g.y.to_vec()),
        ("h", ev.constraints(x, p), g.h.to_vec()),
    ];
    for (kind, interpreted, generated) in rows {
        for (i, (a, b)) in generated.iter().zip(&interpreted).enumerate() {
            let what = if kind == "y" {
                format!("y[{}]", names[i])
            } else {
                format!("{kind}[{i}]")
            };
            c.close(&what, k, pt, *a, *b, TOL_VALUE, a.abs() + b.abs());
        }
    }
}

/// Exact derivatives: dual numbers through the interpreter, over `z = (x, u)`.
fn check_duals(c: &mut Checker, ev: &Evaluator, k: usize, pt: &Point, g: &Generated) {
    let names = fish::Model::OUTPUT_NAMES;
    let (x, u, p) = (&pt.x, &pt.u, &pt.p);
    let z: Vec<f64> = x.iter().chain(u).copied().collect();
    let pd: Vec<Dual<DUAL_WIDTH>> = p.iter().map(|&v| Dual::constant(v)).collect();
    let dual_f = dual_jacobian(&z, fish::NX, |zd| {
        ev.dynamics(&zd[..fish::NX], &zd[fish::NX..], &pd)
    });
    let dual_y = dual_jacobian(x, fish::NY, |xd| ev.outputs(xd, &pd));
    let dual_h = dual_jacobian(x, fish::NH, |xd| ev.constraints(xd, &pd));
    let mut close = |what: String, a: f64, d: f64| {
        c.close(&what, k, pt, a, d, TOL_VALUE, a.abs() + d.abs());
    };
    for j in 0..fish::NX {
        for i in 0..fish::NX {
            close(format!("jx[{i}][{j}] vs dual"), g.jx[i][j], dual_f[(i, j)]);
        }
        for i in 0..fish::NY {
            let what = format!("jy[{}][{j}] vs dual", names[i]);
            close(what, g.jy[i][j], dual_y[(i, j)]);
        }
        for i in 0..fish::NH {
            close(format!("jh[{i}][{j}] vs dual"), g.jh[i][j], dual_h[(i, j)]);
        }
    }
    for j in 0..fish::NU {
        for i in 0..fish::NX {
            let d = dual_f[(i, fish::NX + j)];
            close(format!("ju[{i}][{j}] vs dual"), g.ju[i][j], d);
        }
    }
}

/// Central differences on the interpreter (see the module docs for the step).
fn check_central(c: &mut Checker, ev: &Evaluator, k: usize, pt: &Point, g: &Generated) {
    let names = fish::Model::OUTPUT_NAMES;
    let (x, u, p) = (&pt.x, &pt.u, &pt.p);
    let z: Vec<f64> = x.iter().chain(u).copied().collect();
    let at_target = pt.d == 0.0;
    let kink = [fish::state::U, fish::state::V, fish::state::OMEGA]
        .iter()
        .map(|&i| x[i].abs())
        .fold(f64::INFINITY, f64::min);
    let kink_scale = if kink == 0.0 { 0.01 } else { 100.0 * kink };
    let d_scale = if at_target { 1.0 } else { 100.0 * pt.d };
    let step = (1e-6 * d_scale.min(100.0 * pt.s).min(kink_scale).min(1.0)).max(1e-9);
    let fd_f = central_jacobian(&z, step, |zz| {
        ev.dynamics(&zz[..fish::NX], &zz[fish::NX..], p)
    });
    // Angles are differenced modulo 2π: the two values may straddle the cut.
    let fd_y = central_jacobian_by(
        x,
        step,
        |xx| ev.outputs(xx, p),
        |i, plus, minus| {
            if is_angle(names[i]) {
                wrap(plus - minus)
            } else {
                plus - minus
            }
        },
    );
    let fd_h = central_jacobian(x, step, |xx| ev.constraints(xx, p));
    for j in 0..fish::NX + fish::NU {
        for i in 0..fish::NX {
            let (jac, what) = if j < fish::NX {
                (g.jx[i][j], format!("jx[{i}][{j}] vs central difference"))
            } else {
                let ju = j - fish::NX;
                (g.ju[i][ju], format!("ju[{i}][{ju}] vs central difference"))
            };
            let scale = jac.abs() + g.f[i].abs();
            c.close(&what, k, pt, jac, fd_f[(i, j)], TOL_FD, scale);
        }
        if j >= fish::NX {
            continue;
        }
        for i in 0..fish::NY {
            if at_target && is_angle(names[i]) {
                continue;
            }
            let what = format!("jy[{}][{j}] vs central difference", names[i]);
            let scale = g.jy[i][j].abs() + g.y[i].abs();
            c.close(&what, k, pt, g.jy[i][j], fd_y[(i, j)], TOL_FD, scale);
        }
        for i in 0..fish::NH {
            let what = format!("jh[{i}][{j}] vs central difference");
            let scale = g.jh[i][j].abs() + g.h[i].abs();
            c.close(&what, k, pt, g.jh[i][j], fd_h[(i, j)], TOL_FD, scale);
        }
    }
}

#[test]
fn generated_kernels_match_interpreter_and_derivatives() {
    let spec = fish_spec();
    let ev = Evaluator::new(&spec);
    let model = fish::Model;
    let seed = seed();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut c = Checker {
        seed,
        compared: 0,
        worst: Default::default(),
    };
    for k in 0..POINTS {
        let pt = sample(&mut rng, k);
        let (x, p) = (&pt.x, &pt.p);
        let g = generated(seed, k, &pt);
        check_values(&mut c, &ev, k, &pt, &g);
        check_duals(&mut c, &ev, k, &pt, &g);
        check_central(&mut c, &ev, k, &pt, &g);

        // Modes and weights: generated vs interpreter, exactly.
        for ctl in 0..spec.controllers.len() {
            for mode in 0..spec.modes.len() {
                assert_eq!(
                    model.next_mode(ctl, mode, x, p),
                    ev.next_mode(ctl, mode, x, p),
                    "seed {seed} point #{k}: next_mode({ctl}, {mode})"
                );
                c.compared += 1;
            }
        }
        if k == 0 {
            for mode in 0..spec.modes.len() {
                let (mut q, mut r, mut qt) = ([1.0; fish::NY], [1.0; fish::NU], [1.0; fish::NY]);
                model.weights(mode, p, &mut q, &mut r, &mut qt);
                let (qi, ri, qti) = ev.weights(mode, p);
                assert_eq!(
                    (q.to_vec(), r.to_vec(), qt.to_vec()),
                    (qi, ri, qti),
                    "weights of mode {mode}"
                );
            }
        }
    }
    // The guard against a vacuous pass: every point compared every entry.
    let per_point = fish::NX + fish::NY + fish::NH // values
        + fish::NX * (fish::NX + fish::NY + fish::NH) + fish::NU * fish::NX; // duals
    assert!(
        c.compared >= POINTS * per_point,
        "only {} comparisons made",
        c.compared
    );
    println!("seed {seed}: {} comparisons at {POINTS} points", c.compared);
    for (class, (ratio, what)) in &c.worst {
        println!("  {class}: worst |diff|/bound = {ratio:.2e} ({what})");
    }
}

/// The switch guard flips where the interpreter says it does: points on both sides of
/// |α_h| = η give the same next mode.
#[test]
fn switch_follows_interpreter_across_the_threshold() {
    let spec = fish_spec();
    let ev = Evaluator::new(&spec);
    let mut p = fish::Model::DEFAULT_PARAMS;
    p[fish::param::X_T] = 4.0;
    p[fish::param::Y_T] = 0.0;
    let eta = p[fish::param::ETA];
    let mut compared = 0;
    for k in -50..=50 {
        // Heading psi such that alpha_h = -psi (target straight ahead along +X).
        let psi = eta * (1.0 + f64::from(k) * 1e-3);
        let x = [0.0, 0.0, psi, 0.0, 0.0, 0.0];
        let m = fish::Model.next_mode(fish::controller::TSOV, fish::mode::STAGE1, &x, &p);
        assert_eq!(
            m,
            ev.next_mode(fish::controller::TSOV, fish::mode::STAGE1, &x, &p),
            "psi = {psi}"
        );
        // Exactly at the threshold (k = 0) rounding in atan2 decides; both sides agree above.
        if k != 0 {
            let expected = if psi.abs() < eta {
                fish::mode::STAGE2
            } else {
                fish::mode::STAGE1
            };
            assert_eq!(m, expected, "psi = {psi}");
        }
        compared += 1;
    }
    assert!(compared > 0);
}

/// The fused `rk4_sensitivities` kernel of a generated model against
/// `rk4_sensitivities_generic` (the trait default over `dynamics_tangent`) on the same model,
/// at the sampled points: the fused kernel performs the same operations per entry in the same
/// order, so the end state and every sensitivity must be equal (`==`: only the sign of a zero
/// may differ), for one, two and ten substeps.
fn fused_rk4_equals_generic<
    const NX: usize,
    const NU: usize,
    const NP: usize,
    const NY: usize,
    const NH: usize,
    M: Model<NX, NU, NP, NY, NH>,
>(
    model: &M,
    x0: &[f64; NX],
    u: &[f64; NU],
    p: &[f64; NP],
    what: &str,
) -> usize {
    let mut compared = 0;
    for n in [1, 2, 10] {
        let h = 1.0 / n as f64;
        let (mut xf, mut xg) = (*x0, *x0);
        // Garbage on entry: both must ignore it.
        let (mut af, mut bf) = ([[f64::NAN; NX]; NX], [[f64::NAN; NU]; NX]);
        let (mut ag, mut bg) = ([[7.0; NX]; NX], [[7.0; NU]; NX]);
        model.rk4_sensitivities(&mut xf, u, p, h, n, &mut af, &mut bf);
        tsov_runtime::integrator::rk4_sensitivities_generic(
            model, &mut xg, u, p, h, n, &mut ag, &mut bg,
        );
        assert_eq!(
            xf, xg,
            "{what}, {n} substeps: end state, x0 = {x0:?}, u = {u:?}"
        );
        for i in 0..NX {
            assert_eq!(
                af[i], ag[i],
                "{what}, {n} substeps: A row {i}, x0 = {x0:?}, u = {u:?}"
            );
            assert_eq!(
                bf[i], bg[i],
                "{what}, {n} substeps: B row {i}, x0 = {x0:?}, u = {u:?}"
            );
        }
        compared += NX * (1 + NX + NU);
    }
    compared
}

#[test]
fn fused_rk4_kernel_equals_the_generic_recursion() {
    use tsov_generated::robotic_fish_default as dflt;
    let seed = seed();
    println!("seed {seed:#x}");
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut compared = 0;
    for k in 0..200 {
        let pt = sample(&mut rng, k);
        compared += fused_rk4_equals_generic(&fish::Model, &pt.x, &pt.u, &pt.p, "robotic_fish");
        // The default spec's parameters (a water current on every other point, so the
        // kinematics' constant terms are exercised too).
        let mut p = dflt::Model::DEFAULT_PARAMS;
        p[dflt::param::X_T] = pt.p[fish::param::X_T];
        p[dflt::param::Y_T] = pt.p[fish::param::Y_T];
        if k % 2 == 1 {
            p[dflt::param::C_X] = rng.random_range(-0.05..0.05);
            p[dflt::param::C_Y] = rng.random_range(-0.05..0.05);
        }
        compared +=
            fused_rk4_equals_generic(&dflt::Model, &pt.x, &pt.u, &p, "robotic_fish_default");
    }
    assert!(compared > 0);
}

/// The beat spec's fused kernel (7 states with the tail phase, inputs `s`, `b`: 77 products
/// per stage of the 119 of its 17 `∂f/∂x` non-zeros over 7 columns) against the generic
/// recursion, bit for bit up to the sign of a zero, as the two fish specs above.
#[test]
fn fused_rk4_kernel_of_the_beat_spec_equals_the_generic_recursion() {
    use std::f64::consts::PI;
    use tsov_generated::robotic_fish_beat as beat;
    let seed = seed() ^ 0xbea7;
    println!("seed {seed:#x}");
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut compared = 0;
    for k in 0..200 {
        let pt = sample(&mut rng, k);
        let mut x = [0.0; beat::NX];
        x[..fish::NX].copy_from_slice(&pt.x);
        x[beat::state::THETA] = rng.random_range(0.0..2.0 * PI);
        let u = [rng.random_range(0.0..0.7), rng.random_range(-1.0..1.0)];
        let mut p = beat::Model::DEFAULT_PARAMS;
        p[beat::param::X_T] = pt.p[fish::param::X_T];
        p[beat::param::Y_T] = pt.p[fish::param::Y_T];
        if k % 2 == 1 {
            p[beat::param::C_X] = rng.random_range(-0.05..0.05);
            p[beat::param::C_Y] = rng.random_range(-0.05..0.05);
        }
        compared += fused_rk4_equals_generic(&beat::Model, &x, &u, &p, "robotic_fish_beat");
    }
    assert!(compared > 0);
}
