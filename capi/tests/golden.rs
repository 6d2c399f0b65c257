//! Golden files of the generated C front: the fish default controller's (committed under
//! `docs/generated/c/` so a reader can open the C API without building) and two small
//! fixture specs of the compiler's tests (`capi/tests/golden/`), which exercise a spec
//! without a target, case-distinct names and unbounded inputs, and the fish estimation spec
//! (`capi/tests/golden/`), the one with the extended Kalman filter's functions.
//!
//! After an intended change to the generator, rewrite them with
//! `UPDATE_GOLDEN=1 cargo test -p tsov-capi --test golden` and review their diff.

use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_default()
}

/// The C front of the spec at `rel` (from the repository root).
fn generate(rel: &str, options: &tsov_capi::Options) -> tsov_capi::CApi {
    let loaded =
        tsov_model_spec::parse_with_loader(rel, |name| std::fs::read_to_string(root().join(name)))
            .unwrap_or_else(|e| panic!("{e}"));
    let sha = tsov_codegen::sha256_hex(&loaded.combined_source());
    tsov_capi::generate(&loaded.spec, rel, &sha, options).unwrap_or_else(|e| panic!("{e}"))
}

fn check(path: &Path, text: &str) {
    if std::env::var_os("UPDATE_GOLDEN").is_some() {
        std::fs::write(path, text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        return;
    }
    let expected = std::fs::read_to_string(path).unwrap_or_default();
    if text != expected {
        let first = text.lines().zip(expected.lines()).position(|(a, b)| a != b);
        panic!(
            "{} is stale (first differing line: {:?}); if the change is intended, rerun with \
             UPDATE_GOLDEN=1 cargo test -p tsov-capi --test golden and review the diff",
            path.display(),
            first.map(|i| i + 1)
        );
    }
}

/// The fish default controller's C front, as `examples/c-fish` builds it.
fn fish() -> tsov_capi::CApi {
    generate(
        "fish/specs/robotic_fish_default.nmpc",
        &tsov_capi::Options {
            model_path: None,
            max_size: Some(FISH_MAX_SIZE),
        },
    )
}

/// The memory budget `examples/c-fish` builds the fish with.
const FISH_MAX_SIZE: usize = 16384;

#[test]
fn the_committed_fish_c_api_is_current() {
    let c = fish();
    let dir = root().join("docs/generated/c");
    check(&dir.join(tsov_capi::COMMON_HEADER), &c.common_header);
    check(&dir.join(&c.header_name), &c.header);
    check(&dir.join(&c.layer_name), &c.layer);
}

#[test]
fn fixtures_match_golden_files() {
    for name in ["pendulum", "minimal"] {
        let c = generate(
            &format!("codegen/tests/fixtures/{name}.nmpc"),
            &tsov_capi::Options::default(),
        );
        let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/golden");
        check(&dir.join(&c.header_name), &c.header);
        check(&dir.join(&c.layer_name), &c.layer);
    }
}

/// The fish estimation spec's C front, with the extended Kalman filter's functions (the
/// only golden of a spec with `measure` items).
#[test]
fn the_ekf_fish_c_api_matches_its_golden_files() {
    let c = generate(
        "fish/specs/robotic_fish_ekf.nmpc",
        &tsov_capi::Options::default(),
    );
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/golden");
    check(&dir.join(&c.header_name), &c.header);
    check(&dir.join(&c.layer_name), &c.layer);
}

#[test]
fn generation_is_deterministic() {
    assert_eq!(fish(), fish());
}
