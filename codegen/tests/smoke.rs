//! Generated-code smoke check: every spec of the repository's corpora that the front end
//! accepts (the codegen fixtures, the CLI fixtures, the fish specs with their includes and the
//! fuzz corpus) generates a module that `syn::parse_file` accepts; every spec it rejects is a
//! `file:line:col: error:` message with one label. Hostile inputs (deep nesting, long sums,
//! many states) are also checked at the limits.

use std::path::{Path, PathBuf};

use tsov_model_spec::limits::{MAX_NESTING, MAX_STATES};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn nmpc_files(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "nmpc"))
        .collect();
    v.sort();
    v
}

/// Generates `spec` and parses the output; returns the module text's length.
fn generate_and_parse(spec: &tsov_model_spec::ModelSpec, name: &str, src: &str) -> usize {
    let g = tsov_codegen::generate(spec, name, src).unwrap_or_else(|e| panic!("{name}: {e}"));
    if let Err(e) = syn::parse_file(&g.code) {
        panic!("{name}: the generated module does not parse: {e}");
    }
    g.code.len()
}

#[test]
fn every_accepted_corpus_spec_generates_parsable_code() {
    let r = root();
    let (mut accepted, mut rejected) = (0, 0);
    for dir in [
        "codegen/tests/fixtures",
        "cli/tests/fixtures",
        "fish/specs",
        "fuzz/corpus/front",
    ] {
        for path in nmpc_files(&r.join(dir)) {
            let name = path.display().to_string();
            match tsov_model_spec::load_file(&path) {
                Ok(l) => {
                    generate_and_parse(&l.spec, &name, &l.combined_source());
                    accepted += 1;
                }
                Err(e) => {
                    let msg = e.to_string();
                    assert!(
                        msg.contains(": error: ") && !msg.contains("error: error:"),
                        "{name}: {msg}"
                    );
                    rejected += 1;
                }
            }
        }
    }
    assert!(
        accepted >= 10 && rejected >= 10,
        "{accepted} accepted, {rejected} rejected"
    );
}

fn cart(der_v: &str) -> String {
    format!(
        "model cart;\nstate x;\nstate v;\ninput F in -1.0..=1.0;\nder x = v;\nder v = {der_v};\n\
         output e = 1.0 - x;\nhorizon {{ N = 5, dt = 0.1, Tc = 2, integrator = rk4, substeps = 1 }}\n\
         mode track {{ outputs {{ e: 10.0 }} inputs {{ F: 0.1 }} }}\ncontroller main {{ modes track; }}\n"
    )
}

#[test]
fn nesting_at_the_limit_generates() {
    let e = format!("{}F{}", "sin(".repeat(MAX_NESTING), ")".repeat(MAX_NESTING));
    let src = cart(&e);
    let spec = tsov_model_spec::parse_str(&src, "cart.nmpc").unwrap_or_else(|e| panic!("{e}"));
    generate_and_parse(&spec, "cart.nmpc", &src);
}

#[test]
fn a_long_sum_generates() {
    let terms: Vec<String> = (0..2000)
        .map(|i| format!("{}.0 * F * v", i % 7 + 1))
        .collect();
    let src = cart(&terms.join(" + "));
    let spec = tsov_model_spec::parse_str(&src, "cart.nmpc").unwrap_or_else(|e| panic!("{e}"));
    generate_and_parse(&spec, "cart.nmpc", &src);
}

/// A chain of `n` states, each driven by the previous one.
fn chain(n: usize) -> String {
    let mut s = String::from("model chain;\ninput F in -1.0..=1.0;\n");
    for i in 0..n {
        s.push_str(&format!("state x{i};\n"));
    }
    s.push_str("der x0 = F - x0;\n");
    for i in 1..n {
        s.push_str(&format!("der x{i} = x{} - x{i};\n", i - 1));
    }
    s.push_str(&format!("output e = 1.0 - x{};\n", n - 1));
    s.push_str("horizon { N = 5, dt = 0.1, Tc = 2, integrator = rk4, substeps = 1 }\n");
    s.push_str(
        "mode track { outputs { e: 10.0 } inputs { F: 0.1 } }\ncontroller main { modes track; }\n",
    );
    s
}

#[test]
fn many_states_generate() {
    let src = chain(24);
    let spec = tsov_model_spec::parse_str(&src, "chain.nmpc").unwrap_or_else(|e| panic!("{e}"));
    generate_and_parse(&spec, "chain.nmpc", &src);
}

/// Timings of the code generator against the size of the spec (run by hand:
/// `cargo test --release -p tsov-codegen --test smoke -- --ignored --nocapture`).
#[test]
#[ignore]
fn scaling() {
    for n in [1000, 2000, 5000, 10_000] {
        let terms: Vec<String> = (0..n).map(|i| format!("{}.0 * v", i % 7 + 1)).collect();
        let src = cart(&terms.join(" + "));
        let t = std::time::Instant::now();
        let spec = tsov_model_spec::parse_str(&src, "cart.nmpc").unwrap_or_else(|e| panic!("{e}"));
        let t_parse = t.elapsed().as_secs_f64();
        let len = generate_and_parse(&spec, "cart.nmpc", &src);
        println!(
            "sum of {n} terms: parse {t_parse:.3} s, total {:.3} s, {len} B",
            t.elapsed().as_secs_f64()
        );
    }
    for n in [16, 32, 64, 128, MAX_STATES] {
        let src = chain(n);
        let t = std::time::Instant::now();
        let spec = tsov_model_spec::parse_str(&src, "chain.nmpc").unwrap_or_else(|e| panic!("{e}"));
        let len = generate_and_parse(&spec, "chain.nmpc", &src);
        println!(
            "chain of {n} states: {:.3} s, {len} B",
            t.elapsed().as_secs_f64()
        );
    }
}
