//! What makes the generated file read like the spec: the names of its locals, one helper for
//! the guarded quotient, and doc text that states each thing once.

use std::path::PathBuf;

fn fixture(name: &str) -> String {
    let rel = format!("codegen/tests/fixtures/{name}.nmpc");
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("tests/fixtures/{name}.nmpc"));
    let source = std::fs::read_to_string(path).expect("fixture readable");
    code(&source, &rel)
}

fn code(source: &str, rel: &str) -> String {
    let spec = tsov_model_spec::parse_str(source, rel).unwrap_or_else(|e| panic!("{e}"));
    tsov_codegen::generate(&spec, rel, source)
        .unwrap_or_else(|e| panic!("{e}"))
        .code
}

/// A one-state spec with `body` spliced in before its outputs.
fn spec(body: &str) -> String {
    format!(
        "model s;\n\
         state x;\n\
         input w in -1.0..=1.0;\n\
         {body}\n\
         output y = x;\n\
         horizon {{ N = 3, dt = 0.1, Tc = 1, integrator = rk4, substeps = 1 }}\n\
         mode only {{ outputs {{ y: 1.0 }} inputs {{ w: 0.1 }} }}\n\
         controller c {{ modes only; }}\n"
    )
}

#[test]
fn functions_of_a_named_variable_are_named_after_both() {
    let pendulum = fixture("pendulum");
    assert!(pendulum.contains("let (sin_theta, cos_theta) = tsov_runtime::math::sincos(theta);"));
    let code = code(
        &spec("der x = w * exp(x) + exp(x) * abs(w) * abs(w);"),
        "s.nmpc",
    );
    assert!(code.contains("let exp_x = libm::exp(x);"), "{code}");
    assert!(code.contains("let abs_w = libm::fabs(w);"), "{code}");
}

#[test]
fn a_spec_name_is_never_taken_by_a_generated_local() {
    // The spec's own `cos_x` keeps its meaning; `cos(x)` falls back to a temporary.
    let code = code(
        &spec("let cos_x = 2.0 * x;\nder x = sin(x) * cos(x) + cos_x * cos_x + w;"),
        "s.nmpc",
    );
    assert!(code.contains("let cos_x = 2.0 * x;"), "{code}");
    assert!(
        code.contains("let (sin_x, t0) = tsov_runtime::math::sincos(x);"),
        "{code}"
    );
}

#[test]
fn the_guarded_quotient_is_one_helper_emitted_only_when_called() {
    let code = fixture("pendulum");
    assert!(code.contains("div_or_zero("));
    assert_eq!(code.matches("fn div_or_zero(").count(), 1);
    // The helper's body is the only zero test of a divisor.
    assert_eq!(code.matches("== 0.0 { 0.0 } else").count(), 1);
    assert!(!fixture("minimal").contains("div_or_zero"));
    let err = tsov_model_spec::parse_str(
        &spec("let div_or_zero = x;\nder x = div_or_zero + w;"),
        "s.nmpc",
    )
    .map(|s| tsov_codegen::generate(&s, "s.nmpc", "").map(|_| ()))
    .unwrap_or_else(|e| panic!("{e}"))
    .expect_err("a spec name may not hide the helper");
    assert!(err.to_string().contains("div_or_zero"), "{err}");
}

#[test]
fn the_header_says_do_not_edit_once() {
    let code = fixture("pendulum");
    assert_eq!(code.to_lowercase().matches("do not edit").count(), 1);
    assert!(
        code.lines()
            .next()
            .unwrap_or_default()
            .ends_with("— do not edit")
    );
}

#[test]
fn a_constant_doc_shows_its_value_once() {
    let code = code(
        &spec("const k = -10.0;\nconst j = 2.0 * k;\nder x = k * j * x + w;"),
        "s.nmpc",
    );
    assert!(code.contains("/// `k` = -10 (spec line"), "{code}");
    assert!(
        code.contains("/// `j` = `2.0 * k` = -20 (spec line"),
        "{code}"
    );
}
