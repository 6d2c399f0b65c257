//! Parks the unicycle to three poses and prints each closed loop's transcript and verdict.
//!
//! `cargo run --release` (in this directory); `-- --cold` starts the first solve from the
//! controller's own cold start instead of the feedback plan.

use tsov_example_unicycle::{ColdStart, Run, park};

fn print(name: &str, run: &Run) {
    println!(
        "== {name}: target ({:.2}, {:.2}, {:.1}°)",
        run.target[0],
        run.target[1],
        run.target[2].to_degrees()
    );
    println!("   t      x        y        theta°    v        w        status          it");
    for r in run.records.iter().step_by(5) {
        println!(
            "{:5.1} {:8.4} {:8.4} {:9.3} {:8.4} {:8.4} {:15} {:3}",
            r.t,
            r.x[0],
            r.x[1],
            r.x[2].to_degrees(),
            r.u[0],
            r.u[1],
            r.status.as_str(),
            r.iterations
        );
    }
    let its: Vec<usize> = run.records.iter().map(|r| r.iterations).collect();
    let mean_it = its.iter().sum::<usize>() as f64 / its.len().max(1) as f64;
    let mean_t = run.records.iter().map(|r| r.solve_time).sum::<f64>() / its.len().max(1) as f64;
    println!(
        "final ({:.4}, {:.4}, {:.3}°): position error {:.2} mm, heading error {:.3}°, \
         excursion {:.3} m, mean {:.1} iterations, mean {:.3} ms per step",
        run.final_state[0],
        run.final_state[1],
        run.final_state[2].to_degrees(),
        run.position_error() * 1e3,
        run.heading_error().to_degrees(),
        run.excursion(),
        mean_it,
        mean_t * 1e3
    );
    println!(
        "verdict: {}",
        if run.parked() { "PARKED" } else { "NOT PARKED" }
    );
}

fn main() {
    let cold = if std::env::args().any(|a| a == "--cold") {
        ColdStart::Controller
    } else {
        ColdStart::FeedbackPlan
    };
    let cases = [
        ("sideways", [0.0, 0.0, 0.0], [0.0, 0.5, 0.0]),
        ("ahead and turned", [0.0, 0.0, 0.0], [1.0, 0.5, 1.0]),
        ("behind, reversed", [0.0, 0.0, 0.0], [-0.8, 0.2, 3.0]),
    ];
    let mut all = true;
    for (name, start, target) in cases {
        let run = park(start, target, 20.0, cold);
        print(name, &run);
        all &= run.parked();
    }
    println!(
        "overall: {}",
        if all { "all parked" } else { "NOT all parked" }
    );
    if !all {
        std::process::exit(1);
    }
}
