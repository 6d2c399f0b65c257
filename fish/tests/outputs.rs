//! The files of `tsov paper` and `tsov deploy`: the JSON fields and
//! the figures, from short runs of the HOV-PID baseline in a temporary directory.

use std::path::{Path, PathBuf};

use serde_json::Value;
use tsov_fish::deploy::{DeployConfig, deploy_mission};
use tsov_fish::experiments::PAPER_TARGETS;
use tsov_fish::figures::{deploy_figures, paper_figures};
use tsov_fish::{ControllerFactory, SweepConfig, paper_sweep};

/// A fresh directory under the system temp dir, unique per test and process.
fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("tsov-fish-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn read_json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn assert_non_empty_figures(paths: &[PathBuf], stems: &[&str]) {
    for stem in stems {
        for ext in ["svg", "png"] {
            let p = paths.iter().find(|p| {
                p.file_stem().is_some_and(|s| s == *stem) && p.extension().is_some_and(|e| e == ext)
            });
            let p = p.unwrap_or_else(|| panic!("figure {stem}.{ext} not written: {paths:?}"));
            let len = std::fs::metadata(p).unwrap().len();
            assert!(len > 2000, "{} has only {len} bytes", p.display());
        }
    }
    for p in paths
        .iter()
        .filter(|p| p.extension().is_some_and(|e| e == "png"))
    {
        let bytes = std::fs::read(p).unwrap();
        assert_eq!(
            &bytes[..8],
            b"\x89PNG\r\n\x1a\n",
            "{} is a PNG",
            p.display()
        );
    }
}

#[test]
fn paper_json_schema_and_figures() {
    let dir = temp_dir("paper");
    let mut config = SweepConfig::paper();
    config.duration_s = 30.0;
    config.progress = false;
    let targets = [PAPER_TARGETS[0], PAPER_TARGETS[4]];
    let results = paper_sweep(&[ControllerFactory::pid()], &targets, &config);
    let mut written = results.write(&dir).unwrap();
    written.extend(paper_figures(&results, &dir, Some("hov-pid")).unwrap());
    println!("{}", results.terminal_error_table());

    let json = read_json(&dir.join("paper.json"));
    let records = json["records"].as_array().expect("records array");
    assert_eq!(records.len(), 2);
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
        assert_eq!(r["controller"], "hov-pid");
        assert_eq!(r["target"].as_array().map(Vec::len), Some(2));
        assert!(r["terminal_error_m"].is_f64() && r["success"].is_boolean());
        assert!(r["time_to_arrive_s"].is_null() || r["time_to_arrive_s"].is_f64());
    }
    assert_eq!(records[1]["target"], serde_json::json!([-4.0, 0.0]));
    let stats = json["controllers"].as_array().expect("controllers array");
    assert_eq!(stats.len(), 1);
    for field in ["controller", "success_count", "median_terminal_error_m"] {
        assert!(
            stats[0].get(field).is_some(),
            "controller stats lack `{field}`"
        );
    }

    let csv = std::fs::read_to_string(dir.join("trajectories/hov-pid_4_0.csv")).unwrap();
    assert!(csv.starts_with("t,X,Y,psi,u,v,omega,u1,u2,V_e,alpha_h,alpha_v,r,speed,mode,status"));
    assert_eq!(
        csv.lines().count(),
        1 + 30 + 1,
        "header, 30 periods, final state"
    );

    assert_non_empty_figures(
        &written,
        &[
            "fig2_trajectories",
            "fig3_terminal_error",
            "fig4_speed_inputs",
            "fig5_twist_braking",
        ],
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn deploy_json_schema_and_figures() {
    let dir = temp_dir("deploy");
    let mut config = DeployConfig::new(4, 3);
    config.max_leg_s = 40.0;
    let results = deploy_mission(&ControllerFactory::pid(), &config);
    let mut written = results.write(&dir).unwrap();
    written.extend(deploy_figures(&results, &dir).unwrap());

    let json = read_json(&dir.join("deploy.json"));
    for field in [
        "sensors",
        "order",
        "tour_length_m",
        "optimal_tour_length_m",
        "ga_gap",
        "legs",
        "total_time_s",
    ] {
        assert!(json.get(field).is_some(), "deploy.json lacks `{field}`");
    }
    assert_eq!(json["sensors"].as_array().map(Vec::len), Some(4));
    assert_eq!(json["order"].as_array().map(Vec::len), Some(4));
    let legs = json["legs"].as_array().unwrap();
    assert_eq!(
        legs.len(),
        5,
        "one leg per sensor and one back to the origin"
    );
    for leg in legs {
        for field in ["arrival_error_m", "arrival_speed_mps", "time_s"] {
            assert!(leg[field].is_f64(), "leg lacks `{field}`: {leg}");
        }
    }
    assert_eq!(legs[4]["target"], serde_json::json!([0.0, 0.0]));
    let gap = json["ga_gap"].as_f64().unwrap();
    assert!(
        gap.abs() < 1e-9,
        "4 sensors: the GA finds the optimum, gap {gap}"
    );
    let total: f64 = legs.iter().map(|l| l["time_s"].as_f64().unwrap()).sum();
    assert!((total - json["total_time_s"].as_f64().unwrap()).abs() < 1e-6);
    assert!(dir.join("deploy_trajectory.csv").exists());

    assert_non_empty_figures(&written, &["fig6_deployment"]);
    let _ = std::fs::remove_dir_all(&dir);
}
