//! `solve`, `eval` and `sim` with `--spec FILE`: any model, through the reference solver (the
//! spec interpreter with dual-number derivatives), or through the generated controller when
//! the spec is one of those compiled into this binary (the fish specs, matched by model name
//! and by the text of the file).

use std::path::Path;
use std::time::Instant;

use serde_json::{Value, json};
use tsov_fish::nmpc::Config;
use tsov_model_spec::ModelSpec;
use tsov_reference::spec_ocp::SpecOcp;
use tsov_reference::{ReferenceSettings, ReferenceSolution};

use crate::check::{load_spec, target_names};
use crate::commands::{
    CliError, EvalArgs, Problem, ProblemArgs, SolveArgs, SolverKind, generated_any, parse_list,
    print_json, usage,
};
use crate::sweep::parse_params;

/// Indices (into the spec's params) of the target parameters, in the order `--target` takes
/// their values.
pub fn target_indices(spec: &ModelSpec) -> Vec<usize> {
    spec.target.map(|(ix, iy)| vec![ix, iy]).unwrap_or_default()
}

/// The fish controller names, for the message when one is asked of another spec.
const FISH_CONTROLLERS: [&str; 7] = ["tsov", "tsov_pose", "hov", "vov", "pe", "pcpe", "hov-pid"];

/// Index of controller `name` of `spec` (default: the first one), with a message naming the
/// spec's controllers otherwise.
pub fn controller_index(spec: &ModelSpec, name: Option<&str>) -> Result<usize, CliError> {
    let names: Vec<&str> = spec.controllers.iter().map(|c| c.name.as_str()).collect();
    match name {
        None if names.is_empty() => Err(usage(format!(
            "spec `{}` declares no controller",
            spec.name
        ))),
        None => Ok(0),
        Some(n) => names.iter().position(|c| *c == n).ok_or_else(|| {
            let fish = if FISH_CONTROLLERS.contains(&n) && !spec.name.starts_with("robotic_fish") {
                " (that is a controller of the robotic fish study)"
            } else {
                ""
            };
            usage(format!(
                "--controller: spec `{}` has no controller `{n}`{fish}; its controllers: {}",
                spec.name,
                names.join(", ")
            ))
        }),
    }
}

/// The spec's parameter defaults with the target values and the `NAME=VALUE` overrides.
pub fn spec_params(
    spec: &ModelSpec,
    target: Option<&[f64]>,
    overrides: &[(String, f64)],
) -> Result<Vec<f64>, CliError> {
    let mut p: Vec<f64> = spec.params.iter().map(|p| p.default).collect();
    if let Some(values) = target {
        let idx = target_indices(spec);
        if idx.len() != values.len() {
            return Err(usage(format!(
                "--target: spec `{}` takes {} target values, got {}",
                spec.name,
                idx.len(),
                values.len()
            )));
        }
        for (i, v) in idx.iter().zip(values) {
            if let Some(slot) = p.get_mut(*i) {
                *slot = *v;
            }
        }
    }
    for (name, v) in overrides {
        let i = spec
            .params
            .iter()
            .position(|q| &q.name == name)
            .ok_or_else(|| {
                usage(format!(
                    "--param: spec `{}` has no parameter `{name}`; its parameters: {}",
                    spec.name,
                    spec.params
                        .iter()
                        .map(|q| q.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ))
            })?;
        if let Some(slot) = p.get_mut(i) {
            *slot = *v;
        }
    }
    Ok(p)
}

/// `--state` of a spec: one number per state, the names in the message.
pub fn parse_state(spec: &ModelSpec, option: &str, text: &str) -> Result<Vec<f64>, CliError> {
    parse_list(option, text, spec.states.len()).map_err(|e| {
        usage(format!(
            "{e} (the states of `{}`: {})",
            spec.name,
            spec.states
                .iter()
                .map(|s| s.name.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        ))
    })
}

/// `--target` of a spec: one number per target parameter.
pub fn parse_target(spec: &ModelSpec, text: &str) -> Result<Vec<f64>, CliError> {
    let names = target_names(spec);
    if names.is_empty() {
        return Err(usage(format!(
            "--target: spec `{}` declares no `target`; set its parameters with --param NAME=VALUE",
            spec.name
        )));
    }
    parse_list("--target", text, names.len()).map_err(|e| {
        usage(format!(
            "{e} (the target of `{}`: {})",
            spec.name,
            names.join(", ")
        ))
    })
}

/// The compiled fish configuration whose generated controller is this spec, or why not.
pub fn compiled_config(spec: &ModelSpec, path: &Path) -> Result<Config, CliError> {
    use tsov_generated::{robotic_fish, robotic_fish_beat, robotic_fish_default};
    let (config, sha) = match spec.name.as_str() {
        "robotic_fish" => (Config::Paper, robotic_fish::SPEC_SHA256),
        "robotic_fish_default" => (Config::Default, robotic_fish_default::SPEC_SHA256),
        "robotic_fish_beat" => (Config::Beat, robotic_fish_beat::SPEC_SHA256),
        other => {
            return Err(usage(format!(
                "--solver generated: model `{other}` is not compiled into this binary (compiled: \
                 robotic_fish, robotic_fish_default, robotic_fish_beat); use --solver \
                 reference, or compile it with `tsov gen --spec FILE --crate DIR`"
            )));
        }
    };
    // The compiled hash covers the spec and every file it includes.
    let source = tsov_model_spec::load_file(path)
        .map_err(|e| usage(format!("--spec: {e}")))?
        .combined_source();
    if tsov_codegen::sha256_hex(&source) != sha {
        return Err(usage(format!(
            "--solver generated: {} differs from the text `{}` was compiled from; rebuild \
             tsov, or use --solver reference",
            path.display(),
            spec.name
        )));
    }
    Ok(config)
}

/// Options that belong to the fish only, refused with `--spec`.
pub fn refuse_fish_options(given: &[(&str, bool)]) -> Result<(), CliError> {
    match given.iter().find(|(_, present)| *present) {
        Some((name, _)) => Err(usage(format!(
            "{name}: an option of the robotic fish study; with --spec the spec file defines \
             the model, its plant and its problem"
        ))),
        None => Ok(()),
    }
}

/// A spec's problem for the reference solver: parameters, controller, mode.
pub struct RefProblem {
    /// The spec behind the interpreter.
    pub ocp: SpecOcp,
    /// Parameter values (defaults, target, overrides).
    pub params: Vec<f64>,
    /// The mode of the solve.
    pub mode: usize,
}

/// The reference problem of `ocp` from `x0`: the controller's supervisor picks the mode from
/// its initial one unless `mode` forces it.
pub fn ref_problem(
    ocp: SpecOcp,
    x0: &[f64],
    params: Vec<f64>,
    controller: usize,
    mode: Option<&str>,
) -> Result<RefProblem, CliError> {
    let spec = ocp.spec();
    let mode = match mode {
        Some(m) => ocp.mode_index(m).ok_or_else(|| {
            usage(format!(
                "--mode: unknown mode `{m}` (modes: {})",
                spec.modes
                    .iter()
                    .map(|m| m.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            ))
        })?,
        None => {
            let initial = spec.controllers.get(controller).map_or(0, |c| c.initial);
            ocp.evaluator().next_mode(controller, initial, x0, &params)
        }
    };
    Ok(RefProblem { ocp, params, mode })
}

fn cost_parts(cp: &tsov_reference::CostParts) -> Value {
    json!({
        "outputs": cp.outputs.iter().sum::<f64>(),
        "inputs": cp.inputs.iter().sum::<f64>(),
        "soft": cp.soft.iter().sum::<f64>(),
        "terminal": cp.terminal.iter().sum::<f64>(),
    })
}

fn output_names(r: &RefProblem) -> Vec<String> {
    r.ocp
        .spec()
        .outputs
        .iter()
        .map(|o| o.name.clone())
        .collect()
}

/// `solve` on the reference solver from `x0`, from `init` or the cold start.
pub fn reference_solve_json(
    r: &RefProblem,
    x0: &[f64],
    init: Option<&[f64]>,
) -> Result<Value, CliError> {
    let w0 = tsov_reference::spec_ocp_loop::cold_start(&r.ocp);
    let w0 = match init {
        Some(w) if w.len() == w0.len() => w.to_vec(),
        Some(w) => {
            return Err(usage(format!(
                "--init: expected {} comma-separated numbers, got {}",
                w0.len(),
                w.len()
            )));
        }
        None => w0,
    };
    let start = Instant::now();
    let settings = ReferenceSettings::default();
    let sol = tsov_reference::solve(&r.ocp, x0, &r.params, r.mode, &w0, &settings);
    let solve_us = start.elapsed().as_secs_f64() * 1e6;
    Ok(json!({
        "solver": "reference",
        "mode": r.ocp.spec().modes[r.mode].name,
        "controls": sol.w,
        "cost": sol.cost,
        "cost_parts": cost_parts(&sol.cost_parts),
        "status": status_name(&sol),
        "iterations": sol.iterations,
        "qp_iterations": sol.qp_iterations,
        "solve_us": solve_us,
        "trajectory": sol.trajectory,
        "outputs": sol.outputs,
        "output_names": output_names(r),
    }))
}

/// The reference status as the JSON names it (`solved`, `maxiterations`, ...).
pub fn status_name(sol: &ReferenceSolution) -> String {
    format!("{:?}", sol.status).to_lowercase()
}

/// `eval` on the reference solver: the cost and trajectory of `controls` from `x0`.
pub fn reference_eval_json(
    r: &RefProblem,
    x0: &[f64],
    controls: &[f64],
) -> Result<Value, CliError> {
    let nw = r.ocp.spec().inputs.len() * r.ocp.spec().horizon.tc;
    if controls.len() != nw {
        return Err(usage(format!(
            "--controls: expected {nw} comma-separated numbers (nu × Tc = {} × {}), got {}",
            r.ocp.spec().inputs.len(),
            r.ocp.spec().horizon.tc,
            controls.len()
        )));
    }
    let ev = tsov_reference::evaluate(&r.ocp, x0, &r.params, r.mode, controls);
    Ok(json!({
        "solver": "reference",
        "mode": r.ocp.spec().modes[r.mode].name,
        "controls": controls,
        "cost": ev.cost,
        "cost_parts": cost_parts(&ev.parts),
        "hard_violation": ev.hard_violation,
        "trajectory": ev.trajectory,
        "outputs": ev.outputs,
        "output_names": output_names(r),
    }))
}

/// `solve`/`eval` with `--spec`: `controls` set for `eval`, `init` for `solve`.
fn spec_problem_json(
    a: &ProblemArgs,
    path: &Path,
    controls: Option<&[f64]>,
    init: Option<&[f64]>,
) -> Result<Value, CliError> {
    refuse_fish_options(&[("--config", a.config.is_some())])?;
    let spec = load_spec("--spec", path)?;
    let x0 = parse_state(&spec, "--state", &a.state)?;
    let target = a
        .target
        .as_deref()
        .map(|t| parse_target(&spec, t))
        .transpose()?;
    let overrides = parse_params(&a.params)?;
    let controller = controller_index(&spec, a.controller.as_deref())?;
    let params = spec_params(&spec, target.as_deref(), &overrides)?;
    let mut out = match a.solver.unwrap_or(SolverKind::Reference) {
        SolverKind::Generated => {
            let config = compiled_config(&spec, path)?;
            let x0: [f64; 6] = x0.as_slice().try_into().map_err(|_| {
                usage(format!(
                    "--solver generated: `solve` and `eval` of `{}` (a state of {}) are \
                     available with --solver reference",
                    spec.name,
                    x0.len()
                ))
            })?;
            let idx = target_indices(&spec);
            let target = [0, 1].map(|k| idx.get(k).and_then(|&i| params.get(i)).copied());
            let [Some(xt), Some(yt)] = target else {
                return Err(usage("--solver generated: the spec declares no 2-D target"));
            };
            let p = Problem {
                x0,
                target: [xt, yt],
                config,
                controller: spec.controllers[controller].name.clone(),
                mode: a.mode.clone(),
                params: overrides,
            };
            generated_any(&p, controls, init)?
        }
        SolverKind::Reference => {
            let r = ref_problem(
                SpecOcp::new(spec.clone()),
                &x0,
                params,
                controller,
                a.mode.as_deref(),
            )?;
            match controls {
                Some(w) => reference_eval_json(&r, &x0, w)?,
                None => reference_solve_json(&r, &x0, init)?,
            }
        }
    };
    if let Value::Object(map) = &mut out {
        map.insert("spec".into(), json!(path.display().to_string()));
        map.insert("model".into(), json!(spec.name));
        map.insert(
            "controller".into(),
            json!(spec.controllers[controller].name),
        );
    }
    Ok(out)
}

/// `tsov solve --spec FILE`.
pub fn solve_spec(a: &SolveArgs, path: &Path, init: Option<&[f64]>) -> Result<(), CliError> {
    let out = spec_problem_json(&a.problem, path, None, init)?;
    print_json(&out)
}

/// `tsov eval --spec FILE`.
pub fn eval_spec(a: &EvalArgs, path: &Path, controls: &[f64]) -> Result<(), CliError> {
    let out = spec_problem_json(&a.problem, path, Some(controls), None)?;
    print_json(&out)
}
