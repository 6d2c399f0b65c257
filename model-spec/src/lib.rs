//! The tsov model-spec language.
//!
//! A `.nmpc` file declares an NMPC model: constants, runtime parameters, states with their
//! ODE right-hand sides, bounded inputs, named intermediates, outputs (the error signals a
//! cost weighs), path constraints, hard linear input constraints, the horizon, cost modes and controllers that switch
//! between modes. [`parse_str`] / [`parse_file`] turn the text into a validated
//! [`spec::ModelSpec`] (every name resolved to an index), or a [`SpecError`] with the file,
//! line and column. [`eval::Evaluator`] interprets the validated spec; it is the oracle the
//! compiler and the reference solver are tested against.
//!
//! # Includes
//! `include "PATH";` stands for the items of another file (constants, params, states,
//! inputs, lets, derivatives, outputs, any item), spliced in where the `include` is, so that
//! several specs share one plant. `PATH` is relative to the directory of the including file.
//! The included file's `//!` text documents that file and is not part of the model's doc.
//! Errors inside an included file name that file's own `path:line:col`. A file may be
//! included once per spec; an include cycle, a file included twice, a file that cannot be
//! read, and includes nested deeper than [`MAX_INCLUDE_DEPTH`] are errors at the `include`.
//!
//! Resolving includes needs the files: [`parse_file`] reads them from the file system,
//! [`load_file`] and [`parse_with_loader`] (any source of text) also return every file they
//! read ([`LoadedSpec::sources`]: for `cargo:rerun-if-changed`, and
//! [`LoadedSpec::combined_source`] for the spec hash). [`parse_str`] parses one text without
//! a file system and rejects `include` with an error.
//!
//! # Why `syn`
//! The syntax is Rust-flavoured so that `proc-macro2` tokenises it (comments, literals,
//! `///` docs as attributes, spans with line and column for free) and `syn` parses its
//! expressions with Rust's precedence. Only the item structure is custom.
//!
//! # Grammar
//! ```text
//! file       := ("//!" doc)* item*          // every item may carry `///` doc lines
//! item       := "model" NAME ";"
//!             | "include" STRING ";"        // the items of file STRING (relative path)
//!             | "const" NAME "=" expr ";"   // numbers and earlier consts; folded, finite
//!             | "param" NAME "=" expr ";"   // runtime parameter; default a const expr
//!             | "target" NAME "," NAME ";"  // two params: target (x, y)
//!             | "state" NAME ("in" expr "..=" expr ("," "soft" "(" expr "," expr ")")?)? ";"
//!                             // bounds: the path constraint `NAME: lo <= NAME <= hi`
//!             | "input" NAME "in" expr "..=" expr ";"
//!             | "let" NAME "=" expr ";"     // may use earlier lets, not outputs
//!             | "der" NAME "=" expr ";"     // exactly one per state
//!             | "output" NAME "=" expr ";"  // no inputs; may use other outputs, acyclic
//!             | "constraint" NAME ":" chain ("," "soft" "(" expr "," expr ")")? ";"
//!             | "horizon" "{" "N" "=" int "," "dt" "=" expr "," "Tc" "=" int ","
//!                             "integrator" "=" "rk4" "," "substeps" "=" int "}"  // any order
//!             | "mode" NAME "{" (("outputs" | "inputs" | "terminal") section)* "}"
//!             | "controller" NAME "{" "modes" NAME ("," NAME)* ";" ("initial" NAME ";")?
//!                             ("switch" NAME "->" NAME "when" guard ("," "latch")? ";")* "}"
//! chain      := expr (">=" | "<=") expr | expr "<=" expr "<=" expr | expr ">=" expr ">=" expr
//!               // one side of each comparison is a constant expression (the bound);
//!               // a path constraint's expression uses no inputs; one that uses inputs is a
//!               // hard linear input constraint (`lo <= a · u <= hi` with constant `a`, no
//!               // states or params, safe input feasible), imposed on every free move
//! section    := "{" (NAME ":" weight),* "}"
//!             | "(" NAME,* ")" "=" "diag" "(" weight,* ")"   // same entries, zipped in order
//! weight     := PARAM | expr                // a param (tunable) or a non-negative const expr
//! guard      := expr ("<" | "<=" | ">" | ">=") expr | guard "&&" guard | guard "||" guard
//!             | "!" guard | "(" guard ")"
//! expr       := number | NAME | "-" expr | expr ("+" | "-" | "*" | "/") expr | "(" expr ")"
//!             | FUNC "(" expr ("," expr)* ")"
//! FUNC       := sqrt exp ln sin cos tan tanh atan | atan2 hypot min max (2 args)
//!             | abs sign wrap | powi(expr, INTEGER LITERAL)
//! ```
//! `pi` is a built-in constant (π as the nearest `f64`), usable in every expression, also in
//! constants, bounds and weights; declaring a name `pi` is an error. No other constant is
//! built in (`e` and `tau` are common names of states and params).
//!
//! Names share one namespace (consts, params, states, inputs, lets, outputs); modes,
//! controllers and constraints each have their own. `initial` defaults to the first mode
//! listed. A mode entered by a non-latching switch may be entered by no other switch, so
//! "return to where the switch came from" is well defined.
//!
//! ```
//! let spec = tsov_model_spec::parse_str(
//!     "model cart;\n\
//!      state x;\nstate v;\ninput F in -1.0..=1.0;\n\
//!      der x = v;\nder v = F / 2.0;\noutput e = 1.0 - x;\n\
//!      horizon { N = 10, dt = 0.1, Tc = 3, integrator = rk4, substeps = 1 }\n\
//!      mode track { outputs { e: 10.0 } inputs { F: 0.1 } }\n\
//!      controller main { modes track; }\n",
//!     "cart.nmpc",
//! )?;
//! let ev = tsov_model_spec::Evaluator::new(&spec);
//! assert_eq!(ev.dynamics(&[0.0, 1.0], &[0.5], &[]), vec![1.0, 0.25]);
//!
//! let src = "model m;\ninput F in 0.0..=1.0;\nstate x;\nder x = y;\n";
//! let err = tsov_model_spec::parse_str(src, "m.nmpc").unwrap_err();
//! assert_eq!(
//!     err.to_string(),
//!     "m.nmpc:4:9: error: unknown name `y`\n  |\n4 | der x = y;\n  |         ^"
//! );
//!
//! // Includes need files: any loader of text by name will do.
//! let files = std::collections::HashMap::from([
//!     ("specs/cart.nmpc", "model cart;\ninclude \"plant/mass.nmpc\";\n\
//!                          output e = 1.0 - x;\n\
//!                          horizon { N = 10, dt = 0.1, Tc = 3, integrator = rk4, substeps = 1 }\n\
//!                          mode track { outputs { e: 10.0 } inputs { F: 0.1 } }\n\
//!                          controller main { modes track; }\n"),
//!     ("specs/plant/mass.nmpc", "state x;\nstate v;\ninput F in -1.0..=1.0;\n\
//!                                der x = v;\nder v = F / m;\n"),
//! ]);
//! let read = |name: &str| {
//!     files.get(name).map(|t| t.to_string()).ok_or(std::io::ErrorKind::NotFound.into())
//! };
//! let err = tsov_model_spec::parse_with_loader("specs/cart.nmpc", read).unwrap_err();
//! assert_eq!(
//!     err.to_string(),
//!     "specs/plant/mass.nmpc:5:13: error: unknown name `m`\n  |\n5 | der v = F / m;\n  |             ^"
//! );
//! # Ok::<(), tsov_model_spec::SpecError>(())
//! ```
#![forbid(unsafe_code)]
pub mod error;
pub mod eval;
pub mod include;
pub mod limits;
pub mod parse;
pub mod spec;
mod syntax;
pub mod validate;

use std::path::Path;

pub use error::SpecError;
pub use eval::{Evaluator, Real};
pub use include::{LoadedSpec, MAX_INCLUDE_DEPTH, Source, load_file, parse_with_loader};
pub use spec::ModelSpec;

/// Parses and validates a spec from text. `file` names it in error messages. With no file
/// system to read from, an `include` is an error (see [`parse_file`]).
pub fn parse_str(src: &str, file: &str) -> Result<ModelSpec, SpecError> {
    let ast = syntax::parse_ast(src, file, 0)?;
    validate::validate(&ast, file, src)
}

/// Reads, parses and validates a spec file, resolving its includes from the file system.
/// Errors name the file by `path` as given ([`load_file`] also returns the files read).
pub fn parse_file(path: &Path) -> Result<ModelSpec, SpecError> {
    load_file(path).map(|l| l.spec)
}
