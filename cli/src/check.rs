//! `tsov check SPEC`: parse and validate a spec, then print its dimensions and items.

use std::path::{Path, PathBuf};

use clap::Args;
use serde_json::{Value, json};
use tsov_model_spec::ModelSpec;
use tsov_model_spec::spec::{IntegratorKind, Weight};

use crate::commands::{CliError, print_out, run_err, usage};

/// Arguments of `tsov check`.
#[derive(Args, Debug)]
pub struct CheckArgs {
    /// The spec file (`.nmpc`).
    pub spec: PathBuf,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
}

/// Reads and validates the spec file at `path`: a path that is not a readable file is a usage
/// error (exit code 2), a spec that does not validate a run error (exit code 1) carrying the
/// front end's `file:line:col: error: ...` message.
pub fn load_spec(option: &str, path: &Path) -> Result<ModelSpec, CliError> {
    if !path.is_file() {
        return Err(usage(format!(
            "{option}: `{}` is not a spec file (expected the path of a `.nmpc` file)",
            path.display()
        )));
    }
    // Resolves `include`s relative to the spec file.
    tsov_model_spec::load_file(path)
        .map(|loaded| loaded.spec)
        .map_err(run_err)
}

/// `tsov check`.
pub fn check_cmd(a: &CheckArgs) -> Result<(), CliError> {
    let spec = load_spec("SPEC", &a.spec)?;
    if a.json {
        let text = serde_json::to_string_pretty(&summary_json(&spec, &a.spec)).map_err(run_err)?;
        print_out(&text)
    } else {
        print_out(summary_text(&spec, &a.spec).trim_end())
    }
}

/// The first line of a doc comment.
fn first_line(doc: &str) -> &str {
    doc.lines().next().unwrap_or("").trim()
}

fn integrator_name(k: IntegratorKind) -> &'static str {
    match k {
        IntegratorKind::Rk4 => "rk4",
    }
}

fn weight_json(spec: &ModelSpec, w: &Weight) -> Value {
    match w {
        Weight::Value(v) => json!(v),
        Weight::Param(i) => json!(spec.params.get(*i).map(|p| p.name.as_str())),
    }
}

fn weights_json(spec: &ModelSpec, ws: &[(usize, Weight)], names: &[&str]) -> Value {
    let map: serde_json::Map<String, Value> = ws
        .iter()
        .map(|(i, w)| {
            let name = names.get(*i).copied().unwrap_or("?").to_owned();
            (name, weight_json(spec, w))
        })
        .collect();
    Value::Object(map)
}

/// The names of the target parameters, in the order `--target` takes their values.
pub fn target_names(spec: &ModelSpec) -> Vec<String> {
    crate::any_spec::target_indices(spec)
        .iter()
        .filter_map(|&i| spec.params.get(i).map(|p| p.name.clone()))
        .collect()
}

/// `lo <= ... <= hi` bounds as JSON (`null` for an absent side).
fn bound(v: f64) -> Value {
    if v.is_finite() { json!(v) } else { Value::Null }
}

/// The summary as JSON: dimensions, then every item by name.
pub fn summary_json(spec: &ModelSpec, path: &Path) -> Value {
    let h = &spec.horizon;
    let outputs: Vec<&str> = spec.outputs.iter().map(|o| o.name.as_str()).collect();
    let inputs: Vec<&str> = spec.inputs.iter().map(|i| i.name.as_str()).collect();
    json!({
        "spec": path.display().to_string(),
        "model": spec.name,
        "doc": first_line(&spec.doc),
        "nx": spec.states.len(),
        "nu": spec.inputs.len(),
        "np": spec.params.len(),
        "ny": spec.outputs.len(),
        "nh": spec.constraints.len(),
        "n_input_constraints": spec.input_constraints.len(),
        "N": h.n,
        "dt": h.dt,
        "Tc": h.tc,
        "integrator": integrator_name(h.integrator),
        "substeps": h.substeps,
        "states": spec.states.iter().map(|s| s.name.as_str()).collect::<Vec<_>>(),
        "inputs": spec.inputs.iter().map(|i| json!({"name": i.name, "lo": bound(i.lo), "hi": bound(i.hi)})).collect::<Vec<_>>(),
        "params": spec.params.iter().map(|p| json!({"name": p.name, "default": p.default})).collect::<Vec<_>>(),
        "consts": spec.consts.iter().map(|c| json!({"name": c.name, "value": c.value})).collect::<Vec<_>>(),
        "outputs": outputs,
        "constraints": spec.constraints.iter().map(|c| json!({
            "name": c.name,
            "lo": bound(c.lo),
            "hi": bound(c.hi),
            "soft": c.soft.map(|(l1, l2)| json!([l1, l2])),
        })).collect::<Vec<_>>(),
        "input_constraints": spec.input_constraints.iter().map(|c| json!({
            "name": c.name,
            "coeffs": c.coeffs,
            "lo": bound(c.lo),
            "hi": bound(c.hi),
        })).collect::<Vec<_>>(),
        "modes": spec.modes.iter().map(|m| json!({
            "name": m.name,
            "outputs": weights_json(spec, &m.output_weights, &outputs),
            "inputs": weights_json(spec, &m.input_weights, &inputs),
            "terminal": weights_json(spec, &m.terminal_weights, &outputs),
        })).collect::<Vec<_>>(),
        "controllers": spec.controllers.iter().map(|c| json!({
            "name": c.name,
            "modes": c.modes.iter().filter_map(|&m| spec.modes.get(m).map(|m| m.name.as_str())).collect::<Vec<_>>(),
            "initial": spec.modes.get(c.initial).map(|m| m.name.as_str()),
            "switches": c.switches.len(),
        })).collect::<Vec<_>>(),
        "target": target_names(spec),
    })
}

fn range(lo: f64, hi: f64) -> String {
    match (lo.is_finite(), hi.is_finite()) {
        (true, true) => format!("in [{lo}, {hi}]"),
        (true, false) => format!(">= {lo}"),
        (false, true) => format!("<= {hi}"),
        (false, false) => "unbounded".to_owned(),
    }
}

fn list(items: impl IntoIterator<Item = String>) -> String {
    let v: Vec<String> = items.into_iter().collect();
    if v.is_empty() {
        "(none)".to_owned()
    } else {
        v.join(", ")
    }
}

/// The summary as text, one item class a line.
pub fn summary_text(spec: &ModelSpec, path: &Path) -> String {
    let h = &spec.horizon;
    let mut out = format!("{}: model `{}` is valid\n", path.display(), spec.name);
    let doc = first_line(&spec.doc);
    if !doc.is_empty() {
        out.push_str(&format!("  {doc}\n"));
    }
    out.push_str(&format!(
        "  nx = {}, nu = {}, np = {}, ny = {}, nh = {}\n",
        spec.states.len(),
        spec.inputs.len(),
        spec.params.len(),
        spec.outputs.len(),
        spec.constraints.len()
    ));
    out.push_str(&format!(
        "  horizon: N = {}, dt = {} s (prediction {} s), Tc = {}, integrator {} with {} substeps\n",
        h.n,
        h.dt,
        h.dt * h.n as f64,
        h.tc,
        integrator_name(h.integrator),
        h.substeps
    ));
    let line = |label: &str, body: String| format!("  {label}: {body}\n");
    out.push_str(&line(
        "states",
        list(spec.states.iter().map(|s| s.name.clone())),
    ));
    out.push_str(&line(
        "inputs",
        list(
            spec.inputs
                .iter()
                .map(|i| format!("{} {}", i.name, range(i.lo, i.hi))),
        ),
    ));
    out.push_str(&line(
        "params",
        list(
            spec.params
                .iter()
                .map(|p| format!("{} = {}", p.name, p.default)),
        ),
    ));
    out.push_str(&line(
        "outputs",
        list(spec.outputs.iter().map(|o| o.name.clone())),
    ));
    out.push_str(&line(
        "constraints",
        list(spec.constraints.iter().map(|c| {
            let kind = match c.soft {
                Some((l1, l2)) => format!("soft({l1}, {l2})"),
                None => "hard".to_owned(),
            };
            format!("{} {} {kind}", c.name, range(c.lo, c.hi))
        })),
    ));
    out.push_str(&line(
        "input constraints",
        list(
            spec.input_constraints
                .iter()
                .map(|c| format!("{} {} hard", c.name, range(c.lo, c.hi))),
        ),
    ));
    out.push_str(&line(
        "modes",
        list(spec.modes.iter().map(|m| m.name.clone())),
    ));
    out.push_str(&line(
        "controllers",
        list(spec.controllers.iter().map(|c| {
            let modes: Vec<&str> = c
                .modes
                .iter()
                .filter_map(|&m| spec.modes.get(m).map(|m| m.name.as_str()))
                .collect();
            let initial = spec.modes.get(c.initial).map_or("?", |m| m.name.as_str());
            format!(
                "{} (modes {}; initial {initial}; {} switches)",
                c.name,
                modes.join(", "),
                c.switches.len()
            )
        })),
    ));
    out.push_str(&line("target", list(target_names(spec))));
    out
}
