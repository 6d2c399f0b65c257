//! The generated unicycle solver against the reference solver (the spec interpreter with
//! dual-number derivatives, its own RK4, condensing and clarabel QPs) at 200 seeded states.
//!
//! The generated controller has the example's settings ([`tsov_example_unicycle::controller`]:
//! the Newton Hessian after 30 Gauss–Newton iterations, as the reference switches after 10).
//!
//! Success criterion: at every state both solvers converge from the same cold start and
//! either agree (controls within 1e-5, cost within 1e-7 relative) or stop at distinct local
//! optima of the same problem, each a fixed point of the other solver; and the generated cost
//! of the reference's controls equals the reference's cost to 1e-9 relative. Rerun a failure
//! with `TSOV_SEED=<seed>`.

use tsov_example_unicycle::unicycle::{self, NW, NX};
use tsov_reference::differential::{GenSolve, Generated, Rng, cases, run_cases, seed};
use tsov_reference::spec_ocp::SpecOcp;

struct Gen(unicycle::Controller);

impl Generated for Gen {
    fn solve(&mut self, x0: &[f64], p: &[f64], w0: &[f64]) -> GenSolve {
        for (i, &v) in p.iter().enumerate() {
            let _ = self.0.set_param(i, v);
        }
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
        for (i, &v) in p.iter().enumerate() {
            let _ = self.0.set_param(i, v);
        }
        let x: [f64; NX] = x0.try_into().unwrap_or([0.0; NX]);
        let w: [f64; NW] = w.try_into().unwrap_or([0.0; NW]);
        self.0.inspect_mut().evaluate(&x, &w).total
    }
}

fn ocp() -> SpecOcp {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/model/unicycle.nmpc");
    SpecOcp::load(path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

#[test]
fn generated_matches_reference_at_200_seeded_states() {
    let seed = seed(16_001);
    let mut rng = Rng::new(seed);
    // Starts within 1.5 m of a target pose of any heading, at any heading.
    let states: Vec<(Vec<f64>, Vec<f64>)> = (0..cases(200))
        .map(|_| {
            let pi = std::f64::consts::PI;
            let target = [
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
                rng.range(-pi, pi),
            ];
            let x0 = vec![
                target[0] + rng.range(-1.0, 1.0),
                target[1] + rng.range(-1.0, 1.0),
                target[2] + rng.range(-pi, pi),
            ];
            (x0, tsov_example_unicycle::params_for(&target).to_vec())
        })
        .collect();
    run_cases(
        seed,
        0,
        &states,
        || (Gen(tsov_example_unicycle::controller()), ocp()),
        &[0.0; NW],
    );
}
