//! `target A, B, ...;`: any number of distinct params, in order, and its errors (insta
//! snapshots).

use tsov_model_spec::parse_str;

/// A pose target of three params, declared out of the params' own order.
const POSE: &str = "\
model unicycle;
param theta_T = 0.0;
param x_T = 1.0;
param y_T = 0.5;
param w = 2.0;
target x_T, y_T, theta_T;
state x;
state y;
state theta;
input v in -1.0..=1.0;
input om in -1.0..=1.0;
der x = v * cos(theta);
der y = v * sin(theta);
der theta = om;
output ex = x - x_T;
output ey = y - y_T;
output eth = theta - theta_T;
horizon { N = 10, dt = 0.1, Tc = 3, integrator = rk4, substeps = 1 }
mode park { outputs { ex: w, ey: w, eth: 1.0 } inputs { v: 0.1, om: 0.1 } }
controller main { modes park; }
";

fn error_of(src: &str) -> String {
    match parse_str(src, "specs/unicycle.nmpc") {
        Ok(_) => panic!("expected an error for:\n{src}"),
        Err(e) => e.to_string(),
    }
}

fn with_target(item: &str) -> String {
    assert!(POSE.contains("target x_T, y_T, theta_T;"));
    POSE.replacen("target x_T, y_T, theta_T;", item, 1)
}

#[test]
fn target_lists_its_params_in_the_declared_order() {
    let spec = parse_str(POSE, "unicycle.nmpc").unwrap_or_else(|e| panic!("{e}"));
    let names: Vec<&str> = (spec.target.iter())
        .map(|&i| spec.params[i].name.as_str())
        .collect();
    assert_eq!(names, ["x_T", "y_T", "theta_T"]);
    assert_eq!(spec.target, [1, 2, 0]);
}

#[test]
fn one_param_is_a_target() {
    let spec = parse_str(&with_target("target w;"), "u.nmpc").unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(spec.target, [3]);
}

#[test]
fn no_target_item_is_an_empty_target() {
    let spec = parse_str(&with_target(""), "u.nmpc").unwrap_or_else(|e| panic!("{e}"));
    assert!(spec.target.is_empty());
}

#[test]
fn target_errors() {
    insta::assert_snapshot!(
        "target_param_twice",
        error_of(&with_target("target x_T, y_T, x_T;"))
    );
    insta::assert_snapshot!(
        "target_not_a_param_state",
        error_of(&with_target("target x_T, theta;"))
    );
    insta::assert_snapshot!(
        "target_unknown_param",
        error_of(&with_target("target x_T, y_t;"))
    );
    insta::assert_snapshot!("target_empty", error_of(&with_target("target ;")));
    insta::assert_snapshot!(
        "target_trailing_comma",
        error_of(&with_target("target x_T, ;"))
    );
    insta::assert_snapshot!(
        "target_twice",
        error_of(&with_target("target x_T;\ntarget y_T;"))
    );
}
