//! `tsov sweep` and `tsov merge`: the seeded random-target sweep (`tsov_fish::sweep`), with
//! plant-side faults and shards, written as `DIR/sweep.json`, `DIR/timing.json`,
//! `DIR/sweep_targets.{svg,png}` and `DIR/run.json`, with the summary printed as JSON.

use std::path::PathBuf;

use clap::Args;
use serde_json::json;
use tsov_fish::nmpc::Config;
use tsov_fish::sweep::{Shard, SweepResults, SweepSpec, SweepTiming, merge, run_sweep};
use tsov_runtime::Policy;

use crate::args::{self, Low, MAX_CASES, MAX_CURRENT_MPS, MAX_DURATION_SCALE};
use crate::commands::{CliError, ConfigArg, PlantArg, print_out};
use crate::faults::{FaultArgs, commit_out, prepare_out};

/// Arguments of `tsov sweep`.
#[derive(Args, Debug)]
pub struct SweepArgs {
    /// Refused: this command is specific to the robotic fish study (a clear message instead
    /// of clap's "unexpected argument").
    #[arg(long, hide = true, value_name = "FILE")]
    pub spec: Option<std::path::PathBuf>,
    /// Number of random cases, from 1 to 100000.
    #[arg(long, allow_negative_numbers = true, default_value_t = 500,
          value_parser = args::count(1, MAX_CASES))]
    pub cases: usize,
    /// Seed of the cases (targets, start headings, current directions) and of each case's
    /// faults.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Plant.
    #[arg(long, value_enum, default_value = "averaged")]
    pub plant: PlantArg,
    /// Speed of a constant water current, in [0, 10] m/s, in a random direction per case.
    #[arg(long, allow_negative_numbers = true, default_value_t = 0.0,
          value_parser = args::real(0.0, Low::Closed, MAX_CURRENT_MPS, "m/s"))]
    pub current: f64,
    /// Factor on the duration rule (1: 100 s up to 5 m, +30 s per metre beyond), in (0, 100].
    #[arg(long, allow_negative_numbers = true, default_value_t = 1.0,
          value_parser = args::real(0.0, Low::Open, MAX_DURATION_SCALE, ""))]
    pub duration_scale: f64,
    /// Problem configuration.
    #[arg(long, value_enum, default_value = "default")]
    pub config: ConfigArg,
    /// Controller (`tsov`, `hov`, `vov`, `pe`, `pcpe`, `hov-pid`).
    #[arg(long, default_value = "tsov")]
    pub controller: String,
    /// Override a spec parameter of the controller, `NAME=VALUE` (repeatable; for tuning
    /// experiments; the plant is unchanged).
    #[arg(long = "param", value_name = "NAME=VALUE")]
    pub params: Vec<String>,
    /// Plant-side faults.
    #[command(flatten)]
    pub faults: FaultArgs,
    /// Compute the best open-loop time to arrive (a minimum-time OCP per case, a few
    /// seconds each) for only the first `K` cases (0 to 100000); 0 skips it. Default: every
    /// case. Only for the nominal plant in still water.
    #[arg(long, allow_negative_numbers = true, value_name = "K",
          value_parser = args::count(0, MAX_CASES))]
    pub min_time_cases: Option<usize>,
    /// Run only the cases whose index is K modulo N (`K/N`, 0 <= K < N); `tsov merge`
    /// combines the shards' directories into the unsharded result.
    #[arg(long, value_name = "K/N", value_parser = Shard::parse)]
    pub shard: Option<Shard>,
    /// Solver policy of a generated controller: `converged` (a converged SQP solve per
    /// period), `rti` or `realtime:N` (the real-time policy with N preparation iterations,
    /// through `step`).
    #[arg(long, default_value = "converged")]
    pub policy: String,
    /// The state estimator between the measurement and the controller. `ekf` measures
    /// position and heading only (with the `--noise` level as its measurement noise).
    #[arg(long, value_enum, default_value = "none")]
    pub estimator: crate::commands::EstimatorArg,
    /// Output directory (absent, empty, or with --force an earlier tsov run's).
    #[arg(long, default_value = "out/sweep")]
    pub out: PathBuf,
    /// Replace an earlier tsov run's output directory.
    #[arg(long)]
    pub force: bool,
}

/// Arguments of `tsov merge`.
#[derive(Args, Debug)]
pub struct MergeArgs {
    /// The shards' output directories (each holds the `sweep.json` of one `--shard K/N`).
    #[arg(required = true, value_name = "DIR")]
    pub dirs: Vec<PathBuf>,
    /// Output directory of the merged sweep.
    #[arg(long)]
    pub out: PathBuf,
    /// Replace an earlier tsov run's output directory.
    #[arg(long)]
    pub force: bool,
}

/// Parses `NAME=VALUE` overrides: finite values of magnitude at most
/// [`args::MAX_PARAM`].
pub fn parse_params(items: &[String]) -> Result<Vec<(String, f64)>, CliError> {
    items
        .iter()
        .map(|s| args::name_value(s).map_err(|e| CliError::Usage(format!("--param: {e}"))))
        .collect()
}

/// `tsov sweep`.
pub fn sweep_cmd(a: &SweepArgs) -> Result<(), CliError> {
    crate::commands::fish_only("sweep", a.spec.is_some())?;
    let config: Config = a.config.into();
    let faults = a.faults.faults()?;
    let params = parse_params(&a.params)?;
    let policy = Policy::from_name(&a.policy).ok_or_else(|| {
        CliError::Usage(format!(
            "--policy: `{}` is not `converged`, `rti` or `realtime:N`",
            a.policy
        ))
    })?;
    let factory = crate::commands::factory_for(
        &a.controller,
        config,
        &params,
        policy,
        a.estimator,
        faults.noise_sigma,
    )?;
    let out = prepare_out(&a.out, a.force)?;
    let mut spec = SweepSpec::new(a.cases, a.seed);
    spec.plant = a.plant.into();
    spec.current_speed_mps = a.current;
    spec.duration_scale = a.duration_scale;
    spec.faults = faults;
    spec.shard = a.shard;
    if let Some(k) = a.min_time_cases {
        spec.min_time_cases = k;
    }
    spec.progress = true;
    let results = run_sweep(&factory, config.name(), &spec);
    finish(&results, out, a.seed, &params, Some(&a.policy))
}

/// Writes `results` into `out`, moves it into place and prints the summary.
fn finish(
    results: &SweepResults,
    out: tsov_fish::output::OutputDir,
    seed: u64,
    params: &[(String, f64)],
    policy: Option<&str>,
) -> Result<(), CliError> {
    let written = results
        .write(out.path())
        .map_err(|e| CliError::Run(e.to_string()))?;
    let dir = commit_out(out, Some(seed))?;
    eprintln!("wrote {} files under {}", written.len() + 1, dir.display());
    let text = serde_json::to_string_pretty(&json!({
        "config": results.config,
        "policy": policy,
        "params": params.iter().map(|(n, v)| format!("{n}={v}")).collect::<Vec<_>>(),
        "shard": results.spec.shard.map(|s| s.to_string()),
        "summary": results.summary,
    }))
    .map_err(|e| CliError::Run(e.to_string()))?;
    print_out(&text)
}

/// Reads one shard's `sweep.json` and `timing.json`.
fn read_part(dir: &std::path::Path) -> Result<SweepResults, CliError> {
    let path = dir.join("sweep.json");
    let text = std::fs::read_to_string(&path)
        .map_err(|e| CliError::Usage(format!("{}: {e}", path.display())))?;
    let mut part: SweepResults = serde_json::from_str(&text)
        .map_err(|e| CliError::Usage(format!("{}: not a tsov sweep.json: {e}", path.display())))?;
    let timing = dir.join("timing.json");
    if let Ok(t) = std::fs::read_to_string(&timing) {
        part.timing = serde_json::from_str::<SweepTiming>(&t).map_err(|e| {
            CliError::Usage(format!("{}: not a tsov timing.json: {e}", timing.display()))
        })?;
    }
    Ok(part)
}

/// `tsov merge`.
pub fn merge_cmd(a: &MergeArgs) -> Result<(), CliError> {
    let out = prepare_out(&a.out, a.force)?;
    let mut manifests = Vec::new();
    let mut parts = Vec::new();
    for d in &a.dirs {
        parts.push(read_part(d)?);
        let m = std::fs::read_to_string(d.join(tsov_fish::output::MANIFEST))
            .ok()
            .and_then(|t| serde_json::from_str::<tsov_fish::output::Manifest>(&t).ok());
        manifests.push((d, m));
    }
    // Shards of one sweep come from one build: the same version and specs.
    let mut reference: Option<(&PathBuf, tsov_fish::output::Manifest)> = None;
    for (d, m) in manifests {
        let Some(m) = m else { continue };
        match &reference {
            Some((d0, m0)) if m0.version != m.version || m0.specs != m.specs => {
                return Err(CliError::Usage(format!(
                    "{} and {} were written by different tsov builds (version or spec hashes \
                     differ): their cases are not one sweep",
                    d0.display(),
                    d.display()
                )));
            }
            Some(_) => {}
            None => reference = Some((d, m)),
        }
    }
    let merged = merge(parts).map_err(|e| CliError::Usage(e.to_string()))?;
    let seed = merged.spec.seed;
    finish(&merged, out, seed, &[], None)
}
