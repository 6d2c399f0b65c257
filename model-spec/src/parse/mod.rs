//! Syntax: `.nmpc` text → spanned AST, with `syn` custom `Parse` impls.
//!
//! The text is tokenised by `proc-macro2` (so `//` comments vanish and `///` comments arrive
//! as `#[doc = "..."]` attributes), then parsed item by item. Expressions are parsed with
//! `syn::Expr` and converted to [`AExpr`], rejecting everything that is not arithmetic, a
//! name or a function call. Constraints `lo <= e <= hi` are split on their top-level
//! comparison operators first, because Rust (and so `syn`) forbids chained comparisons.
//! Names are not resolved here; that is `validate`'s job, and `include` items are left in
//! place for `crate::include` to replace by the items of the files they name.
//!
//! # Input constraints
//! There is no separate syntax for constraints on the inputs: a `constraint` item whose
//! expression uses an input (directly or through a let) is an *input constraint*, e.g.
//!
//! ```text
//! constraint steer_cw: u1 - 0.5 * u2 >= 0.0;
//! constraint mix: -1.0 <= 2.0 * (u1 + u2) - 0.1 <= 1.0;
//! ```
//!
//! `validate` then requires it to be linear in the inputs with constant coefficients (numbers,
//! consts and lets of those; no states, params or outputs), hard (no `soft`), and satisfied by
//! the safe input (the point of the input box nearest zero), and stores it as
//! `lo <= a · u <= hi` with the constant offset moved into the bounds
//! (`spec::InputConstraint`). Anything else is a `file:line:col` error at the offending token.
//! The solvers impose it on every free move as a constant QP row.

use std::cell::Cell;

use proc_macro2::{Span, TokenStream, TokenTree};
use syn::parse::{Parse, ParseStream};
use syn::punctuated::Punctuated;
use syn::spanned::Spanned;
use syn::{Attribute, Ident, Token, braced, parenthesized};

use crate::spec::{BinOp, CmpOp, Pos};

mod estimation;
mod expr;

use expr::{convert_expr, convert_guard, parse_expr};

mod kw {
    syn::custom_keyword!(model);
    syn::custom_keyword!(param);
    syn::custom_keyword!(target);
    syn::custom_keyword!(state);
    syn::custom_keyword!(input);
    syn::custom_keyword!(der);
    syn::custom_keyword!(output);
    syn::custom_keyword!(constraint);
    syn::custom_keyword!(soft);
    syn::custom_keyword!(horizon);
    syn::custom_keyword!(mode);
    syn::custom_keyword!(controller);
    syn::custom_keyword!(modes);
    syn::custom_keyword!(initial);
    syn::custom_keyword!(switch);
    syn::custom_keyword!(when);
    syn::custom_keyword!(latch);
    syn::custom_keyword!(include);
    syn::custom_keyword!(diag);
    syn::custom_keyword!(measure);
    syn::custom_keyword!(noise);
    syn::custom_keyword!(angle);
    syn::custom_keyword!(process_noise);
    syn::custom_keyword!(disturbance);
}

/// The item keywords, for "unknown item" suggestions.
pub const ITEM_KEYWORDS: [&str; 17] = [
    "model",
    "const",
    "param",
    "target",
    "state",
    "input",
    "let",
    "der",
    "output",
    "constraint",
    "horizon",
    "mode",
    "controller",
    "include",
    "measure",
    "process_noise",
    "disturbance",
];

thread_local! {
    /// The index of the file being parsed, stamped on every position: `syn`'s `Parse` takes
    /// no context, and the spans of `proc-macro2` count lines within one parsed string.
    static FILE: Cell<usize> = const { Cell::new(0) };
}

/// Parses the text of file number `file` (its positions carry that index; see
/// [`Pos::file`]).
pub fn parse_file_text(src: &str, file: usize) -> syn::Result<AstFile> {
    let outer = FILE.replace(file);
    let ast = syn::parse_str::<AstFile>(src);
    FILE.set(outer);
    ast
}

/// The 1-based position of a span's start, in the file being parsed.
pub fn pos_of(span: Span) -> Pos {
    let lc = span.start();
    Pos {
        file: FILE.get(),
        line: lc.line,
        column: lc.column + 1,
    }
}

/// A name with its position.
#[derive(Clone, Debug)]
pub struct Name {
    /// The identifier.
    pub s: String,
    /// Where it is written.
    pub pos: Pos,
}

impl Parse for Name {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        let id: Ident = input.parse()?;
        Ok(Name {
            s: id.to_string(),
            pos: pos_of(id.span()),
        })
    }
}

/// An unresolved expression.
#[derive(Clone, Debug)]
pub enum AExpr {
    /// A literal; `true` when written as an integer literal.
    Num(f64, bool, Pos),
    /// A name.
    Name(Name),
    /// `-a` (position of the `-`).
    Neg(Box<AExpr>, Pos),
    /// `a OP b` (position of the operator).
    Bin(BinOp, Box<AExpr>, Box<AExpr>, Pos),
    /// `f(args)` (the function name carries the position).
    Call(Name, Vec<AExpr>),
}

impl AExpr {
    /// Position for messages.
    pub fn pos(&self) -> Pos {
        match self {
            AExpr::Num(_, _, p) | AExpr::Neg(_, p) | AExpr::Bin(_, _, _, p) => *p,
            AExpr::Name(n) | AExpr::Call(n, _) => n.pos,
        }
    }
}

/// An unresolved guard.
#[derive(Clone, Debug)]
pub enum AGuard {
    /// `a OP b`.
    Cmp(CmpOp, AExpr, AExpr),
    /// `a && b`.
    And(Box<AGuard>, Box<AGuard>),
    /// `a || b`.
    Or(Box<AGuard>, Box<AGuard>),
    /// `!a`.
    Not(Box<AGuard>),
}

/// `switch FROM -> TO when GUARD [, latch];`
#[derive(Clone, Debug)]
pub struct ASwitch {
    /// Source mode.
    pub from: Name,
    /// Target mode.
    pub to: Name,
    /// Guard.
    pub guard: AGuard,
    /// `latch` given.
    pub latch: bool,
    /// Position of `switch`.
    pub pos: Pos,
}

/// One `key: weight` inside a mode section.
pub type WeightEntry = (Name, AExpr);

/// The bounds of a `state NAME in lo..=hi [, soft(l1, l2)];`.
#[derive(Clone, Debug)]
pub struct StateBounds {
    /// Lower bound (a constant expression).
    pub lo: AExpr,
    /// Upper bound (a constant expression).
    pub hi: AExpr,
    /// `soft(l1, l2)`: the penalties of a soft bound.
    pub soft: Option<(AExpr, AExpr)>,
}

/// A top-level item with its doc comment.
#[derive(Clone, Debug)]
pub enum Item {
    /// `model NAME;`
    Model(Name),
    /// `include "PATH";` (the position of the path).
    Include(String, Pos),
    /// `const NAME = expr;`
    Const(Name, AExpr),
    /// `param NAME = expr;`
    Param(Name, AExpr),
    /// `target X, Y;` (position of `target`).
    Target(Name, Name, Pos),
    /// `state NAME;` or `state NAME in lo..=hi [, soft(l1, l2)];`
    State(Name, Option<StateBounds>),
    /// `input NAME in lo..=hi;`
    Input(Name, AExpr, AExpr),
    /// `let NAME = expr;`
    Let(Name, AExpr),
    /// `der NAME = expr;`
    Der(Name, AExpr),
    /// `output NAME = expr;`
    Output(Name, AExpr),
    /// `constraint NAME: chain [, soft(l1, l2)];`
    Constraint {
        /// Name.
        name: Name,
        /// The compared expressions (2 or 3).
        parts: Vec<AExpr>,
        /// The comparison operators between them, with positions.
        ops: Vec<(CmpOp, Pos)>,
        /// `soft(l1, l2)`.
        soft: Option<(AExpr, AExpr)>,
    },
    /// `horizon { key = value, ... }` (position of `horizon`).
    Horizon(Vec<(Name, AExpr)>, Pos),
    /// `mode NAME { section { key: w, ... } ... }`
    Mode(Name, Vec<(Name, Vec<WeightEntry>)>),
    /// `controller NAME { modes a, b; initial a; switch ...; }`
    Controller {
        /// Name.
        name: Name,
        /// `modes` lists (normally one), in order.
        modes: Vec<Name>,
        /// `modes` keyword position, when given.
        modes_pos: Option<Pos>,
        /// `initial NAME;`
        initial: Option<Name>,
        /// Switches in order.
        switches: Vec<ASwitch>,
    },
    /// `measure NAME [= expr], noise = sigma [, angle];` (no expression: the state `NAME`).
    Measure {
        /// Name of the measurement (a state's name when `expr` is `None`).
        name: Name,
        /// The measured expression of states and params.
        expr: Option<AExpr>,
        /// The noise standard deviation (an expression of consts and params).
        noise: AExpr,
        /// Position of `noise`.
        noise_pos: Pos,
        /// `angle` given: innovations are wrapped to (-pi, pi].
        angle: bool,
    },
    /// `process_noise { state: sigma, ... }` (position of the keyword).
    ProcessNoise(Vec<WeightEntry>, Pos),
}

/// An item and its doc comment.
#[derive(Clone, Debug)]
pub struct DocItem {
    /// The doc comment (`///` lines joined with `\n`, one leading space stripped).
    pub doc: String,
    /// The item.
    pub item: Item,
}

/// A parsed file.
#[derive(Clone, Debug)]
pub struct AstFile {
    /// Inner doc (`//!`) at the top of the file.
    pub inner_doc: String,
    /// Items in order.
    pub items: Vec<DocItem>,
}

fn doc_of(attrs: &[Attribute]) -> syn::Result<String> {
    let mut lines = Vec::new();
    for a in attrs {
        if !a.path().is_ident("doc") {
            return Err(syn::Error::new(
                a.span(),
                "attributes are not supported (only `///` doc comments)",
            ));
        }
        if let syn::Meta::NameValue(nv) = &a.meta
            && let syn::Expr::Lit(syn::ExprLit {
                lit: syn::Lit::Str(s),
                ..
            }) = &nv.value
        {
            let v = s.value();
            for line in v.lines() {
                lines.push(
                    line.strip_prefix(' ')
                        .unwrap_or(line)
                        .trim_end()
                        .to_string(),
                );
            }
            if v.is_empty() {
                lines.push(String::new());
            }
            continue;
        }
        return Err(syn::Error::new(a.span(), "malformed doc comment"));
    }
    Ok(lines.join("\n").trim().to_string())
}

impl Parse for AstFile {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        let inner = input.call(Attribute::parse_inner)?;
        let inner_doc = doc_of(&inner)?;
        let mut items = Vec::new();
        while !input.is_empty() {
            let attrs = input.call(Attribute::parse_outer)?;
            let doc = doc_of(&attrs)?;
            if input.is_empty() {
                return Err(input.error("a doc comment must be followed by an item"));
            }
            if input.peek(kw::disturbance) {
                for item in estimation::parse_disturbance(input)? {
                    items.push(DocItem {
                        doc: doc.clone(),
                        item,
                    });
                }
                continue;
            }
            let item = parse_item(input)?;
            items.push(DocItem { doc, item });
        }
        Ok(AstFile { inner_doc, items })
    }
}

fn parse_item(input: ParseStream) -> syn::Result<Item> {
    let la = input.lookahead1();
    if la.peek(kw::model) {
        input.parse::<kw::model>()?;
        let name = input.parse()?;
        input.parse::<Token![;]>()?;
        Ok(Item::Model(name))
    } else if la.peek(kw::include) {
        input.parse::<kw::include>()?;
        let path: syn::LitStr = input.parse()?;
        input.parse::<Token![;]>()?;
        Ok(Item::Include(path.value(), pos_of(path.span())))
    } else if la.peek(Token![const]) || la.peek(kw::param) || la.peek(Token![let]) {
        let which = if input.peek(Token![const]) {
            input.parse::<Token![const]>()?;
            0
        } else if input.peek(kw::param) {
            input.parse::<kw::param>()?;
            1
        } else {
            input.parse::<Token![let]>()?;
            2
        };
        let name = input.parse()?;
        input.parse::<Token![=]>()?;
        let e = parse_expr(input)?;
        input.parse::<Token![;]>()?;
        Ok(match which {
            0 => Item::Const(name, e),
            1 => Item::Param(name, e),
            _ => Item::Let(name, e),
        })
    } else if la.peek(kw::target) {
        let t = input.parse::<kw::target>()?;
        let x = input.parse()?;
        input.parse::<Token![,]>()?;
        let y = input.parse()?;
        input.parse::<Token![;]>()?;
        Ok(Item::Target(x, y, pos_of(t.span)))
    } else if la.peek(kw::state) {
        input.parse::<kw::state>()?;
        let name = input.parse()?;
        let bounds = if input.peek(Token![in]) {
            input.parse::<Token![in]>()?;
            let (lo, hi) = closed_range(input, "state")?;
            let soft = parse_soft(input)?;
            Some(StateBounds { lo, hi, soft })
        } else {
            None
        };
        input.parse::<Token![;]>()?;
        Ok(Item::State(name, bounds))
    } else if la.peek(kw::input) {
        input.parse::<kw::input>()?;
        let name = input.parse()?;
        input.parse::<Token![in]>()?;
        let (lo, hi) = closed_range(input, "input")?;
        input.parse::<Token![;]>()?;
        Ok(Item::Input(name, lo, hi))
    } else if la.peek(kw::der) || la.peek(kw::output) {
        let is_der = input.peek(kw::der);
        if is_der {
            input.parse::<kw::der>()?;
        } else {
            input.parse::<kw::output>()?;
        }
        let name = input.parse()?;
        input.parse::<Token![=]>()?;
        let e = parse_expr(input)?;
        input.parse::<Token![;]>()?;
        Ok(if is_der {
            Item::Der(name, e)
        } else {
            Item::Output(name, e)
        })
    } else if la.peek(kw::constraint) {
        parse_constraint(input)
    } else if la.peek(kw::horizon) {
        let h = input.parse::<kw::horizon>()?;
        let content;
        braced!(content in input);
        let entries = Punctuated::<HorizonEntry, Token![,]>::parse_terminated(&content)?;
        Ok(Item::Horizon(
            entries.into_iter().map(|e| (e.0, e.1)).collect(),
            pos_of(h.span),
        ))
    } else if la.peek(kw::mode) {
        parse_mode(input)
    } else if la.peek(kw::controller) {
        parse_controller(input)
    } else if la.peek(kw::measure) {
        estimation::parse_measure(input)
    } else if la.peek(kw::process_noise) {
        estimation::parse_process_noise(input)
    } else if input.peek(Ident) {
        let id: Ident = input.fork().parse()?;
        let s = id.to_string();
        Err(syn::Error::new(
            id.span(),
            match crate::error::did_you_mean(&s, ITEM_KEYWORDS) {
                Some(k) => format!("unknown item `{s}`; did you mean `{k}`?"),
                None => format!(
                    "unknown item `{s}`; expected one of {}",
                    ITEM_KEYWORDS
                        .iter()
                        .map(|k| format!("`{k}`"))
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            },
        ))
    } else {
        Err(la.error())
    }
}

struct HorizonEntry(Name, AExpr);

impl Parse for HorizonEntry {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        let key = input.parse()?;
        input.parse::<Token![=]>()?;
        Ok(HorizonEntry(key, parse_expr(input)?))
    }
}

struct WeightItem(Name, AExpr);

impl Parse for WeightItem {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        let key = input.parse()?;
        input.parse::<Token![:]>()?;
        Ok(WeightItem(key, parse_expr(input)?))
    }
}

fn parse_mode(input: ParseStream) -> syn::Result<Item> {
    input.parse::<kw::mode>()?;
    let name = input.parse()?;
    let content;
    braced!(content in input);
    let mut sections = Vec::new();
    while !content.is_empty() {
        let sec: Name = content.parse()?;
        if content.peek(syn::token::Paren) {
            sections.push((sec, parse_diag(&content)?));
            continue;
        }
        let body;
        braced!(body in content);
        let entries = Punctuated::<WeightItem, Token![,]>::parse_terminated(&body)?;
        sections.push((sec, entries.into_iter().map(|w| (w.0, w.1)).collect()));
    }
    Ok(Item::Mode(name, sections))
}

/// `(a, b, c) = diag(wa, wb, wc)`: the weights of a mode section written as a diagonal, the
/// same entries as `{ a: wa, b: wb, c: wc }`.
fn parse_diag(input: ParseStream) -> syn::Result<Vec<WeightEntry>> {
    let names;
    parenthesized!(names in input);
    let names = Punctuated::<Name, Token![,]>::parse_terminated(&names)?;
    input.parse::<Token![=]>()?;
    let kw = input.parse::<kw::diag>()?;
    let weights;
    parenthesized!(weights in input);
    let weights = Punctuated::<AExpr, Token![,]>::parse_terminated_with(&weights, parse_expr)?;
    if names.len() != weights.len() {
        return Err(syn::Error::new(
            kw.span,
            format!(
                "`diag` lists {} weight{} for {} name{}",
                weights.len(),
                if weights.len() == 1 { "" } else { "s" },
                names.len(),
                if names.len() == 1 { "" } else { "s" },
            ),
        ));
    }
    Ok(names.into_iter().zip(weights).collect())
}

fn parse_controller(input: ParseStream) -> syn::Result<Item> {
    input.parse::<kw::controller>()?;
    let name = input.parse()?;
    let content;
    braced!(content in input);
    let mut modes = Vec::new();
    let mut modes_pos = None;
    let mut initial = None;
    let mut switches = Vec::new();
    while !content.is_empty() {
        let la = content.lookahead1();
        if la.peek(kw::modes) {
            let k = content.parse::<kw::modes>()?;
            if modes_pos.is_some() {
                return Err(syn::Error::new(k.span, "duplicate `modes` list"));
            }
            modes_pos = Some(pos_of(k.span));
            let list = Punctuated::<Name, Token![,]>::parse_separated_nonempty(&content)?;
            modes.extend(list);
            content.parse::<Token![;]>()?;
        } else if la.peek(kw::initial) {
            let k = content.parse::<kw::initial>()?;
            if initial.is_some() {
                return Err(syn::Error::new(k.span, "duplicate `initial`"));
            }
            initial = Some(content.parse()?);
            content.parse::<Token![;]>()?;
        } else if la.peek(kw::switch) {
            let k = content.parse::<kw::switch>()?;
            let from = content.parse()?;
            content.parse::<Token![->]>()?;
            let to = content.parse()?;
            content.parse::<kw::when>()?;
            let g: syn::Expr = content.parse()?;
            let guard = convert_guard(&g)?;
            let latch = if content.peek(Token![,]) {
                content.parse::<Token![,]>()?;
                content.parse::<kw::latch>()?;
                true
            } else {
                false
            };
            content.parse::<Token![;]>()?;
            switches.push(ASwitch {
                from,
                to,
                guard,
                latch,
                pos: pos_of(k.span),
            });
        } else {
            return Err(la.error());
        }
    }
    Ok(Item::Controller {
        name,
        modes,
        modes_pos,
        initial,
        switches,
    })
}

fn parse_constraint(input: ParseStream) -> syn::Result<Item> {
    input.parse::<kw::constraint>()?;
    let name: Name = input.parse()?;
    input.parse::<Token![:]>()?;
    // Collect the tokens of the comparison chain, up to a top-level `,` or `;`.
    let (chunks, ops) = input.step(|cursor| {
        let mut rest = *cursor;
        let mut chunks: Vec<(Vec<TokenTree>, Span)> = vec![(Vec::new(), cursor.span())];
        let mut ops = Vec::new();
        while let Some((tt, next)) = rest.token_tree() {
            if let TokenTree::Punct(p) = &tt {
                let c = p.as_char();
                if c == ',' || c == ';' {
                    break;
                }
                if c == '<' || c == '>' {
                    let mut after = next;
                    let mut with_eq = false;
                    if p.spacing() == proc_macro2::Spacing::Joint
                        && let Some((TokenTree::Punct(q), n2)) = next.token_tree()
                        && q.as_char() == '='
                    {
                        with_eq = true;
                        after = n2;
                    }
                    let op = match (c, with_eq) {
                        ('<', true) => CmpOp::Le,
                        ('<', false) => CmpOp::Lt,
                        ('>', true) => CmpOp::Ge,
                        _ => CmpOp::Gt,
                    };
                    ops.push((op, p.span()));
                    chunks.push((Vec::new(), after.span()));
                    rest = after;
                    continue;
                }
            }
            if let Some(last) = chunks.last_mut() {
                last.0.push(tt);
            }
            rest = next;
        }
        Ok(((chunks, ops), rest))
    })?;
    if ops.is_empty() {
        return Err(syn::Error::new(
            chunks.first().map_or(Span::call_site(), |c| c.1),
            "a constraint needs a comparison: `expr >= lo`, `expr <= hi` or `lo <= expr <= hi`",
        ));
    }
    if ops.len() > 2 {
        return Err(syn::Error::new(
            ops[2].1,
            "a constraint has at most two comparisons: `lo <= expr <= hi`",
        ));
    }
    let mut parts = Vec::new();
    for (i, (tokens, span)) in chunks.into_iter().enumerate() {
        if tokens.is_empty() {
            let at = if i < ops.len() { ops[i].1 } else { span };
            return Err(syn::Error::new(at, "expected an expression here"));
        }
        let ts: TokenStream = tokens.into_iter().collect();
        let e: syn::Expr = syn::parse2(ts)?;
        let r = convert_expr(&e);
        expr::drop_spine(e);
        parts.push(r?);
    }
    let ops: Vec<(CmpOp, Pos)> = ops.into_iter().map(|(o, s)| (o, pos_of(s))).collect();
    let soft = parse_soft(input)?;
    input.parse::<Token![;]>()?;
    Ok(Item::Constraint {
        name,
        parts,
        ops,
        soft,
    })
}

/// `lo..=hi` after `in`: the bounds of an input or a state.
fn closed_range(input: ParseStream, what: &str) -> syn::Result<(AExpr, AExpr)> {
    let range: syn::Expr = input.parse()?;
    if let syn::Expr::Range(r) = &range
        && let (Some(lo), syn::RangeLimits::Closed(_), Some(hi)) = (&r.start, &r.limits, &r.end)
    {
        return Ok((convert_expr(lo)?, convert_expr(hi)?));
    }
    Err(syn::Error::new(
        range.span(),
        format!("{what} bounds must be a closed range `lo..=hi`"),
    ))
}

/// An optional `, soft(l1, l2)` (of a constraint or a state bound).
fn parse_soft(input: ParseStream) -> syn::Result<Option<(AExpr, AExpr)>> {
    if !input.peek(Token![,]) {
        return Ok(None);
    }
    input.parse::<Token![,]>()?;
    input.parse::<kw::soft>()?;
    let content;
    parenthesized!(content in input);
    let l1 = parse_expr(&content)?;
    content.parse::<Token![,]>()?;
    let l2 = parse_expr(&content)?;
    if !content.is_empty() {
        return Err(content.error("`soft` takes two penalties: `soft(l1, l2)`"));
    }
    Ok(Some((l1, l2)))
}
