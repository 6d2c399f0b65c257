//! Replays the committed corpus of both targets: every input runs without a crash.

use std::path::Path;

fn inputs(target: &str) -> Vec<(String, Vec<u8>)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("corpus")
        .join(target);
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .filter_map(|e| e.ok().map(|e| e.path()))
        .collect();
    files.sort();
    files
        .into_iter()
        .map(|f| {
            (
                f.display().to_string(),
                std::fs::read(&f).unwrap_or_default(),
            )
        })
        .collect()
}

#[test]
fn front_corpus_replays_without_crash() {
    let all = inputs("front");
    assert!(
        all.len() >= 10,
        "the front corpus has only {} inputs",
        all.len()
    );
    for (name, bytes) in all {
        if let Err(e) = tsov_fuzz::front(&String::from_utf8_lossy(&bytes)) {
            panic!("{name}: {e}");
        }
    }
}

#[test]
fn step_corpus_replays_without_crash() {
    let all = inputs("step");
    assert!(
        all.len() >= 10,
        "the step corpus has only {} inputs",
        all.len()
    );
    for (name, bytes) in all {
        if let Err(e) = tsov_fuzz::step(&bytes) {
            panic!("{name}: {e}");
        }
    }
}
