//! Literals and identifiers for the emitted tokens (bindgen style: never format strings
//! into code).

use proc_macro2::{Ident, Span, TokenStream};
use quote::quote;

/// An `f64` as tokens: an unsuffixed literal in its shortest round-trip form (`2.0`,
/// `0.0053`, `1e-20`), explicit negation for negative values (`-0.5` is `-` then `0.5`,
/// so it is never glued to a preceding operator), and the `f64::NAN` / `f64::INFINITY` /
/// `f64::NEG_INFINITY` paths for non-finite values.
pub fn f64_tokens(v: f64) -> TokenStream {
    if v.is_nan() {
        return quote!(f64::NAN);
    }
    if v.is_infinite() {
        return if v > 0.0 {
            quote!(f64::INFINITY)
        } else {
            quote!(f64::NEG_INFINITY)
        };
    }
    let lit = unsigned_literal(v.abs());
    if v.is_sign_negative() {
        quote!(-#lit)
    } else {
        quote!(#lit)
    }
}

/// True when `f64_tokens(v)` starts with a unary minus.
pub fn f64_is_negated(v: f64) -> bool {
    !v.is_nan() && v.is_sign_negative()
}

fn unsigned_literal(v: f64) -> syn::LitFloat {
    let mut plain = format!("{v}");
    if !plain.contains('.') {
        plain.push_str(".0");
    }
    let exp = format!("{v:e}");
    let repr = if plain.len() > 12 && exp.len() < plain.len() {
        exp
    } else {
        plain
    };
    syn::LitFloat::new(&repr, Span::call_site())
}

/// A `usize` as an unsuffixed literal.
pub fn usize_tokens(v: usize) -> TokenStream {
    let lit = proc_macro2::Literal::usize_unsuffixed(v);
    quote!(#lit)
}

/// An identifier for a spec name; a raw identifier (`r#type`) for Rust keywords.
pub fn ident(name: &str) -> Ident {
    if syn::parse_str::<Ident>(name).is_ok() {
        Ident::new(name, Span::call_site())
    } else {
        Ident::new_raw(name, Span::call_site())
    }
}

/// `#[doc = " line"]` attributes, one per line (prettyplease prints them as `///` lines).
pub fn doc(text: &str) -> TokenStream {
    let lines = text.trim_end().lines().map(|l| {
        let l = if l.is_empty() {
            String::new()
        } else {
            format!(" {l}")
        };
        quote!(#[doc = #l])
    });
    quote!(#(#lines)*)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(v: f64) -> String {
        f64_tokens(v).to_string()
    }

    #[test]
    fn integral_value_gets_a_point() {
        assert_eq!(s(2.0), "2.0");
    }
    #[test]
    fn negative_is_explicit_negation() {
        assert_eq!(s(-0.5), "- 0.5");
    }
    #[test]
    fn small_value_uses_exponent() {
        assert_eq!(s(1e-20), "1e-20");
    }
    #[test]
    fn plain_decimal_stays_plain() {
        assert_eq!(s(0.0053), "0.0053");
    }
    #[test]
    fn non_finite_paths() {
        assert_eq!(s(f64::NAN), "f64 :: NAN");
        assert_eq!(s(f64::INFINITY), "f64 :: INFINITY");
        assert_eq!(s(f64::NEG_INFINITY), "f64 :: NEG_INFINITY");
    }
    #[test]
    fn round_trips() {
        for v in [0.1 + 0.2, 1.0 / 3.0, 6.02e23, 5e-324, f64::MAX] {
            let t = s(v);
            assert_eq!(t.parse::<f64>().unwrap(), v, "{t}");
        }
    }
    #[test]
    fn keyword_becomes_raw_ident() {
        assert_eq!(ident("type").to_string(), "r#type");
        assert_eq!(ident("psi").to_string(), "psi");
    }
}
