//! The underwater sensor-network deployment mission of paper Sect. 4.3.
//!
//! - Sensors: `n` positions drawn uniformly from the box `[−5, 5]²` (m) with ChaCha8 seeded
//!   by the mission seed, by rejection so that every sensor is at least 1 m from the origin
//!   and from every other sensor.
//! - Visiting order: the travelling-salesman tour from the origin through every sensor and
//!   back, by a genetic algorithm ([`ga_tour`]: permutation encoding, tournament selection,
//!   order crossover OX1, swap or inversion mutation, elitism, seeded), and exactly by
//!   enumeration of all `n!` orders for `n <= 9` ([`exact_tour`]) to report the GA's gap.
//! - Flight: the fish starts at rest at the origin; for each leg the controller is reset and
//!   given the leg's target; the target switches at the first control instant at which the
//!   fish is at the target and at rest over ground by the study's one success rule
//!   ([`crate::success`]: within 5 cm, below 1 cm/s), or after [`DeployConfig::max_leg_s`]
//!   (200 s), in which case the leg is marked not arrived.

use std::path::{Path, PathBuf};

use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::closed_loop::{CSV_HEADER, ClosedLoop, StepRow, csv_row};
use crate::experiments::{ControllerFactory, PlantKind};
use crate::faults::Faults;
use crate::plant::WaterCurrent;
use crate::{SimError, ensure_dir, success, write_json};

/// Settings of the genetic algorithm.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct GaConfig {
    /// Individuals per generation.
    pub population: usize,
    /// Generations.
    pub generations: usize,
    /// Tournament size for parent selection.
    pub tournament: usize,
    /// Probability of crossover (otherwise the first parent is copied).
    pub crossover_rate: f64,
    /// Probability that a child is mutated (swap or inversion, equally likely).
    pub mutation_rate: f64,
    /// Best individuals copied unchanged into the next generation.
    pub elites: usize,
}

impl Default for GaConfig {
    fn default() -> Self {
        GaConfig {
            population: 100,
            generations: 300,
            tournament: 3,
            crossover_rate: 0.9,
            mutation_rate: 0.3,
            elites: 2,
        }
    }
}

/// Length of the closed tour origin → `points[order[0]]` → … → origin (m).
pub fn tour_length(points: &[[f64; 2]], order: &[usize]) -> f64 {
    let mut last = [0.0, 0.0];
    let mut len = 0.0;
    for &i in order {
        let p = points[i];
        len += (p[0] - last[0]).hypot(p[1] - last[1]);
        last = p;
    }
    len + last[0].hypot(last[1])
}

/// Order crossover (OX1): the slice `a..=b` of `p1`, the rest in `p2`'s order.
fn order_crossover(p1: &[usize], p2: &[usize], a: usize, b: usize) -> Vec<usize> {
    let n = p1.len();
    let mut child = vec![usize::MAX; n];
    let mut used = vec![false; n];
    for i in a..=b {
        child[i] = p1[i];
        used[p1[i]] = true;
    }
    let mut pos = (b + 1) % n;
    for k in 0..n {
        let gene = p2[(b + 1 + k) % n];
        if !used[gene] {
            child[pos] = gene;
            used[gene] = true;
            pos = (pos + 1) % n;
        }
    }
    child
}

/// The GA's tour of `points` (a permutation of `0..n`), seeded by `seed`.
pub fn ga_tour(points: &[[f64; 2]], config: &GaConfig, seed: u64) -> Vec<usize> {
    let n = points.len();
    if n <= 2 {
        return (0..n).collect();
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let pop_size = config.population.max(2);
    let mut pop: Vec<(f64, Vec<usize>)> = (0..pop_size)
        .map(|_| {
            let mut p: Vec<usize> = (0..n).collect();
            p.shuffle(&mut rng);
            (tour_length(points, &p), p)
        })
        .collect();
    let by_len = |a: &(f64, Vec<usize>), b: &(f64, Vec<usize>)| a.0.total_cmp(&b.0);
    pop.sort_by(by_len);
    for _ in 0..config.generations {
        let mut next: Vec<(f64, Vec<usize>)> = pop
            .iter()
            .take(config.elites.min(pop_size))
            .cloned()
            .collect();
        while next.len() < pop_size {
            let pick = |rng: &mut ChaCha8Rng| {
                let mut best = rng.random_range(0..pop_size);
                for _ in 1..config.tournament.max(1) {
                    let c = rng.random_range(0..pop_size);
                    if pop[c].0 < pop[best].0 {
                        best = c;
                    }
                }
                best
            };
            let (i, j) = (pick(&mut rng), pick(&mut rng));
            let mut child = if rng.random::<f64>() < config.crossover_rate {
                let a = rng.random_range(0..n);
                let b = rng.random_range(0..n);
                order_crossover(&pop[i].1, &pop[j].1, a.min(b), a.max(b))
            } else {
                pop[i].1.clone()
            };
            if rng.random::<f64>() < config.mutation_rate {
                let a = rng.random_range(0..n);
                let b = rng.random_range(0..n);
                if rng.random::<bool>() {
                    child.swap(a, b);
                } else {
                    child[a.min(b)..=a.max(b)].reverse();
                }
            }
            next.push((tour_length(points, &child), child));
        }
        next.sort_by(by_len);
        pop = next;
    }
    pop.swap_remove(0).1
}

/// The optimal tour and its length by enumerating all `n!` orders (Heap's algorithm);
/// `None` for more than 9 points.
pub fn exact_tour(points: &[[f64; 2]]) -> Option<(Vec<usize>, f64)> {
    let n = points.len();
    if n > 9 {
        return None;
    }
    let mut perm: Vec<usize> = (0..n).collect();
    let mut best = (perm.clone(), tour_length(points, &perm));
    let mut c = vec![0usize; n];
    let mut i = 0;
    while i < n {
        if c[i] < i {
            if i % 2 == 0 {
                perm.swap(0, i)
            } else {
                perm.swap(c[i], i)
            }
            let len = tour_length(points, &perm);
            if len < best.1 {
                best = (perm.clone(), len);
            }
            c[i] += 1;
            i = 0;
        } else {
            c[i] = 0;
            i += 1;
        }
    }
    Some(best)
}

/// The configuration of a mission.
#[derive(Clone, Debug, Serialize)]
pub struct DeployConfig {
    /// Number of sensors.
    pub sensors: usize,
    /// Seed for the sensor positions, the GA (seed + 1) and the measurement noise (seed + 2).
    pub seed: u64,
    /// Sensors lie in `[−half_width_m, half_width_m]²`.
    pub half_width_m: f64,
    /// Least distance between two sensors and between a sensor and the origin (m).
    pub min_separation_m: f64,
    /// Longest leg before giving up on it (s).
    pub max_leg_s: f64,
    /// Control period (s).
    pub control_period_s: f64,
    /// Plant.
    pub plant: PlantKind,
    /// Water current.
    pub current: WaterCurrent,
    /// Measurement noise (see [`crate::run_closed_loop`]).
    pub noise_sigma: f64,
    /// GA settings.
    pub ga: GaConfig,
}

impl DeployConfig {
    /// The mission of Sect. 4.3 with `sensors` sensors and the module's defaults.
    pub fn new(sensors: usize, seed: u64) -> Self {
        DeployConfig {
            sensors,
            seed,
            half_width_m: 5.0,
            min_separation_m: 1.0,
            max_leg_s: 200.0,
            control_period_s: 1.0,
            plant: PlantKind::Averaged,
            current: WaterCurrent::default(),
            noise_sigma: 0.0,
            ga: GaConfig::default(),
        }
    }
}

/// Sensor positions for `config` (see the module docs).
pub fn draw_sensors(config: &DeployConfig) -> Vec<[f64; 2]> {
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let h = config.half_width_m;
    let mut sensors: Vec<[f64; 2]> = Vec::with_capacity(config.sensors);
    let mut attempts = 0usize;
    while sensors.len() < config.sensors {
        let p = [rng.random_range(-h..=h), rng.random_range(-h..=h)];
        attempts += 1;
        // After many rejections the separation is dropped rather than looping forever.
        let sep = if attempts > 100_000 {
            0.0
        } else {
            config.min_separation_m
        };
        let far = p[0].hypot(p[1]) >= sep
            && sensors
                .iter()
                .all(|q| (p[0] - q[0]).hypot(p[1] - q[1]) >= sep);
        if far {
            sensors.push(p);
        }
    }
    sensors
}

/// One leg of the mission.
#[derive(Clone, Debug, Serialize)]
pub struct Leg {
    /// The leg's target (a sensor or, last, the origin).
    pub target: [f64; 2],
    /// Index of the sensor, `None` for the return to the origin.
    pub sensor: Option<usize>,
    /// Distance to the target when the leg ended (m).
    pub arrival_error_m: f64,
    /// Speed over ground when the leg ended (m/s).
    pub arrival_speed_mps: f64,
    /// Duration of the leg (s).
    pub time_s: f64,
    /// Mission time at the end of the leg (s).
    pub end_time_s: f64,
    /// Whether the arrival criterion was met (otherwise the leg timed out).
    pub arrived: bool,
}

/// The results of a mission; `deploy.json` is its serialisation (the field names are the
/// file's format; the rows are skipped).
#[derive(Clone, Debug, Serialize)]
pub struct DeployResults {
    /// Controller name.
    pub controller: String,
    /// The configuration.
    pub config: DeployConfig,
    /// Sensor positions `[x, y]` (m).
    pub sensors: Vec<[f64; 2]>,
    /// The GA's visiting order (indices into `sensors`).
    pub order: Vec<usize>,
    /// Length of the GA's tour (m).
    pub tour_length_m: f64,
    /// The optimal order by enumeration (`None` for more than 9 sensors).
    pub optimal_order: Option<Vec<usize>>,
    /// Length of the optimal tour (m).
    pub optimal_tour_length_m: Option<f64>,
    /// `(tour_length_m − optimal_tour_length_m) / optimal_tour_length_m`.
    pub ga_gap: Option<f64>,
    /// One leg per sensor in visiting order, then one back to the origin.
    pub legs: Vec<Leg>,
    /// Mission time (s).
    pub total_time_s: f64,
    /// Whether every leg arrived.
    pub all_arrived: bool,
    /// Path length of the whole mission (m).
    pub path_length_m: f64,
    /// The rows of the whole mission (not in the JSON).
    #[serde(skip)]
    pub rows: Vec<StepRow>,
    /// For each row, the index of its leg (not in the JSON).
    #[serde(skip)]
    pub row_legs: Vec<usize>,
    /// Final state and time (not in the JSON).
    #[serde(skip)]
    pub final_sample: (f64, [f64; 6]),
}

/// Plans and flies the mission with a controller from `factory`.
pub fn deploy_mission(factory: &ControllerFactory, config: &DeployConfig) -> DeployResults {
    let sensors = draw_sensors(config);
    let order = ga_tour(&sensors, &config.ga, config.seed.wrapping_add(1));
    let tour_length_m = tour_length(&sensors, &order);
    let exact = exact_tour(&sensors);
    let optimal_tour_length_m = exact.as_ref().map(|e| e.1);
    let ga_gap = optimal_tour_length_m.map(|opt| {
        if opt > 0.0 {
            (tour_length_m - opt) / opt
        } else {
            0.0
        }
    });

    let mut controller = factory.build();
    let mut plant = config.plant.make(config.current);
    plant.reset([0.0; 6]);
    let mut lp = ClosedLoop::new(
        config.control_period_s,
        &Faults::noise(config.noise_sigma),
        config.seed.wrapping_add(2),
        [0.0; 6],
    );
    let mut row_legs = Vec::new();
    let mut legs = Vec::new();
    let targets: Vec<(Option<usize>, [f64; 2])> = order
        .iter()
        .map(|&i| (Some(i), sensors[i]))
        .chain(std::iter::once((None, [0.0, 0.0])))
        .collect();
    let max_steps = (config.max_leg_s / config.control_period_s)
        .round()
        .max(1.0) as usize;
    for (leg_index, &(sensor, target)) in targets.iter().enumerate() {
        controller.reset();
        controller.set_target(target[0], target[1]);
        let t_start = lp.time();
        let mut arrived = false;
        for _ in 0..max_steps {
            lp.step(controller.as_mut(), plant.as_mut(), target, |_, _, _| {});
            row_legs.push(leg_index);
            let s = plant.state();
            if success::arrived([s[0], s[1]], plant.ground_velocity(), target) {
                arrived = true;
                break;
            }
        }
        let s = plant.state();
        legs.push(Leg {
            target,
            sensor,
            arrival_error_m: success::distance([s[0], s[1]], target),
            arrival_speed_mps: success::speed(plant.ground_velocity()),
            time_s: lp.time() - t_start,
            end_time_s: lp.time(),
            arrived,
        });
    }
    let total_time = lp.time();
    DeployResults {
        controller: factory.name.clone(),
        config: config.clone(),
        sensors,
        order,
        tour_length_m,
        optimal_order: exact.map(|e| e.0),
        optimal_tour_length_m,
        ga_gap,
        all_arrived: legs.iter().all(|l| l.arrived),
        legs,
        total_time_s: total_time,
        path_length_m: lp.path_length_m,
        rows: std::mem::take(&mut lp.rows),
        row_legs,
        final_sample: (total_time, plant.state()),
    }
}

impl DeployResults {
    /// The target of leg `i`.
    pub fn leg_target(&self, i: usize) -> [f64; 2] {
        self.legs.get(i).map_or([0.0, 0.0], |l| l.target)
    }

    /// Writes `dir/deploy.json` and `dir/deploy_trajectory.csv` (columns `leg,target_x,target_y`
    /// then [`CSV_HEADER`]; outputs relative to the leg's target); returns the paths.
    pub fn write(&self, dir: &Path) -> Result<Vec<PathBuf>, SimError> {
        ensure_dir(dir)?;
        let json = dir.join("deploy.json");
        write_json(&json, self)?;
        let csv = dir.join("deploy_trajectory.csv");
        let mut text = format!("leg,target_x,target_y,{CSV_HEADER}\n");
        for (row, &leg) in self.rows.iter().zip(&self.row_legs) {
            let t = self.leg_target(leg);
            text.push_str(&format!("{leg},{},{},{}\n", t[0], t[1], csv_row(row)));
        }
        std::fs::write(&csv, text).map_err(|e| SimError::io(&csv, e))?;
        Ok(vec![json, csv])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn random_points(n: usize, seed: u64) -> Vec<[f64; 2]> {
        let mut cfg = DeployConfig::new(n, seed);
        cfg.min_separation_m = 0.5;
        draw_sensors(&cfg)
    }

    #[test]
    fn exact_tour_is_optimal_on_a_square() {
        // Corners of a square with the origin as a corner: the optimum is the perimeter.
        let pts = [[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]];
        let (order, len) = exact_tour(&pts).unwrap();
        assert!((len - 4.0).abs() < 1e-12, "{order:?} {len}");
        assert!(exact_tour(&[[0.0, 0.0]; 10]).is_none());
    }

    #[test]
    fn order_crossover_is_a_permutation() {
        let c = order_crossover(&[0, 1, 2, 3, 4, 5], &[5, 3, 1, 0, 4, 2], 1, 3);
        assert_eq!(&c[1..=3], &[1, 2, 3]);
        let mut s = c.clone();
        s.sort_unstable();
        assert_eq!(s, vec![0, 1, 2, 3, 4, 5], "{c:?}");
    }

    #[test]
    fn ga_finds_the_optimum_on_small_instances() {
        for n in 6..=8 {
            for seed in 0..5u64 {
                let pts = random_points(n, 100 + seed);
                let ga = ga_tour(&pts, &GaConfig::default(), seed);
                let (_, opt) = exact_tour(&pts).unwrap();
                let len = tour_length(&pts, &ga);
                assert!(
                    (len - opt).abs() < 1e-9,
                    "n = {n}, instance seed = {}, GA seed = {seed}: GA {len} vs optimum {opt}",
                    100 + seed
                );
            }
        }
    }

    #[test]
    fn sensors_respect_box_and_separation() {
        let cfg = DeployConfig::new(6, 1);
        let s = draw_sensors(&cfg);
        assert_eq!(s, draw_sensors(&cfg), "seeded");
        for (i, p) in s.iter().enumerate() {
            assert!(p[0].abs() <= 5.0 && p[1].abs() <= 5.0);
            assert!(p[0].hypot(p[1]) >= 1.0);
            for q in &s[..i] {
                assert!((p[0] - q[0]).hypot(p[1] - q[1]) >= 1.0);
            }
        }
    }
}
