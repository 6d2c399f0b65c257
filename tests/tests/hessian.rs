//! The exact-Hessian path: the generated second-derivative kernels against central
//! differences of the generated first-derivative kernels, the generated stage congruence
//! kernel against the dense `Tᵀ H T` of the checked second derivatives (for an RK4 tangent),
//! the fused tangent-congruence kernel and the vector-Jacobian product against the kernels
//! they replace (bit for bit), and the controller's exact
//! Lagrangian Hessian (second-order adjoint of RK4) against its forward-difference Hessian.
//!
//! Kernel points (seeded, `TSOV_SEED` replays) are drawn away from the non-smooth points of
//! the fish (`|u| u` at zero speed, `atan2` at the target): speeds `0.05 ≤ |·| ≤ 1`, target
//! 0.5–10 m away. There every third derivative is O(1e3) at most, so with a central step
//! `δ = 1e-5 (1 + |z|)` the truncation error is `δ² |f''''| / 6 ≈ 1e-8` and rounding
//! `ε |J| / δ ≈ 2e-11 |J|`; the tolerance `1e-6 (1 + |H| + |J|)` is far above both while a
//! wrong or missing second derivative is off by O(|H|).
//!
//! The end-to-end check compares the exact reduced Hessian, at warm-started closed-loop points
//! with the QP's multipliers, with central differences of the exact Lagrangian gradient
//! (`δ = 1e-6 (1 + |w|)`) to `1e-6` of the Hessian's largest entry, and with the controller's
//! forward-difference Hessian (`δ = 5e-7 (1 + |w|)`, an O(δ) error, largest near the target
//! where the third derivatives grow as `1/d³`) to `1e-3`. The central differences' error
//! shrinks as `δ²`, so at these steps it is their truncation error, not a wrong second
//! derivative, that the tolerance has to absorb; the test prints the worst cases.

// Index loops over (row, column) read as the matrix formulas they check.
#![allow(clippy::needless_range_loop)]

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tsov_reference::fd::{Step, central_jacobian};
use tsov_runtime::Model;

fn seed() -> u64 {
    std::env::var("TSOV_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0x5eed_4e55)
}

fn close(a: f64, b: f64, scale: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * (1.0 + scale)
}

macro_rules! kernel_test {
    ($name:ident, $module:ident) => {
        #[test]
        fn $name() {
            use tsov_generated::$module::{Model as M, NH, NU, NX, NY};
            let seed = seed();
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let m = M;
            let speed = |rng: &mut ChaCha8Rng| {
                let s: f64 = rng.random_range(0.05..1.0);
                if rng.random_bool(0.5) { s } else { -s }
            };
            for k in 0..200 {
                let mut p = M::DEFAULT_PARAMS;
                let mut x = [0.0; NX];
                x[0] = rng.random_range(-5.0..5.0);
                x[1] = rng.random_range(-5.0..5.0);
                x[2] = rng.random_range(-3.0..3.0);
                for v in x.iter_mut().skip(3) {
                    *v = speed(&mut rng);
                }
                if let Some((ix, iy)) = M::TARGET {
                    let r: f64 = rng.random_range(0.5..10.0);
                    let a: f64 = rng.random_range(-3.2..3.2);
                    p[ix] = x[0] + r * a.cos();
                    p[iy] = x[1] + r * a.sin();
                }
                let mut u = [0.0; NU];
                for (j, v) in u.iter_mut().enumerate() {
                    *v = rng.random_range(M::U_LO[j]..M::U_HI[j]);
                }
                let mut mu = [0.0; NX];
                for v in mu.iter_mut() {
                    *v = rng.random_range(-2.0..2.0);
                }
                let mut cy = [0.0; NY];
                for v in cy.iter_mut() {
                    *v = rng.random_range(-2.0..2.0);
                }
                let mut ch = [0.0; NH];
                for v in ch.iter_mut() {
                    *v = rng.random_range(-2.0..2.0);
                }
                let ctx = format!("seed {seed} point {k}: x {x:?} u {u:?} p {p:?}");

                // Dynamics: H[a][b] = ∂/∂z_b (muᵀ ∂f/∂z_a), z = (x, u).
                let (mut hxx, mut hxu, mut huu) = ([[0.0; NX]; NX], [[0.0; NU]; NX], [[0.0; NU]; NU]);
                m.dynamics_hessian(&x, &u, &p, &mu, &mut hxx, &mut hxu, &mut huu);
                let jac = |x: &[f64; NX], u: &[f64; NU]| {
                    let (mut f, mut jx, mut ju) = ([0.0; NX], [[0.0; NX]; NX], [[0.0; NU]; NX]);
                    m.dynamics_jacobian(x, u, &p, &mut f, &mut jx, &mut ju);
                    // muᵀ ∂f/∂z as one row.
                    let mut g = vec![0.0; NX + NU];
                    for i in 0..NX {
                        for a in 0..NX {
                            g[a] += mu[i] * jx[i][a];
                        }
                        for a in 0..NU {
                            g[NX + a] += mu[i] * ju[i][a];
                        }
                    }
                    g
                };
                let gscale = jac(&x, &u).iter().fold(0.0f64, |s, v| s.max(v.abs()));
                let z: Vec<f64> = x.iter().chain(&u).copied().collect();
                let cd = central_jacobian(&z, Step::Relative(1e-5), |zz| {
                    let (xz, uz) = zz.split_at(NX);
                    jac(xz.try_into().unwrap(), uz.try_into().unwrap())
                });
                for b in 0..NX + NU {
                    for a in 0..NX + NU {
                        let fd = cd[(a, b)];
                        let ex = match (a < NX, b < NX) {
                            (true, true) => hxx[a][b],
                            (true, false) => hxu[a][b - NX],
                            (false, true) => hxu[b][a - NX],
                            (false, false) => huu[a - NX][b - NX],
                        };
                        assert!(
                            close(ex, fd, ex.abs() + gscale, 1e-6),
                            "dynamics_hessian[{a}][{b}] = {ex:e}, central difference {fd:e}; {ctx}"
                        );
                    }
                }

                // The stage congruence kernel: acc + Tᵀ H T with H the (just checked) dense
                // dynamics Hessian, for a tangent of the RK4 recursion (the kernel's contract:
                // inert columns `e_j`, zeros where no dependency path exists), here the
                // sensitivities of one substep of random length from the point, and a random
                // accumulator.
                let (mut ta, mut tb) = ([[0.0; NX]; NX], [[0.0; NU]; NX]);
                let mut xr = x;
                m.rk4_sensitivities(&mut xr, &u, &p, rng.random_range(0.05..0.5), 1, &mut ta, &mut tb);
                let (mut axx, mut axu, mut auu) = ([[0.0; NX]; NX], [[0.0; NU]; NX], [[0.0; NU]; NU]);
                for r in 0..NX {
                    for c in 0..NX {
                        axx[r][c] = rng.random_range(-1.0..1.0);
                    }
                    for c in 0..NU {
                        axu[r][c] = rng.random_range(-1.0..1.0);
                    }
                }
                for r in 0..NU {
                    for c in 0..NU {
                        auu[r][c] = rng.random_range(-1.0..1.0);
                    }
                }
                let (axx0, axu0, auu0) = (axx, axu, auu);
                m.dynamics_hessian_congruence(
                    &x, &u, &p, &mu, &ta, &tb, &mut axx, &mut axu, &mut auu,
                );
                // T as a dense (NX + NU) × (NX + NU) matrix, H likewise.
                let tz = |i: usize, d: usize| -> f64 {
                    match (i < NX, d < NX) {
                        (true, true) => ta[i][d],
                        (true, false) => tb[i][d - NX],
                        (false, true) => 0.0,
                        (false, false) => f64::from(u8::from(i == d)),
                    }
                };
                let hz = |a: usize, b: usize| -> f64 {
                    match (a < NX, b < NX) {
                        (true, true) => hxx[a][b],
                        (true, false) => hxu[a][b - NX],
                        (false, true) => hxu[b][a - NX],
                        (false, false) => huu[a - NX][b - NX],
                    }
                };
                let hscale = (0..NX + NU)
                    .flat_map(|a| (0..NX + NU).map(move |b| (a, b)))
                    .fold(0.0f64, |s, (a, b)| s.max(hz(a, b).abs()));
                for r in 0..NX + NU {
                    for c in 0..NX + NU {
                        let mut want = 0.0;
                        for a in 0..NX + NU {
                            for b in 0..NX + NU {
                                want += tz(a, r) * hz(a, b) * tz(b, c);
                            }
                        }
                        let (got, base) = match (r < NX, c < NX) {
                            (true, true) => (axx[r][c], axx0[r][c]),
                            (true, false) => (axu[r][c - NX], axu0[r][c - NX]),
                            // The ux block is not a separate output (the xu block's transpose).
                            (false, true) => continue,
                            (false, false) => (auu[r - NX][c - NX], auu0[r - NX][c - NX]),
                        };
                        // Sums of ≤ 64 products of O(4 |H|): rounding ~1e-14 of the scale.
                        assert!(
                            close(got - base, want, 16.0 * hscale, 1e-12),
                            "dynamics_hessian_congruence[{r}][{c}] adds {:e}, dense Tᵀ H T {want:e}; {ctx}",
                            got - base
                        );
                    }
                }

                // The fused stage kernel is the congruence and tangent kernels, bit for bit.
                let (mut fd, mut fda, mut fdb) = ([0.0; NX], [[0.0; NX]; NX], [[0.0; NU]; NX]);
                let (mut fxx, mut fxu, mut fuu) = (axx0, axu0, auu0);
                m.dynamics_tangent_congruence(
                    &x, &u, &p, &mu, &ta, &tb, &mut fd, &mut fda, &mut fdb, &mut fxx, &mut fxu,
                    &mut fuu,
                );
                let (mut gd, mut gda, mut gdb) = ([0.0; NX], [[0.0; NX]; NX], [[0.0; NU]; NX]);
                m.dynamics_tangent(&x, &u, &p, &mut gd, &ta, &tb, &mut gda, &mut gdb);
                assert_eq!((fxx, fxu, fuu), (axx, axu, auu), "dynamics_tangent_congruence; {ctx}");
                assert_eq!((fd, fda, fdb), (gd, gda, gdb), "dynamics_tangent_congruence; {ctx}");

                // The vector-Jacobian product is the dense (∂f/∂x)ᵀ mu, summed in row order.
                let (mut vd, mut vbar) = ([0.0; NX], [0.0; NX]);
                m.dynamics_vjp(&x, &u, &p, &mu, &mut vd, &mut vbar);
                let (mut f, mut jx, mut ju) = ([0.0; NX], [[0.0; NX]; NX], [[0.0; NU]; NX]);
                m.dynamics_jacobian(&x, &u, &p, &mut f, &mut jx, &mut ju);
                assert_eq!(vd, f, "dynamics_vjp xdot; {ctx}");
                for l in 0..NX {
                    let mut want = 0.0;
                    for i in 0..NX {
                        want += jx[i][l] * mu[i];
                    }
                    assert_eq!(vbar[l], want, "dynamics_vjp[{l}]; {ctx}");
                }

                // Outputs and constraints: Σ_i c_i ∂²(row i)/∂x².
                let mut hy = [[0.0; NX]; NX];
                m.outputs_hessian(&x, &p, &cy, &mut hy);
                let mut hh = [[0.0; NX]; NX];
                m.constraints_hessian(&x, &p, &ch, &mut hh);
                let grad_y = |x: &[f64; NX]| {
                    let (mut y, mut jy) = ([0.0; NY], [[0.0; NX]; NY]);
                    m.outputs_jacobian(x, &p, &mut y, &mut jy);
                    let mut g = [0.0; NX];
                    for i in 0..NY {
                        for a in 0..NX {
                            g[a] += cy[i] * jy[i][a];
                        }
                    }
                    g
                };
                let grad_h = |x: &[f64; NX]| {
                    let (mut h, mut jh) = ([0.0; NH], [[0.0; NX]; NH]);
                    m.constraints_jacobian(x, &p, &mut h, &mut jh);
                    let mut g = [0.0; NX];
                    for (c, row) in ch.iter().zip(&jh) {
                        for a in 0..NX {
                            g[a] += c * row[a];
                        }
                    }
                    g
                };
                let sy = grad_y(&x).iter().fold(0.0f64, |s, v| s.max(v.abs()));
                let sh = grad_h(&x).iter().fold(0.0f64, |s, v| s.max(v.abs()));
                let step = Step::Relative(1e-5);
                let fd_y = central_jacobian(&x, step, |xx| grad_y(xx.try_into().unwrap()).to_vec());
                let fd_h = central_jacobian(&x, step, |xx| grad_h(xx.try_into().unwrap()).to_vec());
                for b in 0..NX {
                    for a in 0..NX {
                        let fy = fd_y[(a, b)];
                        assert!(
                            close(hy[a][b], fy, hy[a][b].abs() + sy, 1e-6),
                            "outputs_hessian[{a}][{b}] = {:e}, central difference {fy:e}; {ctx}",
                            hy[a][b]
                        );
                        let fh = fd_h[(a, b)];
                        assert!(
                            close(hh[a][b], fh, hh[a][b].abs() + sh, 1e-6),
                            "constraints_hessian[{a}][{b}] = {:e}, central difference {fh:e}; {ctx}",
                            hh[a][b]
                        );
                    }
                }
            }
        }
    };
}

kernel_test!(
    paper_second_derivative_kernels_match_central_differences,
    robotic_fish
);
kernel_test!(
    default_second_derivative_kernels_match_central_differences,
    robotic_fish_default
);

/// The largest absolute entry.
fn max_abs<const K: usize>(h: &[[f64; K]; K]) -> f64 {
    h.iter().flatten().fold(0.0f64, |s, v| s.max(v.abs()))
}

macro_rules! end_to_end {
    ($name:ident, $module:ident) => {
        #[test]
        fn $name() {
            use tsov_generated::$module::{Controller, NW, NX};
            let mut worst_fd = 0.0f64;
            let mut worst_cd = 0.0f64;
            let mut checked = 0;
            for (t, target) in [[4.0, -4.0], [-4.0, 4.0], [0.5, 0.3]].iter().enumerate() {
                let mut ctl = Controller::new();
                ctl.set_target(target[0], target[1]).unwrap();
                let mut x = [0.0; NX];
                for step in 0..12 {
                    let s = ctl.step(&x).unwrap();
                    if step % 3 == 2 {
                        let x0 = *ctl.inspect().initial_state();
                        let w = *ctl.inspect().controls();
                        let lam = ctl.inspect().qp().lam_rows;
                        let exact = ctl.inspect_mut().lagrangian_hessian(&x0, &w, &lam, true);
                        let exact = exact.expect("exact Hessian available");
                        let fd = ctl.inspect_mut().lagrangian_hessian(&x0, &w, &lam, false).unwrap();
                        // Central differences of the exact Lagrangian gradient.
                        let grad = |ctl: &mut Controller, w: &[f64; NW]| {
                            ctl.inspect_mut().evaluate(&x0, w);
                            ctl.inspect().lagrangian_gradient_at(&lam)
                        };
                        let cd = central_jacobian(&w, Step::Relative(1e-6), |ws| {
                            grad(&mut ctl, ws.try_into().unwrap()).to_vec()
                        });
                        ctl.inspect_mut().evaluate(&x0, &w);
                        let scale = max_abs(&exact);
                        for a in 0..NW {
                            for b in 0..NW {
                                assert!(
                                    (exact[a][b] - exact[b][a]).abs() <= 1e-12 * scale,
                                    "exact Hessian not symmetric at [{a}][{b}]"
                                );
                                let e_fd = (exact[a][b] - fd[a][b]).abs() / scale;
                                let e_cd = (exact[a][b] - 0.5 * (cd[(a, b)] + cd[(b, a)])).abs() / scale;
                                worst_fd = worst_fd.max(e_fd);
                                worst_cd = worst_cd.max(e_cd);
                                assert!(
                                    e_fd <= 1e-3 && e_cd <= 1e-6,
                                    "target {t} step {step}: H[{a}][{b}] exact {:e}, forward \
                                     difference {:e}, central difference {:e} (scale {scale:e}, \
                                     status {:?})",
                                    exact[a][b],
                                    fd[a][b],
                                    cd[(a, b)],
                                    s.status
                                );
                            }
                        }
                        checked += 1;
                    }
                    let u = s.u;
                    tsov_runtime::integrator::Rk4::integrate(
                        ctl.model(),
                        &mut x,
                        &u,
                        ctl.params(),
                        1.0,
                        20,
                    );
                }
            }
            println!(
                "{}: {checked} points, worst |exact − forward difference| / max|H| = {worst_fd:e}, \
                 against central differences {worst_cd:e}",
                stringify!($module)
            );
            assert!(checked >= 9);
        }
    };
}

end_to_end!(
    paper_exact_hessian_matches_the_difference_hessian,
    robotic_fish
);
end_to_end!(
    default_exact_hessian_matches_the_difference_hessian,
    robotic_fish_default
);
