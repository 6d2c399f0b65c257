//! The build API as an embedder uses it: a fresh crate outside the workspace whose build
//! script calls `tsov_build::compile`, built and run with `cargo run`.
//!
//! The crate depends on this workspace's `tsov-build` and `tsov-runtime` by path and builds
//! offline on a target directory shared by these tests (`common::shared_target`), so only the
//! first run compiles the dependencies.

mod common;

use std::path::Path;

use common::{TempDir, UNICYCLE, cargo, text, workspace};

/// Writes the embedder's crate into `dir`, with `spec` as `model/unicycle.nmpc`.
fn write_crate(dir: &Path, spec: &str) {
    let ws = workspace();
    let manifest = format!(
        r#"[package]
name = "unicycle-app"
version = "0.1.0"
edition = "2024"
publish = false

[dependencies]
tsov-build = {{ path = "{build}" }}
tsov-runtime = {{ path = "{runtime}" }}
libm = "0.2"

[build-dependencies]
tsov-build = {{ path = "{build}" }}

[workspace]
"#,
        build = ws.join("codegen/build").display(),
        runtime = ws.join("runtime").display(),
    );
    let build_rs = "fn main() {\n    tsov_build::compile(\"model/unicycle.nmpc\");\n}\n";
    // A closed loop on the model's own dynamics: RK4 over `Model::dynamics`, ten substeps
    // per control interval.
    let main_rs = r#"tsov_build::include_model!(unicycle);

use tsov_runtime::Model as _;

fn rk4(x: &mut [f64; unicycle::NX], u: &[f64; unicycle::NU], p: &[f64; unicycle::NP], h: f64) {
    let m = unicycle::Model;
    let (mut k1, mut k2, mut k3, mut k4) = ([0.0; 3], [0.0; 3], [0.0; 3], [0.0; 3]);
    let at = |k: &[f64; 3], a: f64| core::array::from_fn(|i| x[i] + a * k[i]);
    m.dynamics(x, u, p, &mut k1);
    m.dynamics(&at(&k1, 0.5 * h), u, p, &mut k2);
    m.dynamics(&at(&k2, 0.5 * h), u, p, &mut k3);
    m.dynamics(&at(&k3, h), u, p, &mut k4);
    for i in 0..unicycle::NX {
        x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
}

fn main() {
    let mut controller = unicycle::Controller::new();
    controller.set_target(1.0, 0.5).expect("a finite target");
    let p = *controller.params();
    let mut x = [0.0; unicycle::NX];
    for _ in 0..150 {
        let step = controller.step(&x).expect("a finite state");
        for _ in 0..10 {
            rk4(&mut x, &step.u, &p, unicycle::DT / 10.0);
        }
    }
    println!("spec {}", unicycle::SPEC_PATH);
    println!("final {:.4} {:.4} {:.4}", x[0], x[1], x[2]);
}
"#;
    std::fs::create_dir_all(dir.join("model")).unwrap();
    std::fs::create_dir_all(dir.join("src")).unwrap();
    std::fs::write(dir.join("Cargo.toml"), manifest).unwrap();
    std::fs::write(dir.join("build.rs"), build_rs).unwrap();
    std::fs::write(dir.join("src/main.rs"), main_rs).unwrap();
    std::fs::write(dir.join("model/unicycle.nmpc"), spec).unwrap();
}

#[test]
fn an_embedder_crate_compiles_its_spec_and_reaches_the_target() {
    let tmp = TempDir::new("app");
    write_crate(&tmp.0, UNICYCLE);
    let out = cargo(&tmp.0, &["run", "--quiet"]);
    let (stdout, stderr) = text(&out);
    assert!(out.status.success(), "cargo run failed:\n{stderr}");
    // The module names the spec as the build script wrote it, relative to the crate.
    assert!(stdout.contains("spec model/unicycle.nmpc\n"), "{stdout}");
    let last = stdout
        .lines()
        .find_map(|l| l.strip_prefix("final "))
        .unwrap_or_else(|| panic!("no final state in\n{stdout}"));
    let x: Vec<f64> = last.split(' ').map(|v| v.parse().unwrap()).collect();
    let miss = (x[0] - 1.0).hypot(x[1] - 0.5);
    assert!(
        miss < 0.05,
        "final position {x:?} misses (1, 0.5) by {miss}"
    );
}

#[test]
fn a_broken_spec_fails_the_build_with_its_position_and_no_panic() {
    let tmp = TempDir::new("broken");
    // `der psi` uses a name the spec does not define, at column 11 of its line.
    let broken = UNICYCLE.replace("der psi = w;", "der psi = omega;");
    let line = 1 + broken[..broken.find("der psi").unwrap()]
        .matches('\n')
        .count();
    write_crate(&tmp.0, &broken);
    let out = cargo(&tmp.0, &["build"]);
    let (_, stderr) = text(&out);
    assert!(!out.status.success(), "the build succeeded:\n{stderr}");
    let at = format!("model/unicycle.nmpc:{line}:11: error:");
    assert!(stderr.contains(&at), "no `{at}` in:\n{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(!stderr.contains("RUST_BACKTRACE"), "{stderr}");
}
