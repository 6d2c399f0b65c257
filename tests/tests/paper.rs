//! The paper sweep (Sect. 4.1–4.2, paper-faithful configuration) as `tsov paper` runs it: all
//! six controllers toward the eight targets for 100 s, then `paper.json`, the trajectory CSVs,
//! Figs. 2–5 and `report.html`. It takes about 45 s in release on 2 cores, so it runs in CI.

use std::path::PathBuf;

use serde_json::Value;
use tsov_fish::experiments::{PAPER_TARGETS, SweepConfig};
use tsov_fish::nmpc::{ALL_CONTROLLERS, Config, paper_factories};

fn out_dir() -> PathBuf {
    let dir = std::env::temp_dir().join(format!("tsov-paper-test-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

#[test]
fn paper_sweep_writes_schema_figures_and_report() {
    let factories = paper_factories(Config::Paper);
    assert_eq!(factories.len(), 6, "six controllers");
    let mut cfg = SweepConfig::paper();
    cfg.progress = false;
    let results = tsov_fish::paper_sweep(&factories, &PAPER_TARGETS, &cfg);
    let dir = out_dir();
    let written = match tsov_fish::report::write_paper(&results, Config::Paper, &dir) {
        Ok(w) => w,
        Err(e) => panic!("write_paper: {e}"),
    };

    // paper.json: one record per controller and target with the field names.
    let text = std::fs::read_to_string(dir.join("paper.json")).unwrap();
    let json: Value = serde_json::from_str(&text).unwrap();
    let records = json["records"].as_array().unwrap();
    assert_eq!(records.len(), 48);
    for r in records {
        for field in [
            "controller",
            "target",
            "terminal_error_m",
            "final_speed_mps",
            "path_length_m",
            "time_to_arrive_s",
            "success",
            "converged_fraction",
            "max_solve_us",
        ] {
            assert!(r.get(field).is_some(), "record lacks `{field}`: {r}");
        }
        assert!(r["terminal_error_m"].as_f64().unwrap().is_finite());
        assert_eq!(r["target"].as_array().unwrap().len(), 2);
    }
    let stats = json["controllers"].as_array().unwrap();
    let names: Vec<&str> = stats
        .iter()
        .map(|c| c["controller"].as_str().unwrap())
        .collect();
    assert_eq!(names, ALL_CONTROLLERS);
    for c in stats {
        assert!(c["success_count"].as_u64().is_some());
        assert!(c["median_terminal_error_m"].as_f64().is_some());
    }

    // Figures 2–5, SVG and PNG, non-empty; one CSV per run.
    for stem in [
        "fig2_trajectories",
        "fig3_terminal_error",
        "fig4_speed_inputs",
        "fig5_twist_braking",
    ] {
        for ext in ["svg", "png"] {
            let p = dir.join(format!("{stem}.{ext}"));
            let len = std::fs::metadata(&p).map(|m| m.len()).unwrap_or(0);
            assert!(
                len > 1000,
                "{} is missing or tiny ({len} bytes)",
                p.display()
            );
        }
    }
    let csvs = written
        .iter()
        .filter(|p| p.extension().is_some_and(|e| e == "csv"))
        .count();
    assert_eq!(csvs, 48, "one trajectory CSV per run");

    // The report has the tables and the computed agreement section.
    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    assert!(html.contains("Agreement with the paper"));
    assert!(html.contains("fig2_trajectories.svg"));
    let claims: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("agreement.json")).unwrap())
            .unwrap();
    assert!(
        claims.as_array().unwrap().len() >= 6,
        "every Sect. 4 claim is checked"
    );

    // What the reproduction is sure of on the faithful problem. (1) It is mirror-symmetric:
    // toward (x, y) and (x, −y) every controller ends equally far from its target.
    for name in ALL_CONTROLLERS {
        for [x, y] in PAPER_TARGETS.iter().copied().filter(|t| t[1] > 0.0) {
            let (a, b) = (
                results.run(name, [x, y]).unwrap(),
                results.run(name, [x, -y]).unwrap(),
            );
            let (ea, eb) = (a.summary.terminal_error_m, b.summary.terminal_error_m);
            assert!(
                (ea - eb).abs() <= 1e-6,
                "{name} toward ({x}, ±{y}): {ea} m vs {eb} m"
            );
        }
    }
    // (2) TSOV toward (4, 0) does not stay on the symmetric saddle of the straight approach
    // (u2 ≡ 0, a KKT point but not a minimum once the twist-braking optimum appears): it
    // leaves the x-axis and ends off it, as the reference solver does (the differential
    // test of that closed loop). Staying on the saddle would end on the axis.
    let tsov_4_0 = results.run("tsov", [4.0, 0.0]).unwrap();
    let y_end = tsov_4_0.summary.final_state[1];
    assert!(
        y_end.abs() > 1e-3,
        "TSOV toward (4, 0) ends on the axis (y = {y_end:e}): it stayed on the saddle: {:?}",
        tsov_4_0.summary
    );
    let _ = std::fs::remove_dir_all(&dir);
}
