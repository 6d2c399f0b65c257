//! Fuzzing of tsov on stable Rust: a grammar-aware spec generator with text mutation for the
//! front end, and byte-decoded arguments for a generated controller's `step`.
//!
//! Two targets, each a function from an input to `Ok(outcome)` or `Err(crash)`:
//!
//! - [`front`]: a spec text through `parse_str` → `tsov_codegen::generate` →
//!   `syn::parse_file` of the generated module. A crash is a panic anywhere, or generated
//!   code that does not parse.
//! - [`step`]: bytes decoded into the state, target, params and settings of the fish's
//!   default controller, then a few `step`s. A crash is a panic, or an `Ok` step whose input
//!   is not finite or not within the input bounds.
//!
//! The search is guided by behaviour, not by coverage instrumentation (that needs a nightly
//! toolchain): an input whose outcome class ([`Outcome::class`]) is new joins the in-memory
//! corpus, so later mutations start from every distinct error and every distinct success.
//! Everything is seeded and deterministic; the committed corpus under `fuzz/corpus/` is
//! replayed by this crate's tests.

pub mod grammar;
pub mod mutate;
pub mod rng;
mod step_target;

use std::panic::{AssertUnwindSafe, catch_unwind};

pub use step_target::step;

/// What one input did.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Outcome {
    /// A short class of the outcome: the first words of the error, or the success shape.
    pub class: String,
}

impl Outcome {
    /// The class of an outcome: the error message without its position and quoted parts.
    pub fn class(&self) -> &str {
        &self.class
    }
}

/// The error message's words outside backquotes, without the `file:line:col:` prefix.
fn error_class(msg: &str) -> String {
    let first = msg.lines().next().unwrap_or("");
    let body = first.split_once(": error: ").map_or(first, |(_, b)| b);
    let mut out = String::new();
    let mut quoted = false;
    for c in body.chars() {
        if c == '`' {
            quoted = !quoted;
        } else if !quoted && !c.is_ascii_digit() {
            out.push(c);
        }
    }
    out.chars().take(60).collect()
}

/// Runs `f`, turning a panic into `Err` with its message.
pub(crate) fn no_panic<T>(what: &str, f: impl FnOnce() -> T) -> Result<T, String> {
    catch_unwind(AssertUnwindSafe(f)).map_err(|p| {
        let msg = p
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| p.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "(no message)".to_string());
        format!("{what} panicked: {msg}")
    })
}

/// The front-end target: parse, validate, generate, and parse the generated code.
pub fn front(src: &str) -> Result<Outcome, String> {
    let parsed = no_panic("parse_str", || tsov_model_spec::parse_str(src, "fuzz.nmpc"))?;
    let spec = match parsed {
        Ok(s) => s,
        Err(e) => {
            let msg = e.to_string();
            if !msg.starts_with("fuzz.nmpc:") || msg.contains("error: error:") {
                return Err(format!("malformed spec error: {msg}"));
            }
            return Ok(Outcome {
                class: error_class(&msg),
            });
        }
    };
    let generated = no_panic("generate", || {
        tsov_codegen::generate(&spec, "fuzz.nmpc", src)
    })?;
    let code = match generated {
        Ok(g) => g.code,
        Err(e) => {
            let msg = e.to_string();
            if msg.contains("emitted invalid Rust") {
                return Err(msg);
            }
            return Ok(Outcome {
                class: format!("codegen: {}", error_class(&msg)),
            });
        }
    };
    if let Err(e) = syn::parse_file(&code) {
        return Err(format!("generated code does not parse: {e}"));
    }
    Ok(Outcome {
        class: format!(
            "ok nx={} nu={} np={} nh={}",
            spec.states.len(),
            spec.inputs.len(),
            spec.params.len(),
            spec.constraints.len()
        ),
    })
}
