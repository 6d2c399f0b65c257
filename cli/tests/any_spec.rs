//! The commands for any spec file, end to end: `check`, and `solve`, `eval` and `sim` with
//! `--spec` on a small non-fish spec (`fixtures/unicycle.nmpc`, a kinematic unicycle), the
//! generated and reference solvers agreeing on a fish spec through `--spec`, the README's
//! command lines, and clear errors (exit code 2 for bad arguments, 1 for a bad spec).

use std::path::PathBuf;
use std::process::Command;

use serde_json::Value;

const UNICYCLE: &str = "tests/fixtures/unicycle.nmpc";
const FISH: &str = "../fish/specs/robotic_fish.nmpc";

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

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap_or_else(|| panic!("not an array: {v}"))
        .iter()
        .map(|x| x.as_f64().expect("a number"))
        .collect()
}

/// A file in this test binary's temporary directory.
fn temp_file(name: &str, text: &str) -> PathBuf {
    let path = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    std::fs::write(&path, text).expect("write the temporary spec");
    path
}

#[test]
fn check_prints_dimensions_and_items() {
    let (code, stdout, stderr) = tsov(&["check", UNICYCLE]);
    assert_eq!(code, 0, "{stderr}");
    for line in [
        "model `unicycle` is valid",
        "nx = 3, nu = 2, np = 4, ny = 4, nh = 1",
        "N = 20, dt = 0.1 s (prediction 2 s), Tc = 5, integrator rk4 with 2 substeps",
        "states: x, y, theta",
        "inputs: v in [-1, 1], w in [-2, 2]",
        "params: x_t = 1, y_t = 0, theta_t = 0, q_pos = 10",
        "outputs: e_x, e_y, e_s, e_c",
        "constraints: lane in [-1, 1] soft(10, 100)",
        "input constraints: effort in [-2.5, 2.5] hard",
        "modes: park",
        "controllers: park (modes park; initial park; 0 switches)",
        "target: x_t, y_t",
    ] {
        assert!(stdout.contains(line), "missing `{line}` in:\n{stdout}");
    }
    let v = json(&["check", UNICYCLE, "--json"]);
    assert_eq!(v["model"], "unicycle");
    assert_eq!((v["nx"].as_u64(), v["nu"].as_u64()), (Some(3), Some(2)));
    assert_eq!((v["N"].as_u64(), v["Tc"].as_u64()), (Some(20), Some(5)));
    assert_eq!(v["dt"].as_f64(), Some(0.1));
    assert_eq!(v["integrator"], "rk4");
    assert_eq!(v["states"], serde_json::json!(["x", "y", "theta"]));
    assert_eq!(v["target"], serde_json::json!(["x_t", "y_t"]));
    assert_eq!(v["inputs"][1]["hi"].as_f64(), Some(2.0));
    assert_eq!(
        v["constraints"][0]["soft"],
        serde_json::json!([10.0, 100.0])
    );
    assert_eq!(v["modes"][0]["outputs"]["e_x"], "q_pos");
    assert_eq!(v["controllers"][0]["initial"], "park");
}

#[test]
fn check_reports_spec_errors_at_their_position() {
    let text = std::fs::read_to_string(UNICYCLE)
        .expect("fixture")
        .replace("der theta = w;", "der theta = ww;");
    let path = temp_file("unicycle_typo.nmpc", &text);
    let p = path.to_str().expect("utf-8 path");
    let (code, stdout, stderr) = tsov(&["check", p]);
    assert_eq!(code, 1, "{stdout}{stderr}");
    let line = text
        .lines()
        .position(|l| l.contains("ww"))
        .expect("the typo")
        + 1;
    assert!(
        stderr.contains(&format!("{p}:{line}:13: error: unknown name `ww`")),
        "{stderr}"
    );
    // The same message from the commands that load a spec.
    let (code, _, stderr) = tsov(&["solve", "--spec", p, "--state", "0,0,0"]);
    assert_eq!(code, 1);
    assert!(
        stderr.contains(&format!("{p}:{line}:13: error:")),
        "{stderr}"
    );
    let (code, _, stderr) = tsov(&["check", "no/such.nmpc"]);
    assert_eq!(code, 2);
    assert!(
        stderr.contains("`no/such.nmpc` is not a spec file"),
        "{stderr}"
    );
}

#[test]
fn solve_spec_respects_the_spec_bounds_and_heads_to_the_target() {
    let v = json(&[
        "solve", "--spec", UNICYCLE, "--state", "0,0,0", "--target", "1,0.5",
    ]);
    assert_eq!(v["solver"], "reference");
    assert_eq!(v["model"], "unicycle");
    assert_eq!(v["controller"], "park");
    assert_eq!(v["status"], "solved", "{v}");
    let w = floats(&v["controls"]);
    assert_eq!(w.len(), 10, "nu × Tc");
    for m in w.chunks(2) {
        assert!(
            m[0].abs() <= 1.0 + 1e-12 && m[1].abs() <= 2.0 + 1e-12,
            "{m:?}"
        );
        assert!(
            (m[0] + m[1]).abs() <= 2.5 + 1e-9,
            "input constraint `effort`: {m:?}"
        );
    }
    // Forward and turning left: the target is ahead and to the left.
    assert!(w[0] > 0.5 && w[1] > 0.5, "{w:?}");
    let traj = v["trajectory"].as_array().expect("trajectory");
    assert_eq!(traj.len(), 21, "x_0..x_N");
    let end = floats(&traj[20]);
    let start_dist = 1.0f64.hypot(0.5);
    assert!(
        (end[0] - 1.0).hypot(end[1] - 0.5) < 0.5 * start_dist,
        "{end:?}"
    );
    // A parameter override moves the target too.
    let v2 = json(&[
        "solve", "--spec", UNICYCLE, "--state", "0,0,0", "--param", "x_t=1", "--param", "y_t=0.5",
    ]);
    assert_eq!(v2["controls"], v["controls"]);
}

#[test]
fn eval_spec_integrates_the_spec_dynamics() {
    // v = 1, w = 0 on every move: x(t) = t, y = theta = 0; the cost is then known in closed
    // form: stage Σ_k q (x_k − 1)² over k = 1..20 plus the terminal 100 (x_20 − 1)², and
    // r v² on every interval.
    let v = json(&[
        "eval",
        "--spec",
        UNICYCLE,
        "--state",
        "0,0,0",
        "--controls",
        "1,0,1,0,1,0,1,0,1,0",
    ]);
    let traj = v["trajectory"].as_array().expect("trajectory");
    assert_eq!(traj.len(), 21);
    for (k, x) in traj.iter().enumerate() {
        let x = floats(x);
        assert!((x[0] - 0.1 * k as f64).abs() < 1e-12, "x_{k} = {x:?}");
        assert_eq!((x[1], x[2]), (0.0, 0.0));
    }
    let stage: f64 = (1..=20)
        .map(|k| 10.0 * (0.1 * k as f64 - 1.0).powi(2))
        .sum();
    let expected = stage + 100.0 * 1.0 + 20.0 * 0.01;
    let cost = v["cost"].as_f64().expect("cost");
    assert!((cost - expected).abs() < 1e-9, "{cost} vs {expected}");
    assert_eq!(v["hard_violation"].as_f64(), Some(0.0));
    let (code, _, stderr) = tsov(&[
        "eval",
        "--spec",
        UNICYCLE,
        "--state",
        "0,0,0",
        "--controls",
        "1,0",
    ]);
    assert_eq!(code, 2);
    assert!(
        stderr.contains("expected 10 comma-separated numbers (nu × Tc = 2 × 5), got 2"),
        "{stderr}"
    );
}

#[test]
fn sim_spec_parks_the_unicycle_on_its_own_dynamics() {
    // Success: within 1 cm of the target position and 1° of the heading after 3 s, every
    // step solved, every applied input within its bounds.
    let v = json(&[
        "sim",
        "--spec",
        UNICYCLE,
        "--state",
        "0,0.2,0",
        "--target",
        "1,0",
        "--duration",
        "3",
        "--json",
    ]);
    assert_eq!(v["steps"].as_u64(), Some(30));
    assert_eq!(
        v["plant"]["substeps_per_period"].as_u64(),
        Some(20),
        "10 × the spec's 2"
    );
    assert_eq!(v["converged_steps"].as_u64(), Some(30), "{}", v["statuses"]);
    let x = &v["final_state"];
    let (px, py, th) = (
        x["x"].as_f64().expect("x"),
        x["y"].as_f64().expect("y"),
        x["theta"].as_f64().expect("theta"),
    );
    assert!((px - 1.0).hypot(py) < 0.01, "{x}");
    assert!(th.abs() < 1f64.to_radians(), "{x}");
    assert!(v["iterations"]["mean"].as_f64().expect("mean") >= 1.0);
    assert!(v["time_per_step_us"]["median"].as_f64().expect("median") > 0.0);
    // The plain summary and the files.
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("sim_spec_out");
    // A fresh directory: `--out` refuses to overwrite an earlier run without `--force`.
    let _ = std::fs::remove_dir_all(&dir);
    let d = dir.to_str().expect("utf-8 path");
    let (code, stdout, stderr) =
        tsov(&["sim", "--spec", UNICYCLE, "--duration", "0.3", "--out", d]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("final state: x = "), "{stdout}");
    assert!(stdout.contains("iterations per step: mean"), "{stdout}");
    let csv = std::fs::read_to_string(dir.join("unicycle.csv")).expect("the CSV");
    assert!(
        csv.starts_with("t,x,y,theta,v,w,mode,status,iterations,solve_us\n"),
        "{csv}"
    );
    assert_eq!(
        csv.lines().count(),
        1 + 3 + 1,
        "header, 3 periods, final state"
    );
}

#[test]
fn the_fish_spec_agrees_between_the_two_solvers_through_spec() {
    for (state, target) in [
        ("0,0,0,0,0,0", "4,0"),
        ("0.5,-0.3,0.4,0.08,0.01,-0.02", "4,-1"),
        ("1,2,-2.5,0.12,0.03,-0.2", "-3,1"),
    ] {
        let run = |solver: &str| {
            json(&[
                "solve", "--spec", FISH, "--solver", solver, "--state", state, "--target", target,
            ])
        };
        let (g, r) = (run("generated"), run("reference"));
        assert_eq!(g["solver"], "generated");
        assert_eq!(r["solver"], "reference");
        assert_eq!(g["status"], "solved", "{state}");
        assert_eq!(r["status"], "solved", "{state}");
        assert_eq!(g["mode"], r["mode"], "{state}");
        let (wg, wr) = (floats(&g["controls"]), floats(&r["controls"]));
        assert_eq!(wg.len(), wr.len());
        let diff = wg
            .iter()
            .zip(&wr)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(
            diff < 1e-6,
            "{state} → {target}: controls differ by {diff:e}"
        );
    }
}

#[test]
fn generated_solver_needs_the_compiled_text() {
    let text = std::fs::read_to_string(FISH).expect("fish spec") + "\n// edited\n";
    // The edited copy needs the files the spec includes beside it.
    let include = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("include");
    std::fs::create_dir_all(&include).expect("create the include folder");
    for name in ["fish_physics.nmpc", "fish_averaged.nmpc"] {
        let from = PathBuf::from("../fish/specs/include").join(name);
        std::fs::copy(&from, include.join(name)).expect("copy an included file");
    }
    let path = temp_file("robotic_fish_edited.nmpc", &text);
    let p = path.to_str().expect("utf-8 path");
    let args = [
        "solve",
        "--spec",
        p,
        "--state",
        "0,0,0,0,0,0",
        "--target",
        "4,0",
    ];
    let (code, _, stderr) = tsov(&[&args[..], &["--solver", "generated"]].concat());
    assert_eq!(code, 2);
    assert!(
        stderr.contains("differs from the text `robotic_fish` was compiled from"),
        "{stderr}"
    );
    // The interpreter runs the edited file.
    assert_eq!(json(&args)["status"], "solved");
}

#[test]
fn bad_arguments_get_clear_errors() {
    let cases: [(&[&str], &str); 12] = [
        (
            &["sim", "--spec", UNICYCLE, "--plant", "periodic"],
            "--plant: an option of the robotic fish study",
        ),
        (
            &[
                "solve", "--spec", UNICYCLE, "--state", "0,0,0", "--config", "paper",
            ],
            "--config: an option of the robotic fish study",
        ),
        (
            &["sim", "--spec", UNICYCLE, "--controller", "hov-pid"],
            "spec `unicycle` has no controller `hov-pid` (that is a controller of the robotic \
             fish study); its controllers: park",
        ),
        (
            &[
                "solve", "--spec", UNICYCLE, "--state", "0,0,0", "--target", "1",
            ],
            "--target: expected 2 comma-separated numbers, got 1 in `1` (the target of \
             `unicycle`: x_t, y_t)",
        ),
        (
            &["solve", "--spec", UNICYCLE, "--state", "0,0"],
            "(the states of `unicycle`: x, y, theta)",
        ),
        (
            &[
                "solve", "--spec", UNICYCLE, "--state", "0,0,0", "--param", "k=1",
            ],
            "--param: spec `unicycle` has no parameter `k`; its parameters: x_t, y_t, theta_t, \
             q_pos",
        ),
        (
            &[
                "solve", "--spec", UNICYCLE, "--state", "0,0,0", "--mode", "fast",
            ],
            "--mode: unknown mode `fast` (modes: park)",
        ),
        (
            &[
                "solve",
                "--spec",
                UNICYCLE,
                "--state",
                "0,0,0",
                "--solver",
                "generated",
            ],
            "model `unicycle` is not compiled into this binary",
        ),
        (
            &["sim", "--spec", UNICYCLE, "--duration", "-1"],
            "`-1`: must be a number in (0, 86400] s",
        ),
        (
            &["paper", "--spec", UNICYCLE],
            "`tsov paper` belongs to the robotic fish study",
        ),
        (
            &["sweep", "--spec", UNICYCLE],
            "`tsov sweep` belongs to the robotic fish study",
        ),
        (
            &["deploy", "--spec", UNICYCLE],
            "`tsov deploy` belongs to the robotic fish study",
        ),
    ];
    for (args, message) in cases {
        let (code, stdout, stderr) = tsov(args);
        assert_eq!(code, 2, "{args:?}: {stdout}{stderr}");
        assert!(stderr.contains(message), "{args:?}:\n{stderr}");
        assert!(!stderr.contains("panicked"), "{stderr}");
    }
    let (code, _, stderr) = tsov(&["bench", "--spec", UNICYCLE]);
    assert_eq!(code, 2);
    assert!(
        stderr.contains("`tsov bench` belongs to the robotic fish study"),
        "{stderr}"
    );
}

/// Every `check`, `solve`, `eval` and `sim --spec` command line of the README runs as written.
#[test]
fn readme_command_lines_run_as_written() {
    let readme = std::fs::read_to_string("../README.md").expect("README.md");
    let mut ran = 0;
    for line in readme.lines() {
        let Some(rest) = line.trim().strip_prefix("cargo run --release -- ") else {
            continue;
        };
        let cmd = rest.split('#').next().unwrap_or("").trim();
        let args: Vec<&str> = cmd.split_whitespace().collect();
        let quick = match args.first() {
            Some(&("check" | "solve" | "eval")) => true,
            Some(&"sim") => args.contains(&"--spec"),
            _ => false,
        };
        if !quick {
            continue;
        }
        // The README runs from the repository root; the tests run in `cli/`.
        let args: Vec<String> = args
            .iter()
            .map(|a| {
                if a.ends_with(".nmpc") {
                    format!("../{a}")
                } else {
                    (*a).to_owned()
                }
            })
            .collect();
        let refs: Vec<&str> = args.iter().map(String::as_str).collect();
        let (code, _, stderr) = tsov(&refs);
        assert_eq!(code, 0, "README: `{cmd}` failed: {stderr}");
        ran += 1;
    }
    assert!(
        ran >= 4,
        "the README's command lines were not found ({ran})"
    );
}
