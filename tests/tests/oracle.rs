//! The reference crate's oracle pieces on the paper's fish spec (`fish/specs/robotic_fish.nmpc`):
//! the dual-number Jacobians of the spec adapter against central differences, and the KKT
//! checker on reference optima (which must pass) and on perturbed points (which must fail).

use tsov_reference::fd::central_jacobian;
use tsov_reference::kkt::check_kkt;
use tsov_reference::spec_ocp::SpecOcp;
use tsov_reference::{ReferenceOcp, ReferenceSettings, ReferenceStatus, solve};

fn fish() -> SpecOcp {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../fish/specs/robotic_fish.nmpc"
    );
    SpecOcp::load(path).expect("the fish spec parses")
}

/// The fish spec: duals against central differences at rest (u = v = ω = 0, where |u|u
/// and the regularised |V| and α_v are delicate), near rest and at a generic state.
#[test]
fn fish_duals_match_central_differences() {
    let ocp = fish();
    let p = ocp.params_with_target(4.0, -1.0);
    let points: [[f64; 8]; 4] = [
        [0.0; 8],
        [0.1, -0.2, 0.3, 1e-4, -2e-4, 3e-4, 0.25, 0.05],
        [1.0, 2.0, -2.5, 0.12, 0.03, -0.2, 0.4, -0.15],
        [3.9, -0.9, 0.7, 0.01, -0.004, 0.05, 0.0, 0.2],
    ];
    for z in points {
        let (x, u) = (&z[..6], &z[6..]);
        let (ja, jb) = ocp.dynamics_jacobians(x, u, &p);
        // h = 1e-7 at rest: the |u|u terms have a second-derivative jump at 0, so the
        // central difference there errs by ~h (exact for the odd |u|u: 0).
        let fd = central_jacobian(&z, 1e-7, |zz| ocp.dynamics(&zz[..6], &zz[6..], &p));
        assert!((&ja - fd.columns(0, 6)).amax() < 1e-6, "∂f/∂x at {z:?}");
        assert!((&jb - fd.columns(6, 2)).amax() < 1e-6, "∂f/∂u at {z:?}");
        let jy = ocp.outputs_jacobian(x, &p);
        let fdy = central_jacobian(x, 1e-7, |xx| ocp.outputs(xx, &p));
        let scale = 1.0 + fdy.amax();
        assert!(
            (&jy - &fdy).amax() < 1e-5 * scale,
            "∂y/∂x at {z:?}:\n{jy}\n{fdy}"
        );
        let jh = ocp.constraints_jacobian(x, &p);
        let fdh = central_jacobian(x, 1e-7, |xx| ocp.constraints(xx, &p));
        assert!(
            (&jh - &fdh).amax() < 1e-5 * (1.0 + fdh.amax()),
            "∂h/∂x at {z:?}"
        );
        assert!(
            ja.iter()
                .chain(jb.iter())
                .chain(jy.iter())
                .all(|v| v.is_finite())
        );
    }
}

/// The reference optimum satisfies KKT; the same point moved by 1e-3 does not.
fn optimum_passes_and_perturbation_fails(x0: &[f64], target: (f64, f64), mode: &str) {
    let ocp = fish();
    let p = ocp.params_with_target(target.0, target.1);
    let mode = ocp.mode_index(mode).expect("mode exists");
    let sol = solve(
        &ocp,
        x0,
        &p,
        mode,
        &[0.0; 10],
        &ReferenceSettings::default(),
    );
    assert_eq!(sol.status, ReferenceStatus::Solved, "{sol:?}");
    let rep = check_kkt(ocp.spec(), x0, &p, mode, &sol.w);
    // Tolerances: FD noise is ~1e-8 (see DEFAULT_FD_STEP) and the reference stops at
    // ‖Δw‖ ≤ 1e-10; 1e-6 relative to the gradient (absolute when it is small) leaves two
    // orders of magnitude for the NNLS fit and still fails a 1e-3 perturbation.
    let tol = 1e-6 * rep.gradient_norm.max(1.0);
    assert!(rep.stationarity < tol, "{rep:?}");
    assert!(rep.complementarity < tol, "{rep:?}");
    assert!(rep.feasibility <= 0.0, "{rep:?}");
    assert!(
        (rep.cost - sol.cost).abs() < 1e-9 * (1.0 + sol.cost),
        "{rep:?} vs {}",
        sol.cost
    );
    // Perturb a free component (not at a bound) by 1e-3, staying in the box.
    let (lo, hi) = ([0.0, -0.2], [0.5, 0.2]);
    let i = (0..10)
        .find(|&i| sol.w[i] > lo[i % 2] + 2e-3 && sol.w[i] < hi[i % 2] - 2e-3)
        .unwrap_or(1);
    let mut w = sol.w.clone();
    w[i] = (w[i] + 1e-3).min(hi[i % 2]);
    if w[i] == sol.w[i] {
        w[i] -= 1e-3;
    }
    let bad = check_kkt(ocp.spec(), x0, &p, mode, &w);
    assert!(
        bad.residual() > 10.0 * tol && bad.residual() > 1e3 * rep.residual(),
        "a perturbed point must fail: {bad:?} (optimum {rep:?})"
    );
}

#[test]
fn fish_from_rest_stage1() {
    optimum_passes_and_perturbation_fails(&[0.0; 6], (4.0, 0.0), "stage1");
}

#[test]
fn fish_turning_stage1() {
    optimum_passes_and_perturbation_fails(&[0.0, 0.0, 0.3, 0.05, 0.0, 0.0], (2.0, 3.0), "stage1");
}

#[test]
fn fish_fast_near_target_violates_the_velocity_bound() {
    // Moving at 0.1 m/s half a metre from the target: V_e < 0 at first, soft penalty active.
    let x0 = [3.5, 0.0, 0.0, 0.1, 0.0, 0.0];
    let ocp = fish();
    let p = ocp.params_with_target(4.0, 0.0);
    let mode = ocp.mode_index("stage2").expect("mode");
    let sol = solve(
        &ocp,
        &x0,
        &p,
        mode,
        &[0.0; 10],
        &ReferenceSettings::default(),
    );
    assert_eq!(sol.status, ReferenceStatus::Solved, "{sol:?}");
    let rep = check_kkt(ocp.spec(), &x0, &p, mode, &sol.w);
    assert!(
        rep.slacks.iter().any(|s| *s > 0.0),
        "the soft constraint must be active"
    );
    let tol = 1e-6 * rep.gradient_norm.max(1.0);
    assert!(
        rep.stationarity < tol && rep.complementarity < tol,
        "{rep:?}"
    );
}
