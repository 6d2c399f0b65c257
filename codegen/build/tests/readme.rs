//! The README's section "Embed your own model", followed as written in a fresh directory
//! outside the workspace: `cargo new`, the section's `Cargo.toml` lines, spec, `build.rs`
//! and `src/main.rs` (each code block names its file on its first line), then `cargo run`.
//!
//! The one change to the text: the crates.io requirements of `tsov-runtime` and `tsov-build`
//! become paths to this workspace, as the section says to do with a checkout, since the test
//! must build the code under test offline.

mod common;

use common::{TempDir, cargo, text, workspace};

/// The section's fenced code blocks: (info string, text).
fn section_blocks() -> Vec<(String, String)> {
    let readme = std::fs::read_to_string(workspace().join("README.md")).expect("README.md");
    let start = readme
        .find("\n## Embed your own model\n")
        .expect("the README has a section \"Embed your own model\"");
    let rest = &readme[start + 1..];
    let end = rest[3..].find("\n## ").map_or(rest.len(), |i| i + 4);
    let section = &rest[..end];
    let mut blocks = Vec::new();
    let mut lines = section.lines();
    while let Some(line) = lines.next() {
        if let Some(info) = line.strip_prefix("```") {
            let body: Vec<&str> = lines.by_ref().take_while(|l| *l != "```").collect();
            blocks.push((info.to_string(), body.join("\n") + "\n"));
        }
    }
    blocks
}

/// The file a block names on its first line (`// path` or `# path`).
fn named_file(body: &str) -> Option<&str> {
    let first = body.lines().next()?;
    first
        .strip_prefix("// ")
        .or_else(|| first.strip_prefix("# "))
        .map(str::trim)
}

#[test]
fn the_readme_section_builds_and_runs_a_closed_loop_from_an_empty_directory() {
    let blocks = section_blocks();
    let ws = workspace();
    let tmp = TempDir::new("readme");
    // Step 1: the shell block's `cargo new NAME`.
    let shell = blocks
        .iter()
        .find(|(info, _)| info == "sh")
        .expect("a shell block");
    let name = shell
        .1
        .split_whitespace()
        .skip_while(|w| *w != "new")
        .nth(1)
        .expect("`cargo new NAME` in the shell block")
        .to_string();
    let out = cargo(&tmp.0, &["new", "--vcs", "none", &name]);
    assert!(out.status.success(), "cargo new: {}", text(&out).1);
    let dir = tmp.0.join(&name);
    std::fs::create_dir_all(dir.join("model")).unwrap();
    // Steps 1–3: every block that names its file.
    let mut written = Vec::new();
    for (info, body) in &blocks {
        let Some(file) = named_file(body) else {
            continue;
        };
        let path = dir.join(file);
        if file == "Cargo.toml" {
            assert_eq!(info, "toml");
            let local = body
                .replace(
                    "tsov-runtime = \"0.1\"",
                    &format!("tsov-runtime = {{ path = {:?} }}", ws.join("runtime")),
                )
                .replace(
                    "tsov-build = \"0.1\"",
                    &format!("tsov-build = {{ path = {:?} }}", ws.join("codegen/build")),
                );
            assert_ne!(&local, body, "the Cargo.toml block names no tsov crate");
            let manifest = std::fs::read_to_string(&path).unwrap();
            // `cargo new` ends the manifest with an empty `[dependencies]` table.
            let manifest = manifest.replace("[dependencies]\n", "");
            std::fs::write(&path, manifest + &local).unwrap();
        } else {
            std::fs::write(&path, body).unwrap();
        }
        written.push(file.to_string());
    }
    for needed in ["Cargo.toml", "build.rs", "src/main.rs"] {
        assert!(
            written.iter().any(|f| f == needed),
            "no {needed} block in {written:?}"
        );
    }
    assert!(
        written.iter().any(|f| f.ends_with(".nmpc")),
        "no spec block in {written:?}"
    );
    let out = cargo(&dir, &["run", "--quiet"]);
    let (stdout, stderr) = text(&out);
    assert!(out.status.success(), "cargo run failed:\n{stderr}");
    // The last line of the loop: the cart has reached 1 m and stopped.
    let last = stdout.lines().last().unwrap_or_default();
    let field = |key: &str| -> f64 {
        let mut words = last.split_whitespace();
        words.find(|w| *w == key);
        words
            .next()
            .and_then(|v| v.parse().ok())
            .unwrap_or_else(|| panic!("no `{key}` in the last line `{last}`"))
    };
    assert!((field("x") - 1.0).abs() <= 0.01, "not at 1 m: {last}");
    assert!(field("v").abs() <= 0.01, "not stopped: {last}");
}
