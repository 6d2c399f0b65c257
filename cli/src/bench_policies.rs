//! `tsov bench`'s real-time report: for each policy (converged SQP with the `exact` and the
//! `control` tolerance presets, RTI, the real-time policy with 2 and 4 preparation
//! iterations) the closed loops toward the paper's 8 targets on the averaged plant, with the
//! feedback latency (the time from the measured state to the input), the preparation time,
//! the whole step, the iterations, the time per solver phase and the closed-loop result.
//!
//! A converged policy's feedback is its whole `step`. A real-time policy runs `prepare()`
//! (at the model's one-period prediction from the last state and input) after the plant
//! advanced and before it is measured, then `feedback(x)`: the two are timed apart.

use std::time::Instant;

use serde_json::{Value, json};
use tsov_fish::WaterCurrent;
use tsov_fish::experiments::{PAPER_TARGETS, PlantKind};
use tsov_fish::nmpc::Config;
use tsov_runtime::{Policy, Preset, Settings};

use crate::bench::{make_controller, percentiles, run_error};
use crate::commands::CliError;

/// The policies the report flies, by name.
fn policies() -> Vec<(&'static str, Settings)> {
    let base = Settings {
        phase_times: true,
        ..Settings::default()
    };
    vec![
        ("converged/exact", base.with_preset(Preset::Exact)),
        ("converged/control", base.with_preset(Preset::Control)),
        ("rti", base.with_policy(Policy::RealTime { iterations: 0 })),
        (
            "realtime:2",
            base.with_policy(Policy::RealTime { iterations: 2 }),
        ),
        (
            "realtime:4",
            base.with_policy(Policy::RealTime { iterations: 4 }),
        ),
    ]
}

/// What one policy's closed loops measured (µs; phases summed over the steps).
#[derive(Default)]
struct PolicyRun {
    feedback: Vec<f64>,
    prepare: Vec<f64>,
    whole: Vec<f64>,
    iterations: Vec<f64>,
    converged: usize,
    phases: [f64; 4],
    distance: Vec<f64>,
    speed: Vec<f64>,
}

fn fly(config: Config, settings: Settings, steps: usize) -> Result<PolicyRun, CliError> {
    let realtime = matches!(settings.policy, Policy::RealTime { .. });
    let mut run = PolicyRun::default();
    for &target in PAPER_TARGETS.iter() {
        let mut ctl = make_controller(config)?;
        ctl.set_settings(settings).map_err(run_error)?;
        ctl.set_target(target[0], target[1]).map_err(run_error)?;
        let mut plant = PlantKind::Averaged.make(WaterCurrent::default());
        plant.reset([0.0; 6]);
        let mut u = [0.0; 2];
        for k in 0..steps {
            let mut prepare_us = 0.0;
            if realtime && k > 0 {
                let t = Instant::now();
                ctl.prepare();
                prepare_us = t.elapsed().as_secs_f64() * 1e6;
            }
            let x = plant.state();
            let t = Instant::now();
            let info = if realtime {
                ctl.feedback(&x, &mut u)
            } else {
                ctl.step(&x, &mut u)
            };
            let feedback_us = t.elapsed().as_secs_f64() * 1e6;
            let info = info.map_err(|e| CliError::Run(format!("step failed: {e}")))?;
            // The first feedback prepares itself: its preparation is inside its time.
            if !info.prepared_in_feedback {
                run.feedback.push(feedback_us);
            }
            if realtime && k > 0 {
                run.prepare.push(prepare_us);
            }
            run.whole.push(prepare_us + feedback_us);
            run.iterations.push(info.iterations as f64);
            run.converged += usize::from(info.status.is_converged());
            let p = info.phases;
            for (acc, v) in run
                .phases
                .iter_mut()
                .zip([p.linearize, p.hessian, p.qp, p.line_search])
            {
                *acc += v * 1e6;
            }
            plant.advance(u, 1.0);
        }
        let x = plant.state();
        run.distance
            .push((x[0] - target[0]).hypot(x[1] - target[1]));
        run.speed.push(x[3].hypot(x[4]));
    }
    Ok(run)
}

fn stats(v: &[f64]) -> Value {
    let mut v = v.to_vec();
    let (m, p99, max) = percentiles(&mut v);
    json!({ "median": m, "p99": p99, "max": max, "n": v.len() })
}

/// The report of every policy on `config`, `steps` control periods (1 s each) per target.
pub(crate) fn policies_report(config: Config, steps: usize) -> Result<Value, CliError> {
    let mut out = serde_json::Map::new();
    for (name, settings) in policies() {
        let run = fly(config, settings, steps)?;
        let n = run.whole.len().max(1) as f64;
        let reached = run
            .distance
            .iter()
            .zip(&run.speed)
            .filter(|(d, s)| **d < 0.02 && **s < 0.01)
            .count();
        let [lin, hess, qp, ls] = run.phases.map(|v| v / n);
        out.insert(
            name.to_owned(),
            json!({
                "feedback_us": stats(&run.feedback),
                "prepare_us": stats(&run.prepare),
                "step_us": stats(&run.whole),
                "iterations": stats(&run.iterations),
                "iterations_mean": run.iterations.iter().sum::<f64>() / n,
                "converged_fraction": run.converged as f64 / n,
                "phases_us_per_step": {
                    "linearize": lin, "hessian": hess, "qp": qp, "line_search": ls,
                },
                "final_distance_m": run.distance,
                "final_speed_mps": run.speed,
                "mean_final_distance_m": run.distance.iter().sum::<f64>() / run.distance.len().max(1) as f64,
                "targets_within_2cm_below_1cms": reached,
            }),
        );
    }
    Ok(Value::Object(out))
}
