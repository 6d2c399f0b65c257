//! Accuracy of fewer RK4 substeps for the default configuration (`robotic_fish_default`,
//! N = 20, dt = 1 s): the state error of one interval and over the whole horizon against a
//! fine reference (1000 substeps per interval), on the horizons the controller actually plans.
//!
//! The trajectories are the converged SQP solutions of the closed loop of the generated
//! default controller toward the paper's 8 targets (plant: the model integrated at 0.01 s),
//! 100 steps each; every step's planned moves are re-simulated from its measured state with
//! 10, 5, 2 and 1 substeps. The steps are grouped by phase: from rest (the first 3 steps),
//! turning (stage 1 after the start), cruising (stage 2, farther than 0.5 m), final approach
//! (stage 2 within 0.5 m).
//!
//! ```text
//! cargo run --release -p tsov-generated --example substep_accuracy
//! ```
#![allow(missing_docs)]

use tsov_generated::PAPER_TARGETS;
use tsov_generated::robotic_fish_default::{Controller, Model as FishModel, NP};
use tsov_runtime::Settings;
use tsov_runtime::integrator::Rk4;

const N: usize = 20;
const TC: usize = 6;
const SUBSTEPS: [usize; 4] = [10, 5, 2, 1];
const FINE: usize = 1000;

/// Per phase and substep count: worst and mean of (position error after one interval,
/// position error over the horizon, heading error over the horizon, speed error over the
/// horizon).
#[derive(Clone, Copy, Default)]
struct Acc {
    n: usize,
    max: [f64; 4],
    sum: [f64; 4],
}

impl Acc {
    fn add(&mut self, e: [f64; 4]) {
        self.n += 1;
        for ((m, s), v) in self.max.iter_mut().zip(&mut self.sum).zip(e) {
            *m = m.max(v);
            *s += v;
        }
    }
}

fn horizon(x0: &[f64; 6], w: &[f64], p: &[f64; NP], substeps: usize) -> [[f64; 6]; N] {
    let mut x = *x0;
    let mut out = [[0.0; 6]; N];
    for (k, o) in out.iter_mut().enumerate() {
        let m = k.min(TC - 1);
        let u = [w[2 * m], w[2 * m + 1]];
        Rk4::integrate(&FishModel, &mut x, &u, p, 1.0, substeps);
        *o = x;
    }
    out
}

fn errors(a: &[[f64; 6]; N], b: &[[f64; 6]; N]) -> [f64; 4] {
    let pos = |k: usize| ((a[k][0] - b[k][0]).powi(2) + (a[k][1] - b[k][1]).powi(2)).sqrt();
    let mut e = [pos(0), 0.0, 0.0, 0.0];
    for k in 0..N {
        e[1] = e[1].max(pos(k));
        e[2] = e[2].max((a[k][2] - b[k][2]).abs());
        e[3] = e[3].max(((a[k][3] - b[k][3]).powi(2) + (a[k][4] - b[k][4]).powi(2)).sqrt());
    }
    e
}

fn main() {
    let phases = ["from rest", "turning", "cruising", "final approach"];
    let mut acc = [[Acc::default(); SUBSTEPS.len()]; 4];
    // Same statistics against the 10-substep prediction (what the controller predicts now).
    let mut acc10 = [[Acc::default(); SUBSTEPS.len()]; 4];
    for t in PAPER_TARGETS {
        let mut ctl = Controller::new()
            .with_settings(Settings {
                clock: None,
                ..Settings::default()
            })
            .expect("settings");
        ctl.set_target(t[0], t[1]).expect("target");
        let p: [f64; NP] = *ctl.params();
        let mut x = [0.0; 6];
        for step in 0..100 {
            let s = ctl.step(&x).expect("step");
            let w = *ctl.inspect().controls();
            let r = ((x[0] - t[0]).powi(2) + (x[1] - t[1]).powi(2)).sqrt();
            let phase = if step < 3 {
                0
            } else if ctl.mode_name() == "stage1" {
                1
            } else if r > 0.5 {
                2
            } else {
                3
            };
            let fine = horizon(&x, &w, &p, FINE);
            let ten = horizon(&x, &w, &p, 10);
            for (i, &n) in SUBSTEPS.iter().enumerate() {
                let h = horizon(&x, &w, &p, n);
                acc[phase][i].add(errors(&h, &fine));
                acc10[phase][i].add(errors(&h, &ten));
            }
            Rk4::integrate(&FishModel, &mut x, &s.u, &p, 1.0, 100);
        }
    }
    for (title, acc) in [
        ("against the fine reference (1000 substeps)", &acc),
        ("against 10 substeps", &acc10),
    ] {
        println!("\n## state error {title}: max (mean)");
        println!(
            "| phase | steps | substeps | position, 1 interval (m) | position, horizon (m) | heading, horizon (rad) | velocity, horizon (m/s) |"
        );
        println!("|---|---|---|---|---|---|---|");
        for (ph, row) in acc.iter().enumerate() {
            for (i, a) in row.iter().enumerate() {
                let n = a.n.max(1) as f64;
                println!(
                    "| {} | {} | {} | {:.1e} ({:.1e}) | {:.1e} ({:.1e}) | {:.1e} ({:.1e}) | {:.1e} ({:.1e}) |",
                    phases[ph],
                    a.n,
                    SUBSTEPS[i],
                    a.max[0],
                    a.sum[0] / n,
                    a.max[1],
                    a.sum[1] / n,
                    a.max[2],
                    a.sum[2] / n,
                    a.max[3],
                    a.sum[3] / n
                );
            }
        }
    }
}
