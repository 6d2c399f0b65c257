//! Compiles the default fish spec into the controller module and its C front.
//!
//! Outputs, in `OUT_DIR`: `robotic_fish_default.rs` (the controller, with the kernel choices
//! of the firmware in `examples/embedded`: no fused RK4 kernel and no symbolic output
//! Hessians, so that the C library runs exactly the code whose transcript that firmware
//! checks), `robotic_fish_default_capi.rs` (the C ABI layer); and the headers `tsov.h` and
//! `tsov_robotic_fish_default.h` in `include/` next to this file, where `main.c` and the
//! Makefile find them (written only when their text changed).
use std::path::{Path, PathBuf};
use std::process::exit;

/// The spec, relative to this crate.
const SPEC: &str = "../../fish/specs/robotic_fish_default.nmpc";
/// How the generated files name it (from the repository root).
const SPEC_NAME: &str = "fish/specs/robotic_fish_default.nmpc";
/// The memory budget of one controller (`TSOV_ROBOTIC_FISH_DEFAULT_MAX_SIZE`).
const MAX_SIZE: usize = 65536;

fn fail(message: &str) -> ! {
    eprintln!("{message}");
    exit(1);
}

fn write(path: &Path, text: &str) {
    tsov_codegen::write_if_changed(path, text).unwrap_or_else(|e| fail(&e.to_string()));
}

fn main() {
    let manifest = PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").unwrap_or_default());
    let out =
        PathBuf::from(std::env::var_os("OUT_DIR").unwrap_or_else(|| fail("OUT_DIR is not set")));
    let spec_file = manifest.join(SPEC);
    println!("cargo:rerun-if-changed={}", spec_file.display());
    println!("cargo:rerun-if-changed=build.rs");
    let source = std::fs::read_to_string(&spec_file)
        .unwrap_or_else(|e| fail(&format!("{SPEC_NAME}: error: cannot read the spec: {e}")));
    let spec =
        tsov_model_spec::parse_str(&source, SPEC_NAME).unwrap_or_else(|e| fail(&e.to_string()));
    let options = tsov_codegen::Options {
        fused_rk4: false,
        dynamics_hessian: true,
        row_hessians: false,
    };
    let module = tsov_codegen::generate_with(&spec, SPEC_NAME, &source, options)
        .unwrap_or_else(|e| fail(&format!("{SPEC_NAME}: {e}")));
    write(&out.join(format!("{}.rs", spec.name)), &module.code);
    let sha = tsov_codegen::sha256_hex(&source);
    let c = tsov_capi::generate(
        &spec,
        SPEC_NAME,
        &sha,
        &tsov_capi::Options {
            model_path: None,
            max_size: Some(MAX_SIZE),
        },
    )
    .unwrap_or_else(|e| fail(&format!("{SPEC_NAME}: {e}")));
    write(&out.join(&c.layer_name), &c.layer);
    let include = manifest.join("include");
    std::fs::create_dir_all(&include)
        .unwrap_or_else(|e| fail(&format!("{}: {e}", include.display())));
    write(&include.join(tsov_capi::COMMON_HEADER), &c.common_header);
    write(&include.join(&c.header_name), &c.header);
}
