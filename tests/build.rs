//! Compiles the model fixtures of `fixtures/` (the unicycle and the cart-pole of the
//! second-order tests) with the build API, as an embedding crate would, and generates the C
//! ABI layers the `capi` test calls from Rust, as C would:
//! - `robotic_fish_capi.rs`: the paper-faithful fish's layer over `tsov_generated::robotic_fish`
//!   (a path constraint, five controllers, a target);
//! - `robotic_fish_ekf_capi.rs`: the fish estimation spec's layer over
//!   `tsov_generated::robotic_fish_ekf`, with the extended Kalman filter's functions;
//! - `pendulum.rs` and `pendulum_capi.rs`: the compiler's pendulum fixture (no target, a
//!   hard linear input constraint), its module and its layer side by side.
//!
//! Compiling them here also puts the generated layers under the workspace's clippy.
use std::path::{Path, PathBuf};
use std::process::exit;

fn fail(message: &str) -> ! {
    eprintln!("{message}");
    exit(1);
}

/// The spec `rel` (from the repository root) with its includes, and the text its hash covers.
fn spec(root: &Path, rel: &str) -> (tsov_model_spec::spec::ModelSpec, String) {
    let loaded = tsov_model_spec::parse_with_loader(rel, |name| {
        let path = root.join(name);
        println!("cargo:rerun-if-changed={}", path.display());
        std::fs::read_to_string(path)
    })
    .unwrap_or_else(|e| fail(&e.to_string()));
    let source = loaded.combined_source();
    (loaded.spec, source)
}

fn write(path: &Path, text: &str) {
    tsov_codegen::write_if_changed(path, text).unwrap_or_else(|e| fail(&e.to_string()));
}

fn main() {
    let manifest = PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").unwrap_or_default());
    let root = manifest.parent().map(Path::to_path_buf).unwrap_or_default();
    let out =
        PathBuf::from(std::env::var_os("OUT_DIR").unwrap_or_else(|| fail("OUT_DIR is not set")));
    println!("cargo:rerun-if-changed=build.rs");

    let rel = "fish/specs/robotic_fish.nmpc";
    let (fish, source) = spec(&root, rel);
    let options = tsov_capi::Options {
        model_path: Some("tsov_generated::robotic_fish".into()),
        max_size: None,
    };
    let c = tsov_capi::generate(&fish, rel, &tsov_codegen::sha256_hex(&source), &options)
        .unwrap_or_else(|e| fail(&format!("{rel}: {e}")));
    write(&out.join(&c.layer_name), &c.layer);

    let rel = "fish/specs/robotic_fish_ekf.nmpc";
    let (ekf, source) = spec(&root, rel);
    let options = tsov_capi::Options {
        model_path: Some("tsov_generated::robotic_fish_ekf".into()),
        max_size: None,
    };
    let c = tsov_capi::generate(&ekf, rel, &tsov_codegen::sha256_hex(&source), &options)
        .unwrap_or_else(|e| fail(&format!("{rel}: {e}")));
    write(&out.join(&c.layer_name), &c.layer);

    let rel = "codegen/tests/fixtures/pendulum.nmpc";
    let (pendulum, source) = spec(&root, rel);
    let module = tsov_codegen::generate(&pendulum, rel, &source)
        .unwrap_or_else(|e| fail(&format!("{rel}: {e}")));
    write(&out.join("pendulum.rs"), &module.code);
    let c = tsov_capi::generate(
        &pendulum,
        rel,
        &tsov_codegen::sha256_hex(&source),
        &Default::default(),
    )
    .unwrap_or_else(|e| fail(&format!("{rel}: {e}")));
    write(&out.join(&c.layer_name), &c.layer);

    tsov_build::Builder::new()
        .spec("fixtures/unicycle.nmpc")
        .spec("fixtures/cartpole.nmpc")
        .compile();
}
