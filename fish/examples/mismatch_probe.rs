//! Which plant parameters a mismatch sweep's failures have in common: reads a `sweep.json`
//! run with `--plant-mismatch`, recomputes each case's plant parameters from its seed, and
//! prints, per Table 1 value, the mean ratio plant/nominal over the successful and the failed
//! cases, and the failure rate in each third of the ratio's range.
//!
//! `cargo run --release -p tsov-fish --example mismatch_probe -- DIR/sweep.json`

use tsov_fish::params::{PARAM_NAMES, PlantParams};
use tsov_fish::sweep::SweepResults;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args()
        .nth(1)
        .ok_or("usage: mismatch_probe SWEEP_JSON")?;
    let r: SweepResults = serde_json::from_str(&std::fs::read_to_string(path)?)?;
    let nominal = PlantParams::TABLE1.values();
    let rel = r.spec.faults.mismatch;
    let mut rows: Vec<([f64; 13], bool)> = Vec::new();
    for c in &r.results {
        let p = r.spec.faults.plant_params(c.case.seed)?.values();
        let ratio: [f64; 13] = std::array::from_fn(|i| p[i] / nominal[i]);
        rows.push((ratio, c.success));
    }
    let fails = rows.iter().filter(|r| !r.1).count();
    println!("{} cases, {fails} failed, mismatch ±{rel}", rows.len());
    println!("parameter   mean ratio ok / failed   failure rate: low / mid / high third");
    for (i, name) in PARAM_NAMES.iter().enumerate() {
        let mean = |ok: bool| {
            let v: Vec<f64> = rows.iter().filter(|r| r.1 == ok).map(|r| r.0[i]).collect();
            v.iter().sum::<f64>() / v.len().max(1) as f64
        };
        let third = |lo: f64, hi: f64| {
            let v: Vec<&([f64; 13], bool)> = rows
                .iter()
                .filter(|r| r.0[i] >= lo && r.0[i] < hi)
                .collect();
            let f = v.iter().filter(|r| !r.1).count();
            format!("{:>3}/{:<3}", f, v.len())
        };
        let (a, b) = (1.0 - rel / 3.0, 1.0 + rel / 3.0);
        println!(
            "{name:<10}  {:.3} / {:.3}          {}  {}  {}",
            mean(true),
            mean(false),
            third(0.0, a),
            third(a, b),
            third(b, f64::INFINITY)
        );
    }
    Ok(())
}
