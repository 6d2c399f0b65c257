//! RK4 forward sensitivities against central differences, and the hand-written fish's
//! Jacobians against central differences (so the model used by the other tests is right).
// Matrix code reads best with explicit row/column counters.
#![allow(clippy::needless_range_loop)]

mod common;

use common::Rng;
use common::fish::Fish;
use tsov_runtime::Model;
use tsov_runtime::integrator::{Rk4, Sensitivities};

/// Central-difference step: truncation ~h²·|f'''| ≈ 1e-12, rounding ~1e-16/h ≈ 1e-10.
const H: f64 = 1e-6;
/// Tolerance relative to 1 + |value|: two orders above the difference error above.
const TOL: f64 = 1e-7;

fn random_state(rng: &mut Rng) -> [f64; 6] {
    // Speeds away from 0 where |u|u has a second-derivative kink that breaks the difference.
    let sign = |rng: &mut Rng| if rng.uniform() < 0.5 { -1.0 } else { 1.0 };
    [
        rng.range(-3.0, 3.0),
        rng.range(-3.0, 3.0),
        rng.range(-3.2, 3.2),
        rng.range(0.02, 0.3),
        sign(rng) * rng.range(0.01, 0.1),
        sign(rng) * rng.range(0.01, 0.3),
    ]
}

fn check(name: &str, seed: u64, analytic: f64, numeric: f64) {
    assert!(
        (analytic - numeric).abs() <= TOL * (1.0 + numeric.abs()),
        "{name} (seed {seed}): analytic {analytic:e} vs central difference {numeric:e}, tol {TOL:e}"
    );
}

#[test]
fn rk4_sensitivities_match_central_differences() {
    let seed = 0x5EED_0001;
    println!("seed {seed:#x}");
    let mut rng = Rng(seed);
    let p = [4.0, 0.0];
    let mut rk4 = Rk4::<6, 2>::default();
    for _ in 0..50 {
        let x0 = random_state(&mut rng);
        let u = [rng.range(0.0, 0.5), rng.range(-0.2, 0.2)];
        let mut x = x0;
        let mut sens = Sensitivities::default();
        rk4.integrate_with_sensitivities(&Fish, &mut x, &u, &p, 1.0, 10, &mut sens);
        let mut x_plain = x0;
        Rk4::integrate(&Fish, &mut x_plain, &u, &p, 1.0, 10);
        assert_eq!(
            x, x_plain,
            "integrate and integrate_with_sensitivities must agree exactly"
        );
        for j in 0..6 {
            let (mut xp, mut xm) = (x0, x0);
            xp[j] += H;
            xm[j] -= H;
            Rk4::integrate(&Fish, &mut xp, &u, &p, 1.0, 10);
            Rk4::integrate(&Fish, &mut xm, &u, &p, 1.0, 10);
            for i in 0..6 {
                check(
                    &format!("A[{i}][{j}]"),
                    seed,
                    sens.a[i][j],
                    (xp[i] - xm[i]) / (2.0 * H),
                );
            }
        }
        for j in 0..2 {
            let (mut up, mut um) = (u, u);
            up[j] += H;
            um[j] -= H;
            let (mut xp, mut xm) = (x0, x0);
            Rk4::integrate(&Fish, &mut xp, &up, &p, 1.0, 10);
            Rk4::integrate(&Fish, &mut xm, &um, &p, 1.0, 10);
            for i in 0..6 {
                check(
                    &format!("B[{i}][{j}]"),
                    seed,
                    sens.b[i][j],
                    (xp[i] - xm[i]) / (2.0 * H),
                );
            }
        }
    }
}

#[test]
fn one_rk4_substep_matches_hand_computation_on_linear_ode() {
    // ẋ = v, v̇ = u: RK4 is exact for this polynomial flow.
    use common::linear::DoubleIntegrator;
    let mut rk4 = Rk4::<2, 1>::default();
    let mut x = [1.0, 2.0];
    let mut sens = Sensitivities::default();
    rk4.integrate_with_sensitivities(
        &DoubleIntegrator,
        &mut x,
        &[3.0],
        &[0.0, 0.0],
        0.5,
        1,
        &mut sens,
    );
    assert!((x[0] - (1.0 + 2.0 * 0.5 + 0.5 * 3.0 * 0.25)).abs() < 1e-15);
    assert!((x[1] - (2.0 + 3.0 * 0.5)).abs() < 1e-15);
    assert_eq!(sens.a, [[1.0, 0.5], [0.0, 1.0]]);
    assert!((sens.b[0][0] - 0.125).abs() < 1e-15 && (sens.b[1][0] - 0.5).abs() < 1e-15);
}

#[test]
fn fish_jacobians_match_central_differences() {
    let seed = 0x5EED_0002;
    println!("seed {seed:#x}");
    let mut rng = Rng(seed);
    for _ in 0..100 {
        let x = random_state(&mut rng);
        let u = [rng.range(0.0, 0.5), rng.range(-0.2, 0.2)];
        let p = [rng.range(-5.0, 5.0), rng.range(-5.0, 5.0)];
        let (mut f, mut jx, mut ju) = ([0.0; 6], [[0.0; 6]; 6], [[0.0; 2]; 6]);
        Fish.dynamics_jacobian(&x, &u, &p, &mut f, &mut jx, &mut ju);
        let (mut y, mut jy) = ([0.0; 3], [[0.0; 6]; 3]);
        Fish.outputs_jacobian(&x, &p, &mut y, &mut jy);
        for j in 0..6 {
            let (mut xp, mut xm) = (x, x);
            xp[j] += H;
            xm[j] -= H;
            let (mut fp, mut fm, mut yp, mut ym) = ([0.0; 6], [0.0; 6], [0.0; 3], [0.0; 3]);
            Fish.dynamics(&xp, &u, &p, &mut fp);
            Fish.dynamics(&xm, &u, &p, &mut fm);
            Fish.outputs(&xp, &p, &mut yp);
            Fish.outputs(&xm, &p, &mut ym);
            for i in 0..6 {
                check(
                    &format!("df{i}/dx{j}"),
                    seed,
                    jx[i][j],
                    (fp[i] - fm[i]) / (2.0 * H),
                );
            }
            for i in 0..3 {
                check(
                    &format!("dy{i}/dx{j}"),
                    seed,
                    jy[i][j],
                    (yp[i] - ym[i]) / (2.0 * H),
                );
            }
        }
        for j in 0..2 {
            let (mut up, mut um) = (u, u);
            up[j] += H;
            um[j] -= H;
            let (mut fp, mut fm) = ([0.0; 6], [0.0; 6]);
            Fish.dynamics(&x, &up, &p, &mut fp);
            Fish.dynamics(&x, &um, &p, &mut fm);
            for i in 0..6 {
                check(
                    &format!("df{i}/du{j}"),
                    seed,
                    ju[i][j],
                    (fp[i] - fm[i]) / (2.0 * H),
                );
            }
        }
    }
}
