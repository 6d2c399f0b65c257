//! TSOV closed loop on the hand-written fish: from rest at the origin toward (4, 0), the plant
//! being the same model integrated with RK4 at h = 0.01 s (the paper-faithful closed loop, docs/faithful-limits.md).
// Matrix code reads best with explicit row/column counters.
#![allow(clippy::needless_range_loop)]

mod common;

use common::fish::{Fish, FishController};
use tsov_runtime::Model;
use tsov_runtime::integrator::Rk4;

#[test]
fn tsov_closed_loop_from_rest_toward_4_0() {
    let mut ctl = FishController::new();
    ctl.set_target(4.0, 0.0).unwrap();
    let mut x = [0.0; 6];
    let p = [4.0, 0.0];
    let mut switch_time = None;
    let mut u1_zero_from = None;
    let mut twist_from = None;
    let mut statuses = std::collections::BTreeMap::new();
    let mut iters = Vec::new();
    for t in 0..100 {
        let step = ctl.step(&x).unwrap();
        for j in 0..2 {
            assert!(step.u[j] >= Fish::U_LO[j] && step.u[j] <= Fish::U_HI[j]);
        }
        *statuses.entry(step.status.as_str()).or_insert(0) += 1;
        iters.push(step.iterations);
        if step.mode_switched {
            switch_time = Some(t);
        }
        if step.u[0] < 1e-6 {
            u1_zero_from.get_or_insert(t);
        }
        if twist_from.is_none() && step.u[1].abs() > 1e-3 && t > 5 {
            twist_from = Some(t);
        }
        if t % 5 == 0 || t < 20 {
            println!(
                "t={t:3} x=[{:7.3} {:7.3} {:7.3} {:6.3} {:6.3} {:6.3}] u=[{:.4} {:+.4}] mode={} {} it={} qp={} J={:.4e}",
                x[0],
                x[1],
                x[2],
                x[3],
                x[4],
                x[5],
                step.u[0],
                step.u[1],
                step.mode,
                step.status,
                step.iterations,
                step.qp_iterations,
                step.cost
            );
        }
        Rk4::integrate(&Fish, &mut x, &step.u, &p, 1.0, 100);
    }
    let dist = ((x[0] - 4.0).powi(2) + x[1].powi(2)).sqrt();
    let speed = (x[3] * x[3] + x[4] * x[4]).sqrt();
    iters.sort_unstable();
    println!(
        "final x={x:?} distance={dist:.4} speed={speed:.4} switch at t={switch_time:?} u1 first zero at t={u1_zero_from:?} twist (|u2| > 1e-3) from t={twist_from:?}"
    );
    println!(
        "statuses {statuses:?}; iterations median {} max {}",
        iters[50], iters[99]
    );
    // Sanity, not tuning: the fish must have moved toward the target and ended in stage 2.
    assert!(dist < 4.0, "the fish did not approach the target");
    assert_eq!(ctl.mode(), 1, "TSOV should have switched to stage 2");
}

/// Per-step solve times on the closed loop (printed; timing is a benchmark, not asserted).
#[cfg(feature = "std")]
#[test]
fn closed_loop_step_times() {
    let mut ctl = FishController::new();
    let mut x = [0.0; 6];
    let p = [4.0, 0.0];
    let mut times = Vec::new();
    let mut iters = Vec::new();
    for _ in 0..100 {
        let step = ctl.step(&x).unwrap();
        times.push(step.solve_time.unwrap() * 1e6);
        iters.push(step.iterations);
        Rk4::integrate(&Fish, &mut x, &step.u, &p, 1.0, 100);
    }
    let line: Vec<String> = times
        .iter()
        .zip(&iters)
        .map(|(t, i)| format!("{t:.0}/{i}"))
        .collect();
    println!("us/iterations per step: {}", line.join(" "));
    times.sort_by(f64::total_cmp);
    println!(
        "median {:.1} us, p90 {:.1} us, max {:.1} us",
        times[50], times[90], times[99]
    );
}
