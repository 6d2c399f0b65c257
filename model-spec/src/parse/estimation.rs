//! The estimation items: `measure`, `process_noise` and `disturbance`.
//!
//! ```text
//! measure X, noise = sigma_pos;                     // a state, measured directly
//! measure psi, noise = sigma_psi, angle;            // an angle: innovations are wrapped
//! measure range = sqrt(X * X + Y * Y), noise = 0.1; // an expression of states and params
//! process_noise { u: q_u, omega: q_omega, c_X: q_c }
//! disturbance c_X;                                  // a random-walk state: der c_X = 0
//! ```
//!
//! A `disturbance NAME;` is a state whose derivative is zero: it is parsed into the two
//! items `state NAME;` and `der NAME = 0.0;`, so the rest of the front end sees an ordinary
//! state (its random walk comes from its `process_noise` entry).

use syn::parse::ParseStream;
use syn::punctuated::Punctuated;
use syn::{Token, braced};

use super::expr::parse_expr;
use super::{AExpr, Item, Name, WeightEntry, kw, pos_of};

/// `measure NAME [= expr], noise = sigma [, angle];` (after the keyword's lookahead).
pub(super) fn parse_measure(input: ParseStream) -> syn::Result<Item> {
    input.parse::<kw::measure>()?;
    let name: Name = input.parse()?;
    let expr = if input.peek(Token![=]) {
        input.parse::<Token![=]>()?;
        Some(parse_expr(input)?)
    } else {
        None
    };
    if !input.peek(Token![,]) {
        return Err(input.error(
            "a measurement needs its noise: `measure NAME [= expr], noise = sigma [, angle];`",
        ));
    }
    input.parse::<Token![,]>()?;
    let k = input.parse::<kw::noise>()?;
    input.parse::<Token![=]>()?;
    let noise = parse_expr(input)?;
    let mut angle = false;
    if input.peek(Token![,]) {
        input.parse::<Token![,]>()?;
        input.parse::<kw::angle>()?;
        angle = true;
    }
    input.parse::<Token![;]>()?;
    Ok(Item::Measure {
        name,
        expr,
        noise,
        noise_pos: pos_of(k.span),
        angle,
    })
}

/// `process_noise { state: sigma, ... }`.
pub(super) fn parse_process_noise(input: ParseStream) -> syn::Result<Item> {
    let k = input.parse::<kw::process_noise>()?;
    let content;
    braced!(content in input);
    let entries = Punctuated::<super::WeightItem, Token![,]>::parse_terminated(&content)?;
    let entries: Vec<WeightEntry> = entries.into_iter().map(|w| (w.0, w.1)).collect();
    Ok(Item::ProcessNoise(entries, pos_of(k.span)))
}

/// `disturbance NAME;`: the items `state NAME;` and `der NAME = 0.0;`.
pub(super) fn parse_disturbance(input: ParseStream) -> syn::Result<[Item; 2]> {
    input.parse::<kw::disturbance>()?;
    let name: Name = input.parse()?;
    input.parse::<Token![;]>()?;
    let zero = AExpr::Num(0.0, false, name.pos);
    Ok([Item::State(name.clone(), None), Item::Der(name, zero)])
}
