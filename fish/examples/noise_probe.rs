//! What measurement noise does to the default configuration, with and without its
//! water-current estimator: the first `CASES` cases of the seeded sweep (seed 1, averaged
//! plant) at noise `SIGMA`, success and median terminal error for both.
//!
//! `cargo run --release -p tsov-fish --example noise_probe -- SIGMA CASES`

use tsov_fish::experiments::ControllerFactory;
use tsov_fish::nmpc::{Config, GeneratedNmpc};
use tsov_fish::sweep::{SweepSpec, run_sweep};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let sigma: f64 = args
        .next()
        .ok_or("usage: noise_probe SIGMA CASES")?
        .parse()?;
    let cases: usize = args
        .next()
        .ok_or("usage: noise_probe SIGMA CASES")?
        .parse()?;
    let mut spec = SweepSpec::new(cases, 1);
    spec.min_time_cases = 0;
    spec.faults.noise_sigma = sigma;
    for estimator in [true, false] {
        let f = ControllerFactory::new("tsov", move || {
            match GeneratedNmpc::new("tsov", Config::Default) {
                Ok(c) if estimator => Box::new(c),
                Ok(c) => Box::new(c.without_current_estimator()),
                Err(_) => Box::new(tsov_fish::PidController::new()),
            }
        });
        let r = run_sweep(&f, "default", &spec);
        let s = &r.summary;
        println!(
            "noise {sigma} m, estimator {}: {}/{} successes, {} arrivals, terminal error median {:.4} m, p95 {:.4} m",
            if estimator { "on " } else { "off" },
            s.successes,
            s.cases,
            s.arrivals,
            s.median_terminal_error_m,
            s.p95_terminal_error_m
        );
    }
    Ok(())
}
