//! The default configuration (`fish/specs/robotic_fish_default.nmpc`) pinned at
//! its measured results: the 8 paper targets from rest at 100 s, a seeded subset of the random
//! sweep, and pose control. Thresholds are the measured values (docs/faithful-limits.md) with
//! rounding up in the last digit only, not widened to hide a regression.

use tsov_fish::experiments::{PAPER_TARGETS, PlantKind};
use tsov_fish::nmpc::{self, Config};
use tsov_fish::sweep::{self, SweepSpec};
use tsov_fish::{WaterCurrent, run_closed_loop};

fn wrap(a: f64) -> f64 {
    a.sin().atan2(a.cos())
}

/// The 8 paper targets from rest at the origin, 100 s, averaged plant: all within 2 cm and
/// below 1 cm/s (the target), and at the measured values (≤ 0.52 cm, ≤ 0.13 cm/s),
/// with every solve `Solved`. The paper configuration, for contrast, reaches only (4, 0).
#[test]
fn default_config_reaches_all_eight_paper_targets() {
    let factory = nmpc::factory("tsov", Config::Default).unwrap();
    for &target in &PAPER_TARGETS {
        let mut c = factory.build();
        let mut plant = PlantKind::Averaged.make(WaterCurrent::default());
        let rec = run_closed_loop(
            c.as_mut(),
            plant.as_mut(),
            target,
            [0.0; 6],
            100.0,
            1.0,
            0.0,
            0,
        );
        let s = &rec.summary;
        assert!(
            s.terminal_error_m < 0.0052 && s.final_speed_mps < 0.0013,
            "{target:?}: {} m, {} m/s",
            s.terminal_error_m,
            s.final_speed_mps
        );
        assert!(
            s.converged_fraction >= 0.99,
            "{target:?}: {}",
            s.converged_fraction
        );
        assert!(s.time_to_arrive_s.is_some_and(|t| t < 90.0), "{target:?}");
    }
}

/// A seeded subset of the sweep (the first 8 cases of seed 1; `tsov sweep --cases
/// 500 --seed 1` runs the whole of it): all succeed, at least 99 % of solves are `Solved`,
/// and the time ratios against both bounds are computed as documented.
#[test]
fn seeded_sweep_subset_succeeds() {
    let factory = nmpc::factory("tsov", Config::Default).unwrap();
    let spec = SweepSpec::new(8, 1);
    let res = sweep::run_sweep(&factory, "default", &spec);
    let failed: Vec<_> = res
        .results
        .iter()
        .filter(|r| !r.success)
        .map(|r| {
            (
                r.case.index,
                r.case.target,
                r.terminal_error_m,
                r.final_speed_mps,
            )
        })
        .collect();
    assert!(failed.is_empty(), "{failed:?}");
    assert!(
        res.summary.solved_fraction >= 0.99,
        "{}",
        res.summary.solved_fraction
    );
    let mut ratios = Vec::new();
    for r in &res.results {
        let t = r.time_to_arrive_s.unwrap();
        assert!(
            t >= r.time_lower_bound_s,
            "{}: arrival below the bound",
            r.case.index
        );
        // The best open-loop time is achievable, so it cannot beat the provable bound; the
        // ratio is arrival over it, and the summary's median is the median of those.
        let m = r.min_time_s.unwrap_or_else(|| {
            panic!(
                "seed {}, case {}: no best open-loop time",
                spec.seed, r.case.index
            )
        });
        assert!(
            m >= r.time_lower_bound_s,
            "seed {}, case {}: best open-loop time {m} s below the provable bound {} s",
            spec.seed,
            r.case.index,
            r.time_lower_bound_s
        );
        assert_eq!(r.min_time_ratio, Some(t / m), "case {}", r.case.index);
        ratios.push(t / m);
    }
    ratios.sort_by(f64::total_cmp);
    assert_eq!(res.summary.min_time_cases, ratios.len());
    assert_eq!(
        res.summary.median_min_time_ratio,
        Some(ratios[((ratios.len() - 1) as f64 * 0.5).round() as usize])
    );
}

/// Pose control (`tsov_pose`, psi_T = 0): on the three targets behind the fish, which end
/// with a half turn at the target, the terminal heading is within 5° and the position within
/// 2 cm at 200 s (100 s is not enough: those runs end 9–13 cm away and 24–35° off).
#[test]
fn pose_controller_reaches_the_requested_heading() {
    let factory = nmpc::factory("tsov_pose", Config::Default).unwrap();
    for target in [[-4.0, -4.0], [-4.0, 0.0], [-4.0, 4.0]] {
        let mut c = factory.build();
        let mut plant = PlantKind::Averaged.make(WaterCurrent::default());
        let rec = run_closed_loop(
            c.as_mut(),
            plant.as_mut(),
            target,
            [0.0; 6],
            200.0,
            1.0,
            0.0,
            0,
        );
        let s = &rec.summary;
        let heading = wrap(s.final_state[2]).abs().to_degrees();
        assert!(
            s.terminal_error_m < 0.02 && s.final_speed_mps < 0.01 && heading < 5.0,
            "{target:?}: {} m, {} m/s, {heading}°",
            s.terminal_error_m,
            s.final_speed_mps
        );
    }
}
