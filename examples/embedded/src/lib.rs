//! The closed loop that `fish-m4` flies, written once for the bare-metal firmware and the host.
//!
//! The default configuration's generated controller (`robotic_fish_default.nmpc`) steers the
//! averaged fish model, integrated finely by RK4 as the plant, toward the paper's targets; every
//! control step is reported as one text line. The firmware runs it on an emulated Cortex-M4F
//! and the host runs the same code: f64 arithmetic is IEEE 754 on both (soft-float on the M4F,
//! whose FPU is single precision), `libm` is the same crate and Rust never fuses a multiply and
//! an add by itself, so the two transcripts must be identical byte for byte
//! (`embedded/check.sh` compares them).
#![no_std]
#![forbid(unsafe_code)]

use core::fmt::{self, Write};

use tsov_generated::robotic_fish_default::{Controller, Model};
use tsov_runtime::integrator::Rk4;
use tsov_runtime::model::Model as _;
use tsov_runtime::{ConfigError, Policy, Settings};

/// Control period of the closed loop (s): the spec's `DT`.
pub const DT: f64 = Model::DT;
/// RK4 steps of the plant per control period.
pub const PLANT_STEPS: usize = 100;
pub use tsov_generated::PAPER_TARGETS;

/// The controller as the simulator's default configuration runs it: runtime defaults with the
/// step and stationarity tolerances at 1e-6 (`tsov_fish::nmpc::default_settings`); with the
/// `rti` feature, one SQP iteration per step.
pub fn controller() -> Result<Controller, ConfigError> {
    Controller::new().with_settings(Settings {
        tol_step: 1e-6,
        tol_stat: 1e-6,
        rti: cfg!(feature = "rti"),
        ..Settings::default()
    })
}

/// Preparation iterations of the real-time flight ([`fly_realtime`]).
pub const REALTIME_ITERATIONS: usize = 2;

/// The controller of [`controller`] under the real-time policy with
/// [`REALTIME_ITERATIONS`] preparation iterations.
pub fn realtime_controller() -> Result<Controller, ConfigError> {
    let c = controller()?;
    let s = c.settings().with_policy(Policy::RealTime {
        iterations: REALTIME_ITERATIONS,
    });
    c.with_settings(s)
}

/// What one control step reports.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepRecord {
    /// Index of the control step.
    pub k: usize,
    /// Measured state handed to the controller.
    pub x: [f64; 6],
    /// Input it returned.
    pub u: [f64; 2],
    /// Whether the SQP converged.
    pub converged: bool,
    /// SQP iterations.
    pub iterations: usize,
    /// `clock()` ticks spent in `Controller::step` (in the real-time flight: in
    /// `Controller::feedback`).
    pub ticks: u64,
    /// `clock()` ticks spent in the `Controller::prepare` before this step (`0` in the
    /// converged flight and at the first real-time step, whose feedback prepares itself).
    pub prepare_ticks: u64,
}

/// Flies `steps` control periods toward `target` from rest at the origin; `clock` is read
/// around every `Controller::step` and `on_step` sees every step. Returns the final state, or
/// `None` when the controller rejected the configuration or a measurement.
pub fn fly(
    target: [f64; 2],
    steps: usize,
    mut clock: impl FnMut() -> u64,
    mut on_step: impl FnMut(&StepRecord),
) -> Option<[f64; 6]> {
    let mut ctl = controller().ok()?;
    ctl.set_target(&[target[0], target[1]]).ok()?;
    let mut x = [0.0; 6];
    for k in 0..steps {
        let t0 = clock();
        let s = ctl.step(&x).ok()?;
        let ticks = clock().wrapping_sub(t0);
        on_step(&StepRecord {
            k,
            x,
            u: s.u,
            converged: s.status.is_converged(),
            iterations: s.iterations,
            ticks,
            prepare_ticks: 0,
        });
        // The plant: the spec's averaged dynamics with its default parameters, by the
        // runtime's RK4.
        Rk4::integrate(
            &Model,
            &mut x,
            &s.u,
            &Model::DEFAULT_PARAMS,
            DT,
            PLANT_STEPS,
        );
    }
    Some(x)
}

/// As [`fly`] under the real-time policy ([`realtime_controller`]): before every step but
/// the first, `Controller::prepare` (at the model's prediction from the last state and input)
/// runs before the plant's new state is read, then `Controller::feedback` at that state; both
/// are timed by `clock`.
pub fn fly_realtime(
    target: [f64; 2],
    steps: usize,
    mut clock: impl FnMut() -> u64,
    mut on_step: impl FnMut(&StepRecord),
) -> Option<[f64; 6]> {
    let mut ctl = realtime_controller().ok()?;
    ctl.set_target(&[target[0], target[1]]).ok()?;
    let mut x = [0.0; 6];
    for k in 0..steps {
        let mut prepare_ticks = 0;
        if k > 0 {
            let t0 = clock();
            ctl.prepare();
            prepare_ticks = clock().wrapping_sub(t0);
        }
        let t0 = clock();
        let s = ctl.feedback(&x).ok()?;
        let ticks = clock().wrapping_sub(t0);
        on_step(&StepRecord {
            k,
            x,
            u: s.u,
            converged: s.status.is_converged(),
            iterations: s.iterations,
            ticks,
            prepare_ticks,
        });
        Rk4::integrate(
            &Model,
            &mut x,
            &s.u,
            &Model::DEFAULT_PARAMS,
            DT,
            PLANT_STEPS,
        );
    }
    Some(x)
}

/// The transcript line of one step: every number in full (shortest round-trip) precision, so
/// two runs agree on the line exactly when they agree on every bit.
pub fn write_step(w: &mut impl Write, r: &StepRecord) -> fmt::Result {
    write!(w, "{} {} {}", r.k, u8::from(r.converged), r.iterations)?;
    for v in r.x.iter().chain(r.u.iter()) {
        write!(w, " {v:?}")?;
    }
    writeln!(w)
}

/// The transcript line of a flight's end: target, final distance and speed.
pub fn write_end(w: &mut impl Write, target: [f64; 2], x: &[f64; 6]) -> fmt::Result {
    let dist = libm::hypot(target[0] - x[0], target[1] - x[1]);
    let speed = libm::hypot(x[3], x[4]);
    writeln!(
        w,
        "end {:?} {:?} distance {dist:?} speed {speed:?}",
        target[0], target[1]
    )
}
