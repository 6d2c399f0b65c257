//! tsov simulation: plants, the HOV-PID baseline, the closed loop and its metrics, the paper's
//! experiments (Sect. 4.1–4.3) and their figures.
//!
//! The plants ([`plant`], [`periodic`]) and the error outputs ([`fish`]) are written by hand
//! from the paper and share no code with the generated controllers: a closed-loop run is then
//! a real test of the controller, not of the model against itself. Controllers enter through
//! the small [`FeedbackController`] trait, so the NMPC controllers generated from the specs
//! and the PID baseline are run, measured and plotted by the same code.
//!
//! Map:
//! - [`fish`]: Table 1, `V_max` (9), free deceleration (6), the error outputs (11), (12), (18);
//! - [`plant`]: the [`Plant`] trait and the averaged plant (1) + (4);
//! - [`periodic`]: the periodic tail-beat plant (3) and the `(u1, u2)` → tail-beat rule;
//! - [`open_loop`]: the averaged-vs-periodic open-loop comparison;
//! - [`pid`]: the HOV-PID baseline;
//! - [`nmpc`]: the generated and reference NMPC controllers in the closed loop, by
//!   configuration;
//! - [`estimator`]: the water-current estimator of the default configuration;
//! - [`closed_loop`]: the loop, per-step rows, metrics, trajectory CSV;
//! - [`experiments`]: the parallel sweep of Sect. 4.1–4.2 and `paper.json`;
//! - [`deploy`]: the sensor-deployment mission of Sect. 4.3 with a GA for the tour;
//! - [`figures`]: Figs. 2–6 as SVG and PNG;
//! - [`sweep`]: the seeded random-target sweep (success, time to arrive against bounds), its
//!   faults and shards;
//! - [`min_time`]: the best open-loop time to arrive of a sweep case (minimum-time OCP);
//! - [`output`]: result directories written whole (temporary directory, rename) with a
//!   `run.json` manifest;
//! - [`report`]: `tsov paper`'s outputs and `report.html`;
//! - [`robustness`]: the fault campaign's table and figure;
//! - [`progress`]: progress of the long parallel runs on stderr.
#![forbid(unsafe_code)]

pub mod closed_loop;
pub mod deploy;
pub mod ekf;
pub mod estimator;
pub mod experiments;
pub mod faults;
pub mod figures;
pub mod fish;
pub mod min_time;
pub mod nmpc;
pub mod open_loop;
pub mod output;
pub mod params;
pub mod periodic;
pub mod pid;
pub mod plant;
pub mod progress;
pub mod report;
pub mod robustness;
pub mod success;
pub mod sweep;

pub use closed_loop::{
    ControlDecision, FeedbackController, RunRecord, RunSummary, StepRow, run_closed_loop,
};
pub use experiments::{ControllerFactory, PaperResults, PlantKind, SweepConfig, paper_sweep};
pub use periodic::PeriodicPlant;
pub use pid::PidController;
pub use plant::{AveragedPlant, Plant, WaterCurrent};

use std::path::{Path, PathBuf};

/// An error writing results: which file, and why.
#[derive(Debug)]
pub enum SimError {
    /// Reading or writing a file failed.
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// Serialising JSON failed.
    Json(serde_json::Error),
    /// Drawing a figure failed.
    Figure {
        /// The figure file.
        path: PathBuf,
        /// The backend's message.
        message: String,
    },
}

impl SimError {
    pub(crate) fn io(path: &Path, source: std::io::Error) -> Self {
        SimError::Io {
            path: path.to_owned(),
            source,
        }
    }
}

impl std::fmt::Display for SimError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SimError::Io { path, source } => write!(f, "{}: {source}", path.display()),
            SimError::Json(e) => write!(f, "JSON: {e}"),
            SimError::Figure { path, message } => write!(f, "figure {}: {message}", path.display()),
        }
    }
}

impl std::error::Error for SimError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            SimError::Io { source, .. } => Some(source),
            SimError::Json(e) => Some(e),
            SimError::Figure { .. } => None,
        }
    }
}

impl From<serde_json::Error> for SimError {
    fn from(e: serde_json::Error) -> Self {
        SimError::Json(e)
    }
}

/// Writes `value` as pretty JSON to `path`.
pub fn write_json<T: serde::Serialize + ?Sized>(path: &Path, value: &T) -> Result<(), SimError> {
    let text = serde_json::to_string_pretty(value)?;
    std::fs::write(path, text + "\n").map_err(|e| SimError::io(path, e))
}

/// Creates `dir` (and parents) if needed.
pub fn ensure_dir(dir: &Path) -> Result<(), SimError> {
    std::fs::create_dir_all(dir).map_err(|e| SimError::io(dir, e))
}

/// `text` for an error message: at most 64 characters, with `…` when cut (arguments can be
/// arbitrarily long).
pub fn short(text: &str) -> String {
    const MAX: usize = 64;
    if text.chars().count() <= MAX {
        text.to_owned()
    } else {
        let mut s: String = text.chars().take(MAX).collect();
        s.push('…');
        s
    }
}
