//! Validation: spanned AST → [`ModelSpec`], resolving every name and establishing the
//! invariants documented in [`crate::spec`]. Every failure is a [`SpecError`] at the
//! position of the offending token; the checks run in a fixed order so the first error
//! reported for a file is deterministic.
//!
//! `Validator::run` is that order, one step per kind of item: the model line, the name
//! table (`names`), constants, params, the target, inputs, lets, derivatives and outputs
//! (`items`), constraints (`constraints`), the horizon (`horizon`), then modes and
//! controllers (`control`). Expressions are resolved against the scope of the item they
//! appear in (`expr`).

mod constraints;
mod control;
mod estimation;
mod expr;
mod fold;
mod horizon;
mod items;
mod names;
mod size;
#[cfg(test)]
mod tests;

use std::collections::HashMap;

use crate::error::SpecError;
use crate::parse::{AstFile, Item, Name};
use crate::spec::{Const, ModelSpec, Pos};

/// What a value name denotes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    Const,
    Param,
    State,
    Input,
    Let,
    Output,
}

impl Kind {
    /// With its article: "a constant", "an input".
    fn a(self) -> &'static str {
        match self {
            Kind::Const => "a constant",
            Kind::Param => "a param",
            Kind::State => "a state",
            Kind::Input => "an input",
            Kind::Let => "a let",
            Kind::Output => "an output",
        }
    }

    fn word(self) -> &'static str {
        match self {
            Kind::Const => "constant",
            Kind::Param => "param",
            Kind::State => "state",
            Kind::Input => "input",
            Kind::Let => "let",
            Kind::Output => "output",
        }
    }
}

/// Where an expression appears, which decides the names it may use.
#[derive(Clone, Copy)]
enum Scope<'a> {
    /// The definition of constant `i`: numbers and constants `< i`.
    ConstDef(usize, &'a str),
    /// Any other constant expression (bounds, defaults, weights, horizon): numbers and
    /// constants; the text names it (e.g. "the default of param `eta`").
    ConstExpr(&'a str),
    /// The definition of let `j`: consts, params, states, inputs, lets `< j`.
    LetDef(usize, &'a str),
    /// `der NAME`: consts, params, states, inputs, lets.
    Der(&'a str),
    /// An output, constraint or guard: everything but inputs (also through lets).
    NoInput(&'a str),
    /// A measurement or a noise level: everything but inputs (also through lets); the noise
    /// levels are checked further by `estimation`.
    Measure(&'a str),
}

/// The state of one validation: the sources (for messages) and the name table.
struct Validator<'s> {
    /// `(name, text)` of each file, indexed by [`Pos::file`].
    files: &'s [(&'s str, &'s str)],
    names: HashMap<String, (Kind, usize, Pos)>,
    /// Declaration order of value names, for deterministic suggestions.
    order: Vec<String>,
    consts: Vec<Const>,
    /// For each let: the input it uses (directly or through other lets), with the let chain.
    let_input: Vec<Option<(String, String)>>,
}

type Res<T> = Result<T, SpecError>;

/// Validates a parsed file, `src` named `file`.
pub fn validate(ast: &AstFile, file: &str, src: &str) -> Res<ModelSpec> {
    validate_files(ast, &[(file, src)])
}

/// Validates the items of several files (an `include` replaced by the included file's
/// items): `files` holds the `(name, text)` of each, indexed by [`Pos::file`], the spec's own
/// file first. An `include` left in `ast` is an error: resolving one needs a loader
/// ([`crate::parse_with_loader`]).
pub fn validate_files(ast: &AstFile, files: &[(&str, &str)]) -> Res<ModelSpec> {
    let mut v = Validator {
        files,
        names: HashMap::new(),
        order: Vec::new(),
        consts: Vec::new(),
        let_input: Vec::new(),
    };
    v.run(ast)
}

fn is_finite_nonneg(v: f64) -> bool {
    v.is_finite() && v >= 0.0
}

impl<'s> Validator<'s> {
    fn err(&self, pos: Pos, msg: impl Into<String>) -> SpecError {
        let (file, src) = self.file(pos);
        SpecError::at(file, src, pos, msg)
    }

    /// `(name, text)` of the file `pos` is in.
    fn file(&self, pos: Pos) -> (&'s str, &'s str) {
        self.files
            .get(pos.file)
            .or(self.files.first())
            .copied()
            .unwrap_or(("", ""))
    }

    /// `line:column` of `at` for a message about `here`, preceded by `at`'s file name when
    /// the two are in different files.
    fn loc(&self, at: Pos, here: Pos) -> String {
        if at.file == here.file {
            format!("{}:{}", at.line, at.column)
        } else {
            format!("{}:{}:{}", self.file(at).0, at.line, at.column)
        }
    }

    /// `line N` of `at` for a message about `here`, with `at`'s file name when the two are
    /// in different files.
    fn line_ref(&self, at: Pos, here: Pos) -> String {
        if at.file == here.file {
            format!("line {}", at.line)
        } else {
            format!("line {} of {}", at.line, self.file(at).0)
        }
    }

    /// The checks, in their fixed order.
    fn run(&mut self, ast: &AstFile) -> Res<ModelSpec> {
        self.no_include(ast)?;
        let (model_name, doc) = self.model_line(ast)?;
        self.item_counts(ast)?;
        let ns = self.declare_names(ast, model_name)?;
        self.resolve_consts(ast)?;
        let params = self.params(ast)?;
        let target = self.target(ast)?;
        let inputs = self.inputs(ast)?;
        let lets = self.lets(ast)?;
        let states = self.states(ast, ns)?;
        let outputs = self.outputs(ast)?;
        let (constraints, input_constraints) = self.constraints(ast, &lets, &inputs)?;
        let (horizon, hpos) = self.horizon(ast, model_name.pos)?;
        let dims = crate::limits::Dims {
            nx: states.len(),
            nu: inputs.len(),
            np: params.len(),
            ny: outputs.len(),
            nh: constraints.len(),
            nc: input_constraints.len(),
            n: horizon.n,
            tc: horizon.tc,
        };
        self.controller_size(dims, &horizon, hpos)?;
        let modes = self.modes(ast, &params, model_name)?;
        let controllers = self.controllers(ast, &modes, model_name)?;
        let estimation = self.estimation(ast, &states)?;
        Ok(ModelSpec {
            name: model_name.s.clone(),
            doc,
            consts: std::mem::take(&mut self.consts),
            params,
            states,
            inputs,
            lets,
            outputs,
            constraints,
            input_constraints,
            horizon,
            modes,
            controllers,
            target,
            estimation,
        })
    }

    /// The one `model NAME;` line, and the model's doc: the file's `//!` text and the
    /// model's `///` text.
    fn model_line<'a>(&self, ast: &'a AstFile) -> Res<(&'a Name, String)> {
        let mut model: Option<(&Name, &str)> = None;
        for it in &ast.items {
            if let Item::Model(n) = &it.item {
                if let Some((first, _)) = model {
                    return Err(self.err(
                        n.pos,
                        format!(
                            "duplicate `model` line (first at {})",
                            self.loc(first.pos, n.pos)
                        ),
                    ));
                }
                model = Some((n, &it.doc));
            }
        }
        let Some((model_name, model_doc)) = model else {
            let start = Pos {
                file: 0,
                line: 1,
                column: 1,
            };
            return Err(self.err(start, "missing `model NAME;` line"));
        };
        let doc = [ast.inner_doc.as_str(), model_doc]
            .iter()
            .filter(|d| !d.is_empty())
            .copied()
            .collect::<Vec<_>>()
            // A blank line between the file's `//!` text and the model's `///` text: they are
            // separate paragraphs (and a list ending the first must not swallow the second).
            .join("\n\n");
        Ok((model_name, doc))
    }

    /// An `include` is resolved before validation, by a loader; one left here means the
    /// spec was parsed from text alone.
    fn no_include(&self, ast: &AstFile) -> Res<()> {
        for it in &ast.items {
            if let Item::Include(_, pos) = &it.item {
                return Err(self.err(
                    *pos,
                    "`include` needs the files it names: this spec is parsed from text alone \
                     (`parse_str`); parse it with `parse_file` or `parse_with_loader`",
                ));
            }
        }
        Ok(())
    }
}
