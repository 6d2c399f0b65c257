//! State bounds `state x in lo..=hi [, soft(l1, l2)];`: the path constraint
//! `constraint x: lo <= x <= hi [, soft(l1, l2)];`, and their errors (insta snapshots).

use tsov_model_spec::parse_str;

const BOUNDED: &str = "\
model cart;
/// Position.
state x in -5.0..=5.0;
/// Velocity.
state v in -2.0 * 1.5..=3.0, soft(1e3, 1e5);
input F in -1.0..=1.0;
der x = v;
der v = F;
output e = 1.0 - x;
horizon { N = 10, dt = 0.1, Tc = 3, integrator = rk4, substeps = 1 }
mode track { outputs { e: 10.0 } inputs { F: 0.1 } }
controller main { modes track; }
";

fn explicit() -> String {
    BOUNDED
        .replace("state x in -5.0..=5.0;", "state x;")
        .replace("state v in -2.0 * 1.5..=3.0, soft(1e3, 1e5);", "state v;")
        .replace(
            "input F",
            "constraint x: -5.0 <= x <= 5.0;\nconstraint v: -2.0 * 1.5 <= v <= 3.0, soft(1e3, 1e5);\ninput F",
        )
}

#[test]
fn state_bounds_are_path_constraints() {
    let spec = parse_str(BOUNDED, "cart.nmpc").unwrap_or_else(|e| panic!("{e}"));
    let c = &spec.constraints;
    assert_eq!(c.len(), 2);
    assert_eq!(
        (c[0].name.as_str(), c[0].lo, c[0].hi, c[0].soft),
        ("x", -5.0, 5.0, None)
    );
    assert_eq!(
        (c[1].name.as_str(), c[1].lo, c[1].hi, c[1].soft),
        ("v", -3.0, 3.0, Some((1e3, 1e5)))
    );
    assert_eq!(c[0].doc, "The bounds of state `x`.");
    let same = parse_str(&explicit(), "cart.nmpc").unwrap_or_else(|e| panic!("{e}"));
    for (a, b) in c.iter().zip(&same.constraints) {
        assert_eq!(
            (&a.name, &a.expr, a.lo, a.hi, a.soft),
            (&b.name, &b.expr, b.lo, b.hi, b.soft)
        );
    }
    assert_eq!(spec.states, same.states);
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
            assert!(BOUNDED.contains($from));
            insta::assert_snapshot!(
                stringify!($name),
                error_of(&BOUNDED.replacen($from, $to, 1))
            );
        }
    };
}

case!(state_bounds_reversed, "-5.0..=5.0", "5.0..=-5.0");
case!(state_bounds_half_open, "-5.0..=5.0", "-5.0..5.0");
case!(state_bounds_not_constant, "-5.0..=5.0", "-v..=5.0");
case!(
    state_bounds_negative_penalty,
    "soft(1e3, 1e5)",
    "soft(-1.0, 1e5)"
);
case!(
    state_bounds_duplicate_constraint,
    "input F",
    "constraint x: x <= 1.0;\ninput F"
);
