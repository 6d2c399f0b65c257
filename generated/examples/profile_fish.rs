//! A fixed, deterministic workload for instruction counting: the TSOV closed loop of the
//! generated paper-faithful fish toward the paper's targets, the plant being the model
//! integrated finely. Run under callgrind to compare solver versions:
//!
//! ```text
//! cargo build --profile bench -p tsov-generated --example profile_fish
//! valgrind --tool=callgrind --callgrind-out-file=cg.out \
//!     $CARGO_TARGET_DIR/release/examples/profile_fish [sqp|rti] [targets] [steps] [paper|default]
//! callgrind_annotate cg.out | head -40
//! ```
//!
//! It prints the steps, SQP iterations, linearisations and converged fraction, so a change that
//! alters the iterates (not only their cost) is visible next to the instruction count. The
//! fourth argument picks the spec: `paper` (`robotic_fish`, the default) or `default`
//! (`robotic_fish_default`, flown here without its water-current estimator).
//!
//! Experiment knobs (environment), each named after the `Settings` field it sets:
//! `TSOV_NEWTON_REUSE=0|1`, `TSOV_NEWTON_EXACT=0|1`, `TSOV_NEWTON_WARM_START=0|1` and
//! `TSOV_NEWTON_WARM_REUSE=0|1` set the switches `newton_reuse`, `newton_exact`,
//! `newton_warm_start` and `newton_warm_reuse`; `TSOV_TOL_NEWTON_REUSE`,
//! `TSOV_NEWTON_REUSE_RATIO`, `TSOV_TOL_NEWTON_SWITCH`, `TSOV_TOL_NEWTON_LOCAL`,
//! `TSOV_TOL_STAT` and `TSOV_TOL_STEP` set the numbers `tol_newton_reuse`,
//! `newton_reuse_ratio`, `tol_newton_switch`, `tol_newton_local`, `tol_stat` and `tol_step`.
//! `TSOV_PROFILE_DUMP=<file>` appends one line per step (`u`, cost, last step norm, status,
//! iterations, linearisations) for comparing the closed loops of two solver versions.
//!
//! Built with `--features trace`, the solver also writes one `TRACE` line per SQP iteration to
//! stderr (Hessian kind `gn`/`fresh`/`reused`/`fellback`, Levenberg shift, step norm,
//! stationarity, merit, predicted decrease, line-search step and backtracks, QP active-set
//! changes and active count), the test that ended each solve (`step`, `stat`, `floor`) and
//! the controls before and after it: the data of PERFORMANCE.md, "Where the iterations go".
#![allow(missing_docs)]

use tsov_generated::PAPER_TARGETS;
use tsov_runtime::Settings;
use tsov_runtime::integrator::Rk4;

/// A number from the environment (experiment knobs, see the module docs).
fn env_f64(name: &str) -> Option<f64> {
    std::env::var(name).ok().and_then(|v| v.parse().ok())
}

/// A switch from the environment: `1` on, `0` off, unset or anything else the default.
fn env_switch(name: &str) -> Option<bool> {
    match std::env::var(name).ok()?.as_str() {
        "1" => Some(true),
        "0" => Some(false),
        _ => None,
    }
}

/// The closed loop for one generated module (the two specs have different dimensions).
macro_rules! run {
    ($module:ident, $args:ident) => {{
        use tsov_generated::$module::{Controller, Model as FishModel, NP};
        let args = &$args;
        let rti = args.get(1).is_some_and(|a| a == "rti");
        let targets: usize = args.get(2).and_then(|a| a.parse().ok()).unwrap_or(8);
        let steps: usize = args.get(3).and_then(|a| a.parse().ok()).unwrap_or(100);
        // No solver clock (the time budget is off); the example times each step itself, a few
        // hundred instructions per step under callgrind.
        let defaults = Settings::default();
        let settings = Settings {
            rti,
            clock: None,
            newton_reuse: env_switch("TSOV_NEWTON_REUSE").unwrap_or(defaults.newton_reuse),
            tol_newton_reuse: env_f64("TSOV_TOL_NEWTON_REUSE").unwrap_or(defaults.tol_newton_reuse),
            newton_reuse_ratio: env_f64("TSOV_NEWTON_REUSE_RATIO")
                .unwrap_or(defaults.newton_reuse_ratio),
            newton_exact: env_switch("TSOV_NEWTON_EXACT").unwrap_or(defaults.newton_exact),
            newton_warm_start: env_switch("TSOV_NEWTON_WARM_START")
                .unwrap_or(defaults.newton_warm_start),
            newton_warm_reuse: env_switch("TSOV_NEWTON_WARM_REUSE")
                .unwrap_or(defaults.newton_warm_reuse),
            tol_newton_switch: env_f64("TSOV_TOL_NEWTON_SWITCH")
                .unwrap_or(defaults.tol_newton_switch),
            tol_newton_local: env_f64("TSOV_TOL_NEWTON_LOCAL").unwrap_or(defaults.tol_newton_local),
            tol_stat: env_f64("TSOV_TOL_STAT").unwrap_or(defaults.tol_stat),
            tol_step: env_f64("TSOV_TOL_STEP").unwrap_or(defaults.tol_step),
            ..defaults
        };
        let (mut n, mut iters, mut converged, mut lins) = (0usize, 0usize, 0usize, 0usize);
        let mut final_dist = 0.0;
        let mut statuses = std::collections::BTreeMap::new();
        let mut us = Vec::with_capacity(targets * steps);
        let mut dump = std::env::var("TSOV_PROFILE_DUMP").ok().map(|path| {
            std::fs::OpenOptions::new()
                .append(true)
                .create(true)
                .open(path)
                .unwrap()
        });
        for t in PAPER_TARGETS.iter().take(targets) {
            let mut ctl = Controller::new().with_settings(settings).unwrap();
            ctl.set_target(t[0], t[1]).unwrap();
            let p: [f64; NP] = *ctl.params();
            let mut x = [0.0; 6];
            for _ in 0..steps {
                let t0 = std::time::Instant::now();
                let s = ctl.step(&x).unwrap();
                us.push(t0.elapsed().as_secs_f64() * 1e6);
                n += 1;
                iters += s.iterations;
                lins += ctl.info().linearizations;
                *statuses.entry(s.status.as_str()).or_insert(0usize) += 1;
                if let Some(f) = dump.as_mut() {
                    use std::io::Write;
                    let info = ctl.info();
                    writeln!(
                        f,
                        "{} {} {:e} {:e} {} {} {}",
                        s.u[0],
                        s.u[1],
                        s.cost,
                        info.step_norm,
                        s.status,
                        s.iterations,
                        info.linearizations
                    )
                    .unwrap();
                }
                converged += usize::from(s.status.is_converged());
                Rk4::integrate(&FishModel, &mut x, &s.u, &p, 1.0, 100);
            }
            final_dist += ((x[0] - t[0]).powi(2) + (x[1] - t[1]).powi(2)).sqrt();
        }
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
            "steps {n} iterations {iters} ({:.2}/step) linearisations {lins} ({:.2}/step) \
             converged {:.3} mean final distance {:.7} m",
            iters as f64 / n as f64,
            lins as f64 / n as f64,
            converged as f64 / n as f64,
            final_dist / targets as f64
        );
        println!("statuses {statuses:?}");
    }};
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.get(4).is_some_and(|a| a == "default") {
        run!(robotic_fish_default, args);
    } else {
        run!(robotic_fish, args);
    }
}
