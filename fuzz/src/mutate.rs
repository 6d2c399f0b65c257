//! Text mutations: ranges deleted, duplicated or swapped, tokens of the language (and of
//! hostile inputs) inserted, numbers replaced by extremes.

use crate::rng::Rng;

/// Tokens worth inserting anywhere.
const TOKENS: [&str; 40] = [
    "(",
    ")",
    "{",
    "}",
    ",",
    ";",
    "-",
    "+",
    "*",
    "/",
    "!",
    "<=",
    ">=",
    "..=",
    "=",
    ":",
    "->",
    "abs(",
    "powi(",
    "min(",
    "r#type",
    "\0",
    "\u{202E}",
    "\u{2066}",
    "1e400",
    "1e-400",
    "0.0",
    "-0.0",
    "NaN",
    "inf",
    "state",
    "input",
    "let",
    "der",
    "output",
    "mode",
    "horizon",
    "///",
    "\"",
    "((((((((((((((((((((((((((((((((((((((",
];

/// A mutation of `src`; `other` is another corpus entry for splicing.
pub fn mutate(rng: &mut Rng, src: &str, other: &str) -> String {
    let mut chars: Vec<char> = src.chars().collect();
    for _ in 0..1 + rng.below(4) {
        let len = chars.len();
        let at = rng.below(len + 1);
        match rng.below(7) {
            0 if len > 0 => {
                let end = (at + 1 + rng.below(16)).min(len);
                chars.drain(at.min(end)..end);
            }
            1 if len > 0 => {
                let end = (at + 1 + rng.below(32)).min(len);
                let piece: Vec<char> = chars[at.min(end)..end].to_vec();
                let reps = if rng.one_in(8) { 1 + rng.below(200) } else { 1 };
                for _ in 0..reps {
                    chars.splice(at..at, piece.iter().copied());
                }
            }
            2 | 3 => {
                let t = rng.pick(&TOKENS);
                chars.splice(at..at, t.chars());
            }
            4 if len > 1 => {
                let b = rng.below(len);
                chars.swap(at.min(len - 1), b);
            }
            5 => {
                let o: Vec<char> = other.chars().collect();
                if !o.is_empty() {
                    let s = rng.below(o.len());
                    let e = (s + 1 + rng.below(64)).min(o.len());
                    chars.splice(at..at, o[s..e].iter().copied());
                }
            }
            _ if len > 0 => {
                let c = char::from_u32(rng.below(0x80) as u32).unwrap_or('x');
                chars[at.min(len - 1)] = c;
            }
            _ => {}
        }
    }
    chars.into_iter().collect()
}
