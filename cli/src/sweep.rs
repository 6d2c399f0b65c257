//! `tsov sweep`: the seeded random-target sweep (`tsov_fish::sweep`), written as
//! `DIR/sweep.json` and `DIR/sweep_targets.{svg,png}`, with the summary printed as JSON.

use std::path::PathBuf;

use clap::Args;
use serde_json::json;
use tsov_fish::nmpc::{self, Config};
use tsov_fish::sweep::{SweepSpec, run_sweep};

use crate::commands::{CliError, ConfigArg, PlantArg, print_out};

/// Arguments of `tsov sweep`.
#[derive(Args, Debug)]
pub struct SweepArgs {
    /// Refused: this command is specific to the robotic fish study (a clear message instead
    /// of clap's "unexpected argument").
    #[arg(long, hide = true, value_name = "FILE")]
    pub spec: Option<std::path::PathBuf>,
    /// Number of random cases.
    #[arg(long, default_value_t = 500)]
    pub cases: usize,
    /// Seed of the cases (targets, start headings, current directions).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Plant.
    #[arg(long, value_enum, default_value = "averaged")]
    pub plant: PlantArg,
    /// Speed of a constant water current (m/s), in a random direction per case.
    #[arg(long, default_value_t = 0.0)]
    pub current: f64,
    /// Factor on the duration rule (1: 100 s up to 5 m, +30 s per metre beyond).
    #[arg(long, default_value_t = 1.0)]
    pub duration_scale: f64,
    /// Problem configuration.
    #[arg(long, value_enum, default_value = "default")]
    pub config: ConfigArg,
    /// Controller (`tsov`, `hov`, `vov`, `pe`, `pcpe`, `hov-pid`).
    #[arg(long, default_value = "tsov")]
    pub controller: String,
    /// Override a spec parameter, `NAME=VALUE` (repeatable; for tuning experiments).
    #[arg(long = "param", value_name = "NAME=VALUE")]
    pub params: Vec<String>,
    /// Compute the best open-loop time to arrive (a minimum-time OCP per case, a few
    /// seconds each) for only the first `K` cases; 0 skips it. Default: every case.
    #[arg(long, value_name = "K")]
    pub min_time_cases: Option<usize>,
    /// Output directory.
    #[arg(long, default_value = "out/sweep")]
    pub out: PathBuf,
}

/// Parses `NAME=VALUE` overrides.
pub fn parse_params(items: &[String]) -> Result<Vec<(String, f64)>, CliError> {
    items
        .iter()
        .map(|s| {
            let (n, v) = s.split_once('=').ok_or_else(|| {
                CliError::Usage(format!("--param: expected NAME=VALUE, got `{s}`"))
            })?;
            let v: f64 = v
                .trim()
                .parse()
                .map_err(|_| CliError::Usage(format!("--param: `{v}` in `{s}` is not a number")))?;
            if !v.is_finite() {
                return Err(CliError::Usage(format!("--param: `{s}` is not finite")));
            }
            Ok((n.trim().to_owned(), v))
        })
        .collect()
}

/// `tsov sweep`.
pub fn sweep_cmd(a: &SweepArgs) -> Result<(), CliError> {
    crate::commands::fish_only("sweep", a.spec.is_some())?;
    if a.cases == 0 {
        return Err(CliError::Usage("--cases: must be at least 1".into()));
    }
    if !(a.current.is_finite() && a.current >= 0.0) {
        return Err(CliError::Usage(
            "--current: must be a non-negative speed (m/s)".into(),
        ));
    }
    if !(a.duration_scale.is_finite() && a.duration_scale > 0.0) {
        return Err(CliError::Usage("--duration-scale: must be positive".into()));
    }
    let config: Config = a.config.into();
    let params = parse_params(&a.params)?;
    let factory = nmpc::factory_with_params(&a.controller, config, &params)
        .map_err(|e| CliError::Usage(e.0))?;
    let mut spec = SweepSpec::new(a.cases, a.seed);
    spec.plant = a.plant.into();
    spec.current_speed_mps = a.current;
    spec.duration_scale = a.duration_scale;
    if let Some(k) = a.min_time_cases {
        spec.min_time_cases = k;
    }
    spec.progress = true;
    let results = run_sweep(&factory, config.name(), &spec);
    let written = results
        .write(&a.out)
        .map_err(|e| CliError::Run(e.to_string()))?;
    eprintln!("wrote {} files under {}", written.len(), a.out.display());
    let text = serde_json::to_string_pretty(&json!({
        "config": config.name(),
        "params": params.iter().map(|(n, v)| format!("{n}={v}")).collect::<Vec<_>>(),
        "summary": results.summary,
    }))
    .map_err(|e| CliError::Run(e.to_string()))?;
    print_out(&text)
}
