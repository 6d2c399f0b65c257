//! The dense QP against hand-solvable problems and random SPD problems checked by their KKT
//! conditions (seeded; the seed is printed).
// Matrix code reads best with explicit row/column counters.
#![allow(clippy::needless_range_loop)]

mod common;

use common::Rng;
use tsov_runtime::qp::{DenseQp, QpSettings, QpStatus};

fn solve<const N: usize, const M: usize>(qp: &mut DenseQp<N, M>) -> QpStatus {
    qp.solve(&QpSettings::default())
}

fn assert_close(name: &str, got: f64, want: f64, tol: f64) {
    assert!(
        (got - want).abs() <= tol,
        "{name}: got {got:e}, want {want:e}, tol {tol:e}"
    );
}

#[test]
fn unconstrained_minimiser() {
    let mut qp = DenseQp::<2, 0>::new();
    qp.data.h = [[2.0, 1.0], [1.0, 2.0]];
    qp.data.g = [-1.0, -1.0];
    assert_eq!(solve(&mut qp), QpStatus::Solved);
    // H z = -g: z = [1/3, 1/3].
    assert_close("z0", qp.z[0], 1.0 / 3.0, 1e-15);
    assert_close("z1", qp.z[1], 1.0 / 3.0, 1e-15);
    assert_close("objective", qp.objective, -1.0 / 3.0, 1e-15);
}

#[test]
fn box_bounds_active_on_both_sides() {
    let mut qp = DenseQp::<2, 0>::new();
    qp.data.h = [[1.0, 0.0], [0.0, 1.0]];
    qp.data.g = [-2.0, 3.0];
    qp.data.lb = [-1.0, -1.0];
    qp.data.ub = [1.0, 1.0];
    assert_eq!(solve(&mut qp), QpStatus::Solved);
    assert_close("z0", qp.z[0], 1.0, 1e-15);
    assert_close("z1", qp.z[1], -1.0, 1e-15);
    // H z + g = λ: λ0 = 1 - 2 = -1 (upper active), λ1 = -1 + 3 = 2 (lower active).
    assert_close("lam0", qp.lam_box[0], -1.0, 1e-14);
    assert_close("lam1", qp.lam_box[1], 2.0, 1e-14);
}

#[test]
fn one_general_row() {
    // min ½|z|² s.t. z0 + z1 >= 1: z = (½, ½), λ = ½.
    let mut qp = DenseQp::<2, 1>::new();
    qp.data.h = [[1.0, 0.0], [0.0, 1.0]];
    qp.data.a = [[1.0, 1.0]];
    qp.data.al = [1.0];
    assert_eq!(solve(&mut qp), QpStatus::Solved);
    assert_close("z0", qp.z[0], 0.5, 1e-15);
    assert_close("z1", qp.z[1], 0.5, 1e-15);
    assert_close("lam", qp.lam_rows[0], 0.5, 1e-15);
}

#[test]
fn equality_through_equal_bounds_and_degenerate_rows() {
    // z0 fixed at 0.25 by lb = ub; the same row twice (degenerate) with z0 + z1 <= 0.
    let mut qp = DenseQp::<2, 2>::new();
    qp.data.h = [[1.0, 0.0], [0.0, 1.0]];
    qp.data.g = [0.0, -1.0];
    qp.data.lb = [0.25, f64::NEG_INFINITY];
    qp.data.ub = [0.25, f64::INFINITY];
    qp.data.a = [[1.0, 1.0], [1.0, 1.0]];
    qp.data.au = [0.0, 0.0];
    assert_eq!(solve(&mut qp), QpStatus::Solved);
    assert_close("z0", qp.z[0], 0.25, 1e-15);
    assert_close("z1", qp.z[1], -0.25, 1e-15);
}

#[test]
fn infeasible_indefinite_and_non_finite_are_statuses() {
    let mut qp = DenseQp::<1, 2>::new();
    qp.data.h = [[1.0]];
    qp.data.a = [[1.0], [1.0]];
    qp.data.al = [1.0, f64::NEG_INFINITY];
    qp.data.au = [f64::INFINITY, 0.0];
    assert_eq!(solve(&mut qp), QpStatus::Infeasible);

    let mut qp = DenseQp::<2, 0>::new();
    qp.data.h = [[1.0, 2.0], [2.0, 1.0]];
    assert_eq!(solve(&mut qp), QpStatus::NotConvex);

    let mut qp = DenseQp::<2, 0>::new();
    qp.data.h = [[1.0, 0.0], [0.0, 1.0]];
    qp.data.g = [f64::NAN, 0.0];
    assert_eq!(solve(&mut qp), QpStatus::NonFinite);

    let mut qp = DenseQp::<2, 0>::new();
    qp.data.h = [[1.0, 0.0], [0.0, 1.0]];
    qp.data.lb = [1.0, 0.0];
    qp.data.ub = [0.0, 0.0];
    assert_eq!(solve(&mut qp), QpStatus::Infeasible);
}

/// Checks the KKT conditions of a solved QP with code independent of the solver.
fn check_kkt<const N: usize, const M: usize>(qp: &DenseQp<N, M>, seed: u64, case: usize) {
    let d = &qp.data;
    let z = &qp.z;
    let scale = 1.0 + d.g.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let tol = 1e-9 * scale;
    let ctx = |what: &str| format!("seed {seed:#x} case {case}: {what}");
    // Stationarity H z + g - λ_box - Aᵀ λ_rows = 0.
    for i in 0..N {
        let mut r = d.g[i] - qp.lam_box[i];
        for k in 0..N {
            r += d.h[i.max(k)][i.min(k)] * z[k];
        }
        for (row, lam) in d.a.iter().zip(&qp.lam_rows) {
            r -= row[i] * lam;
        }
        assert!(
            r.abs() <= tol,
            "{}",
            ctx(&format!("stationarity row {i}: {r:e} > {tol:e}"))
        );
    }
    // Primal feasibility, dual sign and complementarity.
    let feas = 1e-10;
    for i in 0..N {
        assert!(
            z[i] >= d.lb[i] - feas && z[i] <= d.ub[i] + feas,
            "{}",
            ctx("bounds")
        );
        let lam = qp.lam_box[i];
        if lam > tol {
            assert!(
                (z[i] - d.lb[i]).abs() <= feas,
                "{}",
                ctx("lower complementarity")
            );
        } else if lam < -tol {
            assert!(
                (z[i] - d.ub[i]).abs() <= feas,
                "{}",
                ctx("upper complementarity")
            );
        }
    }
    for (r, row) in d.a.iter().enumerate() {
        let az: f64 = row.iter().zip(z).map(|(a, b)| a * b).sum();
        assert!(
            az >= d.al[r] - feas && az <= d.au[r] + feas,
            "{}",
            ctx(&format!("row {r} feasibility"))
        );
        let lam = qp.lam_rows[r];
        if lam > tol {
            assert!(
                (az - d.al[r]).abs() <= feas,
                "{}",
                ctx("row lower complementarity")
            );
        } else if lam < -tol {
            assert!(
                (az - d.au[r]).abs() <= feas,
                "{}",
                ctx("row upper complementarity")
            );
        }
    }
}

fn random_qp<const N: usize, const M: usize>(rng: &mut Rng) -> DenseQp<N, M> {
    let mut qp = DenseQp::<N, M>::new();
    // H = BᵀB + 0.1 I: SPD with condition number up to ~1e3.
    let mut b = [[0.0; N]; N];
    for row in b.iter_mut() {
        for v in row.iter_mut() {
            *v = rng.range(-1.0, 1.0);
        }
    }
    for i in 0..N {
        for j in 0..N {
            qp.data.h[i][j] =
                (0..N).map(|k| b[k][i] * b[k][j]).sum::<f64>() + if i == j { 0.1 } else { 0.0 };
        }
        qp.data.g[i] = rng.range(-10.0, 10.0);
    }
    // Bounds and rows around a random feasible point so the problem is feasible.
    let z0: [f64; N] = core::array::from_fn(|_| rng.range(-1.0, 1.0));
    for i in 0..N {
        let c = rng.uniform();
        if c < 0.7 {
            qp.data.lb[i] = z0[i] - rng.range(0.0, 1.0);
        }
        if c > 0.3 {
            qp.data.ub[i] = z0[i] + rng.range(0.0, 1.0);
        }
    }
    for r in 0..M {
        for v in qp.data.a[r].iter_mut() {
            *v = rng.range(-1.0, 1.0);
        }
        let az: f64 = qp.data.a[r].iter().zip(&z0).map(|(a, b)| a * b).sum();
        let c = rng.uniform();
        if c < 0.6 {
            qp.data.al[r] = az - rng.range(0.0, 0.5);
        }
        if c > 0.4 {
            qp.data.au[r] = az + rng.range(0.0, 0.5);
        }
    }
    qp
}

#[test]
fn random_spd_problems_satisfy_kkt() {
    let seed = 0x5EED_0003;
    println!("seed {seed:#x}");
    let mut rng = Rng(seed);
    let mut active_total = 0;
    for case in 0..300 {
        let mut qp = random_qp::<10, 12>(&mut rng);
        assert_eq!(
            solve(&mut qp),
            QpStatus::Solved,
            "seed {seed:#x} case {case}"
        );
        check_kkt(&qp, seed, case);
        active_total += qp.active_count();
        // Warm start on the same data reproduces the solution without more work.
        let (z, iters) = (qp.z, qp.iterations);
        assert_eq!(solve(&mut qp), QpStatus::Solved);
        assert!(
            qp.iterations <= iters,
            "warm start took {} > {iters}",
            qp.iterations
        );
        for i in 0..10 {
            assert!(
                (qp.z[i] - z[i]).abs() <= 1e-10,
                "warm-started solution differs"
            );
        }
    }
    // The generator must actually exercise the active set (guard against vacuous passes).
    assert!(
        active_total > 300,
        "only {active_total} active constraints over 300 problems"
    );
}

#[test]
fn random_larger_problems_satisfy_kkt() {
    let seed = 0x5EED_0004;
    println!("seed {seed:#x}");
    let mut rng = Rng(seed);
    for case in 0..100 {
        let mut qp = random_qp::<25, 30>(&mut rng);
        assert_eq!(
            solve(&mut qp),
            QpStatus::Solved,
            "seed {seed:#x} case {case}"
        );
        check_kkt(&qp, seed, case);
    }
}
