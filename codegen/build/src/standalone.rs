//! A standalone crate around one generated module: what `tsov gen --crate DIR` writes.
//!
//! The crate depends on `tsov-runtime` and `libm` only (no build script, no compiler at build
//! time), is `no_std` (feature `std` turns on the runtime's), and holds:
//! - `src/<model>.rs`: the generated module, byte for byte what a build script would write;
//! - `src/lib.rs`: includes it and re-exports its items at the crate root;
//! - `Cargo.toml`, `README.md` (dimensions, the names of states, inputs, parameters, outputs,
//!   modes and controllers, a usage snippet) and `.gitignore`;
//! - with [`Crate::c_api`], also the C front: `src/<model>_capi.rs` (the `extern "C"`
//!   layer, included next to the module), `include/tsov.h` and `include/tsov_<model>.h`;
//!   the crate then builds a static library for C (`crate-type = ["staticlib", "rlib"]`,
//!   `panic = "abort"`) and its README says how to link it.
//!
//! ```no_run
//! use tsov_build::standalone::Crate;
//!
//! let written = Crate::new("model/unicycle.nmpc", "unicycle-controller")
//!     .runtime_path("../tsov/runtime")
//!     .write()?;
//! println!("wrote {} in {}", written.crate_name, written.dir.display());
//! # Ok::<(), tsov_build::Error>(())
//! ```
//!
//! The files are written to a temporary directory beside `DIR` and renamed into place, so
//! `DIR` is never left half-written; a `DIR` that exists and is not empty is refused unless
//! [`Crate::force`] replaces it.

use std::path::{Path, PathBuf};

use askama::Template;
use tsov_codegen::{ModelSpec, Options};

use crate::builder::read_spec;
use crate::error::Error;
use crate::paths;

/// The version requirement on `tsov-runtime` that generated code is written for.
pub const RUNTIME_VERSION: &str = env!("CARGO_PKG_VERSION");

/// A standalone crate to write: which spec, where, against which runtime.
#[derive(Clone, Debug)]
pub struct Crate {
    spec: PathBuf,
    spec_name: Option<String>,
    dir: PathBuf,
    crate_name: Option<String>,
    runtime_path: Option<PathBuf>,
    options: Options,
    force: bool,
    c_api: bool,
    c_max_size: Option<usize>,
}

/// What [`Crate::write`] wrote.
#[derive(Clone, Debug)]
pub struct Written {
    /// The crate's directory.
    pub dir: PathBuf,
    /// The crate's package name.
    pub crate_name: String,
    /// The model (the generated module's name).
    pub model: String,
    /// The files, relative to `dir`.
    pub files: Vec<PathBuf>,
}

impl Crate {
    /// The crate for the spec at `spec` (relative to the working directory), written to
    /// `dir`, with every optional kernel and a version-only dependency on `tsov-runtime`.
    pub fn new(spec: impl AsRef<Path>, dir: impl AsRef<Path>) -> Self {
        Crate {
            spec: spec.as_ref().to_path_buf(),
            spec_name: None,
            dir: dir.as_ref().to_path_buf(),
            crate_name: None,
            runtime_path: None,
            options: Options::FULL,
            force: false,
            c_api: false,
            c_max_size: None,
        }
    }

    /// Names the spec `name` in messages and in the generated code (default: the path as
    /// given to [`Crate::new`]).
    pub fn spec_name(mut self, name: impl Into<String>) -> Self {
        self.spec_name = Some(name.into());
        self
    }

    /// The package name (default: `dir`'s last component when it is a valid package name,
    /// else the model's name).
    pub fn crate_name(mut self, name: impl Into<String>) -> Self {
        self.crate_name = Some(name.into());
        self
    }

    /// Adds `path` (the `runtime/` directory of a tsov checkout) to the `tsov-runtime`
    /// dependency, next to its version requirement: written relative to the crate when the
    /// two share a directory, else absolute.
    pub fn runtime_path(mut self, path: impl AsRef<Path>) -> Self {
        self.runtime_path = Some(path.as_ref().to_path_buf());
        self
    }

    /// Which optional kernels the module gets (default [`Options::FULL`]).
    pub fn options(mut self, options: Options) -> Self {
        self.options = options;
        self
    }

    /// Replaces a `dir` that exists and is not empty (default: refuse it).
    pub fn force(mut self, force: bool) -> Self {
        self.force = force;
        self
    }

    /// Also writes the C front and makes the crate a C library (default: Rust only).
    pub fn c_api(mut self, emit: bool) -> Self {
        self.c_api = emit;
        self
    }

    /// With [`Crate::c_api`]: the memory budget of one controller in bytes (the build fails
    /// beyond it; the header defines `TSOV_<MODEL>_MAX_SIZE`).
    pub fn c_max_size(mut self, bytes: Option<usize>) -> Self {
        self.c_max_size = bytes;
        self
    }

    /// Generates the module and writes the crate.
    pub fn write(&self) -> Result<Written, Error> {
        check_target(&self.dir, self.force)?;
        let spec_name = self
            .spec_name
            .clone()
            .unwrap_or_else(|| paths::slash(&self.spec));
        let (spec, source, _files) = read_spec(&self.spec, &spec_name)?;
        let generated = tsov_codegen::generate_with(&spec, &spec_name, &source, self.options)
            .map_err(|source| Error::Codegen {
                spec: spec_name.clone(),
                source,
            })?;
        let crate_name = match &self.crate_name {
            Some(name) if valid_package_name(name) => name.clone(),
            Some(name) => return Err(Error::InvalidName(name.clone())),
            None => self
                .dir
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .filter(|n| valid_package_name(n))
                .unwrap_or_else(|| spec.name.clone()),
        };
        let abs_dir = normalized_absolute(&self.dir);
        let runtime = runtime_dependency(self.runtime_path.as_deref(), &abs_dir);
        let sha = tsov_codegen::sha256_hex(&source);
        let c = if self.c_api {
            let options = tsov_capi::Options {
                model_path: None,
                max_size: self.c_max_size,
            };
            Some(
                tsov_capi::generate(&spec, &spec_name, &sha, &options).map_err(|source| {
                    Error::CApi {
                        spec: spec_name.clone(),
                        source,
                    }
                })?,
            )
        } else {
            None
        };
        let mut info = Info::new(&spec, &spec_name, &sha, &crate_name, &runtime);
        info.c = c.as_ref().map(|c| CInfo {
            header: c.header_name.clone(),
            prefix: format!("tsov_{}", spec.name),
            upper: format!("TSOV_{}", spec.name.to_ascii_uppercase()),
            nt: if spec.target.is_some() { 2 } else { 0 },
        });
        let mut files: Vec<(PathBuf, String)> = vec![
            ("Cargo.toml".into(), render(&info.manifest())?),
            ("README.md".into(), render(&info.readme())?),
            (".gitignore".into(), "/target\nCargo.lock\n".to_string()),
            ("src/lib.rs".into(), render(&info.lib())?),
            (format!("src/{}.rs", spec.name).into(), generated.code),
        ];
        if let Some(c) = c {
            files.push((format!("src/{}", c.layer_name).into(), c.layer));
            files.push((
                format!("include/{}", tsov_capi::COMMON_HEADER).into(),
                c.common_header,
            ));
            files.push((format!("include/{}", c.header_name).into(), c.header));
        }
        place(&abs_dir, &files)?;
        Ok(Written {
            dir: self.dir.clone(),
            crate_name,
            model: spec.name,
            files: files.into_iter().map(|(p, _)| p).collect(),
        })
    }
}

/// `dir` must be absent, an empty directory, or (with `force`) any directory.
fn check_target(dir: &Path, force: bool) -> Result<(), Error> {
    if !dir.exists() {
        return Ok(());
    }
    if !dir.is_dir() {
        return Err(Error::Crate(format!(
            "{}: exists and is not a directory",
            dir.display()
        )));
    }
    let empty = std::fs::read_dir(dir)
        .map_err(|e| io_error(dir, e))?
        .next()
        .is_none();
    if !empty && !force {
        return Err(Error::NotEmpty(dir.to_path_buf()));
    }
    Ok(())
}

/// Package names cargo accepts and that need no quoting anywhere: ASCII letters, digits,
/// `-` and `_`, starting with a letter.
fn valid_package_name(name: &str) -> bool {
    name.chars().next().is_some_and(|c| c.is_ascii_alphabetic())
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
}

fn normalized_absolute(path: &Path) -> PathBuf {
    let abs = if path.is_absolute() {
        path.to_path_buf()
    } else {
        std::env::current_dir().unwrap_or_default().join(path)
    };
    paths::normalize(&abs)
}

/// The `tsov-runtime = { ... }` value for a crate in `crate_dir`.
fn runtime_dependency(path: Option<&Path>, crate_dir: &Path) -> String {
    let Some(path) = path else {
        return format!("{{ version = \"{RUNTIME_VERSION}\", default-features = false }}");
    };
    let abs = normalized_absolute(path);
    let shown = paths::relative(crate_dir, &abs).unwrap_or(abs);
    format!(
        "{{ version = \"{RUNTIME_VERSION}\", path = \"{}\", default-features = false }}",
        toml_escape(&paths::slash(&shown))
    )
}

fn toml_escape(s: &str) -> String {
    s.replace('\\', "\\\\").replace('"', "\\\"")
}

fn io_error(path: &Path, e: std::io::Error) -> Error {
    Error::Crate(format!("{}: {e}", path.display()))
}

/// The rendered template, ending in a newline (askama drops a template's last one).
fn render(t: &impl Template) -> Result<String, Error> {
    let mut text = t
        .render()
        .map_err(|e| Error::Crate(format!("crate template: {e}")))?;
    if !text.ends_with('\n') {
        text.push('\n');
    }
    Ok(text)
}

/// Writes `files` into a fresh directory beside `dir`, then renames it to `dir` (moving an
/// existing `dir` aside first and deleting it only once the new one is in place).
fn place(dir: &Path, files: &[(PathBuf, String)]) -> Result<(), Error> {
    let parent = dir.parent().unwrap_or(Path::new("/"));
    let base = dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "crate".to_string());
    std::fs::create_dir_all(parent).map_err(|e| io_error(parent, e))?;
    let pid = std::process::id();
    let tmp = parent.join(format!(".{base}.tsov-new-{pid}"));
    let old = parent.join(format!(".{base}.tsov-old-{pid}"));
    let written = write_all(&tmp, files);
    if let Err(e) = written {
        let _ = std::fs::remove_dir_all(&tmp);
        return Err(e);
    }
    let had_dir = dir.exists();
    if had_dir && let Err(e) = std::fs::rename(dir, &old) {
        let _ = std::fs::remove_dir_all(&tmp);
        return Err(io_error(dir, e));
    }
    if let Err(e) = std::fs::rename(&tmp, dir) {
        if had_dir {
            let _ = std::fs::rename(&old, dir);
        }
        let _ = std::fs::remove_dir_all(&tmp);
        return Err(io_error(dir, e));
    }
    if had_dir {
        std::fs::remove_dir_all(&old).map_err(|e| io_error(&old, e))?;
    }
    Ok(())
}

fn write_all(root: &Path, files: &[(PathBuf, String)]) -> Result<(), Error> {
    if root.exists() {
        std::fs::remove_dir_all(root).map_err(|e| io_error(root, e))?;
    }
    for (rel, text) in files {
        let path = root.join(rel);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent).map_err(|e| io_error(parent, e))?;
        }
        std::fs::write(&path, text).map_err(|e| io_error(&path, e))?;
    }
    Ok(())
}

/// One row of a README table.
struct Row {
    name: String,
    detail: String,
    doc: String,
}

/// What the templates show of the C front.
struct CInfo {
    /// `tsov_<model>.h`.
    header: String,
    /// `tsov_<model>`: the functions' prefix.
    prefix: String,
    /// `TSOV_<MODEL>`: the macros' prefix.
    upper: String,
    /// Target parameters.
    nt: usize,
}

/// What the templates show of the spec.
struct Info {
    crate_name: String,
    lib_ident: String,
    model: String,
    spec_name: String,
    sha: String,
    doc: String,
    runtime: String,
    states: Vec<Row>,
    inputs: Vec<Row>,
    params: Vec<Row>,
    outputs: Vec<Row>,
    modes: Vec<String>,
    controllers: Vec<String>,
    n: usize,
    dt: f64,
    tc: usize,
    target: Option<(String, String)>,
    /// `state::<NAME>` of the first state, for the README's example of an index.
    first_state: String,
    /// The C front, when the crate has one.
    c: Option<CInfo>,
}

/// The first line of a doc comment, fit for a Markdown table cell.
fn cell(doc: &str) -> String {
    doc.trim().lines().next().unwrap_or("").replace('|', "\\|")
}

fn row(name: &str, detail: String, doc: &str) -> Row {
    Row {
        name: name.to_string(),
        detail,
        doc: cell(doc),
    }
}

impl Info {
    fn new(spec: &ModelSpec, spec_name: &str, sha: &str, crate_name: &str, runtime: &str) -> Self {
        let param = |i: usize| spec.params[i].name.clone();
        Info {
            crate_name: crate_name.to_string(),
            lib_ident: crate_name.replace('-', "_"),
            model: spec.name.clone(),
            spec_name: spec_name.to_string(),
            sha: sha.to_string(),
            doc: spec.doc.trim().to_string(),
            runtime: runtime.to_string(),
            states: (spec.states.iter().enumerate())
                .map(|(i, s)| row(&s.name, format!("`x[{i}]`"), &s.doc))
                .collect(),
            inputs: (spec.inputs.iter().enumerate())
                .map(|(i, u)| {
                    row(
                        &u.name,
                        format!("`u[{i}]` in `{:?} ..= {:?}`", u.lo, u.hi),
                        &u.doc,
                    )
                })
                .collect(),
            params: (spec.params.iter().enumerate())
                .map(|(i, p)| row(&p.name, format!("`p[{i}]` = `{:?}`", p.default), &p.doc))
                .collect(),
            outputs: (spec.outputs.iter().enumerate())
                .map(|(i, y)| row(&y.name, format!("`y[{i}]`"), &y.doc))
                .collect(),
            modes: spec.modes.iter().map(|m| m.name.clone()).collect(),
            controllers: spec.controllers.iter().map(|c| c.name.clone()).collect(),
            n: spec.horizon.n,
            dt: spec.horizon.dt,
            tc: spec.horizon.tc,
            target: spec.target.map(|(x, y)| (param(x), param(y))),
            first_state: {
                let names: Vec<&str> = spec.states.iter().map(|x| x.name.as_str()).collect();
                tsov_codegen::index_idents(&names)
                    .first()
                    .map(|u| format!("state::{u}"))
                    .unwrap_or_default()
            },
            c: None,
        }
    }

    fn manifest(&self) -> Manifest<'_> {
        Manifest { i: self }
    }

    fn readme(&self) -> Readme<'_> {
        Readme { i: self }
    }

    fn lib(&self) -> Lib<'_> {
        Lib { i: self }
    }
}

#[derive(Template)]
#[template(path = "standalone/manifest.toml", escape = "none")]
struct Manifest<'a> {
    i: &'a Info,
}

#[derive(Template)]
#[template(path = "standalone/README.md", escape = "none")]
struct Readme<'a> {
    i: &'a Info,
}

#[derive(Template)]
#[template(path = "standalone/lib.rs", escape = "none")]
struct Lib<'a> {
    i: &'a Info,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn package_names() {
        assert!(valid_package_name("unicycle-controller"));
        assert!(valid_package_name("a_1"));
        assert!(!valid_package_name("1a"));
        assert!(!valid_package_name("a b"));
        assert!(!valid_package_name(""));
    }

    #[test]
    fn runtime_dependency_is_relative_when_it_can_be() {
        let dep = runtime_dependency(Some(Path::new("/w/tsov/runtime")), Path::new("/w/ctl"));
        assert!(dep.contains("path = \"../tsov/runtime\""), "{dep}");
        assert!(
            dep.contains(&format!("version = \"{RUNTIME_VERSION}\"")),
            "{dep}"
        );
        let dep = runtime_dependency(None, Path::new("/w/ctl"));
        assert!(!dep.contains("path"), "{dep}");
    }
}
