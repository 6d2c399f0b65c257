//! A fixed, deterministic workload for instruction counting: the TSOV closed loop of the
//! generated paper-faithful fish toward the paper's targets, the plant being the model
//! integrated finely. Run under callgrind to compare solver versions:
//!
//! ```text
//! cargo build --profile bench -p tsov-runtime --example profile_fish
//! valgrind --tool=callgrind --callgrind-out-file=cg.out \
//!     $CARGO_TARGET_DIR/release/examples/profile_fish [sqp|rti] [targets] [steps] [paper|default]
//! callgrind_annotate cg.out | head -40
//! ```
//!
//! It prints the steps, SQP iterations and converged fraction, so a change that alters the
//! iterates (not only their cost) is visible next to the instruction count.
#![allow(missing_docs)]

use tsov_generated::{robotic_fish, robotic_fish_default};
use tsov_runtime::Settings;
use tsov_runtime::integrator::Rk4;

const TARGETS: [[f64; 2]; 8] = [
    [4.0, 0.0],
    [4.0, -4.0],
    [0.0, -4.0],
    [-4.0, -4.0],
    [-4.0, 0.0],
    [-4.0, 4.0],
    [0.0, 4.0],
    [4.0, 4.0],
];

/// The closed loop of one generated module (the paper fish or the default configuration).
macro_rules! closed_loop {
    ($m:ident, $settings:expr, $targets:expr, $steps:expr) => {{
        let (settings, targets, steps) = ($settings, $targets, $steps);
        let (mut n, mut iters, mut converged) = (0usize, 0usize, 0usize);
        let mut final_dist = 0.0;
        let mut us = Vec::with_capacity(targets * steps);
        for t in TARGETS.iter().take(targets) {
            let mut ctl = $m::Controller::new().with_settings(settings).unwrap();
            ctl.set_target(t[0], t[1]).unwrap();
            let p: [f64; $m::NP] = *ctl.params();
            let mut x = [0.0; 6];
            for _ in 0..steps {
                let t0 = std::time::Instant::now();
                let s = ctl.step(&x).unwrap();
                us.push(t0.elapsed().as_secs_f64() * 1e6);
                n += 1;
                iters += s.iterations;
                converged += usize::from(s.status.is_converged());
                Rk4::integrate(&$m::Model, &mut x, &s.u, &p, 1.0, 100);
            }
            final_dist += ((x[0] - t[0]).powi(2) + (x[1] - t[1]).powi(2)).sqrt();
        }
        (n, iters, converged, final_dist, us)
    }};
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let rti = args.get(1).is_some_and(|a| a == "rti");
    let targets: usize = args.get(2).and_then(|a| a.parse().ok()).unwrap_or(8);
    let steps: usize = args.get(3).and_then(|a| a.parse().ok()).unwrap_or(100);
    // No solver clock (the time budget is off); the example times each step itself, a few
    // hundred instructions per step under callgrind.
    let settings = Settings {
        rti,
        clock: None,
        ..Settings::default()
    };
    let default_config = args.get(4).is_some_and(|a| a == "default");
    let (n, iters, converged, final_dist, mut us) = if default_config {
        closed_loop!(robotic_fish_default, settings, targets, steps)
    } else {
        closed_loop!(robotic_fish, settings, targets, steps)
    };
    us.sort_by(f64::total_cmp);
    let rank = |q: f64| us[((q * us.len() as f64).ceil() as usize).clamp(1, us.len()) - 1];
    println!(
        "wall µs per step: median {:.1} p90 {:.1} p99 {:.1} max {:.1}",
        rank(0.5),
        rank(0.9),
        rank(0.99),
        us[us.len() - 1]
    );
    println!(
        "steps {n} iterations {iters} ({:.2}/step) converged {:.3} mean final distance {:.4} m",
        iters as f64 / n as f64,
        converged as f64 / n as f64,
        final_dist / targets as f64
    );
}
