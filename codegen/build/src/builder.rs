//! [`Builder`]: which specs, which kernels, where the modules go.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use tsov_codegen::{Options, Stats};

use crate::c_api::{self, CApiOptions, CFiles};
use crate::error::Error;
use crate::paths;

/// One generated module.
#[derive(Clone, Debug)]
pub struct Compiled {
    /// The model's name (the spec's `model` item): the module's name and the file stem.
    pub model: String,
    /// The spec as messages and the generated code name it.
    pub spec_name: String,
    /// The spec file that was read.
    pub spec_file: PathBuf,
    /// The generated file, `<out dir>/<model>.rs`.
    pub out_file: PathBuf,
    /// Operation counts of the generated kernels.
    pub stats: Stats,
    /// The C front, when [`Builder::c_api`] asked for it.
    pub c_api: Option<CFiles>,
}

/// Compiles specs into modules, with options: the long form of [`crate::compile`].
///
/// ```no_run
/// // build.rs
/// fn main() {
///     tsov_build::Builder::new()
///         .spec("model/unicycle.nmpc")
///         .spec("model/pendulum.nmpc")
///         .dynamics_hessian(false)
///         .compile();
/// }
/// ```
///
/// A relative spec path is resolved against the crate's manifest directory
/// (`CARGO_MANIFEST_DIR`; the working directory when it is not set) and names the spec in
/// messages and in the generated code as written, unless [`Builder::names_relative_to`]
/// chooses another base.
#[derive(Clone, Debug)]
pub struct Builder {
    specs: Vec<PathBuf>,
    options: Options,
    out_dir: Option<PathBuf>,
    names_root: Option<PathBuf>,
    cargo_directives: bool,
    c_api: CApiOptions,
}

impl Default for Builder {
    fn default() -> Self {
        Builder::new()
    }
}

impl Builder {
    /// No spec yet, every optional kernel ([`Options::FULL`]), output to `OUT_DIR`, cargo
    /// directives on.
    pub fn new() -> Self {
        Builder {
            specs: Vec::new(),
            options: Options::FULL,
            out_dir: None,
            names_root: None,
            cargo_directives: true,
            c_api: CApiOptions::default(),
        }
    }

    /// Adds a spec file. Specs are compiled in the order given; two specs may not define
    /// the same model.
    pub fn spec(mut self, path: impl AsRef<Path>) -> Self {
        self.specs.push(path.as_ref().to_path_buf());
        self
    }

    /// Adds several spec files, in order.
    pub fn specs<P: AsRef<Path>>(mut self, paths: impl IntoIterator<Item = P>) -> Self {
        self.specs
            .extend(paths.into_iter().map(|p| p.as_ref().to_path_buf()));
        self
    }

    /// Leaves out the fused RK4 sensitivity kernel (`true`): less code, and the runtime's
    /// generic stage loop computes the same sensitivities to rounding, more slowly.
    pub fn compact_rk4(mut self, compact: bool) -> Self {
        self.options.fused_rk4 = !compact;
        self
    }

    /// Emits (`true`, the default) or leaves out the symbolic second derivatives of the
    /// dynamics that the exact Hessian calls at every RK4 stage; without them the runtime
    /// takes central differences of the dynamics Jacobian.
    pub fn dynamics_hessian(mut self, emit: bool) -> Self {
        self.options.dynamics_hessian = emit;
        self
    }

    /// Emits (`true`, the default) or leaves out the symbolic output and constraint
    /// Hessians; without them the runtime takes central differences of their Jacobians.
    pub fn row_hessians(mut self, emit: bool) -> Self {
        self.options.row_hessians = emit;
        self
    }

    /// Sets all the kernel options at once.
    pub fn options(mut self, options: Options) -> Self {
        self.options = options;
        self
    }

    /// Writes the modules into `dir` instead of `OUT_DIR` (which only build scripts have).
    pub fn out_dir(mut self, dir: impl AsRef<Path>) -> Self {
        self.out_dir = Some(dir.as_ref().to_path_buf());
        self
    }

    /// Names each spec (in messages, the generated header and `SPEC_PATH`) by its path
    /// relative to `root` (itself relative to the manifest directory when relative) instead
    /// of as written; a spec outside `root` keeps the path as written. For a crate whose
    /// specs live elsewhere in its workspace and should be named from the workspace root.
    pub fn names_relative_to(mut self, root: impl AsRef<Path>) -> Self {
        self.names_root = Some(root.as_ref().to_path_buf());
        self
    }

    /// Prints the `cargo:rerun-if-changed` lines (`true`, the default; what a build script
    /// needs) or not (for a tool that is not a build script).
    pub fn cargo_directives(mut self, print: bool) -> Self {
        self.cargo_directives = print;
        self
    }

    /// Also emits each model's C front (`true`): the ABI layer `<model>_capi.rs` next to the
    /// module, for a `staticlib` crate to include beside it ([`crate::include_c_api!`]), and
    /// the headers `tsov.h` and `tsov_<model>.h` in `<out dir>/include` (see `tsov_capi`
    /// for the API). The crate that includes the layer may `deny(unsafe_code)` but not
    /// `forbid` it: the layer's pointer handling is `unsafe`, each block with its reason.
    ///
    /// ```no_run
    /// // build.rs of a C library (crate-type = ["staticlib"])
    /// fn main() {
    ///     tsov_build::Builder::new()
    ///         .spec("model/unicycle.nmpc")
    ///         .c_api(true)
    ///         .c_header_dir("include")
    ///         .compile();
    /// }
    /// ```
    pub fn c_api(mut self, emit: bool) -> Self {
        self.c_api.enabled = emit;
        self
    }

    /// With [`Builder::c_api`]: also writes the headers into `dir` (relative to the manifest
    /// directory), where a C build finds them without knowing `OUT_DIR`.
    pub fn c_header_dir(mut self, dir: impl AsRef<Path>) -> Self {
        self.c_api.header_dir = Some(dir.as_ref().to_path_buf());
        self
    }

    /// With [`Builder::c_api`]: a memory budget of `bytes` per controller. The build fails
    /// when a controller needs more, and the header defines `TSOV_<MODEL>_MAX_SIZE`, a size
    /// for static buffers that always suffices.
    pub fn c_max_size(mut self, bytes: usize) -> Self {
        self.c_api.max_size = Some(bytes);
        self
    }

    /// Compiles every spec, for build scripts: on an error prints its message (the front
    /// end's `file:line:col: error: ...` for a spec error) to stderr, where cargo shows it,
    /// and exits with status 1.
    pub fn compile(&self) -> Vec<Compiled> {
        self.try_compile().unwrap_or_else(|e| {
            eprintln!("{e}");
            std::process::exit(1)
        })
    }

    /// Compiles every spec, in order, and returns what was generated; stops at the first
    /// error. Files already written stay.
    pub fn try_compile(&self) -> Result<Vec<Compiled>, Error> {
        let out_dir = match &self.out_dir {
            Some(dir) => dir.clone(),
            None => std::env::var_os("OUT_DIR")
                .map(PathBuf::from)
                .ok_or(Error::NoOutDir)?,
        };
        let base = paths::manifest_dir();
        let names_root = self.names_root.as_ref().map(|r| base.join(r));
        let mut defined: BTreeMap<String, String> = BTreeMap::new();
        let mut compiled = Vec::with_capacity(self.specs.len());
        for written in &self.specs {
            let file = base.join(written);
            // An absolute path inside the crate is named from the crate too.
            let spec_name = match (&names_root, written.is_absolute()) {
                (Some(root), _) => paths::name_under(&file, root),
                (None, true) => paths::name_under(&file, &base),
                (None, false) => None,
            }
            .unwrap_or_else(|| paths::slash(written));
            if self.cargo_directives {
                println!("cargo:rerun-if-changed={}", file.display());
            }
            let (spec, source, files) = read_spec(&file, &spec_name)?;
            if self.cargo_directives {
                for included in files.iter().skip(1) {
                    println!("cargo:rerun-if-changed={}", included.display());
                }
            }
            if let Some(other) = defined.insert(spec.name.clone(), spec_name.clone()) {
                return Err(Error::DuplicateModel {
                    spec: spec_name,
                    model: spec.name,
                    other,
                });
            }
            let generated = tsov_codegen::generate_with(&spec, &spec_name, &source, self.options)
                .map_err(|source| Error::Codegen {
                spec: spec_name.clone(),
                source,
            })?;
            let out_file = out_dir.join(format!("{}.rs", spec.name));
            tsov_codegen::write_if_changed(&out_file, &generated.code).map_err(Error::Write)?;
            let c_api = if self.c_api.enabled {
                Some(c_api::write(
                    &spec,
                    &spec_name,
                    &source,
                    &out_dir,
                    &base,
                    &self.c_api,
                )?)
            } else {
                None
            };
            compiled.push(Compiled {
                model: spec.name,
                spec_name,
                spec_file: file,
                out_file,
                stats: generated.stats,
                c_api,
            });
        }
        Ok(compiled)
    }
}

/// Reads and validates the spec at `file`, naming it `name` in errors, with every file it
/// includes. Returns the spec, the text its hash covers, and the files read (the spec first).
///
/// Included files are named relative to `name` (as the language resolves them) and read
/// relative to `file`, so messages keep the user's spelling while reads use the real path.
pub(crate) fn read_spec(
    file: &Path,
    name: &str,
) -> Result<(tsov_codegen::ModelSpec, String, Vec<PathBuf>), Error> {
    let name_dir = Path::new(name)
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_default();
    let file_dir = file.parent().map(Path::to_path_buf).unwrap_or_default();
    let real = |n: &str| -> PathBuf {
        if n == name {
            return file.to_path_buf();
        }
        match Path::new(n).strip_prefix(&name_dir) {
            Ok(rest) => file_dir.join(rest),
            Err(_) => file_dir.join(n),
        }
    };
    // A spec that cannot be read at all is a read error, not a spec error.
    std::fs::metadata(file).map_err(|source| Error::Read {
        spec: name.to_string(),
        source,
    })?;
    let loaded = tsov_model_spec::parse_with_loader(name, |n| std::fs::read_to_string(real(n)))
        .map_err(Error::Spec)?;
    let files = loaded.files().map(real).collect();
    let source = loaded.combined_source();
    Ok((loaded.spec, source, files))
}
