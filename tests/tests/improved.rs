//! Issue 5: the default configuration (`model-spec/specs/robotic_fish_default.nmpc`) pinned at
//! its measured results: the 8 paper targets from rest at 100 s, a seeded subset of the random
//! sweep, and pose control. Thresholds are the measured values (docs/faithful-limits.md) with
//! rounding up in the last digit only, not widened to hide a regression.

use tsov_sim::experiments::{PAPER_TARGETS, PlantKind};
use tsov_sim::nmpc::{self, Config};
use tsov_sim::sweep::{self, SweepSpec};
use tsov_sim::{WaterCurrent, run_closed_loop};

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
/// 500 --seed 1` runs the whole of it): all succeed, at least 99 % of solves are `Solved`.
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
    for r in &res.results {
        let t = r.time_to_arrive_s.unwrap();
        assert!(
            t >= r.time_lower_bound_s,
            "{}: arrival below the bound",
            r.case.index
        );
    }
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

/// The periodic tail-beat plant (issue 5), first 3 cases of seed 1 (`tsov sweep --cases 500
/// --seed 1 --plant periodic` runs all of them). With the spec's hard input coupling
/// `u1 ≥ |u2| / 2` every input the controller applies is exactly feasible and realisable by the
/// tail: the plant's inversion to (α0, αA) reproduces it to rounding, with no steering-priority
/// clamping (before the coupling, turning in place with `u1 = 0` was commanded and the tail
/// added thrust of its own). The outcome is pinned as measured: the coupling alone does not
/// make the periodic plant succeed (0/500 on the full sweep, docs/faithful-limits.md §4.3:
/// it still cruises at ≈ 0.56× and turns several times slower than the model predicts), so a
/// change that makes these cases succeed must update that section.
#[test]
#[ignore = "needs the coupling constraints steer_cw/steer_ccw in robotic_fish_default.nmpc, \
            which were reverted: they regress the averaged plant (docs/faithful-limits.md 5.1)"]
fn periodic_plant_subset_inputs_are_coupled_and_realisable() {
    let factory = nmpc::factory("tsov", Config::Default).unwrap();
    let mut spec = SweepSpec::new(3, 1);
    spec.plant = PlantKind::Periodic;
    let map = tsov_sim::periodic::TailBeatMap::default();
    let mut successes = 0;
    for case in sweep::cases(&spec) {
        let mut c = factory.build();
        let mut plant = spec.plant.make(case.current);
        let rec = run_closed_loop(
            c.as_mut(),
            plant.as_mut(),
            case.target,
            case.start,
            case.duration_s,
            1.0,
            0.0,
            0,
        );
        for row in &rec.rows {
            let [u1, u2] = row.u;
            assert!(
                u1 - 0.5 * u2 >= 0.0 && u1 + 0.5 * u2 >= 0.0,
                "case {} t = {}: {:?} violates the coupling",
                case.index,
                row.t,
                row.u
            );
            let back = map.beat(row.u).averaged_inputs();
            assert!(
                (back[0] - u1).abs() <= 1e-12 && (back[1] - u2).abs() <= 1e-12,
                "case {} t = {}: {:?} realised as {back:?}",
                case.index,
                row.t,
                row.u
            );
        }
        let s = &rec.summary;
        println!(
            "case {}: {:.3} m, {:.4} m/s at {} s",
            case.index, s.terminal_error_m, s.final_speed_mps, case.duration_s
        );
        successes += usize::from(s.success);
    }
    assert_eq!(
        successes, 0,
        "the periodic subset now succeeds: update docs/faithful-limits.md"
    );
}
