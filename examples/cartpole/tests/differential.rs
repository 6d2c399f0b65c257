//! The generated cart-pole solvers (both controllers) against the reference solver (the spec
//! interpreter with dual-number derivatives, its own RK4, condensing and clarabel QPs) at
//! 200 seeded states each.
//!
//! Success criterion: at every state both solvers converge from the same cold start and
//! either agree (controls within 1e-5, cost within 1e-7 relative) or stop at distinct local
//! optima of the same problem, each a fixed point of the other solver; and the generated cost
//! of the reference's controls equals the reference's cost to 1e-9 relative. Rerun a failure
//! with `TSOV_SEED=<seed>`.

use tsov_example_cartpole::Cost;
use tsov_example_cartpole::cartpole::{self, NW, NX};
use tsov_reference::differential::{GenSolve, Generated, Rng, cases, run_cases, seed};
use tsov_reference::spec_ocp::SpecOcp;

struct Gen(cartpole::Controller);

impl Generated for Gen {
    fn solve(&mut self, x0: &[f64], p: &[f64], w0: &[f64]) -> GenSolve {
        let _ = self.0.set_target(&[p.first().copied().unwrap_or(0.0)]);
        let x: [f64; NX] = x0.try_into().unwrap_or([0.0; NX]);
        let w: [f64; NW] = w0.try_into().unwrap_or([0.0; NW]);
        self.0.inspect_mut().set_controls(&w);
        let info = self.0.inspect_mut().solve_ocp(&x);
        GenSolve {
            converged: info.status.is_converged(),
            status: info.status.as_str().to_string(),
            iterations: info.iterations,
            w: self.0.inspect().controls().to_vec(),
            cost: info.cost.total,
        }
    }
    fn cost(&mut self, x0: &[f64], p: &[f64], w: &[f64]) -> f64 {
        let _ = self.0.set_target(&[p.first().copied().unwrap_or(0.0)]);
        let x: [f64; NX] = x0.try_into().unwrap_or([0.0; NX]);
        let w: [f64; NW] = w.try_into().unwrap_or([0.0; NW]);
        self.0.inspect_mut().evaluate(&x, &w).total
    }
}

fn ocp() -> SpecOcp {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/model/cartpole.nmpc");
    SpecOcp::load(path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

fn compare_at_seeded_states(cost: Cost, default_seed: u64) {
    let seed = seed(default_seed);
    let mut rng = Rng::new(seed);
    let pi = std::f64::consts::PI;
    // Any pole angle and rate, the cart within 1 m and 2 m/s.
    let states: Vec<(Vec<f64>, Vec<f64>)> = (0..cases(200))
        .map(|_| {
            let x0 = vec![
                rng.range(-1.0, 1.0),
                rng.range(-pi, pi),
                rng.range(-2.0, 2.0),
                rng.range(-3.0, 3.0),
            ];
            // The cart target at its default, 0 (the spec's one param, `p_T`).
            (x0, vec![0.0])
        })
        .collect();
    let ocp0 = ocp();
    let mode = ocp0
        .mode_index(if cost == Cost::Angle {
            "balance"
        } else {
            "balance_periodic"
        })
        .unwrap_or_else(|| panic!("no mode for {cost:?}"));
    let make = || {
        let ctl = tsov_example_cartpole::controller(cost);
        (Gen(ctl), ocp())
    };
    run_cases(seed, mode, &states, make, &[0.0; NW]);
}

#[test]
fn angle_cost_generated_matches_reference_at_200_seeded_states() {
    compare_at_seeded_states(Cost::Angle, 16_101);
}

#[test]
fn periodic_cost_generated_matches_reference_at_200_seeded_states() {
    compare_at_seeded_states(Cost::Periodic, 16_102);
}
