//! Edit a constant of the fish spec (K_x 2.0 → 4.0, a copy in a temp dir), regenerate, and
//! check that the change lands exactly where K_x enters.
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

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tsov_codegen::graph::Var;
use tsov_codegen::lower::lower;
use tsov_model_spec::eval::Evaluator;

const REL: &str = "fish/specs/robotic_fish.nmpc";

fn original() -> String {
    std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../fish/specs/robotic_fish.nmpc"
    ))
    .expect("fish spec readable")
}

/// Copies the spec to a temp dir with K_x = 4.0 and returns the path of the copy.
fn edited_copy() -> std::path::PathBuf {
    let src = original();
    assert!(
        src.contains("const K_x = 2.0;"),
        "the spec's K_x line changed; update this test"
    );
    let dir = std::env::temp_dir().join(format!("tsov-spec-edit-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join("robotic_fish.nmpc");
    std::fs::write(&path, src.replace("const K_x = 2.0;", "const K_x = 4.0;")).expect("write copy");
    path
}

#[test]
fn doubling_k_x_doubles_the_surge_damping_and_nothing_else() {
    let path = edited_copy();
    let edited_src = std::fs::read_to_string(&path).expect("copy readable");
    let orig = tsov_model_spec::parse_str(&original(), REL).unwrap_or_else(|e| panic!("{e}"));
    let edited = tsov_model_spec::parse_file(&path).unwrap_or_else(|e| panic!("{e}"));
    let (ev0, ev1) = (Evaluator::new(&orig), Evaluator::new(&edited));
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

    let low = lower(&edited, true);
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

    let before = tsov_codegen::generate(&orig, REL, &original())
        .unwrap_or_else(|e| panic!("{e}"))
        .code;
    let after = tsov_codegen::generate(&edited, REL, &edited_src)
        .unwrap_or_else(|e| panic!("{e}"))
        .code;
    let (sha0, sha1) = (
        tsov_codegen::sha256_hex(&original()),
        tsov_codegen::sha256_hex(&edited_src),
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
