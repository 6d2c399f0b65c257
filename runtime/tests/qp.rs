//! The dense QP against hand-solvable problems and random SPD problems checked by their KKT
//! conditions (seeded; the seed is printed).
// Matrix code reads best with explicit row/column counters.
#![allow(clippy::needless_range_loop)]

mod common;

use common::Rng;
use tsov_runtime::qp::{DenseQp, QpData, QpSettings, QpStatus};

fn solve<const ND: usize, const N: usize, const M: usize, const NR: usize>(
    qp: &mut DenseQp<ND, N, M, NR>,
) -> QpStatus {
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
    let mut qp = DenseQp::<2, 2, 0, 3>::new();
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
    let mut qp = DenseQp::<2, 2, 0, 3>::new();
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
    let mut qp = DenseQp::<2, 2, 1, 3>::new();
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
    let mut qp = DenseQp::<2, 2, 2, 3>::new();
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
    let mut qp = DenseQp::<1, 1, 2, 1>::new();
    qp.data.h = [[1.0]];
    qp.data.a = [[1.0], [1.0]];
    qp.data.al = [1.0, f64::NEG_INFINITY];
    qp.data.au = [f64::INFINITY, 0.0];
    assert_eq!(solve(&mut qp), QpStatus::Infeasible);

    let mut qp = DenseQp::<2, 2, 0, 3>::new();
    qp.data.h = [[1.0, 2.0], [2.0, 1.0]];
    assert_eq!(solve(&mut qp), QpStatus::NotConvex);

    let mut qp = DenseQp::<2, 2, 0, 3>::new();
    qp.data.h = [[1.0, 0.0], [0.0, 1.0]];
    qp.data.g = [f64::NAN, 0.0];
    assert_eq!(solve(&mut qp), QpStatus::NonFinite);

    let mut qp = DenseQp::<2, 2, 0, 3>::new();
    qp.data.h = [[1.0, 0.0], [0.0, 1.0]];
    qp.data.lb = [1.0, 0.0];
    qp.data.ub = [0.0, 0.0];
    assert_eq!(solve(&mut qp), QpStatus::Infeasible);
}

/// Checks the KKT conditions of a solved QP with code independent of the solver.
/// Entry `(i, k)` of the full Hessian of `d` (see the `qp` module docs).
fn full_h<const ND: usize, const N: usize, const M: usize>(
    d: &QpData<ND, N, M>,
    i: usize,
    k: usize,
) -> f64 {
    let dense = if i < ND && k < ND {
        d.h[i.max(k)][i.min(k)]
    } else {
        0.0
    };
    if i == k { dense + d.d[i] } else { dense }
}

/// The linear forms of row `r`'s lower side (`≥ al_r`) and upper side (`≤ au_r`): the dense
/// part plus, resp. minus, the extra entry (see the `qp` module docs).
fn full_rows<const ND: usize, const N: usize, const M: usize>(
    d: &QpData<ND, N, M>,
    r: usize,
) -> ([f64; N], [f64; N]) {
    let mut lo = [0.0; N];
    lo[..ND].copy_from_slice(&d.a[r]);
    let mut hi = lo;
    if d.a_val[r] != 0.0 {
        lo[d.a_col[r]] += d.a_val[r];
        hi[d.a_col[r]] -= d.a_val[r];
    }
    (lo, hi)
}

fn check_kkt<const ND: usize, const N: usize, const M: usize, const NR: usize>(
    qp: &DenseQp<ND, N, M, NR>,
    seed: u64,
    case: usize,
) {
    let d = &qp.data;
    let rows: Vec<([f64; N], [f64; N])> = (0..M).map(|r| full_rows(d, r)).collect();
    let z = &qp.z;
    let scale = 1.0 + d.g.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let tol = 1e-9 * scale;
    let ctx = |what: &str| format!("seed {seed:#x} case {case}: {what}");
    // Stationarity H z + g - λ_box - Aᵀ λ_rows = 0.
    for i in 0..N {
        let mut r = d.g[i] - qp.lam_box[i];
        for k in 0..N {
            r += full_h(d, i, k) * z[k];
        }
        // A positive multiplier acts on the lower side's form, a negative one on the upper
        // side's (at most one side of a row is active in these problems).
        for ((lo, hi), &lam) in rows.iter().zip(&qp.lam_rows) {
            r -= if lam >= 0.0 { lo[i] * lam } else { hi[i] * lam };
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
    for (r, (lo, hi)) in rows.iter().enumerate() {
        let az_lo: f64 = lo.iter().zip(z).map(|(a, b)| a * b).sum();
        let az_hi: f64 = hi.iter().zip(z).map(|(a, b)| a * b).sum();
        assert!(
            az_lo >= d.al[r] - feas && az_hi <= d.au[r] + feas,
            "{}",
            ctx(&format!("row {r} feasibility"))
        );
        let lam = qp.lam_rows[r];
        if lam > tol {
            assert!(
                (az_lo - d.al[r]).abs() <= feas,
                "{}",
                ctx("row lower complementarity")
            );
        } else if lam < -tol {
            assert!(
                (az_hi - d.au[r]).abs() <= feas,
                "{}",
                ctx("row upper complementarity")
            );
        }
    }
}

fn random_qp<const N: usize, const M: usize, const NR: usize>(
    rng: &mut Rng,
) -> DenseQp<N, N, M, NR> {
    let mut qp = DenseQp::<N, N, M, NR>::new();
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
        let mut qp = random_qp::<10, 12, 55>(&mut rng);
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
        let mut qp = random_qp::<25, 30, 325>(&mut rng);
        assert_eq!(
            solve(&mut qp),
            QpStatus::Solved,
            "seed {seed:#x} case {case}"
        );
        check_kkt(&qp, seed, case);
    }
}

/// A random QP with the controller's structure: a dense block of `ND` variables, `N − ND`
/// separable "slacks" (own curvature, most with `s ≥ 0` and a positive linear cost, some with
/// random bounds or fixed at 0), and rows over the dense block, most relaxed by a slack
/// `s ≥ 0` (extra entry `c > 0`), one- or two-sided like the controller's. Feasible by
/// construction (bounds and rows around a random point).
fn random_structured_qp<const ND: usize, const N: usize, const M: usize, const NR: usize>(
    rng: &mut Rng,
) -> DenseQp<ND, N, M, NR> {
    let mut qp = DenseQp::<ND, N, M, NR>::new();
    let mut b = [[0.0; ND]; ND];
    for row in b.iter_mut() {
        for v in row.iter_mut() {
            *v = rng.range(-1.0, 1.0);
        }
    }
    for i in 0..ND {
        for j in 0..ND {
            qp.data.h[i][j] = (0..ND).map(|k| b[k][i] * b[k][j]).sum::<f64>();
        }
        qp.data.d[i] = rng.range(0.05, 0.2);
        qp.data.g[i] = rng.range(-10.0, 10.0);
    }
    let z0: [f64; N] = core::array::from_fn(|i| {
        if i < ND {
            rng.range(-1.0, 1.0)
        } else {
            rng.range(0.0, 1.0)
        }
    });
    for i in 0..ND {
        if rng.uniform() < 0.5 {
            qp.data.lb[i] = z0[i] - rng.range(0.0, 1.0);
            qp.data.ub[i] = z0[i] + rng.range(0.0, 1.0);
        }
    }
    for i in ND..N {
        qp.data.d[i] = rng.range(0.01, 2.0);
        let c = rng.uniform();
        if c < 0.7 {
            // A slack: s ≥ 0, penalty l1 s.
            qp.data.lb[i] = 0.0;
            qp.data.g[i] = rng.range(0.1, 5.0);
        } else if c < 0.85 {
            qp.data.lb[i] = z0[i] - rng.range(0.0, 1.0);
            qp.data.ub[i] = z0[i] + rng.range(0.0, 1.0);
            qp.data.g[i] = rng.range(-3.0, 3.0);
        } else {
            // A hard constraint's slack, fixed at 0 (z0 is moved there too).
            qp.data.lb[i] = 0.0;
            qp.data.ub[i] = 0.0;
        }
    }
    let mut z0 = z0;
    for i in ND..N {
        if qp.data.ub[i] == 0.0 {
            z0[i] = 0.0;
        }
    }
    for r in 0..M {
        for v in qp.data.a[r].iter_mut() {
            *v = rng.range(-1.0, 1.0);
        }
        // The extra entry relaxes the row (c > 0 on a variable ≥ 0), as the controller's
        // slacks do; mostly 1, sometimes another positive value.
        let j = ND + (rng.uniform() * (N - ND) as f64) as usize % (N - ND).max(1);
        if N > ND && qp.data.lb[j] >= 0.0 && rng.uniform() < 0.9 {
            qp.data.a_col[r] = j;
            qp.data.a_val[r] = if rng.uniform() < 0.7 {
                1.0
            } else {
                rng.range(0.2, 2.0)
            };
        }
        // The interval contains the dense part at z0 (so z0 is feasible whatever its
        // relaxation) and al ≤ au, as the controller's lo < hi: both sides of a row are then
        // never active together, where lam_rows could not tell them apart.
        let az = qp.data.a[r]
            .iter()
            .zip(&z0)
            .map(|(a, b)| a * b)
            .sum::<f64>();
        let c = rng.uniform();
        if c < 0.5 {
            qp.data.au[r] = az + rng.range(0.0, 0.3);
        } else if c < 0.8 {
            qp.data.al[r] = az - rng.range(0.0, 0.3);
        } else {
            qp.data.al[r] = az - rng.range(0.0, 0.3);
            qp.data.au[r] = az + rng.range(0.0, 0.3);
        }
    }
    qp
}

/// The minimiser by brute force, independent of the solver: every assignment of each bound
/// and row to {inactive, lower, upper} is solved as an equality-constrained QP (dense KKT
/// system, Gaussian elimination with partial pivoting), and the one that is primal and dual
/// feasible is the unique minimiser of the strictly convex QP. `None` if no assignment is
/// (e.g. only degenerate ones exist).
fn brute_force_minimiser<const ND: usize, const N: usize, const M: usize>(
    d: &QpData<ND, N, M>,
) -> Option<Vec<f64>> {
    // Constraints as nᵀ z ≥ b.
    let mut cons: Vec<(usize, Vec<f64>, f64)> = Vec::new(); // (variable or N + row, normal, bound)
    for i in 0..N {
        let mut e = vec![0.0; N];
        e[i] = 1.0;
        if d.lb[i].is_finite() {
            cons.push((i, e.clone(), d.lb[i]));
        }
        if d.ub[i].is_finite() {
            cons.push((i, e.iter().map(|v| -v).collect(), -d.ub[i]));
        }
    }
    for r in 0..M {
        let (lo, hi) = full_rows(d, r);
        if d.al[r].is_finite() {
            cons.push((N + r, lo.to_vec(), d.al[r]));
        }
        if d.au[r].is_finite() {
            cons.push((N + r, hi.iter().map(|v| -v).collect(), -d.au[r]));
        }
    }
    let nc = cons.len();
    assert!(nc <= 20, "brute force over {nc} constraints");
    let feasible = |z: &[f64]| {
        cons.iter().all(|(_, n, b)| {
            n.iter().zip(z).map(|(a, x)| a * x).sum::<f64>() >= b - 1e-9 * (1.0 + b.abs())
        })
    };
    for mask in 0u32..(1 << nc) {
        let act: Vec<usize> = (0..nc).filter(|&c| mask & (1 << c) != 0).collect();
        // Both sides of one bound together are dependent, and both sides of one row together
        // would need c·s = (al − au)/2 ≤ 0, i.e. s = 0 and al = au in these problems: skip.
        if act.windows(2).any(|w| cons[w[0]].0 == cons[w[1]].0) {
            continue;
        }
        let na = act.len();
        if na > N {
            continue;
        }
        // [H −Nᵀ; N 0] [z; λ] = [−g; b].
        let dim = N + na;
        let mut k = vec![vec![0.0; dim + 1]; dim];
        for i in 0..N {
            for j in 0..N {
                k[i][j] = full_h(d, i, j);
            }
            for (c, &a) in act.iter().enumerate() {
                k[i][N + c] = -cons[a].1[i];
                k[N + c][i] = cons[a].1[i];
            }
            k[i][dim] = -d.g[i];
        }
        for (c, &a) in act.iter().enumerate() {
            k[N + c][dim] = cons[a].2;
        }
        let mut singular = false;
        for col in 0..dim {
            let piv = (col..dim)
                .max_by(|&a, &b| k[a][col].abs().total_cmp(&k[b][col].abs()))
                .unwrap();
            if k[piv][col].abs() < 1e-10 {
                singular = true;
                break;
            }
            k.swap(col, piv);
            for r in 0..dim {
                if r != col {
                    let f = k[r][col] / k[col][col];
                    if f != 0.0 {
                        for c in col..=dim {
                            k[r][c] -= f * k[col][c];
                        }
                    }
                }
            }
        }
        if singular {
            continue;
        }
        let sol: Vec<f64> = (0..dim).map(|r| k[r][dim] / k[r][r]).collect();
        let (z, lam) = sol.split_at(N);
        if lam.iter().all(|&l| l >= -1e-9) && feasible(z) {
            return Some(z.to_vec());
        }
    }
    None
}

#[test]
fn structured_problems_match_brute_force() {
    let seed = 0x5EED_0005;
    println!("seed {seed:#x}");
    let mut rng = Rng(seed);
    let mut compared = 0;
    let mut started_active = 0;
    for case in 0..300 {
        let mut qp = random_structured_qp::<2, 5, 4, 15>(&mut rng);
        if brute_force_constraints(&qp.data) > 16 {
            continue;
        }
        assert_eq!(
            solve(&mut qp),
            QpStatus::Solved,
            "seed {seed:#x} case {case}"
        );
        check_kkt(&qp, seed, case);
        started_active += qp.active_count();
        let Some(want) = brute_force_minimiser(&qp.data) else {
            continue;
        };
        for i in 0..5 {
            assert!(
                (qp.z[i] - want[i]).abs() <= 1e-9 * (1.0 + want[i].abs()),
                "seed {seed:#x} case {case}: z[{i}] = {:e}, brute force {:e}, tol 1e-9 relative",
                qp.z[i],
                want[i]
            );
        }
        compared += 1;
    }
    // Guards against a vacuous pass: most problems compared, with active constraints.
    assert!(compared >= 150, "only {compared} problems compared");
    assert!(
        started_active >= 300,
        "only {started_active} active constraints"
    );
}

/// Finite bounds and row sides of `d` (the brute force is exponential in this).
fn brute_force_constraints<const ND: usize, const N: usize, const M: usize>(
    d: &QpData<ND, N, M>,
) -> usize {
    let f = |v: &f64| v.is_finite() as usize;
    d.lb.iter()
        .chain(&d.ub)
        .chain(&d.al)
        .chain(&d.au)
        .map(f)
        .sum()
}

#[test]
fn structured_problems_equal_their_dense_expansion() {
    // The same QP stored with its structure and fully dense (ND = N) must give the same
    // solution: the structured paths (extra entries, diagonal curvature) against the dense ones.
    let seed = 0x5EED_0006;
    println!("seed {seed:#x}");
    let mut rng = Rng(seed);
    let mut active = 0;
    for case in 0..200 {
        let mut qp = random_structured_qp::<10, 25, 30, 325>(&mut rng);
        let mut dense = DenseQp::<25, 25, 60, 325>::new();
        for i in 0..25 {
            for k in 0..=i {
                dense.data.h[i][k] = full_h(&qp.data, i, k);
            }
        }
        // The dense expansion has plain rows: each elastic row becomes its two sides.
        for r in 0..30 {
            let (lo, hi) = full_rows(&qp.data, r);
            dense.data.a[2 * r] = lo;
            dense.data.al[2 * r] = qp.data.al[r];
            dense.data.a[2 * r + 1] = hi;
            dense.data.au[2 * r + 1] = qp.data.au[r];
        }
        dense.data.g = qp.data.g;
        dense.data.lb = qp.data.lb;
        dense.data.ub = qp.data.ub;
        assert_eq!(
            solve(&mut qp),
            QpStatus::Solved,
            "seed {seed:#x} case {case}"
        );
        assert_eq!(
            solve(&mut dense),
            QpStatus::Solved,
            "seed {seed:#x} case {case}"
        );
        check_kkt(&qp, seed, case);
        active += qp.active_count();
        for i in 0..25 {
            assert!(
                (qp.z[i] - dense.z[i]).abs() <= 1e-9 * (1.0 + dense.z[i].abs()),
                "seed {seed:#x} case {case}: z[{i}] structured {:e}, dense {:e}, tol 1e-9",
                qp.z[i],
                dense.z[i]
            );
        }
        // A warm start on the same data reproduces the solution.
        let z = qp.z;
        assert_eq!(solve(&mut qp), QpStatus::Solved);
        for i in 0..25 {
            assert!(
                (qp.z[i] - z[i]).abs() <= 1e-10 * (1.0 + z[i].abs()),
                "seed {seed:#x} case {case}: warm-started z[{i}] {:e} vs {:e}",
                qp.z[i],
                z[i]
            );
        }
    }
    assert!(active > 2000, "only {active} active constraints");
}
