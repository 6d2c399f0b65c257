//! The spec's view for the templates, and the rendering.

use askama::Template;
use tsov_model_spec::spec::ModelSpec;

use crate::tables::{self, FieldKind, SOLVE_STATUSES, STATUS_CODES, SolveStatus, StatusCode};
use crate::{ABI_VERSION, CApi, CApiError, Options, names};

const VERSION: &str = env!("CARGO_PKG_VERSION");

/// One settings field as the templates write it.
struct Field {
    name: &'static str,
    doc: &'static str,
    c_type: &'static str,
    rust_type: &'static str,
    /// Runtime `Settings` (`s`) to the C struct.
    to_c: String,
    /// C struct (`c`) to the runtime's field, `?` on a bad value.
    from_c: String,
}

fn fields() -> Vec<Field> {
    tables::SETTINGS_FIELDS
        .iter()
        .map(|f| {
            let n = f.name;
            let (c_type, rust_type, to_c, from_c) = match f.kind {
                FieldKind::Real => ("double", "f64", format!("s.{n}"), format!("c.{n}")),
                FieldKind::Limit => (
                    "uint32_t",
                    "u32",
                    format!("count(s.{n})"),
                    format!(
                        "usize::try_from(c.{n})\n                .map_err(|_| (status::ERR_SETTING_ITERATION_LIMIT, c\"{n}\"))?"
                    ),
                ),
                FieldKind::Flag => (
                    "bool",
                    "u8",
                    format!("u8::from(s.{n})"),
                    format!(
                        "flag(c.{n})\n                .ok_or((status::ERR_SETTING_FLAG, c\"{n}\"))?"
                    ),
                ),
            };
            Field {
                name: n,
                doc: f.doc,
                c_type,
                rust_type,
                to_c,
                from_c,
            }
        })
        .collect()
}

#[derive(Template)]
#[template(path = "tsov.h", escape = "none")]
struct CommonHeader<'a> {
    version: &'a str,
    abi_version: u32,
    statuses: &'a [StatusCode],
    solve_statuses: &'a [SolveStatus],
    settings: Vec<Field>,
}

/// One named item of a group.
struct Item {
    name: String,
    constant: String,
    doc: String,
}

/// One group of names: states, inputs, ...
struct Group {
    /// For comments: "States".
    title: &'static str,
    /// "the state x", for comments: which array the indices index.
    array: &'static str,
    /// "a state", for the name function's comment.
    one: &'static str,
    /// The enum constants' infix: `STATE`.
    prefix: &'static str,
    /// The name function's infix: `state`.
    lower: &'static str,
    items: Vec<Item>,
}

#[derive(Template)]
#[template(path = "model.h", escape = "none")]
struct ModelHeader<'a> {
    version: &'a str,
    spec_name: &'a str,
    sha: &'a str,
    model: &'a str,
    header_name: &'a str,
    prefix: &'a str,
    upper: &'a str,
    doc: Vec<String>,
    nx: usize,
    nu: usize,
    np: usize,
    ny: usize,
    nh: usize,
    nt: usize,
    n: usize,
    tc: usize,
    nw: usize,
    n_modes: usize,
    n_controllers: usize,
    dt: String,
    substeps: usize,
    max_size: Option<usize>,
    groups: Vec<Group>,
    u_lo: String,
    u_hi: String,
    default_params: String,
    target_params: String,
    needs_math: bool,
    /// Measurements of the spec's estimator (0: no estimator functions).
    nm: usize,
}

#[derive(Template)]
#[template(path = "layer.rs", escape = "none")]
struct Layer<'a> {
    version: &'a str,
    spec_name: &'a str,
    sha: &'a str,
    model: &'a str,
    model_path: &'a str,
    header_name: &'a str,
    prefix: &'a str,
    upper: &'a str,
    abi_version: u32,
    magic: String,
    nx: usize,
    nu: usize,
    np: usize,
    ny: usize,
    n: usize,
    nw: usize,
    nt: usize,
    max_size: Option<usize>,
    statuses: &'a [StatusCode],
    solve_statuses: &'a [SolveStatus],
    settings: Vec<Field>,
    /// Measurements of the spec's estimator (0: no estimator functions).
    nm: usize,
}

/// A C double literal: Rust's shortest round-trip form (valid C for finite values),
/// `INFINITY` for infinities.
fn c_double(v: f64, what: &str) -> Result<(String, bool), CApiError> {
    if v.is_nan() {
        Err(CApiError::Value(format!("{what} is NaN")))
    } else if v == f64::INFINITY {
        Ok(("INFINITY".into(), true))
    } else if v == f64::NEG_INFINITY {
        Ok(("-INFINITY".into(), true))
    } else {
        Ok((format!("{v:?}"), false))
    }
}

/// Comma-separated C literals of `values`, and whether one needs `<math.h>`.
fn c_list(values: &[f64], what: &str) -> Result<(String, bool), CApiError> {
    let mut math = false;
    let mut parts = Vec::with_capacity(values.len());
    for (i, &v) in values.iter().enumerate() {
        let (text, m) = c_double(v, &format!("{what} {i}"))?;
        math |= m;
        parts.push(text);
    }
    Ok((parts.join(", "), math))
}

/// Text for a C comment: one line, no comment terminator.
fn comment(text: &str) -> String {
    text.split_whitespace()
        .collect::<Vec<_>>()
        .join(" ")
        .replace("*/", "* /")
}

fn group(
    (title, array, one, prefix, lower): (
        &'static str,
        &'static str,
        &'static str,
        &'static str,
        &'static str,
    ),
    items: &[(&str, &str)],
) -> Result<Group, CApiError> {
    let names: Vec<&str> = items.iter().map(|(n, _)| *n).collect();
    let consts = names::group(&names, one)?;
    Ok(Group {
        title,
        array,
        one,
        prefix,
        lower,
        items: consts
            .into_iter()
            .zip(items)
            .map(|((name, constant), (_, doc))| Item {
                name,
                constant,
                doc: comment(doc),
            })
            .collect(),
    })
}

fn groups(spec: &ModelSpec) -> Result<Vec<Group>, CApiError> {
    fn named<'a, T>(
        items: &'a [T],
        f: impl Fn(&'a T) -> (&'a str, &'a str),
    ) -> Vec<(&'a str, &'a str)> {
        items.iter().map(f).collect()
    }
    let states = named(&spec.states, |s| (&s.name, &s.doc));
    let inputs = named(&spec.inputs, |s| (&s.name, &s.doc));
    let params = named(&spec.params, |s| (&s.name, &s.doc));
    let outputs = named(&spec.outputs, |s| (&s.name, &s.doc));
    let constraints = named(&spec.constraints, |s| (&s.name, &s.doc));
    let modes = named(&spec.modes, |s| (&s.name, &s.doc));
    let controllers = named(&spec.controllers, |s| (&s.name, &s.doc));
    let mut groups = vec![
        group(
            ("States", "the state x", "state", "STATE", "state"),
            &states,
        )?,
        group(
            ("Inputs", "the input u", "input", "INPUT", "input"),
            &inputs,
        )?,
        group(
            (
                "Parameters",
                "the parameters p",
                "parameter",
                "PARAM",
                "param",
            ),
            &params,
        )?,
        group(
            ("Outputs", "the outputs y", "output", "OUTPUT", "output"),
            &outputs,
        )?,
        group(
            (
                "Path constraints",
                "the constraints h",
                "constraint",
                "CONSTRAINT",
                "constraint",
            ),
            &constraints,
        )?,
        group(
            ("Modes", "the modes (_set_mode)", "mode", "MODE", "mode"),
            &modes,
        )?,
        group(
            (
                "Controllers",
                "the controllers (_select_controller)",
                "controller",
                "CONTROLLER",
                "controller",
            ),
            &controllers,
        )?,
    ];
    if let Some(est) = &spec.estimation {
        let measurements = named(&est.measurements, |m| (&m.name, &m.doc));
        groups.push(group(
            (
                "Measurements",
                "the measurements z (_ekf_update)",
                "measurement",
                "MEASUREMENT",
                "measurement",
            ),
            &measurements,
        )?);
    }
    Ok(groups)
}

/// The common header.
pub fn common_header() -> Result<String, CApiError> {
    CommonHeader {
        version: VERSION,
        abi_version: ABI_VERSION,
        statuses: STATUS_CODES,
        solve_statuses: SOLVE_STATUSES,
        settings: fields(),
    }
    .render()
    .map(|t| t.trim_end().to_string() + "\n")
    .map_err(|e| CApiError::Template(e.to_string()))
}

/// The initialisation mark: FNV-1a of the model's name, so that a handle of another model
/// (or a zeroed buffer) never carries this model's mark.
fn magic(model: &str) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in model.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{:016x}", h | 1)
}

/// Renders the header, the layer and the common header of `spec`.
pub fn render(
    spec: &ModelSpec,
    spec_name: &str,
    sha: &str,
    options: &Options,
) -> Result<CApi, CApiError> {
    names::check_ascii(&spec.name, "model name")?;
    let model = spec.name.as_str();
    let upper = format!("TSOV_{}", model.to_ascii_uppercase());
    let prefix = format!("tsov_{model}");
    let header_name = format!("{prefix}.h");
    let nt = spec.target.len();
    let u_lo: Vec<f64> = spec.inputs.iter().map(|i| i.lo).collect();
    let u_hi: Vec<f64> = spec.inputs.iter().map(|i| i.hi).collect();
    let defaults: Vec<f64> = spec.params.iter().map(|p| p.default).collect();
    let (u_lo, m1) = c_list(&u_lo, "input lower bound")?;
    let (u_hi, m2) = c_list(&u_hi, "input upper bound")?;
    let (default_params, m3) = c_list(&defaults, "parameter default")?;
    let (dt, m4) = c_double(spec.horizon.dt, "dt")?;
    let groups = groups(spec)?;
    let nm = spec.estimation.as_ref().map_or(0, |e| e.measurements.len());
    let target_params = spec
        .target
        .iter()
        .map(|&i| {
            groups[2]
                .items
                .get(i)
                .map(|it| format!("{upper}_PARAM_{}", it.constant))
                .ok_or_else(|| CApiError::Value(format!("target parameter {i} does not exist")))
        })
        .collect::<Result<Vec<_>, _>>()?
        .join(", ");
    let doc: Vec<String> = spec
        .doc
        .lines()
        .map(|l| l.trim_end().replace("*/", "* /"))
        .collect();
    let doc = if doc.iter().all(|l| l.is_empty()) {
        Vec::new()
    } else {
        std::iter::once(String::new()).chain(doc).collect()
    };
    let nw = spec.inputs.len() * spec.horizon.tc;
    let header = ModelHeader {
        version: VERSION,
        spec_name,
        sha,
        model,
        header_name: &header_name,
        prefix: &prefix,
        upper: &upper,
        doc,
        nx: spec.states.len(),
        nu: spec.inputs.len(),
        np: spec.params.len(),
        ny: spec.outputs.len(),
        nh: spec.constraints.len(),
        nt,
        n: spec.horizon.n,
        tc: spec.horizon.tc,
        nw,
        n_modes: spec.modes.len(),
        n_controllers: spec.controllers.len(),
        dt,
        substeps: spec.horizon.substeps,
        max_size: options.max_size,
        groups,
        u_lo,
        u_hi,
        default_params,
        target_params,
        needs_math: m1 || m2 || m3 || m4,
        nm,
    }
    .render()
    .map_err(|e| CApiError::Template(e.to_string()))?;
    let default_path = format!("super::{model}");
    let layer = Layer {
        version: VERSION,
        spec_name,
        sha,
        model,
        model_path: options.model_path.as_deref().unwrap_or(&default_path),
        header_name: &header_name,
        prefix: &prefix,
        upper: &upper,
        abi_version: ABI_VERSION,
        magic: magic(model),
        nx: spec.states.len(),
        nu: spec.inputs.len(),
        np: spec.params.len(),
        ny: spec.outputs.len(),
        n: spec.horizon.n,
        nw,
        nt,
        max_size: options.max_size,
        statuses: STATUS_CODES,
        solve_statuses: SOLVE_STATUSES,
        settings: fields(),
        nm,
    }
    .render()
    .map_err(|e| CApiError::Template(e.to_string()))?;
    syn::parse_file(&layer)
        .map_err(|e| CApiError::Template(format!("the C layer does not parse: {e}")))?;
    Ok(CApi {
        model: model.to_string(),
        layer: layer.trim_end().to_string() + "\n",
        layer_name: format!("{model}_capi.rs"),
        header: header.trim_end().to_string() + "\n",
        header_name,
        common_header: common_header()?,
    })
}
