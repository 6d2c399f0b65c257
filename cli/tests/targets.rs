//! `--target` takes exactly as many comma-separated values as the spec's `target` item
//! declares: three for the unicycle example's pose, one for the cart-pole's cart position,
//! two for the fish; a clear error otherwise, and for a spec that declares none.

use std::process::Command;

use serde_json::Value;

const UNICYCLE: &str = "../examples/unicycle/model/unicycle.nmpc";
const CARTPOLE: &str = "../examples/cartpole/model/cartpole.nmpc";
const CSTR: &str = "../examples/cstr/model/cstr.nmpc";

fn tsov(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_tsov"))
        .args(args)
        .output()
        .expect("run tsov");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn json(args: &[&str]) -> Value {
    let (code, stdout, stderr) = tsov(args);
    assert_eq!(code, 0, "tsov {args:?} failed: {stderr}");
    serde_json::from_str(&stdout).unwrap_or_else(|e| panic!("not JSON ({e}): {stdout}"))
}

fn refused(args: &[&str], message: &str) {
    let (code, _, stderr) = tsov(args);
    assert_eq!(
        code, 2,
        "tsov {args:?}: expected a usage error, got {code}: {stderr}"
    );
    assert!(
        stderr.contains(message),
        "tsov {args:?}: expected `{message}` in:\n{stderr}"
    );
}

#[test]
fn check_lists_the_declared_target() {
    let v = json(&["check", UNICYCLE, "--json"]);
    assert_eq!(v["target"], serde_json::json!(["x_T", "y_T", "theta_T"]));
    let v = json(&["check", CARTPOLE, "--json"]);
    assert_eq!(v["target"], serde_json::json!(["p_T"]));
}

#[test]
fn a_pose_target_sets_the_heading_too() {
    // Heading target π/2 from heading 0 at the target position: the plan turns left (w > 0)
    // and the cost falls to near zero only with the heading param set by `--target`.
    let v = json(&[
        "solve",
        "--spec",
        UNICYCLE,
        "--state",
        "0.3,0.2,0",
        "--target",
        "0.3,0.2,1.5707963",
        "--json",
    ]);
    let w = v["controls"][1].as_f64().expect("w");
    assert!(w > 0.5, "turn rate {w} toward the target heading: {v}");
}

#[test]
fn a_one_value_target_moves_the_cart() {
    let v = json(&[
        "solve", "--spec", CARTPOLE, "--state", "0,0,0,0", "--target", "0.5", "--json",
    ]);
    let f = v["controls"][0].as_f64().expect("F");
    // The cart target ahead: the first force is not zero (the pole upright, at rest, the
    // cart at 0 with the target at 0 would need none).
    assert!(f.abs() > 1e-3, "force {f} toward p_T = 0.5: {v}");
}

#[test]
fn a_wrong_number_of_target_values_is_a_clear_error() {
    refused(
        &[
            "solve", "--spec", UNICYCLE, "--state", "0,0,0", "--target", "1,0.5",
        ],
        "--target: expected 3 comma-separated numbers, got 2 in `1,0.5` (the target of \
         `unicycle`: x_T, y_T, theta_T)",
    );
    refused(
        &[
            "sim", "--spec", CARTPOLE, "--state", "0,0,0,0", "--target", "0.5,0",
        ],
        "--target: expected 1 number, got 2 in `0.5,0` (the target of \
         `cartpole`: p_T)",
    );
    refused(
        &[
            "solve", "--spec", CSTR, "--state", "0.5,350", "--target", "1",
        ],
        "--target: spec `cstr` declares no `target`",
    );
    refused(
        &["solve", "--state", "0,0,0,0,0,0", "--target", "4"],
        "--target: expected 2 comma-separated numbers, got 1 in `4`",
    );
}
