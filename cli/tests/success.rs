//! The one success rule and the velocity bound's range, through the CLI: a fish holding
//! station against a current is at rest over ground and succeeds, one swept away by a current
//! neither arrives nor succeeds; the default configuration steers toward any distance, the
//! paper configuration's bound overflows at its documented distance and says so.

use serde_json::Value;
use std::process::Command;

fn tsov_json(args: &[&str]) -> Value {
    let out = Command::new(env!("CARGO_BIN_EXE_tsov"))
        .args(args)
        .output()
        .expect("run tsov");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "tsov {args:?}: {stderr}");
    serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("tsov {args:?}: not JSON ({e}): {stderr}"))
}

#[test]
fn holding_station_in_a_current_succeeds_and_being_swept_away_does_not() {
    let held = tsov_json(&["sim", "--target", "4,0", "--current=-0.05,0", "--json"]);
    assert_eq!(held["success"], true, "{held}");
    // At t = 2 s the symmetric straight plan (u2 ≡ 0) against the estimated current is a
    // saddle; the escape leaves it for a lower cost, and the fish holds station 17 mm off the
    // target at rest (held on the saddle, it would end 0.8 mm off).
    assert!(held["terminal_error_m"].as_f64().unwrap() < 0.02, "{held}");
    assert!(held["time_to_arrive_s"].as_f64().is_some(), "{held}");

    let swept = tsov_json(&["sim", "--target", "4,0", "--current", "10,0", "--json"]);
    assert_eq!(swept["success"], false, "{swept}");
    assert!(swept["time_to_arrive_s"].is_null(), "{swept}");
    assert!(
        swept["terminal_error_m"].as_f64().unwrap() > 100.0,
        "{swept}"
    );
}

#[test]
fn the_default_configuration_steers_toward_any_distance() {
    let far = tsov_json(&["sim", "--target", "1e9,0", "--duration", "200", "--json"]);
    assert_eq!(far["converged_fraction"], 1.0, "{far}");
    let travelled = far["path_length_m"].as_f64().unwrap();
    assert!(travelled > 25.0, "cruises toward the target: {far}");
    let x = far["final_state"][0].as_f64().unwrap();
    assert!(x > 25.0, "toward the target: {far}");
}

#[test]
fn the_paper_configurations_cliff_is_model_non_finite_at_its_distance() {
    let solve = |d: &str| {
        let target = format!("{d},0");
        let v = tsov_json(&[
            "solve",
            "--config",
            "paper",
            "--state",
            "0,0,0,0,0,0",
            "--target",
            &target,
        ]);
        v["status"].as_str().unwrap_or_default().to_owned()
    };
    // At 532 m the first-order conditions hold; the reduced Hessian, scaled by the bound's
    // huge derivatives, is singular to the curvature tolerance, so no minimum is certified.
    assert_eq!(solve("532.0"), "first_order_only");
    assert_eq!(solve("532.5"), "model_non_finite");
}
