//! The front end's limits, and the checks that run on the raw text and its tokens before
//! anything recursive sees them.
//!
//! `syn` parses expressions by recursive descent, and every later stage (validation, the
//! interpreter, lowering, derivatives) walks expression trees recursively. A spec that nests
//! deeper than the stack of the thread running it (a `build.rs` main thread has 8 MiB,
//! a spawned thread 2 MiB) would crash the compiler instead of failing with a message. So the
//! token stream (which `proc-macro2` builds without recursion) is walked here with an
//! explicit stack first, and any nesting beyond [`MAX_NESTING`] or any expression with more
//! than [`MAX_OPERATORS`] binary operators is a `file:line:col` error. At the nesting limit the
//! front end runs in 256 KiB of stack when optimised and in 1 MiB unoptimised (a test runs it
//! at the limit on such a thread); long sums are balanced by the parser, so their depth is
//! logarithmic.
//!
//! The size limits ([`MAX_STATES`], [`MAX_N`], [`MAX_SUBSTEPS`], [`MAX_CONTROLLER_BYTES`] and
//! the rest) are checked by validation before any code is generated, with an error that names
//! the limit.

use proc_macro2::{Span, TokenStream, TokenTree};

use crate::error::SpecError;
use crate::spec::Pos;

/// Deepest nesting of parentheses, brackets, braces, function calls and unary operators
/// (`-`, `!`) in one spec. Each opened group counts one level plus the unary operators
/// written just before it.
pub const MAX_NESTING: usize = 32;
/// Most binary operators (`+ - * /`) in one expression (between two `;` or `,`). A sum of
/// `k` terms has `k - 1` of them; a longer expression is split into `let`s.
pub const MAX_OPERATORS: usize = 20_000;
/// Most states of one model.
pub const MAX_STATES: usize = 128;
/// Most inputs of one model.
pub const MAX_INPUTS: usize = 64;
/// Most runtime parameters of one model.
pub const MAX_PARAMS: usize = 1024;
/// Most outputs of one model.
pub const MAX_OUTPUTS: usize = 1024;
/// Most path constraints of one model.
pub const MAX_CONSTRAINTS: usize = 256;
/// Largest horizon `N` (prediction intervals).
pub const MAX_N: usize = 1000;
/// Largest `Tc` (free control moves).
pub const MAX_TC: usize = 200;
/// Largest number of RK4 substeps per interval.
pub const MAX_SUBSTEPS: usize = 100;
/// Largest estimated `size_of::<Controller>()`, in bytes (see [`controller_bytes`]): the
/// controller is a plain value, and `Controller::new()` builds it on the caller's stack.
pub const MAX_CONTROLLER_BYTES: usize = 64 << 20;

/// Characters that reorder displayed text (the "Trojan Source" bidirectional controls
/// U+202A–U+202E and U+2066–U+2069). Rust rejects them in comments and literals, so a spec
/// using them would generate code that does not compile.
fn is_bidi_control(c: char) -> bool {
    matches!(c, '\u{202A}'..='\u{202E}' | '\u{2066}'..='\u{2069}')
}

/// Rejects a NUL byte or a bidirectional control character anywhere in `src`, at its line
/// and column.
pub(crate) fn check_text(src: &str, file: &str) -> Result<(), SpecError> {
    let (mut line, mut column) = (1, 0);
    for c in src.chars() {
        column += 1;
        if c == '\n' {
            line += 1;
            column = 0;
            continue;
        }
        let msg = if c == '\0' {
            "a NUL byte is not allowed in a spec".to_string()
        } else if is_bidi_control(c) {
            format!(
                "the bidirectional control character U+{:04X} is not allowed (it makes the text \
                 display differently from what it is, and Rust rejects it in generated code)",
                u32::from(c)
            )
        } else {
            continue;
        };
        let pos = Pos {
            file: 0,
            line,
            column,
        };
        return Err(SpecError::at(file, src, pos, msg));
    }
    Ok(())
}

/// One open token sequence of the walk.
struct Level {
    tokens: proc_macro2::token_stream::IntoIter,
    /// Nesting depth of this sequence.
    depth: usize,
    /// Unary-operator candidates (`-`, `!`) since the last operand.
    run: usize,
    /// Binary operators since the last `;` or `,` of this sequence.
    operators: usize,
}

/// Walks the tokens of `src` without recursion: nesting depth, expression length and raw
/// identifiers. A text that does not tokenize passes (the parser reports it).
pub(crate) fn check_tokens(src: &str, file: &str) -> Result<(), SpecError> {
    let Ok(ts) = src.parse::<TokenStream>() else {
        return Ok(());
    };
    let err = |span: Span, msg: String| {
        let lc = span.start();
        let pos = Pos {
            file: 0,
            line: lc.line,
            column: lc.column + 1,
        };
        SpecError::at(file, src, pos, msg)
    };
    let mut stack = vec![Level {
        tokens: ts.into_iter(),
        depth: 0,
        run: 0,
        operators: 0,
    }];
    while let Some(top) = stack.last_mut() {
        let Some(tt) = top.tokens.next() else {
            stack.pop();
            continue;
        };
        match tt {
            TokenTree::Group(g) => {
                let depth = top.depth + 1 + top.run;
                top.run = 0;
                if depth > MAX_NESTING {
                    return Err(err(g.span_open(), nesting_message()));
                }
                stack.push(Level {
                    tokens: g.stream().into_iter(),
                    depth,
                    run: 0,
                    operators: 0,
                });
            }
            TokenTree::Punct(p) => match p.as_char() {
                c @ ('-' | '!') => {
                    top.run += 1;
                    top.operators += usize::from(c == '-');
                    if top.depth + top.run > MAX_NESTING {
                        return Err(err(p.span(), nesting_message()));
                    }
                    if top.operators > MAX_OPERATORS {
                        return Err(err(p.span(), operators_message()));
                    }
                }
                '+' | '*' | '/' => {
                    top.run = 0;
                    top.operators += 1;
                    if top.operators > MAX_OPERATORS {
                        return Err(err(p.span(), operators_message()));
                    }
                }
                ';' | ',' => {
                    top.run = 0;
                    top.operators = 0;
                }
                _ => top.run = 0,
            },
            TokenTree::Ident(id) => {
                top.run = 0;
                let s = id.to_string();
                if let Some(bare) = s.strip_prefix("r#") {
                    return Err(err(
                        id.span(),
                        format!(
                            "raw identifiers are not supported: `{s}`; choose a name that is \
                             not a Rust keyword instead of `{bare}`"
                        ),
                    ));
                }
            }
            TokenTree::Literal(_) => top.run = 0,
        }
    }
    Ok(())
}

fn nesting_message() -> String {
    format!(
        "the spec nests deeper than the limit of {MAX_NESTING} levels (parentheses, calls and \
         unary operators); name a part of the expression with `let`"
    )
}

fn operators_message() -> String {
    format!(
        "this expression has more than the limit of {MAX_OPERATORS} binary operators; split it \
         into `let`s"
    )
}

/// The dimensions [`controller_bytes`] needs.
#[derive(Clone, Copy, Debug)]
pub struct Dims {
    /// States.
    pub nx: usize,
    /// Inputs.
    pub nu: usize,
    /// Params.
    pub np: usize,
    /// Outputs.
    pub ny: usize,
    /// Path constraints.
    pub nh: usize,
    /// Hard linear input constraints.
    pub nc: usize,
    /// Horizon.
    pub n: usize,
    /// Free moves.
    pub tc: usize,
}

/// An estimate of `size_of::<Controller>()` in bytes, from its largest arrays (the QP's
/// Hessian, constraint rows and factors, the second-order correction, the predicted states,
/// the RK4 sensitivities), or `None` when it overflows `usize`. It is a lower bound within a
/// few percent: the remaining fields are vectors of length `NZ` or less.
pub fn controller_bytes(d: Dims) -> Option<usize> {
    let m = |a: usize, b: usize| a.checked_mul(b);
    let nw = m(d.nu, d.tc)?;
    let nz = nw.checked_add(m(d.n, d.nh)?)?;
    let ng = m(d.n, d.nh)?.checked_add(m(d.tc, d.nc)?)?;
    let nr = m(nz, nz.checked_add(1)?)? / 2;
    let words = [
        m(nz, nz)?,                // QP Hessian
        m(nz, nz)?,                // factorisation columns
        m(ng, nz)?,                // constraint rows
        nr,                        // packed triangular factor
        m(nw, nw)?,                // second-order correction
        m(d.n, d.nx + d.nh)?,      // predicted states and constraints
        m(d.nx, 2 * d.nx + d.nu)?, // RK4 sensitivities
        m(d.ny + d.nh, d.nx)?,     // output and constraint Jacobians
        m(nz, 8)?,                 // QP vectors
        m(ng, 4)?,                 // row bounds and multipliers
        2 * d.np,
    ];
    words
        .iter()
        .try_fold(0usize, |acc, w| acc.checked_add(*w))?
        .checked_mul(8)
}
