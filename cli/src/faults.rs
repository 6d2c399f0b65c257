//! The plant-side fault options shared by `sim` and `sweep` (`tsov_fish::faults`), and the
//! output-directory options of every command that writes results.

use std::path::{Path, PathBuf};

use clap::Args;
use tsov_fish::faults::{Faults, MAX_DELAY_S, MAX_MISMATCH, MAX_NOISE};
use tsov_fish::output::{Manifest, OutputDir};

use crate::args::{self, Low};
use crate::commands::CliError;

/// Plant-side faults of the fish, independent of the controller's spec (none by default).
#[derive(Args, Debug, Clone)]
pub struct FaultArgs {
    /// Set a plant parameter of Table 1, `NAME=VALUE` (repeatable; `m_b`, `m_ax`, `m_ay`,
    /// `Lambda_b`, `Lambda_az`, `K_x`, `K_y`, `K_tau`, `K_t`, `K_force`, `K_moment`, `r_bt`,
    /// `L`). The controller keeps its spec's values.
    #[arg(long = "plant-param", value_name = "NAME=VALUE", value_parser = args::name_value)]
    pub plant_params: Vec<(String, f64)>,
    /// Relative mismatch of every plant parameter, in [0, 0.9]: each is scaled by its own
    /// factor 1 + δ, δ uniform in [−REL, REL], drawn from the run's seed (0.2: ±20 %).
    #[arg(long, allow_negative_numbers = true, value_name = "REL",
          value_parser = args::real(0.0, Low::Closed, MAX_MISMATCH, ""))]
    pub plant_mismatch: Option<f64>,
    /// Measurement-noise standard deviation, in [0, 10] (m on the position, rad on the
    /// heading; the velocities get a tenth; default 0).
    #[arg(long, allow_negative_numbers = true, value_name = "SIGMA",
          value_parser = args::real(0.0, Low::Closed, MAX_NOISE, "m"))]
    pub noise: Option<f64>,
    /// Measurement delay, in [0, 60] s: the controller sees the state of DELAY seconds ago
    /// (on the plant's 0.1 s sample grid).
    #[arg(long, allow_negative_numbers = true, value_name = "SECONDS",
          value_parser = args::real(0.0, Low::Closed, MAX_DELAY_S, "s"))]
    pub delay: Option<f64>,
    /// The actuator delivers at most this fraction of the spec's input bounds, in (0, 1]
    /// (u1 ≤ F·0.5, |u2| ≤ F·0.2; default 1).
    #[arg(long, allow_negative_numbers = true, value_name = "F",
          value_parser = args::real(0.0, Low::Open, 1.0, ""))]
    pub actuator_limit: Option<f64>,
    /// Probability that a measurement is lost, in [0, 1): the controller is then given the
    /// last measurement again.
    #[arg(long, allow_negative_numbers = true, value_name = "P", value_parser = args::rate)]
    pub drop_rate: Option<f64>,
}

impl FaultArgs {
    /// The faults, checked (unknown plant parameters, values of the wrong sign).
    pub fn faults(&self) -> Result<Faults, CliError> {
        let none = Faults::default();
        let f = Faults {
            plant_params: self.plant_params.clone(),
            mismatch: self.plant_mismatch.unwrap_or(none.mismatch),
            noise_sigma: self.noise.unwrap_or(none.noise_sigma),
            delay_s: self.delay.unwrap_or(none.delay_s),
            actuator_limit: self.actuator_limit.unwrap_or(none.actuator_limit),
            drop_rate: self.drop_rate.unwrap_or(none.drop_rate),
        };
        f.validate()
            .map_err(|e| CliError::Usage(format!("--plant-param: {e}")))?;
        Ok(f)
    }

    /// The options given, as `(name, given)` pairs (for commands that refuse them).
    pub fn given(&self) -> [(&'static str, bool); 6] {
        [
            ("--plant-param", !self.plant_params.is_empty()),
            ("--plant-mismatch", self.plant_mismatch.is_some()),
            ("--noise", self.noise.is_some()),
            ("--delay", self.delay.is_some()),
            ("--actuator-limit", self.actuator_limit.is_some()),
            ("--drop-rate", self.drop_rate.is_some()),
        ]
    }
}

/// Checks `--out` before any work (see `tsov_fish::output`) and returns the directory the
/// run writes into.
pub fn prepare_out(path: &Path, force: bool) -> Result<OutputDir, CliError> {
    OutputDir::prepare(path, force).map_err(|e| CliError::Usage(format!("--out: {e}")))
}

/// Writes the manifest and moves the run's directory into place.
pub fn commit_out(out: OutputDir, seed: Option<u64>) -> Result<PathBuf, CliError> {
    out.commit(Manifest::new(seed))
        .map_err(|e| CliError::Run(e.to_string()))
}
