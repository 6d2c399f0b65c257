//! The C front through the build API and `tsov gen --crate --c-api`: a C library built by
//! cargo, linked by the system C compiler into a C program that drives the unicycle to its
//! target through the header, and (when the target is installed) the same library for
//! `thumbv7em-none-eabihf`; and the fish estimation spec's extended Kalman filter from C.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use common::{TempDir, UNICYCLE, cargo, shared_target, text, workspace};

/// A C program: the unicycle from rest to the target (1, 0.5) through the C API, with the
/// model's own dynamics (explicit Euler, ten substeps) as the plant; prints the final
/// position, or the first error.
const APP_C: &str = r#"#include <stdio.h>
#include "tsov_unicycle.h"

static _Alignas(TSOV_UNICYCLE_ALIGN) unsigned char memory[1 << 16];

int main(void) {
    tsov_unicycle *ctl;
    tsov_status s = tsov_unicycle_check_header();
    if (s == TSOV_OK) s = tsov_unicycle_init(memory, sizeof memory, &ctl);
    const double target[TSOV_UNICYCLE_NT] = {1.0, 0.5};
    if (s == TSOV_OK) s = tsov_unicycle_set_target(ctl, target, TSOV_UNICYCLE_NT);
    double p[TSOV_UNICYCLE_NP];
    if (s == TSOV_OK) s = tsov_unicycle_get_params(ctl, p, TSOV_UNICYCLE_NP);
    double x[TSOV_UNICYCLE_NX] = {0}, u[TSOV_UNICYCLE_NU], xdot[TSOV_UNICYCLE_NX];
    for (int k = 0; k < 150 && s == TSOV_OK; ++k) {
        s = tsov_unicycle_step(ctl, x, u, NULL);
        for (int j = 0; j < 10 && s == TSOV_OK; ++j) {
            s = tsov_unicycle_dynamics(x, u, p, xdot);
            for (int i = 0; i < TSOV_UNICYCLE_NX; ++i) x[i] += TSOV_UNICYCLE_DT / 10.0 * xdot[i];
        }
    }
    if (s != TSOV_OK) {
        printf("error %s\n", tsov_status_name(s));
        return 1;
    }
    printf("final %.4f %.4f\n", x[TSOV_UNICYCLE_STATE_X], x[TSOV_UNICYCLE_STATE_Y]);
    return 0;
}
"#;

/// Compiles `APP_C` against the headers in `include` and the archive `lib`, runs it and
/// checks that it reached the target.
fn run_app(dir: &Path, include: &Path, lib: &Path) {
    std::fs::write(dir.join("app.c"), APP_C).unwrap();
    let cc = std::env::var_os("CC").unwrap_or_else(|| "cc".into());
    let exe = dir.join("app");
    let out = Command::new(&cc)
        .args(["-std=c11", "-Wall", "-Wextra", "-Werror", "-I"])
        .arg(include)
        .arg(dir.join("app.c"))
        .arg(lib)
        .args(["-lm", "-lpthread", "-ldl", "-o"])
        .arg(&exe)
        .output()
        .unwrap_or_else(|e| panic!("the C compiler {cc:?} does not run: {e}"));
    assert!(out.status.success(), "cc failed:\n{}", text(&out).1);
    let out = Command::new(&exe).output().unwrap();
    let (stdout, _) = text(&out);
    assert!(out.status.success(), "the C program failed: {stdout}");
    let last = stdout
        .strip_prefix("final ")
        .unwrap_or_else(|| panic!("no final state in {stdout}"));
    let x: Vec<f64> = last
        .split_whitespace()
        .map(|v| v.parse().unwrap())
        .collect();
    let miss = (x[0] - 1.0).hypot(x[1] - 0.5);
    assert!(
        miss < 0.05,
        "final position {x:?} misses (1, 0.5) by {miss}"
    );
}

/// The archive cargo builds for a crate named `name`.
fn archive(target: Option<&str>, name: &str) -> PathBuf {
    let mut p = shared_target();
    if let Some(t) = target {
        p = p.join(t);
    }
    p.join("debug").join(format!("lib{name}.a"))
}

fn installed(target: &str) -> bool {
    Command::new("rustup")
        .args(["target", "list", "--installed"])
        .output()
        .is_ok_and(|o| {
            String::from_utf8_lossy(&o.stdout)
                .lines()
                .any(|l| l.trim() == target)
        })
}

#[test]
fn the_builder_writes_the_layer_next_to_the_module_and_the_headers() {
    let tmp = TempDir::new("c-builder");
    let spec = tmp.0.join("unicycle.nmpc");
    std::fs::write(&spec, UNICYCLE).unwrap();
    std::fs::create_dir_all(tmp.0.join("out")).unwrap();
    std::fs::create_dir_all(tmp.0.join("plain")).unwrap();
    let compiled = tsov_build::Builder::new()
        .spec(&spec)
        .out_dir(tmp.0.join("out"))
        .c_api(true)
        .c_header_dir(tmp.0.join("include"))
        .c_max_size(1 << 16)
        .cargo_directives(false)
        .try_compile()
        .unwrap_or_else(|e| panic!("{e}"));
    let c = compiled[0].c_api.as_ref().expect("a C front");
    assert_eq!(c.layer, tmp.0.join("out/unicycle_capi.rs"));
    assert_eq!(c.header, tmp.0.join("out/include/tsov_unicycle.h"));
    for f in [
        "out/include/tsov.h",
        "include/tsov.h",
        "include/tsov_unicycle.h",
    ] {
        assert!(tmp.0.join(f).is_file(), "{f} missing");
    }
    let header = std::fs::read_to_string(&c.header).unwrap();
    assert!(
        header.contains("#define TSOV_UNICYCLE_MAX_SIZE 65536"),
        "{header}"
    );
    assert!(header.contains("TSOV_UNICYCLE_STATE_PSI = 2"), "{header}");
    let layer = std::fs::read_to_string(&c.layer).unwrap();
    assert!(layer.contains("use super::unicycle as model;"), "{layer}");
    // Without c_api, no C front.
    let plain = tsov_build::Builder::new()
        .spec(&spec)
        .out_dir(tmp.0.join("plain"))
        .cargo_directives(false)
        .try_compile()
        .unwrap();
    assert!(plain[0].c_api.is_none());
    assert!(!tmp.0.join("plain/unicycle_capi.rs").exists());
}

#[test]
fn a_build_script_with_c_api_makes_a_library_a_c_program_links() {
    let tmp = TempDir::new("c-app");
    let ws = workspace();
    let manifest = format!(
        r#"[package]
name = "unicycle-c"
version = "0.1.0"
edition = "2024"
publish = false

[lib]
crate-type = ["staticlib"]

[dependencies]
tsov-build = {{ path = "{build}" }}
tsov-runtime = {{ path = "{runtime}" }}
libm = "0.2"

[build-dependencies]
tsov-build = {{ path = "{build}" }}

[profile.dev]
panic = "abort"

[workspace]
"#,
        build = ws.join("codegen/build").display(),
        runtime = ws.join("runtime").display(),
    );
    let build_rs = "fn main() {\n    tsov_build::Builder::new()\n        .spec(\"model/unicycle.nmpc\")\n        .c_api(true)\n        .c_header_dir(\"include\")\n        .compile();\n}\n";
    let lib_rs = "tsov_build::include_model!(unicycle);\ntsov_build::include_c_api!(unicycle);\n";
    std::fs::create_dir_all(tmp.0.join("model")).unwrap();
    std::fs::create_dir_all(tmp.0.join("src")).unwrap();
    std::fs::write(tmp.0.join("Cargo.toml"), manifest).unwrap();
    std::fs::write(tmp.0.join("build.rs"), build_rs).unwrap();
    std::fs::write(tmp.0.join("src/lib.rs"), lib_rs).unwrap();
    std::fs::write(tmp.0.join("model/unicycle.nmpc"), UNICYCLE).unwrap();
    let out = cargo(&tmp.0, &["build", "--quiet"]);
    assert!(
        out.status.success(),
        "cargo build failed:\n{}",
        text(&out).1
    );
    run_app(&tmp.0, &tmp.0.join("include"), &archive(None, "unicycle_c"));
}

#[test]
fn a_standalone_c_crate_builds_for_the_host_and_for_bare_metal() {
    let tmp = TempDir::new("c-standalone");
    let spec = tmp.0.join("unicycle.nmpc");
    std::fs::write(&spec, UNICYCLE).unwrap();
    let dir = tmp.0.join("unicycle-clib");
    let written = tsov_build::standalone::Crate::new(&spec, &dir)
        .spec_name("model/unicycle.nmpc")
        .runtime_path(workspace().join("runtime"))
        .c_api(true)
        .write()
        .unwrap_or_else(|e| panic!("{e}"));
    for f in [
        "src/unicycle_capi.rs",
        "include/tsov.h",
        "include/tsov_unicycle.h",
    ] {
        assert!(written.files.contains(&PathBuf::from(f)), "{f} not written");
    }
    let readme = std::fs::read_to_string(dir.join("README.md")).unwrap();
    assert!(readme.contains("## From C"), "{readme}");
    let out = cargo(&dir, &["build", "--quiet"]);
    assert!(out.status.success(), "host build failed:\n{}", text(&out).1);
    run_app(
        &tmp.0,
        &dir.join("include"),
        &archive(None, "unicycle_clib"),
    );
    let bare = "thumbv7em-none-eabihf";
    if installed(bare) {
        let out = cargo(&dir, &["build", "--quiet", "--target", bare]);
        assert!(
            out.status.success(),
            "{bare} build failed:\n{}",
            text(&out).1
        );
        assert!(archive(Some(bare), "unicycle_clib").is_file());
    } else {
        eprintln!(
            "skipped the {bare} build: the target is not installed (rustup target add {bare})"
        );
    }
}

/// A C program over the fish estimation spec's extended Kalman filter: predicts and updates
/// through the header, then checks from C that a NaN and an outlier measurement return their
/// codes and leave the estimate byte for byte; prints the final estimate.
const EKF_C: &str = r#"#include <stdio.h>
#include <string.h>
#include "tsov_robotic_fish_ekf.h"

#define M(name) TSOV_ROBOTIC_FISH_EKF_##name
#define NX M(NX)

static _Alignas(M(ALIGN)) unsigned char memory[1 << 13];

static int expect(const char *what, tsov_status got, tsov_status want) {
    if (got == want) return 0;
    printf("error %s: %s, expected %s\n", what, tsov_status_name(got), tsov_status_name(want));
    return 1;
}

int main(void) {
    tsov_robotic_fish_ekf_ekf *ekf;
    if (tsov_robotic_fish_ekf_ekf_size() > sizeof memory) return 2;
    if (expect("init", tsov_robotic_fish_ekf_ekf_init(memory, sizeof memory, &ekf), TSOV_OK)) return 1;
    const double x0[NX] = {0, 0, 0, 0.1, 0, 0, 0, 0};
    const double std0[NX] = {0.01, 0.01, 0.01, 0.05, 0.05, 0.1, 0.05, 0.05};
    if (expect("set_state_diag", tsov_robotic_fish_ekf_ekf_set_state_diag(ekf, x0, std0), TSOV_OK)) return 1;
    double x[NX], p[NX * NX], x_before[NX], p_before[NX * NX];
    const double u[M(NU)] = {0.3, 0.05};
    tsov_ekf_info info;
    for (int k = 0; k < 10; ++k) {
        if (expect("predict", tsov_robotic_fish_ekf_ekf_predict(ekf, u), TSOV_OK)) return 1;
        if (expect("state", tsov_robotic_fish_ekf_ekf_state(ekf, x), TSOV_OK)) return 1;
        double z[M(NM)] = {x[M(STATE_X)] + 0.001, x[M(STATE_Y)] - 0.001, x[M(STATE_PSI)]};
        if (expect("update", tsov_robotic_fish_ekf_ekf_update(ekf, z, &info), TSOV_OK)) return 1;
        if (!(info.nis >= 0.0 && info.nis <= info.gate)) return 3;
    }
    tsov_robotic_fish_ekf_ekf_state(ekf, x_before);
    tsov_robotic_fish_ekf_ekf_covariance(ekf, p_before);
    double z[M(NM)] = {x_before[0], x_before[1], x_before[2]};
    z[M(MEASUREMENT_Y)] = 0.0 / 0.0;
    if (expect("NaN update", tsov_robotic_fish_ekf_ekf_update(ekf, z, &info), TSOV_ERR_NON_FINITE_VALUE)) return 1;
    z[M(MEASUREMENT_Y)] = x_before[1] + 3.0;
    if (expect("outlier", tsov_robotic_fish_ekf_ekf_update(ekf, z, &info), TSOV_ERR_MEASUREMENT_REJECTED)) return 1;
    if (!(info.nis > info.gate)) return 4;
    if (expect("NULL update", tsov_robotic_fish_ekf_ekf_update(ekf, NULL, NULL), TSOV_ERR_NULL_POINTER)) return 1;
    tsov_robotic_fish_ekf_ekf_state(ekf, x);
    tsov_robotic_fish_ekf_ekf_covariance(ekf, p);
    if (memcmp(x, x_before, sizeof x) != 0 || memcmp(p, p_before, sizeof p) != 0) {
        printf("error: a refused update changed the estimate\n");
        return 1;
    }
    printf("final %.6f %.6f %.6f\n", x[0], x[1], x[2]);
    return 0;
}
"#;

#[test]
fn the_ekf_of_a_spec_with_measure_items_runs_from_c() {
    let tmp = TempDir::new("c-ekf");
    let specs = workspace().join("fish/specs");
    let dir = tmp.0.join("fish-ekf-clib");
    tsov_build::standalone::Crate::new(specs.join("robotic_fish_ekf.nmpc"), &dir)
        .spec_name("fish/specs/robotic_fish_ekf.nmpc")
        .runtime_path(workspace().join("runtime"))
        .c_api(true)
        .write()
        .unwrap_or_else(|e| panic!("{e}"));
    let out = cargo(&dir, &["build", "--quiet"]);
    assert!(out.status.success(), "host build failed:\n{}", text(&out).1);
    std::fs::write(tmp.0.join("ekf.c"), EKF_C).unwrap();
    let cc = std::env::var_os("CC").unwrap_or_else(|| "cc".into());
    let exe = tmp.0.join("ekf");
    let out = Command::new(&cc)
        .args(["-std=c11", "-Wall", "-Wextra", "-Werror", "-I"])
        .arg(dir.join("include"))
        .arg(tmp.0.join("ekf.c"))
        .arg(archive(None, "fish_ekf_clib"))
        .args(["-lm", "-lpthread", "-ldl", "-o"])
        .arg(&exe)
        .output()
        .unwrap_or_else(|e| panic!("the C compiler {cc:?} does not run: {e}"));
    assert!(out.status.success(), "cc failed:\n{}", text(&out).1);
    let out = Command::new(&exe).output().unwrap();
    let (stdout, _) = text(&out);
    assert!(
        out.status.success() && stdout.starts_with("final "),
        "the C program failed ({:?}): {stdout}",
        out.status.code()
    );
}
