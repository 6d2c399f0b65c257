//! The `tsov` binary end to end: JSON shapes of `solve`/`eval`, agreement of the two solvers
//! through the CLI, and clear errors with exit code 2 on bad arguments (never a panic).

use std::process::Command;

use serde_json::Value;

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

#[test]
fn solve_prints_the_solution_with_every_field() {
    for solver in ["generated", "reference"] {
        let v = json(&[
            "solve",
            "--state",
            "0,0,0,0,0,0",
            "--target",
            "4,0",
            "--config",
            "paper",
            "--solver",
            solver,
            "--json",
        ]);
        assert_eq!(v["controls"].as_array().unwrap().len(), 10, "{solver}");
        let traj = v["trajectory"].as_array().unwrap();
        assert_eq!(traj.len(), 16, "{solver}: x_0..x_15");
        assert!(traj.iter().all(|x| x.as_array().unwrap().len() == 6));
        assert_eq!(v["outputs"].as_array().unwrap().len(), 16);
        assert!(v["cost"].as_f64().unwrap().is_finite());
        assert!(v["cost_parts"]["outputs"].as_f64().is_some());
        assert_eq!(v["status"], "solved", "{solver}");
        assert!(v["iterations"].as_u64().unwrap() >= 1);
        assert!(v["solve_us"].as_f64().unwrap() > 0.0);
    }
}

#[test]
fn generated_and_reference_agree_through_the_cli() {
    let args = |solver| {
        vec![
            "solve",
            "--state",
            "0.5,-0.3,0.4,0.08,0.01,-0.02",
            "--target",
            "-2,3",
            "--config",
            "paper",
            "--mode",
            "stage1",
            "--solver",
            solver,
        ]
    };
    let g = json(&args("generated"));
    let r = json(&args("reference"));
    let (gc, rc) = (
        g["controls"].as_array().unwrap(),
        r["controls"].as_array().unwrap(),
    );
    for (a, b) in gc.iter().zip(rc) {
        let (a, b) = (a.as_f64().unwrap(), b.as_f64().unwrap());
        assert!((a - b).abs() <= 1e-5, "controls {a} vs {b}");
    }
    let (jg, jr) = (g["cost"].as_f64().unwrap(), r["cost"].as_f64().unwrap());
    assert!((jg - jr).abs() <= 1e-7 * jr.abs(), "cost {jg} vs {jr}");
}

#[test]
fn eval_matches_solve_at_the_solution() {
    let s = json(&[
        "solve",
        "--state",
        "0,0,0,0,0,0",
        "--target",
        "4,0",
        "--config",
        "paper",
    ]);
    let controls: Vec<String> = s["controls"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| format!("{}", c.as_f64().unwrap()))
        .collect();
    let joined = controls.join(",");
    for solver in ["generated", "reference"] {
        let e = json(&[
            "eval",
            "--state",
            "0,0,0,0,0,0",
            "--target",
            "4,0",
            "--config",
            "paper",
            "--controls",
            &joined,
            "--solver",
            solver,
            "--json",
        ]);
        let (je, js) = (e["cost"].as_f64().unwrap(), s["cost"].as_f64().unwrap());
        assert!(
            (je - js).abs() <= 1e-9 * js.abs(),
            "{solver}: eval {je} vs solve {js}"
        );
        assert_eq!(e["trajectory"].as_array().unwrap().len(), 16);
    }
}

#[test]
fn bad_arguments_give_a_message_and_exit_code_2() {
    let cases: [(&[&str], &str); 6] = [
        (
            &["solve", "--state", "1,2", "--target", "4,0"],
            "--state: expected 6 comma-separated numbers, got 2",
        ),
        (
            &["solve", "--state", "0,0,0,0,0,x", "--target", "4,0"],
            "--state: item 6 `x` is not a number",
        ),
        (
            &["solve", "--state", "0,0,0,0,0,0", "--target", "4,NaN"],
            "--target: item 2 `NaN` is not finite",
        ),
        (
            &[
                "eval",
                "--state",
                "0,0,0,0,0,0",
                "--target",
                "4,0",
                "--config",
                "paper",
                "--controls",
                "1,2,3",
            ],
            "--controls: expected 10 comma-separated numbers, got 3",
        ),
        (
            &[
                "solve",
                "--state",
                "0,0,0,0,0,0",
                "--target",
                "4,0",
                "--mode",
                "stage9",
            ],
            "--mode: unknown mode `stage9`",
        ),
        (
            &["sim", "--controller", "foo", "--target", "1,1"],
            "--controller: unknown controller `foo`",
        ),
    ];
    for (args, message) in cases {
        let (code, _, stderr) = tsov(args);
        assert_eq!(code, 2, "tsov {args:?}: {stderr}");
        assert!(
            stderr.contains(message),
            "tsov {args:?}: `{stderr}` lacks `{message}`"
        );
        assert!(
            !stderr.contains("panicked"),
            "tsov {args:?} panicked: {stderr}"
        );
    }
}

#[test]
fn gen_prints_the_generated_fish_with_its_header_and_stats() {
    let (code, stdout, stderr) = tsov(&["gen", "--spec", "../fish/specs/robotic_fish.nmpc"]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.starts_with("// @generated by tsov-codegen from fish/specs/robotic_fish.nmpc"));
    assert!(stdout.contains("pub mod robotic_fish"));
    let (code, stdout, _) = tsov(&[
        "gen",
        "--spec",
        "../fish/specs/robotic_fish.nmpc",
        "--stats",
    ]);
    assert_eq!(code, 0);
    assert!(stdout.contains("dynamics_jacobian"), "{stdout}");
    let (code, _, stderr) = tsov(&["gen", "--spec", "no/such.nmpc"]);
    assert_eq!(code, 2);
    assert!(stderr.contains("no/such.nmpc"), "{stderr}");
}

/// `bench --json` reports its documented fields: timings of both modes, allocations,
/// workspace, and (when valgrind is installed) callgrind instruction counts of `step`.
#[test]
fn bench_json_reports_timings_allocations_and_instruction_counts() {
    let v = json(&[
        "bench",
        "--json",
        "--config",
        "default",
        "--steps",
        "2",
        "--reference-targets",
        "0",
        "--panoc-targets",
        "0",
        "--instruction-steps",
        "2",
    ]);
    assert_eq!(v["generated"]["steps"], 16, "{v}");
    assert_eq!(v["generated_rti"]["steps"], 16, "{v}");
    assert!(
        v["generated"]["median_us"]
            .as_f64()
            .is_some_and(|t| t > 0.0),
        "{v}"
    );
    assert_eq!(v["allocations_per_step"].as_f64(), Some(0.0), "{v}");
    assert!(
        v["workspace_bytes"]
            .as_u64()
            .is_some_and(|b| b <= 16 * 1024),
        "{v}"
    );
    assert_eq!(v["build"]["arch"], std::env::consts::ARCH, "{v}");
    // Each target's first step is a cold start, never steady.
    let steady = v["generated"]["steady"]["steps"].as_u64();
    assert!(steady.is_some_and(|n| n <= 8), "{v}");
    let its = &v["generated"]["iterations_median_p99_max"];
    assert!(
        its[0]
            .as_f64()
            .zip(its[2].as_f64())
            .is_some_and(|(m, x)| 1.0 <= m && m <= x),
        "{v}"
    );
    let valgrind = Command::new("valgrind")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    let ins = &v["instructions"];
    if valgrind {
        let sqp = ins["sqp"]["per_step"].as_f64();
        let rti = ins["rti"]["per_step"].as_f64();
        assert_eq!(ins["sqp"]["steps"], 16, "{ins}");
        // A converged step is several linearisations and QPs, an RTI step exactly one of
        // each, and one default-spec linearisation is ~10^5 instructions: counts far off
        // these mean the wrong function (or nothing) was counted.
        assert!(rti.is_some_and(|n| n > 2e4), "{ins}");
        assert!(sqp.zip(rti).is_some_and(|(s, r)| s > 2.0 * r), "{ins}");
    } else {
        assert!(ins["sqp"]["error"].is_string(), "{ins}");
    }
}

#[test]
fn deploy_and_paper_run_behind_the_ekf_with_noise() {
    let dir = std::env::temp_dir().join(format!("tsov-cli-ekf-{}", std::process::id()));
    let deploy = dir.join("deploy");
    let v = json(&[
        "deploy",
        "--sensors",
        "1",
        "--noise",
        "0.01",
        "--estimator",
        "ekf",
        "--out",
        deploy.to_str().unwrap(),
    ]);
    assert_eq!(v["all_arrived"], true, "{v}");
    let paper = dir.join("paper");
    let (code, stdout, stderr) = tsov(&[
        "paper",
        "--duration",
        "2",
        "--compare-cases",
        "0",
        "--noise",
        "0.01",
        "--estimator",
        "ekf",
        "--out",
        paper.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stderr}");
    assert!(
        stdout.contains("tsov") && stdout.contains("hov-pid"),
        "{stdout}"
    );
    let (code, _, stderr) = tsov(&["deploy", "--estimator", "kalman"]);
    assert_eq!(code, 2, "{stderr}");
    let _ = std::fs::remove_dir_all(&dir);
}
