//! `tsov gen`: print or write the generated module of a spec, its operation counts, or a
//! standalone crate around it (`tsov_build::standalone`).

use std::path::{Path, PathBuf};

use clap::Args;
use tsov_fish::nmpc::workspace_root;

use crate::commands::{CliError, print_out, run_err, usage};

/// Arguments of `tsov gen`.
#[derive(Args, Debug)]
pub struct GenArgs {
    /// The spec file.
    #[arg(long, default_value = "fish/specs/robotic_fish.nmpc")]
    pub spec: PathBuf,
    /// Write the generated module here instead of printing it.
    #[arg(long, conflicts_with = "crate_dir")]
    pub out: Option<PathBuf>,
    /// Print operation counts before/after simplification and CSE instead of the code.
    #[arg(long, conflicts_with_all = ["out", "crate_dir"])]
    pub stats: bool,
    /// Write a standalone crate into DIR instead: the module as `src/<model>.rs`, a `lib.rs`,
    /// `Cargo.toml` (dependencies `tsov-runtime` and `libm` only, feature `std`) and a
    /// README. DIR must be absent or empty unless `--force`.
    #[arg(long = "crate", value_name = "DIR")]
    pub crate_dir: Option<PathBuf>,
    /// With `--crate`: the package name (default: DIR's name, or the model's).
    #[arg(long, requires = "crate_dir")]
    pub name: Option<String>,
    /// With `--crate`: the `runtime/` directory of a tsov checkout, added as a `path` next
    /// to the `tsov-runtime` version (default: the runtime of the tsov workspace this binary
    /// was built from, when it exists).
    #[arg(long, value_name = "DIR", requires = "crate_dir")]
    pub runtime_path: Option<PathBuf>,
    /// With `--crate`: depend on `tsov-runtime` by version only (a published runtime).
    #[arg(long, requires = "crate_dir", conflicts_with = "runtime_path")]
    pub no_runtime_path: bool,
    /// With `--crate`: replace DIR even when it exists and is not empty.
    #[arg(long, requires = "crate_dir")]
    pub force: bool,
    /// With `--crate`: also write the C front (`src/<model>_capi.rs`, `include/tsov.h`,
    /// `include/tsov_<model>.h`) and make the crate a static library for C programs.
    #[arg(long, requires = "crate_dir")]
    pub c_api: bool,
    /// With `--c-api`: the memory budget of one controller in bytes; the crate's build fails
    /// beyond it and the header defines `TSOV_<MODEL>_MAX_SIZE` for static buffers.
    #[arg(long, value_name = "BYTES", requires = "c_api", value_parser = clap::value_parser!(u64).range(1..=(1u64 << 32)))]
    pub c_max_size: Option<u64>,
    /// Leave out the fused RK4 sensitivity kernel (less flash, slower steps).
    #[arg(long)]
    pub compact_rk4: bool,
    /// Leave out the symbolic dynamics Hessian (central differences instead).
    #[arg(long)]
    pub no_dynamics_hessian: bool,
    /// Leave out the symbolic output and constraint Hessians (central differences instead).
    #[arg(long)]
    pub no_row_hessians: bool,
}

/// `tsov gen`.
pub fn gen_cmd(a: &GenArgs) -> Result<(), CliError> {
    let options = tsov_build::Options {
        fused_rk4: !a.compact_rk4,
        dynamics_hessian: !a.no_dynamics_hessian,
        row_hessians: !a.no_row_hessians,
    };
    let rel = relative_to_root(&a.spec);
    if let Some(dir) = &a.crate_dir {
        return gen_crate(a, dir, &rel, options);
    }
    // Resolves `include`s; the hash in the header covers every file read.
    let loaded = tsov_model_spec::load_file(&a.spec).map_err(usage)?;
    let source = loaded.combined_source();
    let generated =
        tsov_codegen::generate_with(&loaded.spec, &rel, &source, options).map_err(run_err)?;
    if a.stats {
        return print_out(generated.stats.to_string().trim_end());
    }
    match &a.out {
        Some(path) => {
            tsov_codegen::write_if_changed(path, &generated.code).map_err(run_err)?;
            eprintln!("wrote {} ({} bytes)", path.display(), generated.code.len());
        }
        None => return print_out(generated.code.trim_end()),
    }
    Ok(())
}

/// `tsov gen --crate DIR`: the standalone crate, naming the spec `rel` in the generated code.
fn gen_crate(
    a: &GenArgs,
    dir: &Path,
    rel: &str,
    options: tsov_build::Options,
) -> Result<(), CliError> {
    let mut krate = tsov_build::standalone::Crate::new(&a.spec, dir)
        .spec_name(rel)
        .options(options)
        .force(a.force)
        .c_api(a.c_api)
        .c_max_size(a.c_max_size.and_then(|b| usize::try_from(b).ok()));
    if let Some(name) = &a.name {
        krate = krate.crate_name(name);
    }
    let own_runtime = workspace_root().join("runtime");
    match &a.runtime_path {
        Some(path) => krate = krate.runtime_path(path),
        None if !a.no_runtime_path && own_runtime.join("Cargo.toml").is_file() => {
            krate = krate.runtime_path(own_runtime)
        }
        None => {}
    }
    let written = krate.write().map_err(|e| match e {
        tsov_build::Error::Read { .. }
        | tsov_build::Error::Spec(_)
        | tsov_build::Error::InvalidName(_)
        | tsov_build::Error::CApi { .. } => usage(e),
        tsov_build::Error::NotEmpty(_) => usage(format!("{e} (--force replaces it)")),
        _ => run_err(e),
    })?;
    eprintln!(
        "wrote crate `{}` ({}) in {}",
        written.crate_name,
        written
            .files
            .iter()
            .map(|f| f.display().to_string())
            .collect::<Vec<_>>()
            .join(", "),
        written.dir.display()
    );
    Ok(())
}

/// The spec path as the generated header names it: relative to the workspace root when it is
/// inside it.
fn relative_to_root(path: &Path) -> String {
    let root = workspace_root();
    let abs = std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf());
    let root = std::fs::canonicalize(&root).unwrap_or(root);
    abs.strip_prefix(&root)
        .map(|p| p.display().to_string())
        .unwrap_or_else(|_| path.display().to_string())
}
