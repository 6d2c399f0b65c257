//! The tsov compiler: a validated [`ModelSpec`] in, one formatted Rust module out.
//!
//! ```text
//! ModelSpec ──lower──▶ ExprGraph (hash-consed, simplified on construction)
//!           ──diff───▶ ∂f/∂x, ∂f/∂u, ∂g/∂x, ∂h/∂x, dy/dt (same graph, structural zeros dropped)
//!           ──emit───▶ quote tokens ──syn::parse_file──▶ prettyplease ──▶ "// @generated" + text
//! ```
//!
//! Why it is built this way:
//! - **One graph per spec.** Every expression of every kernel lives in one hash-consed
//!   [`graph::ExprGraph`], so a subexpression shared by `f` and its Jacobian (`cos psi`,
//!   `|u|`, the quotient `K_x / M_x`) is one node; common-subexpression elimination is the
//!   graph itself, and the emitter only decides which nodes get a `let` (those used more
//!   than once, or named by the spec).
//! - **Simplify while building** (CasADi style) rather than in a later pass: the
//!   differentiator produces many `0 · a` and `1 · a` terms, and folding them on
//!   construction keeps the graph small and the zeros structural, which is what lets the
//!   Jacobian kernels write only their structural non-zeros. The graph knows the spec
//!   constants' values, so a constant subexpression that is exactly zero (`M_y − M_x` with
//!   equal masses) is a structural zero too, while non-zero ones stay symbolic. The rules and
//!   their NaN semantics are in [`graph`].
//! - **Readable output.** The generated fish file should be recognisable next to the paper:
//!   Table 1 values stay named `const`s (`K_X / M_X`, not `0.6666666666666666`), the arrays
//!   are destructured into the spec's names, and every item carries doc text saying which
//!   spec item (and so which equation) it implements.
//! - **Pure core, thin I/O.** [`generate`] maps text to text and is deterministic (no hash
//!   iteration reaches the output; the same spec gives a byte-identical file); only
//!   [`generate_file`] touches the file system, and writes only when the text changed so
//!   that cargo does not rebuild dependants needlessly.
#![forbid(unsafe_code)]

pub mod diff;
mod emit;
pub mod graph;
mod literal;
pub mod lower;
mod sparsity;
mod text;

use std::fmt;
use std::path::Path;

use askama::Template;
use sha2::{Digest, Sha256};
pub use tsov_model_spec::spec::ModelSpec;

/// The identifiers of the index constants the generated module declares for `names` (one
/// kind: the states, or the modes, ...), in order: each name upper-cased; names that
/// differ only in case are kept apart, the one already written in upper case keeps its
/// form and the others take the first free `NAME_1`, `NAME_2`, ... in spec order (states
/// `X`, `x` give `state::X`, `state::X_1`). Constants follow the same rule, and also avoid
/// the generated items and the local names.
pub fn index_idents(names: &[&str]) -> Vec<String> {
    emit::mangle_upper(names, &std::collections::BTreeSet::new())
}

/// What can go wrong while generating code.
#[derive(Debug)]
pub enum CodegenError {
    /// The spec file failed to parse or validate; the message is the front end's
    /// `file:line:col: error: ...` text.
    Spec(String),
    /// Two spec names would become the same Rust name, or a spec name would shadow a
    /// generated item.
    NameClash(String),
    /// The emitted tokens did not parse as a Rust file (a compiler bug).
    Syntax(String),
    /// Rendering the module doc template failed.
    Template(String),
    /// Reading the spec or writing the output failed.
    Io {
        /// The file involved.
        path: String,
        /// The underlying error.
        source: std::io::Error,
    },
}

impl fmt::Display for CodegenError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CodegenError::Spec(m) => write!(f, "{m}"),
            CodegenError::NameClash(m) => write!(f, "error: name clash in generated code: {m}"),
            CodegenError::Syntax(m) => {
                write!(f, "error: tsov-codegen emitted invalid Rust (a bug): {m}")
            }
            CodegenError::Template(m) => write!(f, "error: module doc template: {m}"),
            CodegenError::Io { path, source } => write!(f, "{path}: error: {source}"),
        }
    }
}

impl std::error::Error for CodegenError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            CodegenError::Io { source, .. } => Some(source),
            _ => None,
        }
    }
}

/// Operation counts of one kernel (a generated function).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct KernelStats {
    /// Kernel name (`dynamics_jacobian` = f + ∂f/∂x + ∂f/∂u, ...).
    pub name: &'static str,
    /// Operations of the naive expression trees: the spec's expressions with every `let`
    /// expanded and naive derivatives (full product rule, all Jacobian entries), no
    /// simplification, no sharing.
    pub naive_tree_ops: u64,
    /// Operations of the simplified expression trees, still without sharing.
    pub simplified_tree_ops: u64,
    /// Operations the generated code performs: distinct DAG nodes after simplification and
    /// common-subexpression elimination.
    pub emitted_ops: u64,
}

/// Operation counts of every kernel, before and after simplification and CSE.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Stats {
    /// One entry per kernel, in emission order.
    pub kernels: Vec<KernelStats>,
}

impl Stats {
    /// The kernel named `name`.
    pub fn kernel(&self, name: &str) -> Option<&KernelStats> {
        self.kernels.iter().find(|k| k.name == name)
    }
}

impl fmt::Display for Stats {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "{:<22} {:>12} {:>12} {:>9}",
            "kernel", "naive tree", "simplified", "emitted"
        )?;
        for k in &self.kernels {
            writeln!(
                f,
                "{:<22} {:>12} {:>12} {:>9}",
                k.name, k.naive_tree_ops, k.simplified_tree_ops, k.emitted_ops
            )?;
        }
        Ok(())
    }
}

/// The generated module and its statistics.
#[derive(Clone, Debug)]
pub struct Generated {
    /// The formatted Rust source: an `// @generated` header line, then one
    /// `pub mod <spec name> { ... }` item (fit for `include!`).
    pub code: String,
    /// Operation counts.
    pub stats: Stats,
}

#[derive(Template)]
#[template(path = "module_doc.md", escape = "none")]
struct ModuleDoc<'a> {
    title: String,
    doc: &'a str,
    path: &'a str,
    sha: &'a str,
    nx: usize,
    nu: usize,
    np: usize,
    ny: usize,
    nh: usize,
    states: String,
    inputs: String,
    params: String,
    outputs: String,
    constraints: String,
    n_modes: usize,
    modes: String,
    n_controllers: usize,
    controllers: String,
    n: usize,
    dt: f64,
    tc: usize,
    integrator: &'a str,
    substeps: usize,
    kernels: &'a [KernelStats],
}

fn names<'a>(it: impl Iterator<Item = &'a String>) -> String {
    let v: Vec<String> = it.map(|n| format!("`{n}`")).collect();
    if v.is_empty() {
        "—".to_string()
    } else {
        v.join(", ")
    }
}

fn stats_of(naive: &lower::Lowered, low: &lower::Lowered) -> Stats {
    let pick = |l: &lower::Lowered, name: &str| -> lower::Kernel {
        match name {
            "dynamics" => l.dynamics.clone(),
            "dynamics_jacobian" => l.dynamics_jacobian.clone(),
            "outputs" => l.outputs.clone(),
            "outputs_jacobian" => l.outputs_jacobian.clone(),
            "constraints" => l.constraints.clone(),
            "constraints_jacobian" => l.constraints_jacobian.clone(),
            _ => l.output_rates.clone(),
        }
    };
    let kernels = [
        "dynamics",
        "dynamics_jacobian",
        "outputs",
        "outputs_jacobian",
        "constraints",
        "constraints_jacobian",
        "output_rates",
    ]
    .into_iter()
    .map(|name| {
        let (kn, ks) = (pick(naive, name), pick(low, name));
        KernelStats {
            name,
            naive_tree_ops: naive.graph.tree_ops(&kn.ids()),
            simplified_tree_ops: low.graph.tree_ops(&ks.ids()),
            emitted_ops: low.graph.dag_ops(&ks.ids()),
        }
    })
    .collect();
    Stats { kernels }
}

/// Operation counts of `spec`'s kernels (what `tsov gen --stats` prints), without emitting.
pub fn stats(spec: &ModelSpec) -> Stats {
    stats_of(&lower::lower(spec, false), &lower::lower(spec, true))
}

/// SHA-256 of `text`, lower-case hex.
pub fn sha256_hex(text: &str) -> String {
    Sha256::digest(text.as_bytes())
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// Which optional kernels [`generate_with`] emits: a flash-for-speed choice for small targets.
///
/// Each optional kernel overrides a `Model` method whose trait default computes the same
/// quantity from the required kernels (`f`, the Jacobians), so leaving one out changes the
/// cost of a controller step and, for the Hessians, the rounding of the result, never what is
/// solved. The [`Default`] emits everything (what [`generate`] does); [`Options::COMPACT`]
/// nothing optional.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Options {
    /// Emit `rk4_sensitivities`, the fused kernel with the four RK4 stages written out over
    /// the structural non-zeros. Without it the trait default
    /// `integrator::rk4_sensitivities_generic` loops over the stages calling the emitted
    /// `dynamics_tangent`; the two agree to rounding.
    pub fused_rk4: bool,
    /// Emit `dynamics_hessian`, the symbolic second derivatives of `f` the exact Hessian calls
    /// at every RK4 stage point, and `dynamics_hessian_congruence`, the same entries contracted
    /// with the stage tangents. Without them the trait defaults take central differences of
    /// `dynamics_jacobian` (an `O(δ²)` approximation, `δ = 1e-5 (1 + |z|)`, at `2 (NX + NU)`
    /// Jacobian evaluations per call) and contract them generically.
    pub dynamics_hessian: bool,
    /// Emit `outputs_hessian` and `constraints_hessian`, the symbolic output and constraint
    /// curvatures the exact Hessian calls once per interval. Without them the trait defaults
    /// take central differences of the Jacobian kernels (`2 NX` evaluations per call).
    pub row_hessians: bool,
}

impl Options {
    /// Every optional kernel: the fastest controller, and the most flash.
    pub const FULL: Options = Options {
        fused_rk4: true,
        dynamics_hessian: true,
        row_hessians: true,
    };
    /// No optional kernel: the least flash (the trait defaults do their work).
    pub const COMPACT: Options = Options {
        fused_rk4: false,
        dynamics_hessian: false,
        row_hessians: false,
    };
}

impl Default for Options {
    fn default() -> Self {
        Options::FULL
    }
}

/// Compiles `spec` (parsed from `source`, found at `spec_rel_path` relative to the
/// workspace root) into one formatted Rust module with every kernel ([`Options::FULL`]).
/// Pure and deterministic.
pub fn generate(
    spec: &ModelSpec,
    spec_rel_path: &str,
    source: &str,
) -> Result<Generated, CodegenError> {
    generate_with(spec, spec_rel_path, source, Options::default())
}

/// [`generate`] with a choice of the optional kernels (`options`); with
/// [`Options::FULL`] the output is byte-identical to [`generate`]'s.
pub fn generate_with(
    spec: &ModelSpec,
    spec_rel_path: &str,
    source: &str,
    options: Options,
) -> Result<Generated, CodegenError> {
    let sha = sha256_hex(source);
    let low = lower::lower(spec, true);
    let stats = stats_of(&lower::lower(spec, false), &low);
    let emitter = emit::Emitter::new(spec, &low, options)?;
    let h = &spec.horizon;
    let module_doc = ModuleDoc {
        title: format!("The `{}` model, compiled from its spec.", spec.name),
        doc: spec.doc.trim(),
        path: spec_rel_path,
        sha: &sha,
        nx: spec.states.len(),
        nu: spec.inputs.len(),
        np: spec.params.len(),
        ny: spec.outputs.len(),
        nh: spec.constraints.len(),
        states: names(spec.states.iter().map(|x| &x.name)),
        inputs: names(spec.inputs.iter().map(|x| &x.name)),
        params: names(spec.params.iter().map(|x| &x.name)),
        outputs: names(spec.outputs.iter().map(|x| &x.name)),
        constraints: names(spec.constraints.iter().map(|x| &x.name)),
        n_modes: spec.modes.len(),
        modes: names(spec.modes.iter().map(|x| &x.name)),
        n_controllers: spec.controllers.len(),
        controllers: names(spec.controllers.iter().map(|x| &x.name)),
        n: h.n,
        dt: h.dt,
        tc: h.tc,
        integrator: match h.integrator {
            tsov_model_spec::spec::IntegratorKind::Rk4 => "classical RK4",
        },
        substeps: h.substeps,
        kernels: &stats.kernels,
    }
    .render()
    .map_err(|e| CodegenError::Template(e.to_string()))?;
    let tokens = emitter.module(&module_doc, spec_rel_path, &sha);
    let file =
        syn::parse_file(&tokens.to_string()).map_err(|e| CodegenError::Syntax(e.to_string()))?;
    let body = prettyplease::unparse(&file);
    let code = format!(
        "// @generated by tsov-codegen from {spec_rel_path} (sha256 {sha}) — do not edit\n{body}"
    );
    Ok(Generated { code, stats })
}

/// Parses the spec at `spec_path`, generates its module (naming it by `spec_rel_path`) and
/// writes it to `out_path` only when the text differs from what is there.
pub fn generate_file(
    spec_path: &Path,
    spec_rel_path: &str,
    out_path: &Path,
) -> Result<Generated, CodegenError> {
    let source = std::fs::read_to_string(spec_path).map_err(|source| CodegenError::Io {
        path: spec_path.display().to_string(),
        source,
    })?;
    let spec = tsov_model_spec::parse_str(&source, &spec_path.display().to_string())
        .map_err(|e| CodegenError::Spec(e.to_string()))?;
    let generated = generate(&spec, spec_rel_path, &source)?;
    write_if_changed(out_path, &generated.code)?;
    Ok(generated)
}

/// Writes `text` to `path` unless the file already holds exactly `text`.
pub fn write_if_changed(path: &Path, text: &str) -> Result<(), CodegenError> {
    if std::fs::read_to_string(path).is_ok_and(|old| old == text) {
        return Ok(());
    }
    std::fs::write(path, text).map_err(|source| CodegenError::Io {
        path: path.display().to_string(),
        source,
    })
}
