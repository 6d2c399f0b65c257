//! The QP subproblems of the generated paper-faithful fish, for instruction counting and for
//! checking that a QP change keeps the solutions. It flies the TSOV closed loop toward two
//! targets (the plant is the model integrated finely), keeps the last QP of every step, then
//! solves each kept QP warm (its own active set) or cold inside `measure`:
//!
//! ```text
//! cargo build --release -p tsov-generated --example qp_fish
//! valgrind --tool=callgrind --toggle-collect='*measure*' \
//!     $CARGO_TARGET_DIR/release/examples/qp_fish [warm|cold] [out.txt]
//! ```
//!
//! It prints the QP count and the total active-set changes; with `out.txt` it writes every
//! solution `z` and objective (`{:e}`, shortest round-trip) so two versions can be compared
//! entry by entry.
#![allow(missing_docs)]

use std::fmt::Write as _;
use std::hint::black_box;
use tsov_generated::robotic_fish::{Controller, Model as FishModel, NP};
use tsov_runtime::SqpStatus;
use tsov_runtime::integrator::Rk4;
use tsov_runtime::qp::QpSettings;

fn plant(x: &mut [f64; 6], u: &[f64; 2], p: &[f64; NP]) {
    Rk4::integrate(&FishModel, x, u, p, 1.0, 100);
}

/// Solves every QP once (warm: from the active set stored with it; cold: forgotten first).
#[inline(never)]
fn measure<Q: Clone>(qps: &mut [Q], solve: impl Fn(&mut Q) -> usize) -> usize {
    qps.iter_mut().map(|q| solve(black_box(q))).sum()
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let cold = args.get(1).is_some_and(|a| a == "cold");
    let mut qps = Vec::new();
    for target in [[4.0, 4.0], [-4.0, 0.0]] {
        let mut ctl = Controller::new();
        ctl.set_target(target[0], target[1]).unwrap();
        let mut x = [0.0; 6];
        for _ in 0..40 {
            let s = ctl.step(&x).unwrap();
            plant(&mut x, &s.u, ctl.params());
            // After a solve that ended past a line-search step, the QP's Hessian and rows are
            // the new point's (`Controller::qp`): name those QPs, their re-solve differs.
            if s.status != SqpStatus::Solved {
                eprintln!("QP {}: step status {:?}", qps.len(), s.status);
            }
            qps.push(ctl.inspect().qp().clone());
        }
    }
    let settings = QpSettings::default();
    let iterations = measure(&mut qps, |q| {
        if cold {
            q.cold_start();
        }
        q.solve(&settings);
        q.iterations
    });
    println!(
        "{} QPs, {} active-set changes ({}); size_of::<Controller>() = {} B",
        qps.len(),
        iterations,
        if cold { "cold" } else { "warm" },
        std::mem::size_of::<Controller>()
    );
    if let Some(path) = args.get(2) {
        let mut out = String::new();
        for q in &qps {
            assert!(q.status.is_solved(), "QP not solved: {:?}", q.status);
            writeln!(out, "{:e}", q.objective).unwrap();
            for v in &q.z {
                write!(out, "{v:e} ").unwrap();
            }
            out.push('\n');
        }
        std::fs::write(path, out).unwrap();
    }
}
