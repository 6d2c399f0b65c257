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
//! # Why `syn`
//! The syntax is Rust-flavoured so that `proc-macro2` tokenises it (comments, literals,
//! `///` docs as attributes, spans with line and column for free) and `syn` parses its
//! expressions with Rust's precedence. Only the item structure is custom.
//!
//! # Grammar
//! ```text
//! file       := ("//!" doc)* item*          // every item may carry `///` doc lines
//! item       := "model" NAME ";"
//!             | "const" NAME "=" expr ";"   // numbers and earlier consts; folded, finite
//!             | "param" NAME "=" expr ";"   // runtime parameter; default a const expr
//!             | "target" NAME "," NAME ";"  // two params: target (x, y)
//!             | "state" NAME ";"
//!             | "input" NAME "in" expr "..=" expr ";"
//!             | "let" NAME "=" expr ";"     // may use earlier lets, not outputs
//!             | "der" NAME "=" expr ";"     // exactly one per state
//!             | "output" NAME "=" expr ";"  // no inputs; may use other outputs, acyclic
//!             | "constraint" NAME ":" chain ("," "soft" "(" expr "," expr ")")? ";"
//!             | "horizon" "{" "N" "=" int "," "dt" "=" expr "," "Tc" "=" int ","
//!                             "integrator" "=" "rk4" "," "substeps" "=" int "}"  // any order
//!             | "mode" NAME "{" (("outputs" | "inputs" | "terminal") "{" (NAME ":" weight),* "}")* "}"
//!             | "controller" NAME "{" "modes" NAME ("," NAME)* ";" ("initial" NAME ";")?
//!                             ("switch" NAME "->" NAME "when" guard ("," "latch")? ";")* "}"
//! chain      := expr (">=" | "<=") expr | expr "<=" expr "<=" expr | expr ">=" expr ">=" expr
//!               // one side of each comparison is a constant expression (the bound);
//!               // a path constraint's expression uses no inputs; one that uses inputs is a
//!               // hard linear input constraint (`lo <= a · u <= hi` with constant `a`, no
//!               // states or params, safe input feasible), imposed on every free move
//! weight     := PARAM | expr                // a param (tunable) or a non-negative const expr
//! guard      := expr ("<" | "<=" | ">" | ">=") expr | guard "&&" guard | guard "||" guard
//!             | "!" guard | "(" guard ")"
//! expr       := number | NAME | "-" expr | expr ("+" | "-" | "*" | "/") expr | "(" expr ")"
//!             | FUNC "(" expr ("," expr)* ")"
//! FUNC       := sqrt exp ln sin cos tan tanh atan | atan2 hypot min max (2 args)
//!             | abs sign wrap | powi(expr, INTEGER LITERAL)
//! ```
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
//! # Ok::<(), tsov_model_spec::SpecError>(())
//! ```
#![forbid(unsafe_code)]
pub mod error;
pub mod eval;
pub mod parse;
pub mod spec;
pub mod validate;

use std::path::Path;

pub use error::SpecError;
pub use eval::{Evaluator, Real};
pub use spec::ModelSpec;

/// Parses and validates a spec from text. `file` names it in error messages.
pub fn parse_str(src: &str, file: &str) -> Result<ModelSpec, SpecError> {
    let ast = syn::parse_str::<parse::AstFile>(src).map_err(|e| {
        let msg = e.to_string();
        if msg == "cannot parse string into token stream" {
            let (pos, msg) = lex_error(src);
            return SpecError::at(file, src, pos, msg);
        }
        let span = e.span();
        let mut pos = parse::pos_of(span);
        if pos.line == 0 || span.byte_range().is_empty() {
            // No token (end of input): point just past the last non-blank character.
            pos = end_of_text(src);
        } else if msg.starts_with("expected") && starts_line(src, pos) {
            // A missing `;` and the like is reported at the next token; point where it is
            // missing instead: just after the previous code.
            pos = end_of_code_before(src, pos.line);
        }
        SpecError::at(file, src, pos, msg)
    })?;
    validate::validate(&ast, file, src)
}

/// Whether `pos` is the first non-blank character of its line.
fn starts_line(src: &str, pos: spec::Pos) -> bool {
    src.lines()
        .nth(pos.line.saturating_sub(1))
        .is_some_and(|l| {
            l.chars()
                .take(pos.column.saturating_sub(1))
                .all(char::is_whitespace)
        })
}

/// The position just after the last code character on a line before `line` (ignoring
/// blank lines and `//` comments), or 1:1.
fn end_of_code_before(src: &str, line: usize) -> spec::Pos {
    let lines: Vec<&str> = src.lines().collect();
    for l in (1..line).rev() {
        let text = lines.get(l - 1).copied().unwrap_or("");
        let code = text.split("//").next().unwrap_or("").trim_end();
        if !code.is_empty() {
            return spec::Pos {
                line: l,
                column: code.chars().count() + 1,
            };
        }
    }
    spec::Pos { line: 1, column: 1 }
}

/// The position just after the last non-blank character of `src`, or 1:1.
fn end_of_text(src: &str) -> spec::Pos {
    let lines: Vec<&str> = src.lines().collect();
    for (i, l) in lines.iter().enumerate().rev() {
        let t = l.trim_end();
        if !t.is_empty() {
            return spec::Pos {
                line: i + 1,
                column: t.chars().count() + 1,
            };
        }
    }
    spec::Pos { line: 1, column: 1 }
}

/// Explains a tokenizer failure: an unbalanced delimiter, or else an invalid token.
fn lex_error(src: &str) -> (spec::Pos, String) {
    let mut stack: Vec<(char, spec::Pos)> = Vec::new();
    let mut chars = src.chars().peekable();
    let (mut line, mut column) = (1, 0);
    let mut in_string = false;
    while let Some(c) = chars.next() {
        column += 1;
        if c == '\n' {
            line += 1;
            column = 0;
            continue;
        }
        if in_string {
            if c == '\\' {
                chars.next();
                column += 1;
            } else if c == '"' {
                in_string = false;
            }
            continue;
        }
        let pos = spec::Pos { line, column };
        match c {
            '"' => in_string = true,
            '/' if chars.peek() == Some(&'/') => {
                for d in chars.by_ref() {
                    if d == '\n' {
                        line += 1;
                        column = 0;
                        break;
                    }
                }
            }
            '/' if chars.peek() == Some(&'*') => {
                let mut prev = ' ';
                for d in chars.by_ref() {
                    column += 1;
                    if d == '\n' {
                        line += 1;
                        column = 0;
                    }
                    if prev == '*' && d == '/' {
                        break;
                    }
                    prev = d;
                }
            }
            '(' | '[' | '{' => stack.push((c, pos)),
            ')' | ']' | '}' => {
                let open = match c {
                    ')' => '(',
                    ']' => '[',
                    _ => '{',
                };
                match stack.pop() {
                    Some((o, _)) if o == open => {}
                    Some((o, p)) => {
                        return (
                            pos,
                            format!(
                                "mismatched `{c}`: the `{o}` opened at {}:{} is still open",
                                p.line, p.column
                            ),
                        );
                    }
                    None => return (pos, format!("unexpected `{c}` with nothing to close")),
                }
            }
            _ => {}
        }
    }
    match stack.pop() {
        Some((o, p)) => (p, format!("this `{o}` is never closed")),
        None => (
            spec::Pos { line: 1, column: 1 },
            "the spec cannot be tokenized (an invalid character, literal or comment)".to_string(),
        ),
    }
}

/// Reads and parses a spec file. Errors name the file by `path` as given.
pub fn parse_file(path: &Path) -> Result<ModelSpec, SpecError> {
    let file = path.display().to_string();
    let src = std::fs::read_to_string(path).map_err(|e| SpecError {
        file: file.clone(),
        line: 0,
        column: 0,
        message: format!("cannot read the spec: {e}"),
        source_line: String::new(),
    })?;
    parse_str(&src, &file)
}
