//! The random-target sweep: many seeded cases (target distance 1–8 m, any bearing,
//! random start heading, start at rest), one closed loop each, with success, terminal error,
//! final speed, time to arrive against a provable lower bound, and the solver's converged
//! fraction; written as `sweep.json` and a figure over the target plane.
//!
//! **Duration rule.** A case runs for `max(100 s, 100 s + 30 s/m × (d − 5 m))`: 100 s up to
//! 5 m, 190 s at 8 m. The fish's top speed is 0.163 m/s (surge drag against full thrust) and a
//! half turn takes about 30 s (yaw rate at most 0.103 rad/s), so a target 8 m behind needs
//! about 100 s of swimming and turning before any braking; 100 s
//! then leaves no room to stop, and 30 s per metre beyond 5 m keeps the margin of the 4 m
//! cases (which the lower bound puts at about 30 s).
//!
//! **Success** and **arrival**: the study's one rule ([`crate::success`]): at the target
//! (within 5 cm) and at rest over ground (below 1 cm/s) at the end of the run, and the first
//! fine sample (0.1 s) at which that holds.
//!
//! **Faults** ([`crate::faults`]): every case can run with plant-side faults — parameter
//! mismatch, measurement noise, delay and drops, actuator saturation — drawn from the case's
//! own seed ([`Case::seed`], from the sweep's seed and the case's index only).
//!
//! **Shards** ([`Shard`]): `--shard K/N` runs the cases whose index is `K` modulo `N`; each
//! case is the same whatever `N`, and [`merge`] combines the shards' results into exactly the
//! `sweep.json` of the unsharded run. Timing (wall time, solve times) is not part of
//! `sweep.json`, so that the file is a pure function of the sweep's settings; it goes to
//! `timing.json`.
//!
//! **Lower bound on the time to arrive** ([`time_lower_bound`]): with `M_x = M_y = M` the
//! Coriolis terms of (4a)–(4b) do no work, so the kinetic energy `E = ½M(u² + v²)` obeys
//! `Ė = F1 u + F2 v − K_x|u|³ − K_y|v|³` with `F1 = K_force K_t u1 / 2 ≤ 0.053 N`,
//! `|F2| ≤ 0.0212 N`. Hence the speed `s` obeys `ṡ ≤ h(s) := max_θ [F1max max(cos θ, 0) +
//! F2max |sin θ| − s²(K_x|cos θ|³ + K_y|sin θ|³)] / M`, and by the comparison lemma `s(t) ≤
//! s_b(t)` with `ṡ_b = h(s_b)`, `s_b(0) = 0` (the fish starts at rest). A current adds at most
//! its speed. No path is shorter than the straight line, so the time to reach distance `d` is
//! at least the `T` with `∫₀ᵀ (s_b + |current|) = d`. The bound ignores turning and stopping
//! (both take time), so it is loose for targets behind; the ratio arrival/bound is therefore
//! an upper estimate of the controller's inefficiency.
//!
//! **Best open-loop time** ([`crate::min_time`]): next to that provable bound, each case
//! (without a current) gets the arrival time of the best input sequence a minimum-time OCP
//! solver found with perfect knowledge, replayed on the same plant — an achievable time, so
//! an upper estimate of the true minimum, which lies between the two. The ratio arrival /
//! best open-loop time is the controller's inefficiency against a solution that exists; it
//! is not proven to be the optimum (see the module docs of [`crate::min_time`]).

mod figure;
mod merge;

use std::path::{Path, PathBuf};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

pub use figure::SweepFigure;
pub use merge::{MergeError, merge};

use crate::SimError;
use crate::closed_loop::{RunSettings, run_with};
use crate::experiments::{ControllerFactory, PlantKind};
use crate::faults::{Faults, case_seed};
use crate::figures::save_figure;
use crate::fish::{K_FORCE, K_T, K_X, K_Y, M_X};
use crate::min_time::{InputSeed, MinTimeSettings, min_time};
use crate::plant::WaterCurrent;
use crate::progress::Progress;
use crate::success::{self, DISTANCE_M as SUCCESS_DISTANCE_M};
/// Smallest target distance (m).
pub const MIN_DISTANCE_M: f64 = 1.0;
/// Largest target distance (m).
pub const MAX_DISTANCE_M: f64 = 8.0;

/// The duration rule (see the module docs): 100 s up to 5 m, then 30 s per metre more.
pub fn duration_for(distance_m: f64) -> f64 {
    100.0 + 30.0 * (distance_m - 5.0).max(0.0)
}

/// One shard of a sweep: the cases whose index is `index` modulo `count`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// `K` of `K/N`, in `0..count`.
    pub index: usize,
    /// `N` of `K/N`, at least 1.
    pub count: usize,
}

impl Shard {
    /// Parses `K/N` with `0 <= K < N`.
    pub fn parse(text: &str) -> Result<Self, String> {
        let bad = || {
            format!(
                "`{}`: expected K/N with integers 0 <= K < N <= 1000000",
                crate::short(text)
            )
        };
        let (k, n) = text.split_once('/').ok_or_else(bad)?;
        let index: usize = k.trim().parse().map_err(|_| bad())?;
        let count: usize = n.trim().parse().map_err(|_| bad())?;
        if count == 0 || index >= count || count > 1_000_000 {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }

    /// Whether case `index` belongs to this shard.
    pub fn contains(&self, index: usize) -> bool {
        index % self.count == self.index
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// What a sweep runs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SweepSpec {
    /// Number of cases.
    pub cases: usize,
    /// Seed of the case generator (targets, start headings, current directions).
    pub seed: u64,
    /// Plant.
    pub plant: PlantKind,
    /// Speed of a constant water current (m/s) in a random direction per case; 0 for none.
    pub current_speed_mps: f64,
    /// Control period (s).
    pub control_period_s: f64,
    /// Factor on [`duration_for`] (1 for the duration rule of the module docs; the periodic plant, which cruises
    /// at 0.56× the averaged model's speed and turns about 6× slower, needs more).
    pub duration_scale: f64,
    /// Compute the best open-loop time ([`crate::min_time`]) for the first this many cases
    /// (it costs a few seconds per case, more than the closed loop; 0 skips it). Only
    /// without a current: the bound is for the averaged model in still water.
    pub min_time_cases: usize,
    /// Plant-side faults of every case ([`crate::faults`]).
    pub faults: Faults,
    /// Run only this shard of the cases (`None`: all).
    pub shard: Option<Shard>,
    /// Show a progress bar on stderr.
    #[serde(skip)]
    pub progress: bool,
}

impl SweepSpec {
    /// `cases` cases from `seed` on the averaged plant, no current, 1 s control period.
    pub fn new(cases: usize, seed: u64) -> Self {
        Self {
            cases,
            seed,
            plant: PlantKind::Averaged,
            current_speed_mps: 0.0,
            control_period_s: 1.0,
            duration_scale: 1.0,
            min_time_cases: cases,
            faults: Faults::default(),
            shard: None,
            progress: false,
        }
    }
}

/// One case: where the fish starts and where it must go.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Case {
    /// Index in the sweep.
    pub index: usize,
    /// The case's own seed ([`case_seed`] of the sweep's seed and the index): its noise,
    /// drops and parameter mismatch.
    pub seed: u64,
    /// Target `[x, y]` (m).
    pub target: [f64; 2],
    /// Start state (at the origin, at rest, random heading).
    pub start: [f64; 6],
    /// Distance to the target (m).
    pub distance_m: f64,
    /// Bearing of the target relative to the start heading, in (−π, π] (rad).
    pub relative_bearing: f64,
    /// The water current of this case.
    pub current: WaterCurrent,
    /// Simulated time ([`duration_for`]) (s).
    pub duration_s: f64,
}

/// The cases of `spec` (of its shard only, if it has one): distance uniform in area over the
/// 1–8 m annulus, bearing and start heading uniform, current direction uniform; deterministic
/// in the seed, and case `i` is the same whatever the number of cases and the shard.
pub fn cases(spec: &SweepSpec) -> Vec<Case> {
    let mut all = all_cases(spec);
    if let Some(shard) = spec.shard {
        all.retain(|c| shard.contains(c.index));
    }
    all
}

/// Every case of `spec`, ignoring its shard.
fn all_cases(spec: &SweepSpec) -> Vec<Case> {
    let mut rng = ChaCha8Rng::seed_from_u64(spec.seed);
    let two_pi = 2.0 * std::f64::consts::PI;
    (0..spec.cases)
        .map(|index| {
            let (a, b) = (
                MIN_DISTANCE_M * MIN_DISTANCE_M,
                MAX_DISTANCE_M * MAX_DISTANCE_M,
            );
            let d = (a + (b - a) * rng.random::<f64>()).sqrt();
            let bearing = two_pi * rng.random::<f64>();
            let heading = two_pi * rng.random::<f64>() - std::f64::consts::PI;
            let cdir = two_pi * rng.random::<f64>();
            let target = [d * bearing.cos(), d * bearing.sin()];
            let rel = bearing - heading;
            Case {
                index,
                seed: case_seed(spec.seed, index as u64),
                target,
                start: [0.0, 0.0, heading, 0.0, 0.0, 0.0],
                distance_m: d,
                relative_bearing: rel.sin().atan2(rel.cos()),
                current: WaterCurrent {
                    vx: spec.current_speed_mps * cdir.cos(),
                    vy: spec.current_speed_mps * cdir.sin(),
                },
                duration_s: duration_for(d) * spec.duration_scale,
            }
        })
        .collect()
}

/// `h(s)` of the module docs: an upper bound on the rate of change of the speed at speed `s`.
fn speed_rate_bound(s: f64) -> f64 {
    let f1 = K_FORCE * K_T * 0.5 / 2.0;
    let f2 = K_FORCE * K_T * 0.2 / 2.0;
    let n = 3600;
    let mut best = f64::NEG_INFINITY;
    for k in 0..=n {
        // θ ∈ [0, π/2] suffices: the expression depends on |cos θ| (thrust only helps forward)
        // and |sin θ|; the forward quadrant dominates the backward one.
        let th = std::f64::consts::FRAC_PI_2 * f64::from(k) / f64::from(n);
        let (sn, c) = th.sin_cos();
        let v = f1 * c + f2 * sn - s * s * (K_X * c.powi(3) + K_Y * sn.powi(3));
        best = best.max(v);
    }
    // The grid maximum may miss the true one by at most the grid step times the largest
    // slope (< 0.1 N/rad at these speeds): add that margin so the bound stays an upper bound.
    (best + 0.1 * std::f64::consts::FRAC_PI_2 / f64::from(n)) / M_X
}

/// The lower bound on the time to come within `SUCCESS_DISTANCE_M` of a target `d` metres
/// away from rest (module docs), with a current of `current_speed` m/s (s).
pub fn time_lower_bound(d: f64, current_speed: f64) -> f64 {
    let goal = (d - SUCCESS_DISTANCE_M).max(0.0);
    let h = 0.01;
    let (mut t, mut s, mut x) = (0.0, 0.0_f64, 0.0);
    while x < goal && t < 10_000.0 {
        // RK4 on ṡ = h(s); the distance by the trapezoid rule on the monotone s.
        let k1 = speed_rate_bound(s);
        let k2 = speed_rate_bound(s + 0.5 * h * k1);
        let k3 = speed_rate_bound(s + 0.5 * h * k2);
        let k4 = speed_rate_bound(s + h * k3);
        let s_new = (s + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)).max(0.0);
        // Over-estimate the distance (upper Riemann sum of the increasing s): the bound stays
        // a lower bound on time.
        let dx = h * (s_new.max(s) + current_speed);
        if x + dx >= goal {
            return t + h * (goal - x) / dx;
        }
        x += dx;
        s = s_new;
        t += h;
    }
    t
}

/// The outcome of one case.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CaseResult {
    /// The case.
    pub case: Case,
    /// At the target and at rest over ground at the end ([`crate::success`]).
    pub success: bool,
    /// Distance to the target at the end (m).
    #[serde(with = "finite_or_null")]
    pub terminal_error_m: f64,
    /// Ground speed at the end, `|R(ψ)(u, v) + current|` (m/s): with a current, holding
    /// station needs a water-relative speed equal to the current's, so success is judged on
    /// the speed over ground (without a current the two are the same).
    #[serde(with = "finite_or_null")]
    pub final_speed_mps: f64,
    /// The first plant sample at which the fish is at the target and at rest over ground
    /// (s), if any.
    pub time_to_arrive_s: Option<f64>,
    /// [`time_lower_bound`] of this case (s).
    pub time_lower_bound_s: f64,
    /// `time_to_arrive_s / time_lower_bound_s`, if arrived.
    pub time_ratio: Option<f64>,
    /// The best open-loop time to arrive ([`crate::min_time::min_time`], seeded with this
    /// run's own inputs among its starts) (s), if computed; an achievable time, so an
    /// *upper* estimate of the true minimum, which lies between `time_lower_bound_s` and it.
    pub min_time_s: Option<f64>,
    /// `time_to_arrive_s / min_time_s`, if both exist: the controller's inefficiency against
    /// the best open-loop solution found (≥ 1 unless the closed loop beat the optimiser).
    pub min_time_ratio: Option<f64>,
    /// Which start of the min-time solver gave `min_time_s`: `1`/`-1` a generic turn,
    /// `0` this run's own inputs (then the optimiser improved the controller's trajectory
    /// locally rather than finding a better one from scratch).
    pub min_time_start: Option<i8>,
    /// Fraction of control steps whose solve ended `Solved`.
    pub converged_fraction: f64,
    /// Control steps.
    pub steps: usize,
    /// Measurements lost to the drop fault.
    pub dropped_measurements: usize,
    /// Final heading (rad).
    #[serde(with = "finite_or_null")]
    pub final_heading: f64,
    /// Why the case failed (`None` on success): `far` (> 0.5 m at the end), `near` (within
    /// 0.5 m but outside the success distance), `moving` (within the distance but too fast).
    pub failure: Option<String>,
}

/// Serde for an `f64` that may be NaN or infinite: JSON has no such numbers, and
/// `serde_json` writes them as `null`; this reads `null` back as NaN.
mod finite_or_null {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        if v.is_finite() {
            s.serialize_f64(*v)
        } else {
            s.serialize_none()
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
    }
}

/// The timing of a sweep, kept out of `sweep.json` (it differs from run to run):
/// `timing.json`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SweepTiming {
    /// Wall-clock time of the sweep (s); for merged shards, the sum of theirs.
    pub wall_time_s: f64,
    /// Largest solve time over all steps of all cases (µs).
    pub max_solve_us: f64,
    /// Per case, in case order: `[index, largest solve time (µs)]`.
    pub cases: Vec<(usize, f64)>,
}

/// Summary numbers of a sweep.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SweepSummary {
    /// Cases run.
    pub cases: usize,
    /// Successful cases.
    pub successes: usize,
    /// `successes / cases`.
    pub success_rate: f64,
    /// Cases that arrive at some time ([`CaseResult::time_to_arrive_s`] is `Some`), whether or
    /// not they are still there at the end: on the periodic plant the two differ.
    pub arrivals: usize,
    /// Over all control steps of all cases: the fraction ending `Solved`.
    pub solved_fraction: f64,
    /// Median terminal error (m).
    #[serde(with = "finite_or_null")]
    pub median_terminal_error_m: f64,
    /// 95th percentile of the terminal error (m).
    #[serde(with = "finite_or_null")]
    pub p95_terminal_error_m: f64,
    /// Largest terminal error (m).
    #[serde(with = "finite_or_null")]
    pub max_terminal_error_m: f64,
    /// Median time to arrive over arrived cases (s).
    pub median_time_to_arrive_s: Option<f64>,
    /// Median of `time_to_arrive / lower bound` over arrived cases.
    pub median_time_ratio: Option<f64>,
    /// 90th percentile of that ratio.
    pub p90_time_ratio: Option<f64>,
    /// Cases with a best open-loop time ([`CaseResult::min_time_s`]).
    pub min_time_cases: usize,
    /// Median of `time_to_arrive / best open-loop time` over the cases that have both.
    pub median_min_time_ratio: Option<f64>,
    /// 90th percentile of that ratio.
    pub p90_min_time_ratio: Option<f64>,
    /// Measurements lost to the drop fault, over all cases.
    pub dropped_measurements: usize,
    /// Indices of the failed cases.
    pub failures: Vec<usize>,
}

/// A whole sweep: what ran, per-case results and the summary (`sweep.json`, a pure function
/// of the settings), and the timing (`timing.json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SweepResults {
    /// Controller name.
    pub controller: String,
    /// Configuration name (`paper`, `default`).
    pub config: String,
    /// The sweep's settings.
    pub spec: SweepSpec,
    /// The duration rule, in words.
    pub duration_rule: String,
    /// Summary.
    pub summary: SweepSummary,
    /// One result per case.
    pub results: Vec<CaseResult>,
    /// Wall and solve times (`timing.json`, not in `sweep.json`).
    #[serde(skip)]
    pub timing: SweepTiming,
}

fn quantile(mut v: Vec<f64>, q: f64) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let i = ((v.len() - 1) as f64 * q).round() as usize;
    v.get(i).copied()
}

/// Runs one case with a fresh controller from `factory`; returns the result and the case's
/// largest solve time (µs).
pub fn run_case(factory: &ControllerFactory, spec: &SweepSpec, case: &Case) -> (CaseResult, f64) {
    let mut controller = factory.build();
    // The faults were validated with the spec; a bad parameter here leaves Table 1.
    let params = spec.faults.plant_params(case.seed).unwrap_or_default();
    let mut plant = spec.plant.make_with(case.current, params);
    let settings = RunSettings {
        duration_s: case.duration_s,
        control_period_s: spec.control_period_s,
        faults: spec.faults.clone(),
        seed: case.seed,
    };
    let rec = run_with(
        controller.as_mut(),
        plant.as_mut(),
        case.target,
        case.start,
        &settings,
    );
    let s = &rec.summary;
    let arrive = s.time_to_arrive_s;
    let cspeed = case.current.vx.hypot(case.current.vy);
    let lb = time_lower_bound(case.distance_m, cspeed);
    // The best open-loop time is for the nominal plant in still water.
    let nominal = cspeed == 0.0 && spec.faults.is_none();
    let min_time = (case.index < spec.min_time_cases && nominal)
        .then(|| {
            // The run's own inputs up to its arrival are one of the starts: any feasible start
            // only tightens the estimate (the optimiser then improves it locally).
            let seeds: Vec<InputSeed> = arrive
                .map(|t| {
                    let inputs: Vec<[f64; 2]> = rec
                        .rows
                        .iter()
                        .take_while(|r| r.t < t)
                        .map(|r| r.u)
                        .collect();
                    InputSeed {
                        horizon_s: inputs.len() as f64 * spec.control_period_s,
                        inputs,
                    }
                })
                .into_iter()
                .collect();
            min_time(
                case.distance_m,
                case.relative_bearing,
                &seeds,
                &MinTimeSettings::default(),
            )
        })
        .flatten();
    let result = CaseResult {
        case: *case,
        success: s.success,
        terminal_error_m: s.terminal_error_m,
        final_speed_mps: s.final_speed_mps,
        time_to_arrive_s: arrive,
        time_lower_bound_s: lb,
        time_ratio: arrive.map(|t| t / lb),
        min_time_s: min_time.as_ref().map(|m| m.time_s),
        min_time_ratio: arrive.zip(min_time.as_ref()).map(|(t, m)| t / m.time_s),
        min_time_start: min_time.as_ref().map(|m| m.start),
        converged_fraction: s.converged_fraction,
        steps: rec.rows.len(),
        dropped_measurements: s.dropped_measurements,
        final_heading: s.final_state[2],
        failure: success::failure(s.terminal_error_m, s.success).map(str::to_owned),
    };
    (result, s.max_solve_us)
}

/// Runs every case of `spec` in parallel (rayon) with controllers from `factory`.
pub fn run_sweep(factory: &ControllerFactory, config: &str, spec: &SweepSpec) -> SweepResults {
    let started = std::time::Instant::now();
    let all = cases(spec);
    let bar = Progress::new(spec.progress, "sweep", "cases", all.len());
    let runs: Vec<(CaseResult, f64)> = all
        .par_iter()
        .map(|c| {
            let r = run_case(factory, spec, c);
            bar.inc(None);
            r
        })
        .collect();
    bar.finish();
    let timing = SweepTiming {
        wall_time_s: started.elapsed().as_secs_f64(),
        max_solve_us: runs.iter().map(|r| r.1).fold(0.0, f64::max),
        cases: runs.iter().map(|(r, t)| (r.case.index, *t)).collect(),
    };
    let results: Vec<CaseResult> = runs.into_iter().map(|r| r.0).collect();
    let summary = summarise(&results);
    SweepResults {
        controller: factory.name.clone(),
        config: config.to_owned(),
        spec: spec.clone(),
        duration_rule: format!(
            "{} x max(100 s, 100 s + 30 s/m x (distance - 5 m))",
            spec.duration_scale
        ),
        summary,
        results,
        timing,
    }
}

/// The summary of per-case results.
pub fn summarise(results: &[CaseResult]) -> SweepSummary {
    let n = results.len();
    let successes = results.iter().filter(|r| r.success).count();
    let steps: usize = results.iter().map(|r| r.steps).sum();
    let solved: f64 = results
        .iter()
        .map(|r| r.converged_fraction * r.steps as f64)
        .sum();
    let errs: Vec<f64> = results.iter().map(|r| r.terminal_error_m).collect();
    let arrive: Vec<f64> = results.iter().filter_map(|r| r.time_to_arrive_s).collect();
    let ratios: Vec<f64> = results.iter().filter_map(|r| r.time_ratio).collect();
    let mt_ratios: Vec<f64> = results.iter().filter_map(|r| r.min_time_ratio).collect();
    SweepSummary {
        cases: n,
        successes,
        success_rate: successes as f64 / n.max(1) as f64,
        arrivals: arrive.len(),
        solved_fraction: solved / steps.max(1) as f64,
        median_terminal_error_m: quantile(errs.clone(), 0.5).unwrap_or(f64::NAN),
        p95_terminal_error_m: quantile(errs.clone(), 0.95).unwrap_or(f64::NAN),
        max_terminal_error_m: errs.iter().copied().fold(0.0, f64::max),
        median_time_to_arrive_s: quantile(arrive, 0.5),
        median_time_ratio: quantile(ratios.clone(), 0.5),
        p90_time_ratio: quantile(ratios, 0.9),
        min_time_cases: results.iter().filter(|r| r.min_time_s.is_some()).count(),
        median_min_time_ratio: quantile(mt_ratios.clone(), 0.5),
        p90_min_time_ratio: quantile(mt_ratios, 0.9),
        dropped_measurements: results.iter().map(|r| r.dropped_measurements).sum(),
        failures: results
            .iter()
            .filter(|r| !r.success)
            .map(|r| r.case.index)
            .collect(),
    }
}

impl SweepResults {
    /// Writes `sweep.json`, `timing.json` and the figure `sweep_targets.{svg,png}` into
    /// `dir`; returns the paths written.
    pub fn write(&self, dir: &Path) -> Result<Vec<PathBuf>, SimError> {
        crate::ensure_dir(dir)?;
        let json = dir.join("sweep.json");
        crate::write_json(&json, self)?;
        let timing = dir.join("timing.json");
        crate::write_json(&timing, &self.timing)?;
        let mut out = vec![json, timing];
        out.extend(save_figure(
            &SweepFigure {
                results: self,
                title: format!(
                    "{} ({}), {} plant: {}/{} successful",
                    self.controller,
                    self.config,
                    plant_name(self.spec.plant),
                    self.summary.successes,
                    self.summary.cases
                ),
            },
            &dir.join("sweep_targets"),
        )?);
        Ok(out)
    }
}

/// `averaged`, `periodic` or `periodic-whole`.
pub fn plant_name(p: PlantKind) -> &'static str {
    match p {
        PlantKind::Averaged => "averaged",
        PlantKind::Periodic => "periodic",
        PlantKind::PeriodicWhole => "periodic-whole",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cases_are_seeded_and_in_range() {
        let spec = SweepSpec::new(50, 3);
        let a = cases(&spec);
        assert_eq!(a, cases(&spec));
        assert_ne!(a, cases(&SweepSpec::new(50, 4)));
        for c in &a {
            assert!((MIN_DISTANCE_M..=MAX_DISTANCE_M).contains(&c.distance_m));
            assert!((c.target[0].hypot(c.target[1]) - c.distance_m).abs() < 1e-12);
            assert_eq!(c.start[3..], [0.0; 3]);
        }
    }

    #[test]
    fn lower_bound_is_below_straight_line_at_top_speed_plus_spinup() {
        // Top speed from the energy balance with full thrust straight ahead.
        let top = (K_FORCE * K_T * 0.5 / 2.0 / K_X).sqrt();
        let t4 = time_lower_bound(4.0, 0.0);
        assert!(t4 > (4.0 - SUCCESS_DISTANCE_M) / (top * 1.05), "{t4}");
        assert!(t4 < 4.0 / top + 30.0, "{t4}");
        assert!(time_lower_bound(8.0, 0.0) > t4);
        assert!(time_lower_bound(4.0, 0.02) < t4);
    }
}
