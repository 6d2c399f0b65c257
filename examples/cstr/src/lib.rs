//! An exothermic CSTR moved to and held at its open-loop-unstable operating point by the
//! controller that `build.rs` compiles from `model/cstr.nmpc`, in closed loop on a plant
//! integrated from the same spec's ODE.
//!
//! The plant is the generated model's own right-hand side (`Model::dynamics`) integrated by
//! classical RK4 with [`PLANT_SUBSTEPS`] substeps per control period: ten times finer than the
//! controller's prediction (two substeps). The temperature and concentration are checked at
//! every plant substep, not only at the samples.

#![forbid(unsafe_code)]

include!(concat!(env!("OUT_DIR"), "/cstr.rs"));

use cstr::{DT, NP, NU, NX};
use tsov_runtime::SqpStatus;
use tsov_runtime::integrator::Rk4;

/// RK4 substeps of the plant per control period.
pub const PLANT_SUBSTEPS: usize = 20;

/// The reactor's temperature limit (K), as in the spec.
pub const T_MAX: f64 = 360.0;

/// The low-conversion steady state at the nominal coolant temperature: (c_A, T).
pub const LOW_CONVERSION: [f64; NX] = [0.877_2, 324.48];

/// One control period of a closed loop.
#[derive(Clone, Copy, Debug)]
pub struct Record {
    /// Time at the start of the period (min).
    pub t: f64,
    /// Measured state (c_A, T).
    pub x: [f64; NX],
    /// Coolant temperature deviation applied (K).
    pub u: [f64; NU],
    /// Solver status.
    pub status: SqpStatus,
    /// SQP iterations.
    pub iterations: usize,
    /// Wall-clock seconds of the solve.
    pub solve_time: f64,
}

/// A closed loop's transcript.
#[derive(Clone, Debug)]
pub struct Run {
    /// Set point (c_A, T).
    pub set_point: [f64; 2],
    /// Every period.
    pub records: Vec<Record>,
    /// Final state.
    pub final_state: [f64; NX],
    /// Highest temperature at any plant substep (K).
    pub max_temperature: f64,
    /// Lowest and highest concentration at any plant substep (mol/L).
    pub concentration_range: (f64, f64),
}

impl Run {
    /// Within `dc` (mol/L) and `dt` (K) of `(c, T)` over every period from `from` minutes on.
    pub fn settled_at(&self, c: f64, temp: f64, dc: f64, dt: f64, from: f64) -> bool {
        let ok = |x: &[f64; NX]| (x[0] - c).abs() <= dc && (x[1] - temp).abs() <= dt;
        self.records
            .iter()
            .filter(|r| r.t >= from)
            .all(|r| ok(&r.x))
            && ok(&self.final_state)
    }
}

/// Runs the closed loop from `start` toward `set_point` (c_A, T) for `minutes`.
pub fn run(start: [f64; NX], set_point: [f64; 2], minutes: f64) -> Run {
    let mut ctl = cstr::Controller::new();
    // Finite values are always accepted.
    let _ = ctl.set_param(cstr::param::C_REF, set_point[0]);
    let _ = ctl.set_param(cstr::param::T_REF, set_point[1]);
    let p: [f64; NP] = *ctl.params();
    let mut x = start;
    let steps = (minutes / DT).round() as usize;
    let mut records = Vec::with_capacity(steps);
    let mut max_temperature = x[1];
    let mut concentration_range = (x[0], x[0]);
    for k in 0..steps {
        let clock = std::time::Instant::now();
        let Ok(step) = ctl.step(&x) else { break };
        let solve_time = clock.elapsed().as_secs_f64();
        records.push(Record {
            t: k as f64 * DT,
            x,
            u: step.u,
            status: step.status,
            iterations: step.iterations,
            solve_time,
        });
        for _ in 0..PLANT_SUBSTEPS {
            Rk4::integrate(
                &cstr::Model,
                &mut x,
                &step.u,
                &p,
                DT / PLANT_SUBSTEPS as f64,
                1,
            );
            max_temperature = max_temperature.max(x[1]);
            concentration_range = (
                concentration_range.0.min(x[0]),
                concentration_range.1.max(x[0]),
            );
        }
    }
    Run {
        set_point,
        records,
        final_state: x,
        max_temperature,
        concentration_range,
    }
}
