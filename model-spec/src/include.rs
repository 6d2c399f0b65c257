//! `include "PATH";`: specs that share items (a plant's constants, states and dynamics) keep
//! them in one file and include it.
//!
//! An `include` item is replaced by the items of the file it names, in place, so the
//! included items take part in the including file's order exactly as if they were written
//! there (constants may use earlier constants, indices follow declaration order). The path
//! is relative to the directory of the including file. The included file's `//!` text
//! documents that file, not the model, and is dropped; an `include` itself takes no `///`
//! doc (the included items carry theirs). Every position keeps the index of its
//! own file ([`crate::spec::Pos::file`]), so an error inside an included file names that
//! file's path, line and column.
//!
//! A file may be included once per spec: a file that includes itself, directly or through
//! others, is an include cycle; a file included a second time is an error too (its names
//! would all be duplicates). Includes nest at most [`MAX_INCLUDE_DEPTH`] deep.

use std::path::{Component, Path, PathBuf};

use crate::error::SpecError;
use crate::parse::{AstFile, DocItem, Item};
use crate::spec::{ModelSpec, Pos};
use crate::syntax::parse_ast;
use crate::validate;

/// The longest chain of nested includes below a spec: deep enough for a plant split into a
/// few layers, shallow enough that a runaway chain stops with a clear message.
pub const MAX_INCLUDE_DEPTH: usize = 8;

/// One file a spec was read from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Source {
    /// Its name: the spec's name as given, or an included file's path joined to the
    /// directory of the file that includes it. Errors name the file by it; the loader of
    /// [`parse_with_loader`] is asked for it.
    pub name: String,
    /// Its text.
    pub text: String,
}

/// A spec parsed from files, with every file it read.
#[derive(Clone, Debug, PartialEq)]
pub struct LoadedSpec {
    /// The validated spec.
    pub spec: ModelSpec,
    /// Every file read: the spec first, then the included files in the order they were read
    /// (the order of [`crate::spec::Pos::file`]).
    pub sources: Vec<Source>,
}

impl LoadedSpec {
    /// The names of every file read, the spec first (e.g. for `cargo:rerun-if-changed`).
    pub fn files(&self) -> impl Iterator<Item = &str> {
        self.sources.iter().map(|s| s.name.as_str())
    }

    /// The text a spec hash covers: the spec's own text when it includes nothing (so the
    /// hash of a single-file spec is the hash of its file), else the spec's text followed by
    /// each included file's, in read order, each introduced by a line with its length. It
    /// holds no file names, so the hash does not depend on the directory the spec is read
    /// from; the include paths are part of the texts.
    pub fn combined_source(&self) -> String {
        let mut out = self
            .sources
            .first()
            .map(|s| s.text.clone())
            .unwrap_or_default();
        for s in self.sources.iter().skip(1) {
            out.push_str(&format!("\n// included: {} bytes\n", s.text.len()));
            out.push_str(&s.text);
        }
        out
    }
}

/// Parses and validates the spec named `file`, resolving its includes: `load` returns the
/// text of a file by name (the spec's own name first, then every included file's, see
/// [`Source::name`]). An error of `load` for the spec itself is reported at `file:0:0`, for
/// an included file at the `include` that names it.
pub fn parse_with_loader(
    file: &str,
    mut load: impl FnMut(&str) -> std::io::Result<String>,
) -> Result<LoadedSpec, SpecError> {
    let text = load(file).map_err(|e| SpecError {
        file: file.to_string(),
        line: 0,
        column: 0,
        message: format!("cannot read the spec: {e}"),
        source_line: String::new(),
    })?;
    let ast = parse_ast(&text, file, 0)?;
    let mut ex = Expander {
        load: &mut load,
        sources: vec![Source {
            name: file.to_string(),
            text,
        }],
        keys: vec![normalize(Path::new(file))],
        included_at: vec![None],
        stack: vec![0],
    };
    let mut items = Vec::new();
    let inner_doc = ast.inner_doc.clone();
    ex.expand(0, ast, &mut items)?;
    let flat = AstFile { inner_doc, items };
    let files: Vec<(&str, &str)> = ex
        .sources
        .iter()
        .map(|s| (s.name.as_str(), s.text.as_str()))
        .collect();
    let spec = validate::validate_files(&flat, &files)?;
    Ok(LoadedSpec {
        spec,
        sources: ex.sources,
    })
}

/// Reads, parses and validates the spec file at `path`, resolving its includes from the
/// file system. Errors name the spec by `path` as given, and included files by their paths
/// joined to it.
pub fn load_file(path: &Path) -> Result<LoadedSpec, SpecError> {
    parse_with_loader(&path.display().to_string(), |name| {
        std::fs::read_to_string(name)
    })
}

/// The state of one include resolution.
struct Expander<'l> {
    load: &'l mut dyn FnMut(&str) -> std::io::Result<String>,
    /// Every file read so far.
    sources: Vec<Source>,
    /// Each source's name, lexically normalised, to recognise a file named two ways.
    keys: Vec<String>,
    /// Where each source is included (`None` for the spec).
    included_at: Vec<Option<Pos>>,
    /// The files being expanded, outermost first.
    stack: Vec<usize>,
}

impl Expander<'_> {
    fn err(&self, pos: Pos, msg: impl Into<String>) -> SpecError {
        let s = &self.sources[pos.file];
        SpecError::at(&s.name, &s.text, pos, msg)
    }

    /// Appends the items of `ast` (the AST of source `index`) to `out`, each `include`
    /// replaced by the items of the file it names.
    fn expand(
        &mut self,
        index: usize,
        ast: AstFile,
        out: &mut Vec<DocItem>,
    ) -> Result<(), SpecError> {
        for it in ast.items {
            let Item::Include(path, pos) = &it.item else {
                out.push(it);
                continue;
            };
            if !it.doc.is_empty() {
                return Err(self.err(
                    *pos,
                    "an `include` takes no `///` doc comment: document the items of the included file",
                ));
            }
            let j = self.read(index, path, *pos)?;
            let text = &self.sources[j].text;
            let ast = parse_ast(text, &self.sources[j].name, j)?;
            self.stack.push(j);
            self.expand(j, ast, out)?;
            self.stack.pop();
        }
        Ok(())
    }

    /// Reads the file `path` that source `from` includes at `pos` and returns its index.
    fn read(&mut self, from: usize, path: &str, pos: Pos) -> Result<usize, SpecError> {
        let base = Path::new(&self.sources[from].name)
            .parent()
            .unwrap_or(Path::new(""));
        let name = normalize(&base.join(path));
        if let Some(k) = self.stack.iter().position(|&i| self.keys[i] == name) {
            let chain: Vec<&str> = self.stack[k..]
                .iter()
                .map(|&i| self.sources[i].name.as_str())
                .chain([self.sources[self.stack[k]].name.as_str()])
                .collect();
            return Err(self.err(pos, format!("include cycle: {}", chain.join(" includes "))));
        }
        if let Some(i) = self.keys.iter().position(|k| *k == name) {
            let at = match self.included_at[i] {
                Some(p) => format!(
                    " (first at {}:{}:{})",
                    self.sources[p.file].name, p.line, p.column
                ),
                None => String::new(),
            };
            return Err(self.err(
                pos,
                format!("`{name}` is already included{at}; a file may be included once"),
            ));
        }
        if self.stack.len() > MAX_INCLUDE_DEPTH {
            return Err(self.err(
                pos,
                format!(
                    "includes nested too deep: at most {MAX_INCLUDE_DEPTH} levels below the spec"
                ),
            ));
        }
        let text = (self.load)(&name)
            .map_err(|e| self.err(pos, format!("cannot read the included file `{name}`: {e}")))?;
        self.sources.push(Source {
            name: name.clone(),
            text,
        });
        self.keys.push(name);
        self.included_at.push(Some(pos));
        Ok(self.sources.len() - 1)
    }
}

/// `path` with `.` dropped and `dir/..` folded, without touching the file system (the
/// loader may not be one).
fn normalize(path: &Path) -> String {
    let mut out = PathBuf::new();
    for c in path.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => {
                if matches!(out.components().next_back(), Some(Component::Normal(_))) {
                    out.pop();
                } else {
                    out.push("..");
                }
            }
            other => out.push(other),
        }
    }
    out.display().to_string()
}
