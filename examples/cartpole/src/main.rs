//! Swings the cart-pole up from hanging and balances it from 0.3 rad, printing each closed
//! loop's transcript and verdict.
//!
//! `cargo run --release` (in this directory); `-- --cold` starts the first solve from the
//! controller's own cold start instead of the feedback plan.

use tsov_example_cartpole::{ColdStart, Cost, Run, run};

fn print(name: &str, run: &Run) -> bool {
    println!("== {name}");
    println!("   t      p        theta    dp       dtheta   F         status          it");
    for r in run.records.iter().step_by(4) {
        println!(
            "{:5.2} {:8.4} {:8.4} {:8.4} {:8.4} {:9.3} {:15} {:3}",
            r.t,
            r.x[0],
            r.x[1],
            r.x[2],
            r.x[3],
            r.u[0],
            r.status.as_str(),
            r.iterations
        );
    }
    let n = run.records.len().max(1) as f64;
    let mean_it = run.records.iter().map(|r| r.iterations).sum::<usize>() as f64 / n;
    let mean_t = run.records.iter().map(|r| r.solve_time).sum::<f64>() / n;
    let ok = run.balanced_from(4.0) && run.max_abs_angle() <= std::f64::consts::PI + 1e-9;
    println!(
        "final p {:.4} m, theta {:.5} rad; max |theta| {:.4} rad; balanced from {} s; mean \
         {:.1} iterations, mean {:.3} ms per step",
        run.final_state[0],
        run.final_state[1],
        run.max_abs_angle(),
        run.time_to_balance()
            .map_or("never".to_string(), |t| format!("{t:.2}")),
        mean_it,
        mean_t * 1e3
    );
    println!("verdict: {}", if ok { "BALANCED" } else { "NOT BALANCED" });
    ok
}

fn main() {
    let cold = if std::env::args().any(|a| a == "--cold") {
        ColdStart::Controller
    } else {
        ColdStart::FeedbackPlan
    };
    let pi = std::f64::consts::PI;
    let mut all = true;
    for cost in [Cost::Angle, Cost::Periodic] {
        let c = cost.name();
        all &= print(
            &format!("{c}: swing-up from hanging (theta = pi)"),
            &run([0.0, pi, 0.0, 0.0], 5.0, cost, cold),
        );
        all &= print(
            &format!("{c}: balance from theta = 0.3 rad"),
            &run([0.0, 0.3, 0.0, 0.0], 5.0, cost, cold),
        );
    }
    println!(
        "overall: {}",
        if all {
            "all balanced"
        } else {
            "NOT all balanced"
        }
    );
    if !all {
        std::process::exit(1);
    }
}
