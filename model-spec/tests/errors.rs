//! Malformed specs and their exact messages (insta snapshots under `tests/snapshots/`).
//!
//! Every case is the small valid spec [`BASE`] with one edit, so each snapshot shows one
//! error. `base_is_valid` guards that the edits, not the base, cause the errors.

use tsov_model_spec::parse_str;

/// A small, valid spec.
const BASE: &str = "\
/// A point mass.
model cart;
const m = 2.0;
param x_ref = 1.0;
param w_x = 10.0;
state x;
state v;
input F in -1.0..=1.0;
let acc = F / m;
der x = v;
der v = acc;
output e = x_ref - x;
output speed = abs(v);
constraint vmax: -2.0 <= v <= 2.0;
horizon { N = 10, dt = 0.1, Tc = 3, integrator = rk4, substeps = 2 }
mode track { outputs { e: w_x } inputs { F: 0.1 } terminal { e: 100.0 } }
mode rest { outputs { speed: 1.0 } }
controller main {
    modes track, rest;
    initial track;
    switch track -> rest when abs(e) < 0.01, latch;
}
";

/// `BASE` with the first occurrence of `from` replaced by `to` (which must occur).
fn edit(from: &str, to: &str) -> String {
    assert!(BASE.contains(from), "`{from}` is not in BASE");
    BASE.replacen(from, to, 1)
}

fn error_of(src: impl AsRef<str>) -> String {
    let src = src.as_ref();
    match parse_str(src, "specs/cart.nmpc") {
        Ok(_) => panic!("expected an error for:\n{src}"),
        Err(e) => e.to_string(),
    }
}

macro_rules! case {
    ($name:ident, $src:expr) => {
        #[test]
        fn $name() {
            insta::assert_snapshot!(stringify!($name), error_of($src));
        }
    };
}

#[test]
fn base_is_valid() {
    let s = parse_str(BASE, "cart.nmpc").unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.states.len(), 2);
    assert_eq!(s.doc, "A point mass.");
}

case!(unknown_name_did_you_mean, edit("der x = v;", "der x = vv;"));
case!(
    unknown_name_no_suggestion,
    edit("der x = v;", "der x = zzzzz;")
);
case!(duplicate_name, edit("param w_x = 10.0;", "param m = 10.0;"));
case!(wrong_arity, edit("abs(v)", "atan2(v)"));
case!(unknown_function, edit("abs(v)", "abss(v)"));
case!(state_without_der, edit("der v = acc;", ""));
case!(
    der_for_unknown_state,
    edit("der v = acc;", "der vel = acc;")
);
case!(
    der_for_an_input,
    edit("der v = acc;", "der v = acc;\nder F = 0.0;")
);
case!(
    duplicate_der,
    edit("der x = v;", "der x = v;\nder x = 2.0 * v;")
);
case!(
    output_depends_on_itself,
    edit(
        "output e = x_ref - x;",
        "output e = x_ref - x + speed;\noutput speed2 = e;"
    )
    .replace("abs(v)", "speed2")
);
case!(
    output_refers_to_itself,
    edit("output e = x_ref - x;", "output e = e + 1.0;")
);
case!(
    let_used_before_definition,
    edit(
        "let acc = F / m;",
        "let acc = F / m + jerk;\nlet jerk = 2.0;"
    )
);
case!(
    let_refers_to_itself,
    edit("let acc = F / m;", "let acc = acc / m;")
);
case!(
    let_uses_output,
    edit("let acc = F / m;", "let acc = F / m + e;")
);
case!(
    constant_ln_zero,
    edit("const m = 2.0;", "const m = ln(0.0);")
);
case!(
    constant_divided_by_zero,
    edit("const m = 2.0;", "const m = 1.0 / 0.0;")
);
case!(
    constant_refers_to_state,
    edit("const m = 2.0;", "const m = 2.0 * x;")
);
case!(
    constant_refers_to_param,
    edit("const m = 2.0;", "const m = x_ref;")
);
case!(
    constant_uses_later_constant,
    edit("const m = 2.0;", "const m = k;\nconst k = 2.0;")
);
case!(
    param_default_not_constant,
    edit("param x_ref = 1.0;", "param x_ref = v;")
);
case!(input_bounds_reversed, edit("-1.0..=1.0", "1.0..=-1.0"));
case!(input_bounds_not_a_range, edit("-1.0..=1.0", "-1.0..1.0"));
case!(
    constraint_bounds_reversed,
    edit("-2.0 <= v <= 2.0", "2.0 <= v <= -2.0")
);
case!(
    constraint_strict_comparison,
    edit("-2.0 <= v <= 2.0", "v < 2.0")
);
case!(constraint_without_comparison, edit("-2.0 <= v <= 2.0", "v"));
case!(
    constraint_negative_penalty,
    edit("-2.0 <= v <= 2.0;", "v <= 2.0, soft(-1.0, 10.0);")
);
case!(
    input_used_in_output,
    edit("output e = x_ref - x;", "output e = x_ref - x + F;")
);
// A constraint that uses inputs is an input constraint: linear in the inputs, constants only.
case!(
    input_constraint_mixed_with_state,
    edit("-2.0 <= v <= 2.0", "v + F <= 1.0")
);
case!(
    input_constraint_mixed_with_state_through_let,
    edit("let acc = F / m;", "let acc = F * v / m;").replacen("-2.0 <= v <= 2.0", "acc <= 1.0", 1)
);
case!(
    input_constraint_product_of_inputs,
    edit("-2.0 <= v <= 2.0", "F * F <= 0.5")
);
case!(
    input_constraint_function_of_input,
    edit("-2.0 <= v <= 2.0", "abs(F) <= 0.5")
);
case!(
    input_constraint_divides_by_input,
    edit("-2.0 <= v <= 2.0", "1.0 / F <= 2.0")
);
case!(
    input_constraint_soft,
    edit("-2.0 <= v <= 2.0;", "F <= 0.5, soft(1.0, 10.0);")
);
case!(
    input_constraint_excludes_safe_input,
    edit("-2.0 <= v <= 2.0", "F >= 0.5")
);
case!(
    input_constraint_inputs_cancel,
    edit("-2.0 <= v <= 2.0", "F - acc * m >= -1.0")
);
case!(input_used_in_guard, edit("abs(e) < 0.01", "F < 0.01"));
case!(
    mode_unknown_output,
    edit("outputs { e: w_x }", "outputs { err: w_x }")
);
case!(
    mode_unknown_input,
    edit("inputs { F: 0.1 }", "inputs { x: 0.1 }")
);
case!(
    mode_unknown_section,
    edit("terminal { e: 100.0 }", "terminl { e: 100.0 }")
);
case!(
    mode_unknown_weight_name,
    edit("outputs { e: w_x }", "outputs { e: w_xx }")
);
case!(
    mode_negative_weight,
    edit("terminal { e: 100.0 }", "terminal { e: -100.0 }")
);
case!(
    mode_negative_param_weight,
    edit("param w_x = 10.0;", "param w_x = -10.0;")
);
case!(
    mode_weighted_twice,
    edit("outputs { e: w_x }", "outputs { e: w_x, e: 1.0 }")
);
case!(
    controller_unknown_mode,
    edit("modes track, rest;", "modes track, rst;")
);
case!(
    switch_unknown_mode,
    edit("track -> rest", "track -> resting")
);
case!(
    switch_mode_not_in_controller,
    edit("modes track, rest;", "modes track;")
);
case!(
    initial_not_in_controller,
    edit("initial track;", "initial rest;")
        .replace("modes track, rest;", "modes track;")
        .replace("    switch track -> rest when abs(e) < 0.01, latch;\n", "")
);
case!(duplicate_mode, edit("mode rest {", "mode track {"));
case!(guard_with_equality, edit("abs(e) < 0.01", "abs(e) == 0.01"));
case!(horizon_missing_key, edit("Tc = 3, ", ""));
case!(horizon_unknown_key, edit("substeps = 2", "substep = 2"));
case!(horizon_tc_above_n, edit("Tc = 3", "Tc = 11"));
case!(horizon_substeps_zero, edit("substeps = 2", "substeps = 0"));
case!(
    horizon_unknown_integrator,
    edit("integrator = rk4", "integrator = rk5")
);
case!(
    horizon_missing,
    edit(
        "horizon { N = 10, dt = 0.1, Tc = 3, integrator = rk4, substeps = 2 }\n",
        ""
    )
);
case!(missing_model_line, edit("model cart;\n", ""));
case!(syntax_missing_semicolon, edit("der x = v;", "der x = v"));
case!(syntax_unknown_item, edit("state v;", "stat v;"));
case!(syntax_power_operator, edit("der x = v;", "der x = v^2;"));
case!(syntax_method_call, edit("abs(v)", "v.abs()"));
case!(syntax_unterminated_group, edit("abs(v)", "abs(v"));
case!(
    target_not_a_param,
    edit("param w_x = 10.0;", "param w_x = 10.0;\ntarget x_ref, x;")
);
case!(powi_non_integer_exponent, edit("abs(v)", "powi(v, 2.5)"));
case!(powi_variable_exponent, edit("abs(v)", "powi(v, x)"));
case!(
    no_states,
    "/// Nothing.\nmodel empty;\ninput F in 0.0..=1.0;\n"
);
case!(der_uses_output, edit("der v = acc;", "der v = acc + e;"));
case!(syntax_mismatched_delimiter, edit("abs(v)", "abs(v]"));
case!(
    syntax_unclosed_brace,
    edit(
        "    initial track;",
        "    initial track;\n    switch rest -> track when (abs(e) > 0.5, latch;"
    )
);
case!(syntax_missing_semicolon_at_end, format!("{BASE}der x = v"));
case!(
    syntax_unexpected_character,
    edit("der x = v;", "der x = v $ 2.0;")
);
case!(doc_comment_without_item, format!("{BASE}/// dangling\n"));
case!(
    duplicate_model_line,
    edit("const m = 2.0;", "model cart2;\nconst m = 2.0;")
);
case!(horizon_dt_not_positive, edit("dt = 0.1", "dt = -0.1"));
case!(
    constraint_unknown_name,
    edit("-2.0 <= v <= 2.0", "-2.0 <= vel <= 2.0")
);
case!(
    ambiguous_return_mode,
    edit(
        "    switch track -> rest when abs(e) < 0.01, latch;",
        "    switch track -> rest when abs(e) < 0.01;\n    switch track -> rest when x > 5.0, latch;"
    )
);
case!(
    declare_builtin_pi,
    edit("const m = 2.0;", "const pi = 3.14;")
);
