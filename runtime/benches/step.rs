//! One control step, one OCP solve from rest, and one linearisation-sized piece (RK4 with
//! sensitivities) on the hand-written fish.

// criterion's macros generate undocumented items.
#![allow(missing_docs)]

#[path = "../tests/common/mod.rs"]
mod common;

use common::fish::{Fish, FishController};
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use tsov_runtime::integrator::{Rk4, Sensitivities};

fn bench_step(c: &mut Criterion) {
    // A warm-started mid-course step: the state after 10 s of the closed loop toward (4, 0).
    let mut ctl = FishController::new();
    let mut x = [0.0; 6];
    for _ in 0..10 {
        let s = ctl.step(&x).unwrap();
        Rk4::integrate(&Fish, &mut x, &s.u, &[4.0, 0.0], 1.0, 100);
    }
    let snapshot = ctl.clone();
    c.bench_function("fish_step_warm_t10", |b| {
        b.iter_batched_ref(
            || snapshot.clone(),
            |ctl| black_box(ctl.step(black_box(&x)).unwrap()),
            criterion::BatchSize::SmallInput,
        )
    });
    c.bench_function("fish_solve_ocp_cold_from_rest", |b| {
        b.iter_batched_ref(
            FishController::new,
            |ctl| black_box(ctl.inspect_mut().solve_ocp(black_box(&[0.0; 6]))),
            criterion::BatchSize::SmallInput,
        )
    });
    let mut rk4 = Rk4::<6, 2>::default();
    c.bench_function("fish_rk4_interval_with_sensitivities", |b| {
        b.iter(|| {
            let mut x = black_box([0.5, 0.1, 0.3, 0.1, 0.01, 0.05]);
            let mut s = Sensitivities::default();
            rk4.integrate_with_sensitivities(
                &Fish,
                &mut x,
                &[0.3, 0.1],
                &[4.0, 0.0],
                1.0,
                10,
                &mut s,
            );
            black_box((x, s))
        })
    });
}

criterion_group!(benches, bench_step);
criterion_main!(benches);
