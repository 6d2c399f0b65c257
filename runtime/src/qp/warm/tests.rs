//! The warm shortcut against the dual method: warm solves on moved data give the cold
//! solves' solutions and multipliers, and a `NotConvex` problem is never solved.

use crate::qp::{DenseQp, QpSettings, QpStatus};

/// A seeded linear congruential generator: uniform in `[-1, 1)`.
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

/// A random SPD `H = BᵀB + 0.1 I` over the first `ND` variables (the rest separable with
/// curvature in `d`), box bounds `[-1, 1]` and plain rows `|a·z| ≤ 1.5`.
fn random_problem<const ND: usize, const N: usize, const M: usize, const NR: usize>(
    rng: &mut Lcg,
) -> DenseQp<ND, N, M, NR> {
    let mut qp = DenseQp::<ND, N, M, NR>::new();
    let mut b = [[0.0; ND]; ND];
    for row in b.iter_mut() {
        for v in row.iter_mut() {
            *v = rng.next();
        }
    }
    for i in 0..ND {
        for k in 0..ND {
            qp.data.h[i][k] = (0..ND).map(|m| b[m][i] * b[m][k]).sum::<f64>();
        }
    }
    for i in 0..N {
        qp.data.d[i] = if i < ND { 0.1 } else { 0.5 + rng.next().abs() };
        qp.data.g[i] = 3.0 * rng.next();
        qp.data.lb[i] = -1.0;
        qp.data.ub[i] = 1.0;
    }
    for r in 0..M {
        for k in 0..ND {
            qp.data.a[r][k] = rng.next();
        }
        qp.data.al[r] = -1.5;
        qp.data.au[r] = 1.5;
    }
    qp
}

/// A warm solve on slightly moved data (the SQP's situation) against a cold solve of the
/// same data: the shortcut over the previous bound set must give the dual method's
/// solution and multipliers, and be taken on some cases and refused on others (a
/// bound or row that became active, a multiplier that turned negative).
fn shortcut_matches<const ND: usize, const N: usize, const M: usize, const NR: usize>(seed: u64) {
    let (taken, refused, _) = warm_matches_cold::<ND, N, M, NR>(seed, random_problem);
    println!("seed {seed:#x}: shortcut taken {taken}, refused {refused}");
    assert!(
        taken > 50 && refused > 20,
        "seed {seed:#x}: shortcut taken {taken}, refused {refused}"
    );
}

/// 400 warm solves on slightly moved data against cold solves of the same data (same
/// solution and multipliers), from problems of `problem`: returns the warm solves the
/// shortcut took on a bound-only previous set, the others, and the ones it took with a
/// row in the solution's set (the dual method never ends with a row active after no
/// iteration: its start holds bounds only).
fn warm_matches_cold<const ND: usize, const N: usize, const M: usize, const NR: usize>(
    seed: u64,
    problem: fn(&mut Lcg) -> DenseQp<ND, N, M, NR>,
) -> (usize, usize, usize) {
    let mut rng = Lcg(seed);
    let (mut taken, mut refused, mut taken_rows) = (0, 0, 0);
    for case in 0..400 {
        let mut warm = problem(&mut rng);
        assert_eq!(warm.solve(&QpSettings::default()), QpStatus::Solved);
        let scale = [1e-6, 1e-2, 1.0, 30.0][case % 4];
        for i in 0..N {
            warm.data.g[i] += scale * rng.next();
        }
        for i in 0..ND {
            for k in 0..=i {
                let v = 1e-3 * scale.min(1.0) * rng.next();
                warm.data.h[i][k] += v;
                warm.data.h[k][i] = warm.data.h[i][k];
            }
        }
        let mut cold = warm.clone();
        cold.cold_start();
        let prev_rows = warm.prev_active[..warm.prev_nact]
            .iter()
            .any(|&id| id >= 2 * N);
        assert_eq!(warm.solve(&QpSettings::default()), QpStatus::Solved);
        assert_eq!(cold.solve(&QpSettings::default()), QpStatus::Solved);
        if warm.iterations == 0 && warm.prev_nact > 0 && !prev_rows {
            taken += 1;
        } else {
            refused += 1;
        }
        let rows_now = warm.active[..warm.nact].iter().any(|&id| id >= 2 * N);
        if warm.iterations == 0 && rows_now {
            taken_rows += 1;
        }
        for i in 0..N {
            let (a, b) = (warm.z[i], cold.z[i]);
            assert!(
                (a - b).abs() <= 1e-10 * (1.0 + b.abs()),
                "seed {seed:#x} case {case}: z[{i}] warm {a:e} cold {b:e}"
            );
            let (a, b) = (warm.lam_box[i], cold.lam_box[i]);
            assert!(
                (a - b).abs() <= 1e-9 * (1.0 + b.abs()),
                "seed {seed:#x} case {case}: lam_box[{i}] warm {a:e} cold {b:e}"
            );
        }
        for r in 0..M {
            let (a, b) = (warm.lam_rows[r], cold.lam_rows[r]);
            assert!(
                (a - b).abs() <= 1e-9 * (1.0 + b.abs()),
                "seed {seed:#x} case {case}: lam_rows[{r}] warm {a:e} cold {b:e}"
            );
        }
        assert!(
            (warm.objective - cold.objective).abs() <= 1e-10 * (1.0 + cold.objective.abs()),
            "seed {seed:#x} case {case}: objective"
        );
    }
    (taken, refused, taken_rows)
}

/// The paper fish's shape: `ND` dense moves in `[-1, 1]`, then one slack per row
/// (`s ≥ 0`, cost `l1 s + l2 s²`) relaxing both sides of its row
/// `lo − s ≤ a·z_D ≤ hi + s`, every fourth slack fixed at 0 (a hard row), the bounds
/// tight enough that rows are active at most solutions.
fn random_elastic_problem<const ND: usize, const N: usize, const M: usize, const NR: usize>(
    rng: &mut Lcg,
) -> DenseQp<ND, N, M, NR> {
    let mut qp = random_problem::<ND, N, M, NR>(rng);
    for i in ND..N {
        qp.data.d[i] = 0.2 + 2.0 * rng.next().abs();
        qp.data.g[i] = 0.5 + rng.next().abs();
        qp.data.lb[i] = 0.0;
        qp.data.ub[i] = if i % 4 == 0 { 0.0 } else { f64::INFINITY };
    }
    for r in 0..M {
        if ND + r < N {
            qp.data.a_col[r] = ND + r;
            qp.data.a_val[r] = 1.0;
        }
        qp.data.al[r] = -0.3 - 0.5 * rng.next().abs();
        qp.data.au[r] = 0.3 + 0.5 * rng.next().abs();
    }
    qp
}

#[test]
fn previous_row_set_shortcut_matches_the_dual_method() {
    // Elastic rows (the paper fish's), and plain rows with separable variables.
    for seed in [0x5EED_0C03, 0x5EED_0C04] {
        let (taken, refused, rows) =
            warm_matches_cold::<6, 16, 10, 136>(seed, random_elastic_problem);
        println!("seed {seed:#x}: taken {taken} (bounds), {rows} (with rows), refused {refused}");
        assert!(
            rows > 50,
            "seed {seed:#x}: shortcut taken with rows only {rows} times"
        );
    }
    let (_, _, rows) = warm_matches_cold::<6, 10, 4, 55>(0x5EED_0C05, random_problem);
    println!("seed 0x5eed0c05: {rows} with rows");
    assert!(
        rows > 20,
        "seed 0x5eed0c05: shortcut taken with rows only {rows} times"
    );
}

#[test]
fn previous_bound_set_shortcut_matches_the_dual_method() {
    // Dense box QP (the default fish's shape) and a structured one with separable
    // variables and rows (the paper fish's shape).
    shortcut_matches::<12, 12, 0, 78>(0x5EED_0C01);
    shortcut_matches::<6, 10, 4, 55>(0x5EED_0C02);
}

#[test]
fn a_not_convex_failure_keeps_the_warm_set() {
    // The controller's regularisation retry: an indefinite Hessian fails, the same data
    // with a definite one is solved warm from the set before the failure (the shortcut
    // with the `cholesky`-first order), to the cold solution.
    let seed = 0x5EED_0C06;
    let mut rng = Lcg(seed);
    let (mut warm_hits, mut cases) = (0, 0);
    for case in 0..100 {
        let mut qp = random_elastic_problem::<6, 16, 10, 136>(&mut rng);
        assert_eq!(qp.solve(&QpSettings::default()), QpStatus::Solved);
        let d0 = qp.data.d[0];
        qp.data.d[0] = -1e3;
        assert_eq!(
            qp.solve(&QpSettings::default()),
            QpStatus::NotConvex,
            "seed {seed:#x} case {case}"
        );
        assert_eq!(qp.objective, 0.0);
        qp.data.d[0] = d0;
        for g in qp.data.g.iter_mut() {
            *g += 1e-3 * rng.next();
        }
        let mut cold = qp.clone();
        cold.cold_start();
        assert_eq!(qp.solve(&QpSettings::default()), QpStatus::Solved);
        assert_eq!(cold.solve(&QpSettings::default()), QpStatus::Solved);
        cases += 1;
        if qp.iterations == 0 && qp.active[..qp.nact].iter().any(|&id| id >= 2 * 16) {
            warm_hits += 1;
        }
        for i in 0..16 {
            let (a, b) = (qp.z[i], cold.z[i]);
            assert!(
                (a - b).abs() <= 1e-10 * (1.0 + b.abs()),
                "seed {seed:#x} case {case}: z[{i}] warm {a:e} cold {b:e}"
            );
        }
        for r in 0..10 {
            let (a, b) = (qp.lam_rows[r], cold.lam_rows[r]);
            assert!(
                (a - b).abs() <= 1e-9 * (1.0 + b.abs()),
                "seed {seed:#x} case {case}: lam_rows[{r}] warm {a:e} cold {b:e}"
            );
        }
    }
    assert!(
        warm_hits > 30,
        "seed {seed:#x}: warm after NotConvex only {warm_hits} of {cases}"
    );
}

#[test]
fn shortcut_never_hides_a_singular_separable_variable() {
    // Variable 1 is separable and held at its lower bound; then its curvature vanishes.
    let mut qp = DenseQp::<1, 2, 0, 3>::new();
    qp.data.h = [[1.0]];
    qp.data.d = [0.0, 1.0];
    qp.data.g = [-0.5, 5.0];
    qp.data.lb = [-1.0, -1.0];
    qp.data.ub = [1.0, 1.0];
    assert_eq!(qp.solve(&QpSettings::default()), QpStatus::Solved);
    assert_eq!((qp.z[0], qp.z[1]), (0.5, -1.0));
    qp.data.d = [0.0, 0.0];
    assert_eq!(qp.solve(&QpSettings::default()), QpStatus::NotConvex);
}

#[test]
fn shortcut_never_hides_an_indefinite_hessian() {
    // z0 free at 0.5, z1 at its lower bound with multiplier 4.
    let mut qp = DenseQp::<2, 2, 0, 3>::new();
    qp.data.h = [[1.0, 0.0], [0.0, 1.0]];
    qp.data.g = [-0.5, 5.0];
    qp.data.lb = [-1.0, -1.0];
    qp.data.ub = [1.0, 1.0];
    assert_eq!(qp.solve(&QpSettings::default()), QpStatus::Solved);
    assert_eq!((qp.z[0], qp.z[1]), (0.5, -1.0));
    // Indefinite (eigenvalues 3 and −1) while the free block [1] is definite; a KKT point
    // on the previous set exists (z0 = 2.5 violates its bound, so move g too: z0 = 0.5).
    qp.data.h = [[1.0, 2.0], [2.0, 1.0]];
    qp.data.g = [1.5, 5.0];
    assert_eq!(qp.solve(&QpSettings::default()), QpStatus::NotConvex);
}
