//! The architecture invariants of ARCHITECTURE.md, checked against `cargo metadata`:
//! - no product crate (`tsov-model-spec`, `tsov-codegen`, `tsov-capi`, `tsov-runtime`,
//!   `tsov-reference`, and the build API) depends, directly or through another crate, on the fish study
//!   (`tsov-fish`), the generated fish controllers (`tsov-generated`) or an example;
//! - only `tsov-reference` and the test and tool crates depend on nalgebra or clarabel;
//! - `tsov-runtime` depends on no internal crate (its one dependency is `libm`).
//!
//! Dev-dependencies count: a product crate whose tests pull in the study is coupled to it.

use std::collections::{BTreeMap, BTreeSet};
use std::process::Command;

use serde_json::Value;

/// The product crates: the layers an embedder's build depends on.
const PRODUCT: [&str; 6] = [
    "tsov-model-spec",
    "tsov-codegen",
    "tsov-build",
    "tsov-capi",
    "tsov-runtime",
    "tsov-reference",
];

/// Crates a product crate must never reach.
const STUDY: [&str; 2] = ["tsov-fish", "tsov-generated"];

/// The crates allowed to depend on the reference's linear algebra and QP solver.
const MAY_USE_REFERENCE_DEPS: [&str; 2] = ["tsov-reference", "tsov-tests"];

/// Every workspace package with the names of its dependencies (all kinds).
fn workspace_graph() -> BTreeMap<String, BTreeSet<String>> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = Command::new(cargo)
        .args([
            "metadata",
            "--format-version",
            "1",
            "--no-deps",
            "--offline",
        ])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("cargo metadata runs");
    assert!(
        out.status.success(),
        "cargo metadata failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let meta: Value = serde_json::from_slice(&out.stdout).expect("cargo metadata prints JSON");
    let mut graph = BTreeMap::new();
    for pkg in meta["packages"].as_array().expect("packages") {
        let name = pkg["name"].as_str().expect("name").to_owned();
        let deps = pkg["dependencies"]
            .as_array()
            .expect("dependencies")
            .iter()
            .map(|d| d["name"].as_str().expect("dependency name").to_owned())
            .collect();
        graph.insert(name, deps);
    }
    graph
}

/// The workspace crates `from` reaches through workspace edges, `from` excluded.
fn reachable(graph: &BTreeMap<String, BTreeSet<String>>, from: &str) -> BTreeSet<String> {
    let mut seen = BTreeSet::new();
    let mut stack = vec![from.to_owned()];
    while let Some(name) = stack.pop() {
        for dep in graph.get(&name).into_iter().flatten() {
            if graph.contains_key(dep) && seen.insert(dep.clone()) {
                stack.push(dep.clone());
            }
        }
    }
    seen
}

#[test]
fn the_graph_holds_every_layer() {
    let graph = workspace_graph();
    for name in PRODUCT.iter().chain(STUDY.iter()) {
        assert!(
            graph.contains_key(*name),
            "{name} is not a workspace member"
        );
    }
}

#[test]
fn no_product_crate_depends_on_the_study_or_the_examples() {
    let graph = workspace_graph();
    for product in PRODUCT {
        let reached = reachable(&graph, product);
        for bad in STUDY {
            assert!(
                !reached.contains(bad),
                "{product} depends on {bad} (directly or through {reached:?})"
            );
        }
        for name in &reached {
            assert!(
                !name.starts_with("tsov-example"),
                "{product} depends on the example {name}"
            );
        }
    }
}

#[test]
fn only_the_reference_and_tools_use_nalgebra_or_clarabel() {
    let graph = workspace_graph();
    for (name, deps) in &graph {
        for heavy in ["nalgebra", "clarabel"] {
            if deps.contains(heavy) {
                assert!(
                    MAY_USE_REFERENCE_DEPS.contains(&name.as_str()),
                    "{name} depends on {heavy}; only the reference and test/tool crates may"
                );
            }
        }
    }
}

#[test]
fn the_runtime_depends_on_no_internal_crate() {
    let graph = workspace_graph();
    let runtime = &graph["tsov-runtime"];
    let internal: Vec<_> = runtime.iter().filter(|d| graph.contains_key(*d)).collect();
    assert!(internal.is_empty(), "tsov-runtime depends on {internal:?}");
}
