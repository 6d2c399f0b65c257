//! The closed loop: a [`FeedbackController`] driving a [`Plant`], with per-step records and
//! the metrics of paper Sect. 4.
//!
//! Every control period the loop measures the plant's state (through the sensor faults of
//! [`Faults`]: delay, noise, drops), asks the controller for an input, clamps it to the
//! paper's input box (and to the actuator's limit) and holds it over the period. Outputs and
//! metrics are computed from the *true* state by [`ErrorOutputs`], never by the controller.
//! Between control instants the plant is sampled every [`FINE_SAMPLE_S`] for the path length
//! and the arrival time. Success and arrival are judged by the one rule of
//! [`crate::success`]: at the target and at rest over ground.

use std::io::Write;
use std::path::Path;

use serde::Serialize;

use crate::SimError;
use crate::faults::{Faults, Sensor};
use crate::fish::{ErrorOutputs, clamp_input};
use crate::plant::Plant;
use crate::success;

/// Sampling interval of the plant between control instants, for path length and arrival (s).
pub const FINE_SAMPLE_S: f64 = 0.1;

/// What a controller returns at one control instant.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ControlDecision {
    /// The input `[u1, u2]` to hold over the next period.
    pub u: [f64; 2],
    /// Solver status (`Solved`, `MaxIterations`, ...; `PID` for the baseline).
    pub status: String,
    /// Whether the solver converged (always true for the PID).
    pub converged: bool,
    /// The controller's mode (`stage1`, `stage2`, or the controller's only mode).
    pub mode: String,
    /// Wall time of the decision (µs).
    pub solve_us: f64,
    /// Solver iterations (0 for the PID).
    pub iterations: u32,
}

/// A feedback controller for the fish: the NMPC controllers and the HOV-PID baseline.
pub trait FeedbackController {
    /// The controller's name (`tsov`, `hov`, `vov`, `pe`, `pcpe`, `hov-pid`).
    fn name(&self) -> &str;
    /// Forgets all internal state (integrators, warm start, latched mode).
    fn reset(&mut self);
    /// Sets the target position (m).
    fn set_target(&mut self, x: f64, y: f64);
    /// The decision at time `t` (s) for the measured state `x = [X, Y, ψ, u, v, ω]`.
    fn control(&mut self, t: f64, x: &[f64; 6]) -> ControlDecision;
}

/// One control period of a run.
#[derive(Clone, Debug, Serialize)]
pub struct StepRow {
    /// Time at the start of the period (s).
    pub t: f64,
    /// True state `[X, Y, ψ, u, v, ω]` at `t`.
    pub state: [f64; 6],
    /// The state the controller saw (true state plus measurement noise).
    pub measured: [f64; 6],
    /// Input applied over the period (after clamping to the input box).
    pub u: [f64; 2],
    /// Error outputs at the true state.
    pub outputs: ErrorOutputs,
    /// Controller mode.
    pub mode: String,
    /// Solver status.
    pub status: String,
    /// Whether the solver converged.
    pub converged: bool,
    /// Decision wall time (µs).
    pub solve_us: f64,
    /// Solver iterations.
    pub iterations: u32,
}

/// The metrics and configuration of one run: the record of `paper.json` and of
/// `tsov sim --json` (the field names are the files' format).
#[derive(Clone, Debug, Serialize)]
pub struct RunSummary {
    /// Controller name.
    pub controller: String,
    /// Plant name.
    pub plant: String,
    /// Target `[x, y]` (m).
    pub target: [f64; 2],
    /// Start state.
    pub start: [f64; 6],
    /// Simulated time (s).
    pub duration_s: f64,
    /// Control period (s).
    pub control_period_s: f64,
    /// Measurement-noise standard deviation (see [`run_closed_loop`]).
    pub noise_sigma: f64,
    /// The plant-side faults of the run (noise included).
    pub faults: Faults,
    /// Measurements lost to [`Faults::drop_rate`].
    pub dropped_measurements: usize,
    /// Seed of the run's random draws (noise, drops, mismatch).
    pub seed: u64,
    /// Distance to the target at the end (m).
    pub terminal_error_m: f64,
    /// Speed over ground at the end (m/s): the body velocity rotated to the world frame plus
    /// the current (without a current, `sqrt(u² + v²)`).
    pub final_speed_mps: f64,
    /// Length of the path swum, from samples every [`FINE_SAMPLE_S`] (m).
    pub path_length_m: f64,
    /// The first plant sample (every [`FINE_SAMPLE_S`]) at which the fish is at the target
    /// and at rest over ground ([`crate::success::arrived`]), if any (s).
    pub time_to_arrive_s: Option<f64>,
    /// At the target and at rest over ground at the end ([`crate::success::arrived`]).
    pub success: bool,
    /// Fraction of control instants at which the controller converged.
    pub converged_fraction: f64,
    /// Largest decision wall time (µs).
    pub max_solve_us: f64,
    /// Mean decision wall time (µs).
    pub mean_solve_us: f64,
    /// True state at the end.
    pub final_state: [f64; 6],
}

/// A whole run: the summary and the per-period rows.
#[derive(Clone, Debug, Serialize)]
pub struct RunRecord {
    /// Metrics and configuration.
    pub summary: RunSummary,
    /// One row per control period.
    pub rows: Vec<StepRow>,
}

/// The loop's running state: the sensor, fine-sample accumulators and the rows so far.
/// Shared by [`run_closed_loop`] and the deployment mission.
pub(crate) struct ClosedLoop {
    pub(crate) control_period: f64,
    sensor: Sensor,
    faults: Faults,
    pub(crate) path_length_m: f64,
    pub(crate) rows: Vec<StepRow>,
}

impl ClosedLoop {
    /// Time of the next control instant: periods done × period (s), free of the plant's
    /// accumulated rounding.
    pub(crate) fn time(&self) -> f64 {
        self.rows.len() as f64 * self.control_period
    }

    /// A loop with the sensor faults of `faults` drawn from `seed`, whose plant starts at
    /// `start`.
    pub(crate) fn new(control_period: f64, faults: &Faults, seed: u64, start: [f64; 6]) -> Self {
        let mut sensor = Sensor::new(faults, seed);
        sensor.record(0.0, start);
        ClosedLoop {
            control_period,
            sensor,
            faults: faults.clone(),
            path_length_m: 0.0,
            rows: Vec::new(),
        }
    }

    /// Measurements lost so far.
    pub(crate) fn dropped(&self) -> usize {
        self.sensor.dropped
    }

    /// One control period toward `target`. `on_sample(t, state, ground_velocity)` sees every
    /// fine sample after the start of the period.
    pub(crate) fn step(
        &mut self,
        controller: &mut dyn FeedbackController,
        plant: &mut dyn Plant,
        target: [f64; 2],
        mut on_sample: impl FnMut(f64, &[f64; 6], [f64; 2]),
    ) -> &StepRow {
        let t = self.time();
        let state = plant.state();
        let measured = self.sensor.measure(t, state);
        let d = controller.control(t, &measured);
        let u = self.faults.saturate(clamp_input(d.u));
        let chunks = (self.control_period / FINE_SAMPLE_S).round().max(1.0) as usize;
        let dt = self.control_period / chunks as f64;
        let mut last = state;
        for i in 0..chunks {
            plant.advance(u, dt);
            let s = plant.state();
            let ts = t + (i + 1) as f64 * dt;
            self.path_length_m += (s[0] - last[0]).hypot(s[1] - last[1]);
            self.sensor.record(ts, s);
            on_sample(ts, &s, plant.ground_velocity());
            last = s;
        }
        self.rows.push(StepRow {
            t,
            state,
            measured,
            u,
            outputs: ErrorOutputs::at(&state, target),
            mode: d.mode,
            status: d.status,
            converged: d.converged,
            solve_us: d.solve_us,
            iterations: d.iterations,
        });
        &self.rows[self.rows.len() - 1]
    }
}

/// How a closed-loop run goes: its length, control period, faults and seed.
#[derive(Clone, Debug, PartialEq)]
pub struct RunSettings {
    /// Simulated time (s); the run has `round(duration_s / control_period_s)` periods.
    pub duration_s: f64,
    /// Control period (s).
    pub control_period_s: f64,
    /// Plant-side faults (the sensor's; the plant's own, parameters, are the caller's plant).
    pub faults: Faults,
    /// Seed of the run's random draws.
    pub seed: u64,
}

/// Runs `controller` on `plant` from `start` toward `target` for `duration_s` seconds.
///
/// The controller is reset and given the target first; the plant is reset to `start`.
/// `noise_sigma` is the standard deviation of additive Gaussian measurement noise on `X`, `Y`
/// (m) and `ψ` (rad); the velocities `u, v, ω` get `noise_sigma / 10`. The noise is drawn from
/// ChaCha8 seeded with `seed`. The number of control periods is `round(duration_s /
/// control_period)`.
#[allow(clippy::too_many_arguments)]
pub fn run_closed_loop(
    controller: &mut dyn FeedbackController,
    plant: &mut dyn Plant,
    target: [f64; 2],
    start: [f64; 6],
    duration_s: f64,
    control_period: f64,
    noise_sigma: f64,
    seed: u64,
) -> RunRecord {
    let settings = RunSettings {
        duration_s,
        control_period_s: control_period,
        faults: Faults::noise(noise_sigma),
        seed,
    };
    run_with(controller, plant, target, start, &settings)
}

/// Runs `controller` on `plant` from `start` toward `target` with the sensor and actuator
/// faults of `settings` (the plant's parameters are set on `plant` by the caller, for
/// instance from [`Faults::plant_params`]).
pub fn run_with(
    controller: &mut dyn FeedbackController,
    plant: &mut dyn Plant,
    target: [f64; 2],
    start: [f64; 6],
    settings: &RunSettings,
) -> RunRecord {
    let control_period = settings.control_period_s;
    controller.reset();
    controller.set_target(target[0], target[1]);
    plant.reset(start);
    let mut lp = ClosedLoop::new(control_period, &settings.faults, settings.seed, start);
    let steps = (settings.duration_s / control_period).round().max(0.0) as usize;
    let mut arrival: Option<f64> = None;
    let at_rest = |s: &[f64; 6], v: [f64; 2]| success::arrived([s[0], s[1]], v, target);
    if at_rest(&start, plant.ground_velocity()) {
        arrival = Some(0.0);
    }
    for _ in 0..steps {
        lp.step(controller, plant, target, |t, s, v| {
            if arrival.is_none() && at_rest(s, v) {
                arrival = Some(t);
            }
        });
    }
    let final_state = plant.state();
    let ground = plant.ground_velocity();
    let n = lp.rows.len().max(1) as f64;
    let summary = RunSummary {
        controller: controller.name().to_owned(),
        plant: plant.name().to_owned(),
        target,
        start,
        duration_s: lp.time(),
        control_period_s: control_period,
        noise_sigma: settings.faults.noise_sigma,
        faults: settings.faults.clone(),
        dropped_measurements: lp.dropped(),
        seed: settings.seed,
        terminal_error_m: success::distance([final_state[0], final_state[1]], target),
        final_speed_mps: success::speed(ground),
        path_length_m: lp.path_length_m,
        time_to_arrive_s: arrival,
        success: at_rest(&final_state, ground),
        converged_fraction: lp.rows.iter().filter(|r| r.converged).count() as f64 / n,
        max_solve_us: lp.rows.iter().map(|r| r.solve_us).fold(0.0, f64::max),
        mean_solve_us: lp.rows.iter().map(|r| r.solve_us).sum::<f64>() / n,
        final_state,
    };
    RunRecord {
        summary,
        rows: lp.rows,
    }
}

/// The CSV header of [`write_trajectory_csv`].
pub const CSV_HEADER: &str = "t,X,Y,psi,u,v,omega,u1,u2,V_e,alpha_h,alpha_v,r,speed,mode,status,converged,solve_us,iterations";

/// Writes rows as CSV ([`CSV_HEADER`]); if `final_state` is given (at `final_t`), a last line
/// holds it with the input, mode and solver fields empty.
pub fn write_trajectory_csv(
    out: &mut dyn Write,
    rows: &[StepRow],
    target: [f64; 2],
    final_sample: Option<(f64, [f64; 6])>,
) -> std::io::Result<()> {
    writeln!(out, "{CSV_HEADER}")?;
    for r in rows {
        writeln!(out, "{}", csv_row(r))?;
    }
    if let Some((t, s)) = final_sample {
        let o = ErrorOutputs::at(&s, target);
        let [x, y, psi, u, v, w] = s;
        writeln!(
            out,
            "{t},{x},{y},{psi},{u},{v},{w},,,{},{},{},{},{},,,,,",
            o.v_e, o.alpha_h, o.alpha_v, o.r, o.speed
        )?;
    }
    Ok(())
}

/// One row of [`CSV_HEADER`] (without the newline).
pub(crate) fn csv_row(r: &StepRow) -> String {
    let [x, y, psi, u, v, w] = r.state;
    let o = &r.outputs;
    format!(
        "{},{x},{y},{psi},{u},{v},{w},{},{},{},{},{},{},{},{},{},{},{},{}",
        r.t,
        r.u[0],
        r.u[1],
        o.v_e,
        o.alpha_h,
        o.alpha_v,
        o.r,
        o.speed,
        csv_field(&r.mode),
        csv_field(&r.status),
        r.converged,
        r.solve_us,
        r.iterations
    )
}

/// Quotes a CSV field when it holds a comma, quote or newline.
fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_owned()
    }
}

/// The phases of a run's approach that paper Sect. 4.2 describes for TSOV toward (4, 0)
/// ("thrust stops ≈ 15 s, twist-braking starts ≈ 50 s"), measured on the applied inputs.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct BrakingPhases {
    /// Control instant of the largest surge velocity (s).
    pub peak_surge_time_s: f64,
    /// Largest surge velocity (m/s).
    pub peak_surge_mps: f64,
    /// First control instant after the first thrust at which `u1 <` [`BrakingPhases::THRUST_OFF`] (s).
    pub thrust_stop_s: Option<f64>,
    /// First control instant after `thrust_stop_s` at which `|u2| >` [`BrakingPhases::TWIST_ON`] (s).
    pub twist_start_s: Option<f64>,
}

impl BrakingPhases {
    /// Thrust counts as stopped below this `u1` (2 % of its bound).
    pub const THRUST_OFF: f64 = 0.01;
    /// Steering counts as active above this `|u2|` (5 % of its bound).
    pub const TWIST_ON: f64 = 0.01;
}

impl RunRecord {
    /// The braking phases of this run (see [`BrakingPhases`]).
    pub fn braking_phases(&self) -> BrakingPhases {
        let peak = self
            .rows
            .iter()
            .fold(None::<&StepRow>, |best, r| match best {
                Some(b) if b.state[3] >= r.state[3] => Some(b),
                _ => Some(r),
            });
        let first_thrust = self
            .rows
            .iter()
            .position(|r| r.u[0] >= BrakingPhases::THRUST_OFF);
        let stop = first_thrust.and_then(|k| {
            self.rows[k..]
                .iter()
                .position(|r| r.u[0] < BrakingPhases::THRUST_OFF)
                .map(|j| k + j)
        });
        let twist = stop.and_then(|k| {
            self.rows[k..]
                .iter()
                .find(|r| r.u[1].abs() > BrakingPhases::TWIST_ON)
                .map(|r| r.t)
        });
        BrakingPhases {
            peak_surge_time_s: peak.map_or(0.0, |r| r.t),
            peak_surge_mps: peak.map_or(0.0, |r| r.state[3]),
            thrust_stop_s: stop.map(|k| self.rows[k].t),
            twist_start_s: twist,
        }
    }

    /// Writes the run's trajectory CSV (with the final state as the last line) to `path`.
    pub fn write_csv(&self, path: &Path) -> Result<(), SimError> {
        let mut f = std::io::BufWriter::new(
            std::fs::File::create(path).map_err(|e| SimError::io(path, e))?,
        );
        write_trajectory_csv(
            &mut f,
            &self.rows,
            self.summary.target,
            Some((self.summary.duration_s, self.summary.final_state)),
        )
        .and_then(|()| f.flush())
        .map_err(|e| SimError::io(path, e))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::AveragedPlant;

    /// A controller that always returns the same input.
    struct Constant([f64; 2]);

    impl FeedbackController for Constant {
        fn name(&self) -> &str {
            "constant"
        }
        fn reset(&mut self) {}
        fn set_target(&mut self, _: f64, _: f64) {}
        fn control(&mut self, _: f64, _: &[f64; 6]) -> ControlDecision {
            ControlDecision {
                u: self.0,
                status: "Solved".into(),
                converged: true,
                mode: "only".into(),
                solve_us: 1.0,
                iterations: 1,
            }
        }
    }

    #[test]
    fn open_loop_through_closed_loop_matches_plant() {
        let mut c = Constant([0.5, 0.0]);
        let mut p = AveragedPlant::new();
        let rec = run_closed_loop(&mut c, &mut p, [4.0, 0.0], [0.0; 6], 20.0, 1.0, 0.0, 1);
        assert_eq!(rec.rows.len(), 20);
        let mut q = AveragedPlant::new();
        q.advance([0.5, 0.0], 20.0);
        let d = (rec.summary.final_state[0] - q.state()[0]).abs();
        assert!(
            d < 1e-12,
            "fine sampling must not change the trajectory: {d}"
        );
        assert!(
            (rec.summary.path_length_m - q.state()[0]).abs() < 1e-9,
            "straight path length = X"
        );
        assert_eq!(rec.summary.converged_fraction, 1.0);
        assert_eq!(rec.summary.time_to_arrive_s, None);
        assert!(!rec.summary.success);
    }

    #[test]
    fn input_is_clamped_and_noise_is_seeded() {
        let mut c = Constant([3.0, -1.0]);
        let mut p = AveragedPlant::new();
        let a = run_closed_loop(&mut c, &mut p, [4.0, 0.0], [0.0; 6], 5.0, 1.0, 0.01, 7);
        assert_eq!(a.rows[0].u, [0.5, -0.2]);
        let b = run_closed_loop(&mut c, &mut p, [4.0, 0.0], [0.0; 6], 5.0, 1.0, 0.01, 7);
        assert_eq!(
            a.rows[3].measured, b.rows[3].measured,
            "same seed, same noise"
        );
        assert_ne!(a.rows[3].measured, a.rows[3].state);
    }

    #[test]
    fn csv_has_header_rows_and_final_line() {
        let mut c = Constant([0.2, 0.0]);
        let mut p = AveragedPlant::new();
        let rec = run_closed_loop(&mut c, &mut p, [1.0, 0.0], [0.0; 6], 3.0, 1.0, 0.0, 0);
        let mut buf = Vec::new();
        write_trajectory_csv(
            &mut buf,
            &rec.rows,
            [1.0, 0.0],
            Some((3.0, rec.summary.final_state)),
        )
        .unwrap();
        let text = String::from_utf8(buf).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 5);
        let ncol = CSV_HEADER.split(',').count();
        assert!(lines.iter().all(|l| l.split(',').count() == ncol), "{text}");
    }
}
