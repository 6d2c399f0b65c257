//! Hostile inputs to the front end: each is a clear `file:line:col` error (or, for the
//! limits, an accepted spec at the limit), never a crash, a hang or a silent wrong value.

use tsov_model_spec::limits::{MAX_N, MAX_NESTING, MAX_OPERATORS, MAX_STATES, MAX_SUBSTEPS};
use tsov_model_spec::parse_str;

/// A valid spec whose `der v` is `EXPR` and whose horizon line is `HORIZON`.
fn spec(expr: &str, horizon: &str) -> String {
    format!(
        "model cart;\nparam omega = 2.0;\nstate x;\nstate v;\ninput F in -1.0..=1.0;\n\
         der x = v;\nder v = {expr};\noutput e = 1.0 - x;\n{horizon}\n\
         mode track {{ outputs {{ e: 10.0 }} inputs {{ F: 0.1 }} }}\n\
         controller main {{ modes track; }}\n"
    )
}

const HORIZON: &str = "horizon { N = 10, dt = 0.1, Tc = 3, integrator = rk4, substeps = 2 }";

fn error_of(src: &str) -> String {
    match parse_str(src, "cart.nmpc") {
        Ok(_) => panic!("expected an error for:\n{src}"),
        Err(e) => e.to_string(),
    }
}

/// The first line of the error of `der v = EXPR`.
fn der_error(expr: &str) -> String {
    let e = error_of(&spec(expr, HORIZON));
    e.lines().next().unwrap_or("").to_string()
}

/// A small stack: 256 KiB, a thirty-second of a `build.rs` main thread's 8 MiB (1 MiB in
/// unoptimised builds, whose `syn` frames are several times larger).
const SMALL_STACK: usize = if cfg!(debug_assertions) {
    1 << 20
} else {
    256 << 10
};

/// Runs `f` on a thread with a [`SMALL_STACK`].
fn on_small_stack<T: Send + 'static>(f: impl FnOnce() -> T + Send + 'static) -> T {
    std::thread::Builder::new()
        .stack_size(SMALL_STACK)
        .spawn(f)
        .expect("spawn")
        .join()
        .expect("the front end overflowed a 256 KiB stack")
}

fn nested(open: &str, close: &str, depth: usize) -> String {
    format!("{}F{}", open.repeat(depth), close.repeat(depth))
}

#[test]
fn deep_nesting_is_an_error_on_a_small_stack() {
    for (open, close) in [("(", ")"), ("abs(", ")"), ("-", ""), ("-(", ")")] {
        let expr = nested(open, close, 3000);
        let e = on_small_stack(move || der_error(&expr));
        assert!(
            e.starts_with("cart.nmpc:7:") && e.contains(&format!("limit of {MAX_NESTING} levels")),
            "{open}: {e}"
        );
    }
}

#[test]
fn nesting_at_the_limit_parses_on_a_small_stack() {
    // Each `abs(` is one level; the limit counts the outermost too.
    let expr = nested("abs(", ")", MAX_NESTING);
    let ok = on_small_stack(move || parse_str(&spec(&expr, HORIZON), "cart.nmpc").map(|_| ()));
    assert_eq!(ok, Ok(()));
    let e = der_error(&nested("abs(", ")", MAX_NESTING + 1));
    assert!(e.contains("nests deeper"), "{e}");
}

#[test]
fn nesting_error_points_at_the_group() {
    let expr = nested("(", ")", MAX_NESTING + 1);
    // `der v = ` is 8 columns; the 65th `(` is at column 9 + 64.
    assert!(
        der_error(&expr).starts_with(&format!("cart.nmpc:7:{}:", 9 + MAX_NESTING)),
        "{}",
        der_error(&expr)
    );
}

#[test]
fn long_sums_up_to_the_operator_limit() {
    let sum = vec!["F"; 10_000].join(" + ");
    on_small_stack(move || parse_str(&spec(&sum, HORIZON), "cart.nmpc").map(|_| ()))
        .unwrap_or_else(|e| panic!("{e}"));
    let mixed = vec!["F"; MAX_OPERATORS + 1].join(" - ");
    on_small_stack(move || parse_str(&spec(&mixed, HORIZON), "cart.nmpc").map(|_| ()))
        .unwrap_or_else(|e| panic!("{e}"));
    let too_long = vec!["F"; MAX_OPERATORS + 2].join(" + ");
    let e = der_error(&too_long);
    assert!(
        e.contains(&format!("limit of {MAX_OPERATORS} binary operators")),
        "{e}"
    );
}

#[test]
fn raw_identifiers_are_rejected() {
    let src = spec("F", HORIZON).replace("state v;", "state r#type;");
    let e = error_of(&src);
    assert!(
        e.starts_with("cart.nmpc:4:7: error: raw identifiers are not supported: `r#type`"),
        "{e}"
    );
    let e = der_error("r#fn + F");
    assert!(e.starts_with("cart.nmpc:7:9:"), "{e}");
}

#[test]
fn constants_that_fold_to_nonsense_are_errors() {
    for (expr, col, what) in [
        ("omega / 0.0", 15, "division by a constant zero"),
        ("F + sqrt(-1.0)", 13, "`sqrt` of constants evaluates to NaN"),
        ("F * ln(0.0)", 13, "`ln` of constants evaluates to -inf"),
        ("F * exp(1000.0)", 13, "`exp` of constants evaluates to inf"),
        ("F * 1e400", 13, "the number `1e400` is too large"),
        ("omega * 1e-400", 17, "the number `1e-400` is too small"),
        ("F * (1e-200 * 1e-200)", 21, "underflows to 0.0"),
        ("F * exp(-800.0)", 13, "`exp` of constants underflows"),
    ] {
        let e = der_error(expr);
        assert!(
            e.starts_with(&format!("cart.nmpc:7:{col}: error: ")) && e.contains(what),
            "{expr}: {e}"
        );
    }
    // Exact cancellation and structural zeros are fine.
    for ok in [
        "F + (1.0 - 1.0)",
        "F + 0.0 * omega",
        "F * 1e-300",
        "F + sin(0.0)",
    ] {
        parse_str(&spec(ok, HORIZON), "cart.nmpc").unwrap_or_else(|e| panic!("{ok}: {e}"));
    }
}

#[test]
fn bidi_controls_are_rejected_where_they_are() {
    for c in ['\u{202A}', '\u{202E}', '\u{2066}', '\u{2069}'] {
        let src = spec("F", HORIZON).replace("model cart;", &format!("/// a {c}b\nmodel cart;"));
        let e = error_of(&src);
        assert!(
            e.starts_with(&format!(
                "cart.nmpc:1:7: error: the bidirectional control character U+{:04X}",
                u32::from(c)
            )),
            "{e}"
        );
    }
}

#[test]
fn nul_byte_is_reported_where_it_is() {
    let src = spec("F", HORIZON).replace("der x = v;", "der x = v;\0");
    let e = error_of(&src);
    assert!(e.starts_with("cart.nmpc:6:11: error: a NUL byte"), "{e}");
}

#[test]
fn horizon_limits_name_the_limit() {
    let h = |n: &str, sub: &str| {
        format!("horizon {{ N = {n}, dt = 0.1, Tc = 3, integrator = rk4, substeps = {sub} }}")
    };
    let e = error_of(&spec("F", &h("1e6", "2")));
    assert!(
        e.contains(&format!(
            "horizon `N` is 1000000, above the limit of {MAX_N}"
        )),
        "{e}"
    );
    let e = error_of(&spec("F", &h("1000000000", "2")));
    assert!(e.contains(&format!("above the limit of {MAX_N}")), "{e}");
    let e = error_of(&spec("F", &h("10", "1000000")));
    assert!(e.contains(&format!("the limit of {MAX_SUBSTEPS}")), "{e}");
    let e = error_of(&spec("F", &h("10.5", "2")));
    assert!(e.contains("must be a non-negative integer"), "{e}");
    parse_str(
        &spec("F", &h(&MAX_N.to_string(), &MAX_SUBSTEPS.to_string())),
        "c.nmpc",
    )
    .unwrap_or_else(|e| panic!("{e}"));
}

#[test]
fn controller_size_is_limited() {
    // 200 free moves of 64 inputs with path constraints over 1000 intervals: far above 64 MiB.
    let mut src = String::from("model big;\nstate x;\n");
    for i in 0..64 {
        src.push_str(&format!("input u{i} in -1.0..=1.0;\n"));
    }
    let sum: Vec<String> = (0..64).map(|i| format!("u{i}")).collect();
    src.push_str(&format!("der x = {};\noutput e = x;\n", sum.join(" + ")));
    src.push_str("constraint c: -1.0 <= x <= 1.0;\n");
    src.push_str("horizon { N = 1000, dt = 0.1, Tc = 200, integrator = rk4, substeps = 1 }\n");
    src.push_str("mode m { outputs { e: 1.0 } }\ncontroller c { modes m; }\n");
    let e = error_of(&src);
    assert!(
        e.contains("the controller would take about") && e.contains("the limit is 64 MiB"),
        "{e}"
    );
}

#[test]
fn too_many_states_name_the_limit() {
    let mut src = String::from("model big;\ninput F in -1.0..=1.0;\n");
    for i in 0..=MAX_STATES {
        src.push_str(&format!("state x{i};\nder x{i} = F;\n"));
    }
    let e = error_of(&src);
    assert!(
        e.contains(&format!(
            "at most {MAX_STATES} states (the limit is {MAX_STATES})"
        )),
        "{e}"
    );
}
