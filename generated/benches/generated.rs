//! Criterion benches on the *generated* paper-faithful fish (`tsov_generated::robotic_fish`):
//! the kernels, one RK4 interval with sensitivities, one QP, one SQP iteration and one
//! control step. `PERFORMANCE.md` explains how these relate to the closed-loop numbers of
//! `tsov bench`.
//!
//! Run: `cargo bench -p tsov-generated --bench generated`.

// criterion's macros generate undocumented items.
#![allow(missing_docs)]

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use std::time::Duration;
use tsov_generated::robotic_fish::{self as fish, Controller, Model as FishModel};
use tsov_runtime::Model;
use tsov_runtime::Settings;
use tsov_runtime::integrator::{Rk4, Sensitivities, rk4_sensitivities_generic};
use tsov_runtime::qp::QpSettings;

/// The plant: the model itself integrated finely (100 RK4 steps per second).
fn plant(x: &mut [f64; 6], u: &[f64; 2], p: &[f64; fish::NP]) {
    Rk4::integrate(&FishModel, x, u, p, 1.0, 100);
}

/// A controller after `k` closed-loop steps toward (4, 4), and the state it measures next.
fn mid_course(k: usize, settings: Settings) -> (Controller, [f64; 6]) {
    let mut ctl = Controller::new().with_settings(settings).unwrap();
    ctl.set_target(4.0, 4.0).unwrap();
    let mut x = [0.0; 6];
    for _ in 0..k {
        let s = ctl.step(&x).unwrap();
        plant(&mut x, &s.u, ctl.params());
    }
    (ctl, x)
}

fn bench_kernels(c: &mut Criterion) {
    let m = FishModel;
    let x = [0.5, 0.3, 0.4, 0.12, 0.01, 0.05];
    let u = [0.3, 0.1];
    let p = <FishModel as Model<6, 2, 11, 6, 1>>::DEFAULT_PARAMS;
    c.bench_function("kernel_dynamics", |b| {
        let mut xdot = [0.0; 6];
        b.iter(|| {
            m.dynamics(black_box(&x), black_box(&u), &p, &mut xdot);
            black_box(xdot)
        })
    });
    c.bench_function("kernel_dynamics_jacobian", |b| {
        let (mut xdot, mut jx, mut ju) = ([0.0; 6], [[0.0; 6]; 6], [[0.0; 2]; 6]);
        b.iter(|| {
            m.dynamics_jacobian(
                black_box(&x),
                black_box(&u),
                &p,
                &mut xdot,
                &mut jx,
                &mut ju,
            );
            black_box((&xdot, &jx, &ju));
        })
    });
    c.bench_function("kernel_outputs_jacobian", |b| {
        let (mut y, mut jy) = ([0.0; 6], [[0.0; 6]; 6]);
        b.iter(|| {
            m.outputs_jacobian(black_box(&x), &p, &mut y, &mut jy);
            black_box((&y, &jy));
        })
    });
    let mut rk4 = Rk4::<6, 2>::default();
    c.bench_function("rk4_interval_with_sensitivities_10_substeps", |b| {
        b.iter(|| {
            let mut xs = black_box(x);
            let mut s = Sensitivities::default();
            rk4.integrate_with_sensitivities(&m, &mut xs, &u, &p, 1.0, 10, &mut s);
            black_box((xs, s))
        })
    });
    // The same interval through the generic recursion over `dynamics_tangent` (what models
    // without a fused `rk4_sensitivities` kernel run).
    c.bench_function("rk4_interval_with_sensitivities_10_substeps_generic", |b| {
        b.iter(|| {
            let mut xs = black_box(x);
            let (mut a, mut bm) = ([[0.0; 6]; 6], [[0.0; 2]; 6]);
            rk4_sensitivities_generic(&m, &mut xs, &u, &p, 0.1, 10, &mut a, &mut bm);
            black_box((xs, a, bm))
        })
    });
    c.bench_function("rk4_interval_10_substeps", |b| {
        b.iter(|| {
            let mut xs = black_box(x);
            Rk4::integrate(&m, &mut xs, &u, &p, 1.0, 10);
            black_box(xs)
        })
    });
}

fn bench_solver(c: &mut Criterion) {
    let (snapshot, x) = mid_course(10, Settings::default());
    // One QP: the last subproblem of the mid-course step, warm-started from its own active set.
    let mut solved = snapshot.clone();
    solved.step(&x).unwrap();
    let qp = solved.inspect().qp().clone();
    c.bench_function("qp_warm_25var", |b| {
        b.iter_batched_ref(
            || qp.clone(),
            |q| black_box(q.solve(&QpSettings::default())),
            BatchSize::SmallInput,
        )
    });
    c.bench_function("qp_cold_25var", |b| {
        b.iter_batched_ref(
            || {
                let mut q = qp.clone();
                q.cold_start();
                q
            },
            |q| black_box(q.solve(&QpSettings::default())),
            BatchSize::SmallInput,
        )
    });
    // One SQP iteration (linearise, QP, full step): a real-time-iteration step.
    let rti = Settings {
        rti: true,
        ..Settings::default()
    };
    let (rti_snapshot, xr) = mid_course(10, Settings::default());
    c.bench_function("sqp_iteration_rti_step", |b| {
        b.iter_batched_ref(
            || {
                let mut s = rti_snapshot.clone();
                s.set_settings(rti).unwrap();
                s
            },
            |ctl| black_box(ctl.step(black_box(&xr)).unwrap()),
            BatchSize::SmallInput,
        )
    });
    c.bench_function("control_step_warm_t10", |b| {
        b.iter_batched_ref(
            || snapshot.clone(),
            |ctl| black_box(ctl.step(black_box(&x)).unwrap()),
            BatchSize::SmallInput,
        )
    });
    c.bench_function("ocp_solve_cold_from_rest", |b| {
        b.iter_batched_ref(
            || {
                let mut c = Controller::new();
                c.set_target(4.0, 4.0).unwrap();
                c
            },
            |ctl| black_box(ctl.inspect_mut().solve_ocp(black_box(&[0.0; 6]))),
            BatchSize::SmallInput,
        )
    });
    let (mut cg, xg) = mid_course(10, Settings::default());
    let w = *cg.inspect().controls();
    c.bench_function("cost_and_gradient", |b| {
        b.iter(|| black_box(cg.inspect_mut().cost_and_gradient(black_box(&xg), &w)))
    });
}

criterion_group! {
    name = benches;
    // A shared 2-core machine: short runs, medians; compare versions with callgrind.
    config = Criterion::default()
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
        .sample_size(30);
    targets = bench_kernels, bench_solver
}
criterion_main!(benches);
