//! `tsov sim --spec FILE`: a closed loop of any spec. The plant is the spec's own ODE
//! integrated by RK4 with [`SpecPlant::REFINEMENT`] times the spec's substeps per control
//! period; the controller is the reference solver ([`SpecMpc`]) or, for a spec compiled into
//! this binary, its generated controller.

use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

use serde_json::{Value, json};
use tsov_model_spec::ModelSpec;
use tsov_reference::ReferenceStatus;
use tsov_reference::spec_ocp::SpecOcp;
use tsov_reference::spec_ocp_loop::{SpecMpc, SpecPlant, stage_cost};
use tsov_runtime::DynController;

use crate::any_spec::{
    compiled_config, controller_index, parse_state, parse_target, refuse_fish_options, spec_params,
    status_name,
};
use crate::check::load_spec;
use crate::commands::{CliError, SimArgs, SolverKind, print_out, run_err, usage};
use crate::sweep::parse_params;

/// Control periods a run may take at most (a longer `--duration` is refused up front).
const MAX_STEPS: usize = 1_000_000;

/// One control period of the loop.
struct Period {
    t: f64,
    x: Vec<f64>,
    u: Vec<f64>,
    mode: String,
    status: String,
    converged: bool,
    iterations: usize,
    solve_us: f64,
    ocp_cost: f64,
}

/// A controller in the loop: the reference solver or a generated controller.
enum LoopController<'a> {
    Reference(SpecMpc<'a>),
    Generated(Box<dyn DynController>),
}

impl LoopController<'_> {
    /// One period from `x`: the input, and the period's record without `t`/`x`.
    fn control(&mut self, spec: &ModelSpec, x: &[f64]) -> Result<Period, CliError> {
        let start = Instant::now();
        let (u, mode, status, converged, iterations, ocp_cost) = match self {
            LoopController::Reference(mpc) => {
                let sol = mpc.control(x);
                let nu = spec.inputs.len();
                let mode = spec
                    .modes
                    .get(mpc.mode())
                    .map_or(String::new(), |m| m.name.clone());
                let converged = sol.status == ReferenceStatus::Solved;
                let u = sol.w.get(..nu).map(<[f64]>::to_vec).unwrap_or_default();
                (
                    u,
                    mode,
                    status_name(&sol),
                    converged,
                    sol.iterations,
                    sol.cost,
                )
            }
            LoopController::Generated(ctl) => {
                let mut u = vec![0.0; ctl.nu()];
                let step = ctl.step(x, &mut u).map_err(run_err)?;
                let converged = step.status.as_str() == "solved";
                let mode = ctl.mode_name().to_owned();
                let status = step.status.as_str().to_owned();
                (u, mode, status, converged, step.iterations, step.cost)
            }
        };
        Ok(Period {
            t: 0.0,
            x: Vec::new(),
            u,
            mode,
            status,
            converged,
            iterations,
            solve_us: start.elapsed().as_secs_f64() * 1e6,
            ocp_cost,
        })
    }
}

/// `tsov sim --spec FILE`.
pub fn sim_spec(a: &SimArgs, path: &Path) -> Result<(), CliError> {
    refuse_fish_options(&[
        ("--start", a.start.is_some()),
        ("--config", a.config.is_some()),
        ("--plant", a.plant.is_some()),
        ("--current", a.current.is_some()),
        ("--seed", a.seed.is_some()),
    ])?;
    refuse_fish_options(&a.faults.given())?;
    let spec = load_spec("--spec", path)?;
    let x0 = match &a.state {
        Some(text) => parse_state(&spec, "--state", text)?,
        None => vec![0.0; spec.states.len()],
    };
    let target = a
        .target
        .as_deref()
        .map(|t| parse_target(&spec, t))
        .transpose()?;
    let overrides = parse_params(&a.params)?;
    let controller = controller_index(&spec, a.controller.as_deref())?;
    let params = spec_params(&spec, target.as_deref(), &overrides)?;
    let dt = spec.horizon.dt;
    let duration = a.duration.unwrap_or(5.0 * spec.horizon.n as f64 * dt);
    if !(duration.is_finite() && duration > 0.0) {
        return Err(usage("--duration: must be a positive number of seconds"));
    }
    let steps_f = (duration / dt - 1e-9).ceil();
    if steps_f > MAX_STEPS as f64 {
        return Err(usage(format!(
            "--duration: {duration} s is {steps_f} control periods of {dt} s; at most \
             {MAX_STEPS} are run"
        )));
    }
    let steps = (steps_f as usize).max(1);
    let out = match &a.out {
        Some(dir) => Some(crate::faults::prepare_out(dir, a.force)?),
        None => None,
    };
    let ocp = SpecOcp::new(spec.clone());
    let solver = a.solver.unwrap_or(SolverKind::Reference);
    let mut ctl = match solver {
        SolverKind::Reference => LoopController::Reference(
            SpecMpc::new(&ocp, controller, params.clone())
                .ok_or_else(|| usage("--controller: no such controller"))?,
        ),
        SolverKind::Generated => {
            let config = compiled_config(&spec, path)?;
            let name = &spec.controllers[controller].name;
            let mut c = tsov_fish::nmpc::build_dyn(name, config).map_err(usage)?;
            for (i, v) in params.iter().enumerate() {
                c.set_param(i, *v).map_err(run_err)?;
            }
            LoopController::Generated(c)
        }
    };
    let plant = SpecPlant::new(&ocp);
    let mut x = x0.clone();
    let mut periods = Vec::with_capacity(steps);
    let mut closed_loop_cost = 0.0;
    for k in 0..steps {
        let mut period = ctl.control(&spec, &x)?;
        let next = plant.step(&x, &period.u, &params, dt);
        let mode = spec.modes.iter().position(|m| m.name == period.mode);
        if let Some(m) = mode {
            closed_loop_cost += stage_cost(
                &ocp,
                &ocp_weights(&ocp, m, &params),
                &next,
                &period.u,
                &params,
            );
        }
        period.t = k as f64 * dt;
        period.x = std::mem::replace(&mut x, next);
        periods.push(period);
        if x.iter().any(|v| !v.is_finite()) {
            return Err(run_err(format!(
                "the plant's state is not finite after {:.6} s (the spec's ODE diverged)",
                (k + 1) as f64 * dt
            )));
        }
    }
    let summary = summary(
        &spec,
        path,
        &ocp,
        &params,
        solver,
        controller,
        &plant,
        &periods,
        &x,
        closed_loop_cost,
    );
    if let Some(out) = out {
        let dir = out.path();
        let text = serde_json::to_string_pretty(&summary).map_err(run_err)?;
        std::fs::write(dir.join(format!("{}.json", spec.name)), text).map_err(run_err)?;
        std::fs::write(
            dir.join(format!("{}.csv", spec.name)),
            csv(&spec, &periods, &x, dt * steps as f64),
        )
        .map_err(run_err)?;
        let dest = crate::faults::commit_out(out, None)?;
        eprintln!("wrote {}", dest.display());
    }
    if a.json {
        let text = serde_json::to_string_pretty(&summary).map_err(run_err)?;
        print_out(&text)
    } else {
        print_out(summary_text(&spec, &summary).trim_end())
    }
}

fn ocp_weights(ocp: &SpecOcp, mode: usize, p: &[f64]) -> tsov_reference::Weights {
    use tsov_reference::ReferenceOcp;
    ocp.weights(mode, p)
}

fn named(names: impl Iterator<Item = String>, values: &[f64]) -> Value {
    Value::Object(names.zip(values.iter().map(|v| json!(v))).collect())
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    match v.len() {
        0 => 0.0,
        n if n % 2 == 1 => v[n / 2],
        n => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
}

#[allow(clippy::too_many_arguments)]
fn summary(
    spec: &ModelSpec,
    path: &Path,
    ocp: &SpecOcp,
    params: &[f64],
    solver: SolverKind,
    controller: usize,
    plant: &SpecPlant<'_>,
    periods: &[Period],
    x: &[f64],
    closed_loop_cost: f64,
) -> Value {
    use tsov_reference::ReferenceOcp;
    let state_names = || spec.states.iter().map(|s| s.name.clone());
    let n = periods.len().max(1) as f64;
    let iters: Vec<usize> = periods.iter().map(|p| p.iterations).collect();
    let mut times: Vec<f64> = periods.iter().map(|p| p.solve_us).collect();
    let mean_us = times.iter().sum::<f64>() / n;
    let max_us = times.iter().copied().fold(0.0, f64::max);
    let median_us = median(&mut times);
    let mut statuses = serde_json::Map::new();
    for p in periods {
        let c = statuses.entry(p.status.clone()).or_insert(json!(0));
        *c = json!(c.as_u64().unwrap_or(0) + 1);
    }
    let dt = spec.horizon.dt;
    json!({
        "spec": path.display().to_string(),
        "model": spec.name,
        "solver": match solver { SolverKind::Reference => "reference", SolverKind::Generated => "generated" },
        "controller": spec.controllers[controller].name,
        "dt": dt,
        "steps": periods.len(),
        "duration_s": dt * periods.len() as f64,
        "plant": { "integrator": "rk4", "substeps_per_period": plant.substeps() },
        "params": named(spec.params.iter().map(|p| p.name.clone()), params),
        "initial_state": named(state_names(), periods.first().map_or(x, |p| &p.x)),
        "final_state": named(state_names(), x),
        "final_outputs": named(spec.outputs.iter().map(|o| o.name.clone()), &ocp.outputs(x, params)),
        "final_mode": periods.last().map(|p| p.mode.clone()),
        "closed_loop_cost": closed_loop_cost,
        "last_ocp_cost": periods.last().map(|p| p.ocp_cost),
        "converged_steps": periods.iter().filter(|p| p.converged).count(),
        "statuses": statuses,
        "iterations": {
            "mean": iters.iter().sum::<usize>() as f64 / n,
            "max": iters.iter().max().copied().unwrap_or(0),
        },
        "time_per_step_us": {
            "mean": mean_us,
            "median": median_us,
            "max": max_us,
        },
    })
}

fn summary_text(spec: &ModelSpec, s: &Value) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{} ({}): {} steps of {} s, solver {}, controller {}",
        s["model"].as_str().unwrap_or(""),
        s["spec"].as_str().unwrap_or(""),
        s["steps"],
        s["dt"],
        s["solver"].as_str().unwrap_or(""),
        s["controller"].as_str().unwrap_or("")
    );
    let _ = writeln!(
        out,
        "plant: the spec's ODE, RK4 with {} substeps per period",
        s["plant"]["substeps_per_period"]
    );
    // In declaration order (the JSON object's keys are sorted).
    let fmt_map = |v: &Value, names: &mut dyn Iterator<Item = &str>| -> String {
        names
            .map(|k| format!("{k} = {:.6}", v[k].as_f64().unwrap_or(f64::NAN)))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let _ = writeln!(
        out,
        "final state: {}",
        fmt_map(
            &s["final_state"],
            &mut spec.states.iter().map(|x| x.name.as_str())
        )
    );
    let _ = writeln!(
        out,
        "final outputs: {}",
        fmt_map(
            &s["final_outputs"],
            &mut spec.outputs.iter().map(|x| x.name.as_str())
        )
    );
    let _ = writeln!(
        out,
        "final mode: {}",
        s["final_mode"].as_str().unwrap_or("")
    );
    let _ = writeln!(
        out,
        "closed-loop cost: {:.6e} (stage cost of each period, summed); last OCP cost: {:.6e}",
        s["closed_loop_cost"].as_f64().unwrap_or(f64::NAN),
        s["last_ocp_cost"].as_f64().unwrap_or(f64::NAN)
    );
    let _ = writeln!(
        out,
        "converged steps: {} of {} ({})",
        s["converged_steps"], s["steps"], s["statuses"]
    );
    let _ = writeln!(
        out,
        "iterations per step: mean {:.2}, max {}",
        s["iterations"]["mean"].as_f64().unwrap_or(f64::NAN),
        s["iterations"]["max"]
    );
    let _ = writeln!(
        out,
        "time per step: median {:.1} us, mean {:.1} us, max {:.1} us",
        s["time_per_step_us"]["median"].as_f64().unwrap_or(f64::NAN),
        s["time_per_step_us"]["mean"].as_f64().unwrap_or(f64::NAN),
        s["time_per_step_us"]["max"].as_f64().unwrap_or(f64::NAN)
    );
    out
}

/// The trajectory as CSV: one row per period (`t`, the states at its start, the inputs
/// applied, mode, status, iterations, solve time), and the final state.
fn csv(spec: &ModelSpec, periods: &[Period], x_final: &[f64], t_final: f64) -> String {
    let mut out = String::from("t");
    for s in &spec.states {
        let _ = write!(out, ",{}", s.name);
    }
    for i in &spec.inputs {
        let _ = write!(out, ",{}", i.name);
    }
    out.push_str(",mode,status,iterations,solve_us\n");
    for p in periods {
        let _ = write!(out, "{}", p.t);
        for v in p.x.iter().chain(&p.u) {
            let _ = write!(out, ",{v}");
        }
        let _ = writeln!(
            out,
            ",{},{},{},{:.1}",
            p.mode, p.status, p.iterations, p.solve_us
        );
    }
    let _ = write!(out, "{t_final}");
    for v in x_final {
        let _ = write!(out, ",{v}");
    }
    out.push_str(&",".repeat(spec.inputs.len()));
    out.push_str(",,,,\n");
    out
}
