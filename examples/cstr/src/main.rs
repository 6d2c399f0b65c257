//! Moves the reactor from its low-conversion steady state to the unstable high-conversion
//! operating point, then asks for a set point beyond the temperature limit, printing each
//! closed loop's transcript and verdict.
//!
//! `cargo run --release` (in this directory).

use tsov_example_cstr::{LOW_CONVERSION, Run, T_MAX, run};

fn print(name: &str, run: &Run) {
    println!(
        "== {name}: set point c_A = {:.3} mol/L, T = {:.1} K",
        run.set_point[0], run.set_point[1]
    );
    println!("   t      c_A      T         T_c       status          it");
    for r in run.records.iter().step_by(5) {
        println!(
            "{:5.1} {:8.4} {:9.3} {:9.3} {:15} {:3}",
            r.t,
            r.x[0],
            r.x[1],
            300.0 + r.u[0],
            r.status.as_str(),
            r.iterations
        );
    }
    let n = run.records.len().max(1) as f64;
    let mean_it = run.records.iter().map(|r| r.iterations).sum::<usize>() as f64 / n;
    let mean_t = run.records.iter().map(|r| r.solve_time).sum::<f64>() / n;
    println!(
        "final c_A {:.4} mol/L, T {:.3} K; max T {:.3} K (limit {T_MAX}); c_A in [{:.4}, {:.4}]; \
         mean {:.1} iterations, mean {:.3} ms per step",
        run.final_state[0],
        run.final_state[1],
        run.max_temperature,
        run.concentration_range.0,
        run.concentration_range.1,
        mean_it,
        mean_t * 1e3
    );
}

fn main() {
    let a = run(LOW_CONVERSION, [0.5, 350.0], 10.0);
    print("to the unstable operating point", &a);
    let ok_a = a.settled_at(0.5, 350.0, 0.005, 0.5, 5.0) && a.max_temperature <= T_MAX;
    println!("verdict: {}", if ok_a { "HELD" } else { "NOT HELD" });
    let b = run([0.5, 350.0], [0.3, 362.3], 10.0);
    print("toward a set point beyond the temperature limit", &b);
    let ok_b = b.max_temperature <= T_MAX && b.settled_at(b.final_state[0], T_MAX, 1.0, 0.5, 5.0);
    println!(
        "verdict: {}",
        if ok_b {
            "HELD AT THE LIMIT"
        } else {
            "LIMIT NOT HELD"
        }
    );
    println!(
        "overall: {}",
        if ok_a && ok_b {
            "all held"
        } else {
            "NOT all held"
        }
    );
    if !(ok_a && ok_b) {
        std::process::exit(1);
    }
}
