//! Periodic plants. On the periodic plant (`--plant periodic`, the beat means of (4))
//! the default configuration succeeds. The beat configuration
//! (`fish/specs/robotic_fish_beat.nmpc`) predicts with the whole-scaled plant's own
//! dynamics (`--plant periodic-whole`); pinned here: its generated model equals that plant's
//! right-hand side (the spec, the input map `beat_inputs` and the plant's inversion agree),
//! every input of its box is an input of the paper's box, and on that plant it makes the fish
//! arrive where the averaged-model controller never does.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tsov_fish::experiments::PlantKind;
use tsov_fish::nmpc::{self, Config, beat_inputs, beat_phase};
use tsov_fish::periodic::{PeriodicPlant, TailBeatMap, TailScaling};
use tsov_fish::sweep::{self, SweepSpec};
use tsov_fish::{RunSummary, WaterCurrent, run_closed_loop};
use tsov_generated::robotic_fish_beat as beat;
use tsov_runtime::model::Model;

fn params() -> [f64; beat::NP] {
    <beat::Model as Model<7, 2, { beat::NP }, { beat::NY }, { beat::NH }>>::DEFAULT_PARAMS
}

/// The spec's largest beat `s`.
fn s_max() -> f64 {
    <beat::Model as Model<7, 2, { beat::NP }, { beat::NY }, { beat::NH }>>::U_HI[0]
}

/// Over the spec's input box, `beat_inputs` lands in the paper's box `0 <= u1 <= 0.5`,
/// `|u2| <= 0.2`, and the plant's inversion gives back the spec's beat: `alpha_A = s/omega`
/// and the bias that makes `u2 = s^2 alpha_0`.
#[test]
fn beat_inputs_are_in_the_paper_box_and_invert_exactly() {
    let map = TailBeatMap::default();
    for i in 0..=40 {
        for j in 0..=40 {
            let s = s_max() * f64::from(i) / 40.0;
            let b = -1.0 + 2.0 * f64::from(j) / 40.0;
            let u = beat_inputs([s, b]);
            assert!(
                (0.0..=0.5).contains(&u[0]) && u[1].abs() <= 0.2,
                "(s, b) = ({s}, {b}) gives {u:?}"
            );
            let beat = map.beat(u);
            if s > 0.0 {
                assert!(
                    (beat.amplitude - s / map.omega).abs() < 1e-12,
                    "(s, b) = ({s}, {b}): amplitude {} against {}",
                    beat.amplitude,
                    s / map.omega
                );
                assert!(
                    (beat.alpha0 * s * s - u[1]).abs() < 1e-12,
                    "(s, b) = ({s}, {b}): bias {}",
                    beat.alpha0
                );
                let back = beat.averaged_inputs();
                assert!(
                    (back[0] - u[0]).abs() < 1e-12 && (back[1] - u[1]).abs() < 1e-12,
                    "(s, b) = ({s}, {b}): {u:?} realised as {back:?}"
                );
            }
        }
    }
}

/// The generated beat model's right-hand side equals the periodic plant's at 500 seeded
/// points (state, phase, input), to rounding: the largest scaled difference measured is
/// 7.7e-14 (the two sides order their operations differently), `TOL` is 2e-13.
#[test]
fn generated_beat_model_is_the_whole_scaled_periodic_plant() {
    const TOL: f64 = 2e-13;
    let seed = 5;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let model = beat::Model;
    let p = params();
    let map = TailBeatMap::default();
    let mut worst = 0.0_f64;
    for k in 0..500 {
        let x6 = [
            rng.random_range(-5.0..5.0),
            rng.random_range(-5.0..5.0),
            rng.random_range(-4.0..4.0),
            rng.random_range(-0.05..0.2),
            rng.random_range(-0.05..0.05),
            rng.random_range(-0.3..0.3),
        ];
        let t: f64 = rng.random_range(0.0..100.0);
        let w = [rng.random_range(0.0..s_max()), rng.random_range(-1.0..1.0)];
        let x7 = [x6[0], x6[1], x6[2], x6[3], x6[4], x6[5], beat_phase(t)];
        let mut f = [0.0; 7];
        model.dynamics(&x7, &w, &p, &mut f);
        let beat = map.beat(beat_inputs(w));
        let g =
            PeriodicPlant::rhs_scaled(t, &x6, &beat, WaterCurrent::default(), TailScaling::Whole);
        for i in 0..6 {
            let scale = 1.0 + g[i].abs();
            worst = worst.max((f[i] - g[i]).abs() / scale);
            assert!(
                (f[i] - g[i]).abs() < TOL * scale,
                "seed {seed}, point {k}, component {i}: model {} plant {} (x {x6:?}, t {t}, w {w:?})",
                f[i],
                g[i]
            );
        }
        assert!((f[6] - map.omega).abs() < 1e-12);
    }
    println!("seed {seed}: largest scaled difference {worst:e} (tolerance {TOL:e})");
}

fn run(config: Config, target: [f64; 2], duration: f64) -> RunSummary {
    let factory = nmpc::factory("tsov", config).unwrap();
    let mut c = factory.build();
    let mut plant = PlantKind::PeriodicWhole.make(WaterCurrent::default());
    run_closed_loop(
        c.as_mut(),
        plant.as_mut(),
        target,
        [0.0; 6],
        duration,
        1.0,
        0.0,
        0,
    )
    .summary
}

/// On the whole-scaled periodic plant (`--plant periodic-whole`), target (4, 0) from rest,
/// 300 s: the beat configuration arrives
/// (first within 5 cm below 1 cm/s) at the measured 180 s; the default configuration, whose
/// averaged model turns and cruises faster than this fish, never arrives. Neither stops there
/// (the periodic fish cannot brake: docs/faithful-limits.md 4.3), so neither is a success.
#[test]
fn beat_config_arrives_on_the_whole_scaled_periodic_plant() {
    let b = run(Config::Beat, [4.0, 0.0], 300.0);
    let arrive = b.time_to_arrive_s.expect("the beat configuration arrives");
    assert!(
        (170.0..=190.0).contains(&arrive),
        "beat arrival at {arrive} s"
    );
    assert!(
        b.converged_fraction > 0.95,
        "converged {}",
        b.converged_fraction
    );
    let d = run(Config::Default, [4.0, 0.0], 300.0);
    assert_eq!(d.time_to_arrive_s, None, "default: {d:?}");
}

/// The periodic plant (`--plant periodic`: the oscillation of (3), only the beat means scaled
/// to (4), `TailScaling::MeanOnly`): the default configuration, unchanged, succeeds on the
/// first 8 cases of the seed-1 sweep, as on the averaged plant, within 1 cm (measured
/// ≤ 7.5 mm) and with every solve `Solved`.
#[test]
fn default_config_succeeds_on_the_periodic_plant() {
    periodic_subset(0.0, 0.01);
}

/// The same 8 cases with the 2 cm/s current of the sweep (`--plant periodic
/// --current 0.02`, 476/500 over the whole sweep): all succeed, within 2 cm (measured
/// 8.0–13.1 mm; final speeds 2.7–9.9 mm/s, so case 6 is 0.1 mm/s inside the 1 cm/s rule).
#[test]
fn default_config_succeeds_on_the_periodic_plant_in_a_current() {
    periodic_subset(0.02, 0.02);
}

fn periodic_subset(current: f64, max_error: f64) {
    let factory = nmpc::factory("tsov", Config::Default).unwrap();
    let mut spec = SweepSpec::new(8, 1);
    spec.plant = PlantKind::Periodic;
    spec.current_speed_mps = current;
    spec.min_time_cases = 0;
    let res = sweep::run_sweep(&factory, "default", &spec);
    for r in &res.results {
        assert!(
            r.success && r.terminal_error_m < max_error,
            "seed {}, current {current}, case {}: success {}, {} m, {} m/s",
            spec.seed,
            r.case.index,
            r.success,
            r.terminal_error_m,
            r.final_speed_mps
        );
    }
    assert!(
        res.summary.solved_fraction >= 0.99,
        "{}",
        res.summary.solved_fraction
    );
}
