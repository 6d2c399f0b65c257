//! Results on disk: `--out` is checked before any work, a run's directory appears whole with
//! its `run.json` manifest, an earlier run is replaced only with `--force` (and a directory
//! tsov did not write never), and `tsov merge` of `sweep --shard` directories writes the
//! unsharded `sweep.json` byte for byte.

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;

fn tsov(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_tsov"))
        .args(args)
        .output()
        .expect("run tsov");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tsov-outputs-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("scratch directory");
    d
}

fn s(p: &Path) -> String {
    p.display().to_string()
}

fn files(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn a_second_run_is_refused_without_force_and_replaces_the_first_with_it() {
    let root = scratch("sim");
    let out = root.join("run");
    let sim = |target: &str, force: bool| {
        let mut a = vec!["sim", "--target", target, "--duration", "3"];
        let o = s(&out);
        a.extend(["--out", o.as_str()]);
        if force {
            a.push("--force");
        }
        let (code, _, stderr) = tsov(&a);
        (code, stderr)
    };
    assert_eq!(sim("1,0", false).0, 0);
    let first = files(&out);
    assert!(first.contains(&"run.json".to_owned()), "{first:?}");
    assert!(first.contains(&"tsov_1_0.json".to_owned()), "{first:?}");
    let manifest: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
    assert_eq!(manifest["tool"], "tsov");
    assert_eq!(manifest["seed"], 0);
    assert!(manifest["command_line"].as_array().unwrap().len() > 3);
    assert!(
        manifest["specs"]["fish/specs/robotic_fish_default.nmpc"]
            .as_str()
            .is_some_and(|h| h.len() == 64),
        "{manifest}"
    );
    assert!(manifest["started_utc"].as_str().unwrap().ends_with('Z'));

    let (code, stderr) = sim("2,0", false);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("--force"), "{stderr}");
    assert_eq!(files(&out), first, "the refused run changed nothing");

    assert_eq!(sim("2,0", true).0, 0);
    let second = files(&out);
    assert!(second.contains(&"tsov_2_0.json".to_owned()), "{second:?}");
    assert!(
        !second.contains(&"tsov_1_0.json".to_owned()),
        "the first run's files are gone: {second:?}"
    );
    assert_eq!(
        files(&root),
        vec!["run".to_owned()],
        "no temporary directory left"
    );

    // A directory tsov did not write is never replaced.
    let foreign = root.join("thesis");
    std::fs::create_dir_all(&foreign).unwrap();
    std::fs::write(foreign.join("chapter1.tex"), "keep me").unwrap();
    let f = s(&foreign);
    let (code, _, stderr) = tsov(&[
        "sim",
        "--target",
        "1,0",
        "--duration",
        "2",
        "--out",
        &f,
        "--force",
    ]);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("refusing to remove"), "{stderr}");
    assert_eq!(
        std::fs::read_to_string(foreign.join("chapter1.tex")).unwrap(),
        "keep me"
    );
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn an_unusable_out_fails_before_any_work() {
    let root = scratch("early");
    let file = root.join("a-file");
    std::fs::write(&file, "x").unwrap();
    // A sweep of 100000 cases would take days: these must fail at once.
    for out in [
        s(&file),
        s(&file.join("below")),
        "/proc/tsov-cannot-write-here".to_owned(),
    ] {
        let (code, _, stderr) = tsov(&["sweep", "--cases", "100000", "--out", &out]);
        assert_eq!(code, 2, "--out {out}: {stderr}");
        assert!(stderr.contains("--out"), "{stderr}");
    }
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn merged_shard_directories_give_the_unsharded_sweep_json() {
    let root = scratch("merge");
    let common = [
        "sweep",
        "--cases",
        "5",
        "--seed",
        "9",
        "--duration-scale",
        "0.05",
        "--min-time-cases",
        "0",
        "--noise",
        "0.01",
        "--plant-mismatch",
        "0.2",
    ];
    let run = |extra: &[&str], out: &Path| {
        let mut a: Vec<&str> = common.to_vec();
        a.extend_from_slice(extra);
        let o = s(out);
        a.extend(["--out", o.as_str()]);
        let (code, _, stderr) = tsov(&a);
        assert_eq!(code, 0, "{a:?}: {stderr}");
    };
    run(&[], &root.join("full"));
    for k in 0..2 {
        run(
            &["--shard", &format!("{k}/2")],
            &root.join(format!("part{k}")),
        );
    }
    let (p0, p1, m) = (
        s(&root.join("part0")),
        s(&root.join("part1")),
        s(&root.join("merged")),
    );
    let (code, stdout, stderr) = tsov(&["merge", &p1, &p0, "--out", &m]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("\"successes\""), "{stdout}");
    let full = std::fs::read(root.join("full/sweep.json")).unwrap();
    let merged = std::fs::read(root.join("merged/sweep.json")).unwrap();
    assert!(
        full == merged,
        "merged sweep.json differs from the unsharded one"
    );
    assert!(root.join("merged/timing.json").exists() && root.join("merged/run.json").exists());
    // One shard alone does not merge.
    let (code, _, stderr) = tsov(&["merge", &p0, "--out", &s(&root.join("half"))]);
    assert_eq!(code, 2);
    assert!(stderr.contains("missing"), "{stderr}");
    let _ = std::fs::remove_dir_all(&root);
}
