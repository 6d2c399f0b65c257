//! The fault campaign's table and figure (`docs/robustness.md`): every unsharded
//! `sweep.json` under a directory, one fault each, summarised as a Markdown table on stdout
//! and drawn as success against each fault's size.
//!
//! `cargo run --release -p tsov-fish --example robustness -- CAMPAIGN_DIR docs/img/robustness`

use std::path::{Path, PathBuf};

use tsov_fish::robustness::{CampaignFigure, Point, markdown_table};
use tsov_fish::sweep::SweepResults;

fn sweeps(dir: &Path, out: &mut Vec<PathBuf>) -> std::io::Result<()> {
    for entry in std::fs::read_dir(dir)? {
        let path = entry?.path();
        if path.is_dir() {
            sweeps(&path, out)?;
        } else if path.file_name().is_some_and(|n| n == "sweep.json") {
            out.push(path);
        }
    }
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let (Some(dir), Some(stem)) = (args.next(), args.next()) else {
        return Err("usage: robustness CAMPAIGN_DIR OUT_STEM".into());
    };
    let mut files = Vec::new();
    sweeps(Path::new(&dir), &mut files)?;
    files.sort();
    let mut points = Vec::new();
    for f in &files {
        let r: SweepResults = serde_json::from_str(&std::fs::read_to_string(f)?)?;
        if r.spec.shard.is_some() {
            continue;
        }
        match Point::of(&r) {
            Ok(p) => points.push(p),
            Err(e) => eprintln!("{}: skipped ({e})", f.display()),
        }
    }
    print!("{}", markdown_table(&points));
    let written =
        tsov_fish::figures::save_figure(&CampaignFigure { points: &points }, Path::new(&stem))?;
    for w in written {
        eprintln!("wrote {}", w.display());
    }
    Ok(())
}
