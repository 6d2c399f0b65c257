//! Mode sections written as a diagonal, `outputs (a, b) = diag(wa, wb)`: the same mode as
//! `outputs { a: wa, b: wb }`, and the errors of the form (insta snapshots).

use tsov_model_spec::parse_str;

const DIAG: &str = "\
model cart;
param w_e = 10.0;
state x;
state v;
input F in -1.0..=1.0;
input G in -1.0..=1.0;
der x = v;
der v = F + G;
output e = 1.0 - x;
output speed = v;
horizon { N = 10, dt = 0.1, Tc = 3, integrator = rk4, substeps = 1 }
mode track {
    outputs (e, speed) = diag(w_e, 0.5)
    inputs (F, G) = diag(0.01, 2.0 * 0.01)
    terminal (e) = diag(100.0)
}
controller main { modes track; }
";

#[test]
fn diag_is_the_expanded_form() {
    let expanded = DIAG
        .replace("(e, speed) = diag(w_e, 0.5)", "{ e: w_e, speed: 0.5 }")
        .replace(
            "(F, G) = diag(0.01, 2.0 * 0.01)",
            "{ F: 0.01, G: 2.0 * 0.01 }",
        )
        .replace("(e) = diag(100.0)", "{ e: 100.0 }");
    assert_ne!(expanded, DIAG);
    let a = parse_str(DIAG, "cart.nmpc").unwrap_or_else(|e| panic!("{e}"));
    let b = parse_str(&expanded, "cart.nmpc").unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(a.modes.len(), 1);
    let (ma, mb) = (&a.modes[0], &b.modes[0]);
    assert_eq!(ma.output_weights, mb.output_weights);
    assert_eq!(ma.input_weights, mb.input_weights);
    assert_eq!(ma.terminal_weights, mb.terminal_weights);
    assert_eq!(ma.output_weights.len(), 2);
}

fn error_of(src: &str) -> String {
    match parse_str(src, "specs/cart.nmpc") {
        Ok(_) => panic!("expected an error for:\n{src}"),
        Err(e) => e.to_string(),
    }
}

macro_rules! case {
    ($name:ident, $from:expr, $to:expr) => {
        #[test]
        fn $name() {
            assert!(DIAG.contains($from));
            insta::assert_snapshot!(stringify!($name), error_of(&DIAG.replacen($from, $to, 1)));
        }
    };
}

case!(diag_count_mismatch, "diag(w_e, 0.5)", "diag(w_e)");
case!(diag_unknown_output, "(e, speed)", "(e, sped)");
case!(diag_negative_weight, "diag(0.01,", "diag(-0.01,");
case!(diag_missing_keyword, "= diag(100.0)", "= (100.0)");
case!(diag_weighted_twice, "(e, speed)", "(e, e)");
