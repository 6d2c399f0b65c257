//! Edit a constant of the fish spec (K_x 2.0 → 4.0, in a copy of the spec and the files it
//! includes in a temp dir), regenerate, and check that the change lands exactly where K_x
//! enters.
//!
//! What this test does (compiling a second copy of the generated crate would take minutes,
//! so it stays at the level of `tsov_codegen::generate` and the compiler's DAG):
//! 1. the interpreter's f on the edited spec differs from the original only in `u̇`, by
//!    exactly the doubled surge damping `−(4 − 2)/M_x |u| u` (eq. 4a), at 1,000 points;
//! 2. the compiler's own expression DAG for f (what the emitter prints), evaluated with the
//!    edited constants, equals the edited interpreter's f — the regenerated code computes
//!    the new model;
//! 3. the regenerated file differs from the original in exactly the lines that carry the
//!    spec hash and the `K_X` constant (its value and its doc line): every kernel refers to
//!    K_x by name, so no kernel text changes. `cargo build` then recompiles the new value.

use std::path::{Path, PathBuf};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tsov_codegen::graph::Var;
use tsov_codegen::lower::lower;
use tsov_model_spec::LoadedSpec;
use tsov_model_spec::eval::Evaluator;

const REL: &str = "fish/specs/robotic_fish.nmpc";

/// The fish specs' directory.
fn specs_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("workspace root")
        .join("fish/specs")
}

fn original() -> LoadedSpec {
    tsov_model_spec::load_file(&specs_dir().join("robotic_fish.nmpc"))
        .unwrap_or_else(|e| panic!("{e}"))
}

/// Copies the spec and the files it includes to a temp dir (same layout), with K_x = 4.0 in
/// the file that defines it, and returns the path of the copied spec.
fn edited_copy(orig: &LoadedSpec) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("tsov-spec-edit-{}", std::process::id()));
    let mut edits = 0;
    for source in &orig.sources {
        let rel = Path::new(&source.name)
            .strip_prefix(specs_dir())
            .expect("the fish spec includes files under fish/specs");
        let text = if source.text.contains("const K_x = 2.0;") {
            edits += 1;
            source.text.replace("const K_x = 2.0;", "const K_x = 4.0;")
        } else {
            source.text.clone()
        };
        let path = dir.join(rel);
        std::fs::create_dir_all(path.parent().expect("a file")).expect("temp dir");
        std::fs::write(&path, text).expect("write copy");
    }
    assert_eq!(edits, 1, "the spec's K_x line changed; update this test");
    dir.join("robotic_fish.nmpc")
}

#[test]
fn doubling_k_x_doubles_the_surge_damping_and_nothing_else() {
    let loaded = original();
    let path = edited_copy(&loaded);
    let edited_files = tsov_model_spec::load_file(&path).unwrap_or_else(|e| panic!("{e}"));
    let (orig, edited) = (&loaded.spec, &edited_files.spec);
    let (ev0, ev1) = (Evaluator::new(orig), Evaluator::new(edited));
    let m_x = orig
        .consts
        .iter()
        .find(|c| c.name == "M_x")
        .expect("M_x")
        .value;
    let iu = orig
        .states
        .iter()
        .position(|s| s.name == "u")
        .expect("state u");

    let low = lower(edited, true);
    let seed = 4;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut compared = 0;
    for k in 0..1000 {
        let x: Vec<f64> = (0..6)
            .map(|i| rng.random_range(-1.0..1.0) * if i < 2 { 10.0 } else { 1.0 })
            .collect();
        let u = vec![rng.random_range(0.0..0.5), rng.random_range(-0.2..0.2)];
        let p = ev0.default_params();
        let (f0, f1) = (ev0.dynamics(&x, &u, &p), ev1.dynamics(&x, &u, &p));
        for i in 0..6 {
            let expected = if i == iu {
                f0[i] - (4.0 - 2.0) / m_x * x[iu].abs() * x[iu]
            } else {
                f0[i]
            };
            assert!(
                (f1[i] - expected).abs() <= 1e-12 * (1.0 + expected.abs()),
                "seed {seed} point #{k}: f[{i}] edited {} vs expected {expected}",
                f1[i]
            );
            let value = |v: Var| match v {
                Var::Const(c) => edited.consts[c].value,
                Var::Param(c) => p[c],
                Var::State(c) => x[c],
                Var::Input(c) => u[c],
            };
            let dag = low.graph.eval(low.dynamics.roots[i].1, &value);
            assert!(
                (dag - f1[i]).abs() <= 1e-12 * (1.0 + f1[i].abs()),
                "seed {seed} point #{k}: regenerated f[{i}] {dag} vs edited interpreter {}",
                f1[i]
            );
            compared += 2;
        }
        if x[iu] != 0.0 {
            assert_ne!(f1[iu], f0[iu], "the edit must change u' at u = {}", x[iu]);
        }
    }
    assert_eq!(compared, 12_000);

    let (source0, source1) = (loaded.combined_source(), edited_files.combined_source());
    let before = tsov_codegen::generate(orig, REL, &source0)
        .unwrap_or_else(|e| panic!("{e}"))
        .code;
    let after = tsov_codegen::generate(edited, REL, &source1)
        .unwrap_or_else(|e| panic!("{e}"))
        .code;
    let (sha0, sha1) = (
        tsov_codegen::sha256_hex(&source0),
        tsov_codegen::sha256_hex(&source1),
    );
    assert_eq!(before.lines().count(), after.lines().count(), "same layout");
    let changed: Vec<(&str, &str)> = before
        .lines()
        .zip(after.lines())
        .filter(|(a, b)| a != b)
        .collect();
    let mut k_x_lines = 0;
    for (a, b) in &changed {
        if a.contains(&sha0) {
            assert_eq!(
                a.replace(&sha0, &sha1),
                *b,
                "only the hash changes on a hash line"
            );
        } else if a.contains("K_X: f64") || a.contains("`K_x` = 2") {
            k_x_lines += 1;
            assert!(
                b.contains("K_X: f64 = 4.0") || b.contains("`K_x` = 4"),
                "K_X line: {b}"
            );
        } else {
            panic!("unexpected change in the regenerated code:\n- {a}\n+ {b}");
        }
    }
    assert_eq!(
        k_x_lines, 2,
        "the K_X constant and its doc line change: {changed:#?}"
    );
    std::fs::remove_dir_all(path.parent().expect("temp dir")).ok();
}
