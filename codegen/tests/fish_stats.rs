//! Generates the robotic-fish module and prints its operation counts before and after
//! simplification and common-subexpression elimination (`cargo test -p tsov-codegen
//! --test fish_stats -- --nocapture`).

use std::path::PathBuf;

fn fish() -> (tsov_codegen::ModelSpec, String) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../fish/specs/robotic_fish.nmpc");
    let loaded = tsov_model_spec::load_file(&path).unwrap_or_else(|e| panic!("{e}"));
    let source = loaded.combined_source();
    (loaded.spec, source)
}

#[test]
fn fish_operation_counts() {
    let (spec, source) = fish();
    let generated = tsov_codegen::generate(&spec, "fish/specs/robotic_fish.nmpc", &source)
        .unwrap_or_else(|e| panic!("{e}"));
    let stats = &generated.stats;
    println!("robotic_fish operation counts:\n{stats}");
    println!(
        "generated file: {} bytes, {} lines",
        generated.code.len(),
        generated.code.lines().count()
    );
    if let Ok(dir) = std::env::var("TSOV_DUMP_DIR") {
        std::fs::write(PathBuf::from(dir).join("robotic_fish.rs"), &generated.code).expect("dump");
    }
    assert_eq!(
        stats,
        &tsov_codegen::stats(&spec),
        "stats() and generate() agree"
    );
    for k in &stats.kernels {
        assert!(
            k.emitted_ops <= k.simplified_tree_ops,
            "{}: CSE never adds operations",
            k.name
        );
        assert!(
            k.simplified_tree_ops <= k.naive_tree_ops,
            "{}: simplification never adds operations",
            k.name
        );
    }
    let dj = stats.kernel("dynamics_jacobian").expect("kernel listed");
    assert!(
        dj.emitted_ops * 2 < dj.naive_tree_ops,
        "f + Jacobians shrink by more than half: {dj:?}"
    );
}
