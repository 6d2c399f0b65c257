//! The paper's closed-loop experiments (Sect. 4.1–4.2): every controller toward every target,
//! in parallel, with `paper.json` and trajectory CSVs.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::closed_loop::{FeedbackController, RunRecord, RunSummary, run_closed_loop};
use crate::params::PlantParams;
use crate::periodic::{PeriodicPlant, TailScaling};
use crate::pid::PidController;
use crate::plant::{AveragedPlant, Plant, WaterCurrent};
use crate::progress::Progress;
use crate::{SimError, ensure_dir, write_json};

/// The eight targets of Sect. 4.1, in the paper's order (defined next to the generated
/// controllers, so the firmware shares the list).
pub use tsov_generated::PAPER_TARGETS;

/// The function type a [`ControllerFactory`] holds.
pub type MakeController = dyn Fn() -> Box<dyn FeedbackController + Send> + Send + Sync;

/// A named way to make fresh controllers, one per run (runs happen on several threads).
#[derive(Clone)]
pub struct ControllerFactory {
    /// The controller's name in records and figures.
    pub name: String,
    make: Arc<MakeController>,
}

impl ControllerFactory {
    /// A factory named `name` calling `make` for each run.
    pub fn new(
        name: impl Into<String>,
        make: impl Fn() -> Box<dyn FeedbackController + Send> + Send + Sync + 'static,
    ) -> Self {
        ControllerFactory {
            name: name.into(),
            make: Arc::new(make),
        }
    }

    /// The HOV-PID baseline.
    pub fn pid() -> Self {
        Self::new("hov-pid", || Box::new(PidController::new()))
    }

    /// A fresh controller.
    pub fn build(&self) -> Box<dyn FeedbackController + Send> {
        (self.make)()
    }
}

impl std::fmt::Debug for ControllerFactory {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ControllerFactory")
            .field("name", &self.name)
            .finish_non_exhaustive()
    }
}

/// Which plant a run uses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PlantKind {
    /// [`AveragedPlant`]: (1) + (4), RK4 at 0.01 s.
    #[default]
    Averaged,
    /// [`PeriodicPlant`] with [`TailScaling::MeanOnly`]: (3) with the tail beat, its
    /// oscillation that of (3) and its beat means those of (4); RK4 at 0.005 s.
    Periodic,
    /// [`PeriodicPlant`] with [`TailScaling::Whole`]: the whole tail terms of (3) scaled by
    /// `K_force`/`K_moment`, a stress test whose beat average is not (4).
    PeriodicWhole,
}

impl PlantKind {
    /// A fresh plant of this kind with the given current and Table 1.
    pub fn make(self, current: WaterCurrent) -> Box<dyn Plant + Send> {
        self.make_with(current, PlantParams::TABLE1)
    }

    /// A fresh plant of this kind with the given current and physical parameters.
    pub fn make_with(self, current: WaterCurrent, params: PlantParams) -> Box<dyn Plant + Send> {
        match self {
            PlantKind::Averaged => Box::new(
                AveragedPlant::new()
                    .with_current(current)
                    .with_params(params),
            ),
            PlantKind::Periodic => Box::new(
                PeriodicPlant::new()
                    .with_current(current)
                    .with_scaling(TailScaling::MeanOnly)
                    .with_params(params),
            ),
            PlantKind::PeriodicWhole => Box::new(
                PeriodicPlant::new()
                    .with_current(current)
                    .with_scaling(TailScaling::Whole)
                    .with_params(params),
            ),
        }
    }
}

impl std::str::FromStr for PlantKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "averaged" => Ok(PlantKind::Averaged),
            // `periodic-mean`: an alias of `periodic` (the mean-only scaling).
            "periodic" | "periodic-mean" => Ok(PlantKind::Periodic),
            "periodic-whole" => Ok(PlantKind::PeriodicWhole),
            other => Err(format!(
                "unknown plant `{other}` (expected `averaged`, `periodic` or `periodic-whole`)"
            )),
        }
    }
}

/// The configuration of a sweep (every run shares it).
#[derive(Clone, Debug, Serialize)]
pub struct SweepConfig {
    /// Plant.
    pub plant: PlantKind,
    /// Water current.
    pub current: WaterCurrent,
    /// Start state (the paper: at rest at the origin, heading 0).
    pub start: [f64; 6],
    /// Simulated time per run (s).
    pub duration_s: f64,
    /// Control period (s).
    pub control_period_s: f64,
    /// Measurement noise (see [`run_closed_loop`]).
    pub noise_sigma: f64,
    /// Base seed; run `i` (in controller-major order) uses `seed + i`.
    pub seed: u64,
    /// Draw a progress bar on stderr.
    #[serde(skip)]
    pub progress: bool,
}

impl SweepConfig {
    /// Sect. 4.1: averaged plant, at rest at the origin, 100 s, 1 s period, no noise.
    pub fn paper() -> Self {
        SweepConfig {
            plant: PlantKind::Averaged,
            current: WaterCurrent::default(),
            start: [0.0; 6],
            duration_s: 100.0,
            control_period_s: 1.0,
            noise_sigma: 0.0,
            seed: 0,
            progress: true,
        }
    }
}

/// Per-controller statistics over the targets.
#[derive(Clone, Debug, Serialize)]
pub struct ControllerStats {
    /// Controller name.
    pub controller: String,
    /// Number of runs (targets).
    pub runs: usize,
    /// Runs with `success`.
    pub success_count: usize,
    /// Median terminal error over the runs (m).
    pub median_terminal_error_m: f64,
    /// Mean path length over the runs (m).
    pub mean_path_length_m: f64,
    /// Mean converged fraction over the runs.
    pub mean_converged_fraction: f64,
}

/// The results of a sweep; `paper.json` is its serialisation (the full runs are skipped).
#[derive(Clone, Debug, Serialize)]
pub struct PaperResults {
    /// The configuration.
    pub config: SweepConfig,
    /// Targets in order.
    pub targets: Vec<[f64; 2]>,
    /// Controller names in order.
    pub controller_names: Vec<String>,
    /// One record per controller and target (controller-major).
    pub records: Vec<RunSummary>,
    /// One entry per controller.
    pub controllers: Vec<ControllerStats>,
    /// Wall time of the sweep (s).
    pub wall_time_s: f64,
    /// The full runs, parallel to `records` (not in the JSON; CSVs and figures use them).
    #[serde(skip)]
    pub runs: Vec<RunRecord>,
}

/// The median of `values` (mean of the middle two for an even count; NaN for none).
pub fn median(values: &[f64]) -> f64 {
    let mut v: Vec<f64> = values.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    match n {
        0 => f64::NAN,
        _ if n % 2 == 1 => v[n / 2],
        _ => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
}

/// Runs every (controller, target) pair of the sweep in parallel (rayon), with a progress
/// bar on stderr when `config.progress`.
pub fn paper_sweep(
    controllers: &[ControllerFactory],
    targets: &[[f64; 2]],
    config: &SweepConfig,
) -> PaperResults {
    let started = std::time::Instant::now();
    let jobs: Vec<(usize, &ControllerFactory, [f64; 2])> = controllers
        .iter()
        .flat_map(|c| targets.iter().map(move |&t| (c, t)))
        .enumerate()
        .map(|(i, (c, t))| (i, c, t))
        .collect();
    let bar = Progress::new(config.progress, "runs", "runs", jobs.len());
    let runs: Vec<RunRecord> = jobs
        .par_iter()
        .map(|&(i, factory, target)| {
            let mut controller = factory.build();
            let mut plant = config.plant.make(config.current);
            let mut rec = run_closed_loop(
                controller.as_mut(),
                plant.as_mut(),
                target,
                config.start,
                config.duration_s,
                config.control_period_s,
                config.noise_sigma,
                config.seed.wrapping_add(i as u64),
            );
            // The factory's name is the one the sweep reports under.
            rec.summary.controller.clone_from(&factory.name);
            bar.inc(Some(format!(
                "{} → ({}, {})",
                factory.name, target[0], target[1]
            )));
            rec
        })
        .collect();
    bar.finish();
    let names: Vec<String> = controllers.iter().map(|c| c.name.clone()).collect();
    let mut results = PaperResults::from_runs(config.clone(), targets.to_vec(), names, runs);
    results.wall_time_s = started.elapsed().as_secs_f64();
    results
}

/// The file stem of a run's outputs: `{controller}_{x}_{y}` with `m` for a minus sign
/// (`tsov_4_m4`).
pub fn run_stem(controller: &str, target: [f64; 2]) -> String {
    let f = |v: f64| {
        let s = format!("{v}");
        s.replace('-', "m").replace('.', "p")
    };
    format!("{controller}_{}_{}", f(target[0]), f(target[1]))
}

impl PaperResults {
    /// Results from runs made elsewhere (e.g. one `tsov sim` run), with the per-controller
    /// statistics over `controller_names`; `wall_time_s` is 0.
    pub fn from_runs(
        config: SweepConfig,
        targets: Vec<[f64; 2]>,
        controller_names: Vec<String>,
        runs: Vec<RunRecord>,
    ) -> Self {
        let records: Vec<RunSummary> = runs.iter().map(|r| r.summary.clone()).collect();
        let controllers = controller_names
            .iter()
            .map(|name| {
                let mine: Vec<&RunSummary> =
                    records.iter().filter(|r| &r.controller == name).collect();
                let n = mine.len().max(1) as f64;
                ControllerStats {
                    controller: name.clone(),
                    runs: mine.len(),
                    success_count: mine.iter().filter(|r| r.success).count(),
                    median_terminal_error_m: median(
                        &mine.iter().map(|r| r.terminal_error_m).collect::<Vec<_>>(),
                    ),
                    mean_path_length_m: mine.iter().map(|r| r.path_length_m).sum::<f64>() / n,
                    mean_converged_fraction: mine.iter().map(|r| r.converged_fraction).sum::<f64>()
                        / n,
                }
            })
            .collect();
        PaperResults {
            config,
            targets,
            controller_names,
            records,
            controllers,
            wall_time_s: 0.0,
            runs,
        }
    }

    /// The run of `controller` toward `target`, if it is in the sweep.
    pub fn run(&self, controller: &str, target: [f64; 2]) -> Option<&RunRecord> {
        self.runs
            .iter()
            .find(|r| r.summary.controller == controller && r.summary.target == target)
    }

    /// The runs of `controller` in target order.
    pub fn runs_of(&self, controller: &str) -> Vec<&RunRecord> {
        self.runs
            .iter()
            .filter(|r| r.summary.controller == controller)
            .collect()
    }

    /// Writes `dir/paper.json` and `dir/trajectories/{stem}.csv` per run; returns the paths.
    pub fn write(&self, dir: &Path) -> Result<Vec<PathBuf>, SimError> {
        ensure_dir(dir)?;
        let mut written = Vec::new();
        let json = dir.join("paper.json");
        write_json(&json, self)?;
        written.push(json);
        let traj = dir.join("trajectories");
        ensure_dir(&traj)?;
        for r in &self.runs {
            let path = traj.join(format!(
                "{}.csv",
                run_stem(&r.summary.controller, r.summary.target)
            ));
            r.write_csv(&path)?;
            written.push(path);
        }
        Ok(written)
    }

    /// A text table of terminal errors (m) per controller (rows) and target (columns), with
    /// the success count and median.
    pub fn terminal_error_table(&self) -> String {
        let mut s = format!("{:<10}", "controller");
        for t in &self.targets {
            s.push_str(&format!(" {:>9}", format!("({},{})", t[0], t[1])));
        }
        s.push_str(&format!(" {:>7} {:>8}\n", "success", "median"));
        for c in &self.controllers {
            s.push_str(&format!("{:<10}", c.controller));
            for t in &self.targets {
                match self
                    .records
                    .iter()
                    .find(|r| r.controller == c.controller && r.target == *t)
                {
                    Some(r) => s.push_str(&format!(" {:>9.3}", r.terminal_error_m)),
                    None => s.push_str(&format!(" {:>9}", "-")),
                }
            }
            s.push_str(&format!(
                " {:>4}/{:<2} {:>8.3}\n",
                c.success_count, c.runs, c.median_terminal_error_m
            ));
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_odd_even() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]), 2.5);
        assert!(median(&[]).is_nan());
    }

    #[test]
    fn stems() {
        assert_eq!(run_stem("tsov", [4.0, -4.0]), "tsov_4_m4");
        assert_eq!(run_stem("hov-pid", [0.5, 0.0]), "hov-pid_0p5_0");
    }

    #[test]
    fn sweep_is_deterministic_and_ordered() {
        let mut cfg = SweepConfig::paper();
        cfg.duration_s = 10.0;
        cfg.progress = false;
        let f = [ControllerFactory::pid()];
        let a = paper_sweep(&f, &PAPER_TARGETS[..3], &cfg);
        let b = paper_sweep(&f, &PAPER_TARGETS[..3], &cfg);
        assert_eq!(a.records.len(), 3);
        for (x, y) in a.records.iter().zip(&b.records) {
            assert_eq!(x.target, y.target);
            assert_eq!(x.final_state, y.final_state);
        }
        assert_eq!(a.records[1].target, [4.0, -4.0]);
    }
}
