//! What the crate-building tests share: the workspace, a cargo command that reuses compiled
//! dependencies, fresh directories outside the workspace, and the test model.

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The tsov workspace root.
pub fn workspace() -> PathBuf {
    let here = Path::new(env!("CARGO_MANIFEST_DIR"));
    here.ancestors()
        .nth(2)
        .map(Path::to_path_buf)
        .unwrap_or_else(|| here.to_path_buf())
}

/// The target directory every test crate shares, under the workspace's: its compiled
/// dependencies (syn, the compiler, the runtime) are reused by every test and every run.
pub fn shared_target() -> PathBuf {
    let base = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| workspace().join("target"));
    base.join("tsov-build-tests")
}

/// A new, empty directory outside the workspace, removed when dropped.
pub struct TempDir(pub PathBuf);

impl TempDir {
    /// `<system temp>/tsov-build-<name>-<pid>`, emptied first.
    pub fn new(name: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("tsov-build-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("temp dir");
        TempDir(dir)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// `cargo <args>` in `dir`, offline, on the shared target directory, with the workspace's
/// lock file so that the dependencies resolve to the versions already compiled.
pub fn cargo(dir: &Path, args: &[&str]) -> Output {
    let lock = dir.join("Cargo.lock");
    if !lock.exists() {
        std::fs::copy(workspace().join("Cargo.lock"), &lock).expect("copy Cargo.lock");
    }
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    Command::new(cargo)
        .args(args)
        .arg("--offline")
        .current_dir(dir)
        .env("CARGO_TARGET_DIR", shared_target())
        // The test's own environment is cargo's for this package: keep none of it.
        .env_remove("CARGO_MANIFEST_DIR")
        .env_remove("CARGO_PKG_NAME")
        .env_remove("OUT_DIR")
        .env_remove("RUST_BACKTRACE")
        .output()
        .expect("cargo runs")
}

/// Text of a cargo run's stdout and stderr.
pub fn text(out: &Output) -> (String, String) {
    (
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// A unicycle driven to a target point: three states, two bounded inputs, a target.
pub const UNICYCLE: &str = r#"//! A kinematic unicycle driven to a point.

/// Kinematic unicycle.
model unicycle;

/// Target x (m).
param X_T = 1.0;
/// Target y (m).
param Y_T = 0.5;
target X_T, Y_T;

/// Position x (m).
state X;
/// Position y (m).
state Y;
/// Heading (rad).
state psi;

/// Forward speed (m/s).
input v in -0.5..=0.5;
/// Turn rate (rad/s).
input w in -1.0..=1.0;

der X = v * cos(psi);
der Y = v * sin(psi);
der psi = w;

/// Position error in x.
output ex = X - X_T;
/// Position error in y.
output ey = Y - Y_T;

horizon { N = 20, dt = 0.2, Tc = 5, integrator = rk4, substeps = 1 }

/// Drive to the target.
mode go {
    outputs { ex: 10.0, ey: 10.0 }
    inputs { v: 0.1, w: 0.1 }
    terminal { ex: 50.0, ey: 50.0 }
}

/// The one controller.
controller drive { modes go; }
"#;
