//! The compiler's output rates `dy/dt = ∂y/∂x · f` for V_e, α_h, α_v against the paper's
//! hand-derived eq. (22), at 1,000+ seeded random points away from its singularities
//! (distance to the target r ∈ [1, 10], speed |V| ∈ [0.05, 1], u > 0).
//!
//! Eq. (22) is written for the unregularised outputs (sqrt(u² + v²), sqrt(X_e² + Y_e²),
//! atan2(v, u)); the fish spec regularises them with ε = 1e-3. Two checks:
//!
//! 1. **Exact.** The spec with `eps = 0.0` (edited in memory), lowered and differentiated
//!    by `tsov_codegen::lower`, evaluated straight from the expression DAG that the emitter
//!    prints: agrees with (22) to `1e-9 (1 + |ref|)` (rounding only).
//! 2. **Generated code.** `robotic_fish::Model::output_rates` (ε = 1e-3) against (22) with
//!    a per-point bound on the regularisation's effect, from first-order expansions:
//!    - α_h: no regularisation, `1e-9 (1 + |ref|)`;
//!    - V_e: d/dt of V²/sqrt(V² + ε²) is V̇ (1 + 2δ)/(1 + δ)^{3/2} ≈ V̇ (1 + δ/2), δ = ε²/V²
//!      (≤ 4e-4 here), likewise for r; the tolerance is `4 δ_V |V̇| + (4 δ_r + K_x ε²/(M_x r))
//!      |r term| + 1e-9 (1 + |ref|)`;
//!    - α_v: ũ = u + ε changes γ̇ = (u v̇ − v u̇)/(u² + v²) by at most
//!      `(ε |v̇| + |γ̇| (2 ε u + ε²)) / (u² + v² − 2 ε u)` to first order; the tolerance is twice
//!      that plus `1e-9 (1 + |ref|)`.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tsov_codegen::graph::Var;
use tsov_codegen::lower::{Target, lower};
use tsov_generated::robotic_fish as fish;
use tsov_model_spec::eval::Evaluator;
use tsov_runtime::model::Model;

const POINTS: usize = 1000;
const SPEC: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../fish/specs/robotic_fish.nmpc"
);

/// The paper's eq. (22): (V̇_e, α̇_h, α̇_v) at x with xdot = f(x, u).
fn eq22(x: &[f64; 6], f: &[f64], xt: f64, yt: f64) -> ([f64; 3], [f64; 4]) {
    let (kx, mx, tau) = (fish::K_X, fish::M_X, fish::TAU);
    let [px, py, _, u, v, omega] = *x;
    let (xe, ye) = (xt - px, yt - py);
    let (dx, dy, du, dv) = (f[0], f[1], f[3], f[4]);
    let r = (xe * xe + ye * ye).sqrt();
    let r_term = (kx / mx * r).exp() / tau * (-xe * dx - ye * dy) / r;
    let v_term = (u * du + v * dv) / (u * u + v * v).sqrt();
    let phi_dot = (-xe * dy + ye * dx) / (xe * xe + ye * ye);
    let gamma_dot = (dv * u - du * v) / (u * u + v * v);
    (
        [
            r_term - v_term,
            phi_dot - omega,
            phi_dot - gamma_dot - omega,
        ],
        [r_term, v_term, gamma_dot, r],
    )
}

fn sample(rng: &mut ChaCha8Rng) -> ([f64; 6], [f64; 2], [f64; fish::NP]) {
    use std::f64::consts::PI;
    let mut p = fish::Model::DEFAULT_PARAMS;
    p[fish::param::X_T] = rng.random_range(-10.0..10.0);
    p[fish::param::Y_T] = rng.random_range(-10.0..10.0);
    let (r, theta) = (rng.random_range(1.0..10.0), rng.random_range(-PI..PI));
    let (speed, gamma) = (rng.random_range(0.05..1.0), rng.random_range(-1.2..1.2));
    let x = [
        p[fish::param::X_T] - r * f64::cos(theta),
        p[fish::param::Y_T] - r * f64::sin(theta),
        rng.random_range(-PI..PI),
        speed * f64::cos(gamma),
        speed * f64::sin(gamma),
        rng.random_range(-2.0..2.0),
    ];
    let u = [rng.random_range(0.0..=0.5), rng.random_range(-0.2..=0.2)];
    (x, u, p)
}

fn seed() -> u64 {
    std::env::var("TSOV_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(22)
}

#[test]
fn symbolic_output_rates_equal_eq22_without_regularisation() {
    // The spec read as it is, with `const eps = 1e-3;` (in whichever file holds it) set to 0.
    let mut edits = 0;
    let spec = tsov_model_spec::parse_with_loader(SPEC, |name| {
        let text = std::fs::read_to_string(name)?;
        if text.contains("const eps = 1e-3;") {
            edits += 1;
        }
        Ok(text.replace("const eps = 1e-3;", "const eps = 0.0;"))
    })
    .unwrap_or_else(|e| panic!("{e}"))
    .spec;
    assert_eq!(edits, 1, "the spec's eps line changed; update this test");
    let low = lower(&spec, true);
    let ev = Evaluator::new(&spec);
    let out = |name: &str| {
        spec.outputs
            .iter()
            .position(|o| o.name == name)
            .expect("output")
    };
    let rows = [out("V_e"), out("alpha_h"), out("alpha_v")];
    let roots: Vec<_> = rows
        .iter()
        .map(|&i| {
            low.output_rates
                .roots
                .iter()
                .find(|(t, _)| *t == Target::Ydot(i))
                .expect("root")
                .1
        })
        .collect();
    let seed = seed();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut compared = 0;
    for k in 0..POINTS {
        let (x, u, p) = sample(&mut rng);
        let value = |v: Var| match v {
            Var::Const(i) => spec.consts[i].value,
            Var::Param(i) => p[i],
            Var::State(i) => x[i],
            Var::Input(i) => u[i],
        };
        let f = ev.dynamics(&x, &u, &p);
        let (reference, _) = eq22(&x, &f, p[fish::param::X_T], p[fish::param::Y_T]);
        for (n, &root) in roots.iter().enumerate() {
            let got = low.graph.eval(root, &value);
            let tol = 1e-9 * (1.0 + reference[n].abs());
            assert!(
                (got - reference[n]).abs() <= tol,
                "seed {seed} point #{k} x = {x:?} u = {u:?}: d/dt {}: compiler {got:e} vs eq. (22) {:e} (tol {tol:e})",
                ["V_e", "alpha_h", "alpha_v"][n],
                reference[n]
            );
            compared += 1;
        }
    }
    assert_eq!(compared, 3 * POINTS, "nothing compared");
}

#[test]
fn generated_output_rates_match_eq22_within_regularisation() {
    let spec =
        tsov_model_spec::parse_file(std::path::Path::new(SPEC)).unwrap_or_else(|e| panic!("{e}"));
    let ev = Evaluator::new(&spec);
    let eps = fish::EPS;
    let seed = seed();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut compared = 0;
    for k in 0..POINTS {
        let (x, u, p) = sample(&mut rng);
        let mut ydot = [0.0; fish::NY];
        fish::Model.output_rates(&x, &u, &p, &mut ydot);
        let f = ev.dynamics(&x, &u, &p);
        let (reference, [r_term, v_term, gamma_dot, r]) =
            eq22(&x, &f, p[fish::param::X_T], p[fish::param::Y_T]);
        let (su, sv) = (x[3], x[4]);
        let v2 = su * su + sv * sv;
        let (delta_v, delta_r) = (eps * eps / v2, eps * eps / (r * r));
        let tols = [
            4.0 * delta_v * v_term.abs()
                + (4.0 * delta_r + fish::K_X * eps * eps / (fish::M_X * r)) * r_term.abs()
                + 1e-9 * (1.0 + reference[0].abs()),
            1e-9 * (1.0 + reference[1].abs()),
            2.0 * (eps * f[4].abs() + gamma_dot.abs() * (2.0 * eps * su.abs() + eps * eps))
                / (v2 - 2.0 * eps * su.abs())
                + 1e-9 * (1.0 + reference[2].abs()),
        ];
        for (n, idx) in [
            fish::output::V_E,
            fish::output::ALPHA_H,
            fish::output::ALPHA_V,
        ]
        .into_iter()
        .enumerate()
        {
            let got = ydot[idx];
            assert!(
                (got - reference[n]).abs() <= tols[n],
                "seed {seed} point #{k} x = {x:?} u = {u:?}: d/dt {}: generated {got:e} vs eq. (22) {:e} (tol {:e})",
                fish::Model::OUTPUT_NAMES[idx],
                reference[n],
                tols[n]
            );
            compared += 1;
        }
        // And the emitted rates are ∂y/∂x · f of the emitted Jacobian.
        let (mut y, mut jy, mut xdot) = (
            [0.0; fish::NY],
            [[0.0; fish::NX]; fish::NY],
            [0.0; fish::NX],
        );
        fish::Model.outputs_jacobian(&x, &p, &mut y, &mut jy);
        fish::Model.dynamics(&x, &u, &p, &mut xdot);
        for i in 0..fish::NY {
            let chain: f64 = (0..fish::NX).map(|j| jy[i][j] * xdot[j]).sum();
            assert!(
                (chain - ydot[i]).abs() <= 1e-9 * (1.0 + chain.abs()),
                "seed {seed} point #{k}: ydot[{i}] {} vs jy·f {chain}",
                ydot[i]
            );
        }
    }
    assert_eq!(compared, 3 * POINTS, "nothing compared");
}
