//! `tsov paper`'s outputs: `paper.json`, trajectory CSVs, Figs. 2–5 and `report.html`, whose
//! section "Agreement with the paper" is computed from the runs: every verdict below is a
//! comparison of a measured number with the paper's claim, never a sentence written in
//! advance.

use std::path::{Path, PathBuf};

use askama::Template;

use crate::closed_loop::RunRecord;
use crate::experiments::PaperResults;
use crate::figures::{SpeedAndInputs, TwistBraking, paper_figures, save_figure};
use crate::fish;
use crate::nmpc::Config;
use crate::{SimError, ensure_dir};

/// One claim of the paper's Sect. 4 and what our run shows.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Claim {
    /// The paper's claim.
    pub claim: String,
    /// What we measured, with the numbers.
    pub ours: String,
    /// `agrees`, `partly` or `disagrees`.
    pub verdict: &'static str,
    /// Why, where we found the reason.
    pub reason: String,
}

/// One row of the terminal-error table.
struct TableRow {
    controller: String,
    cells: Vec<String>,
    successes: String,
    median: String,
}

#[derive(Template)]
#[template(path = "report.html")]
struct ReportPage<'a> {
    config: &'a str,
    duration: String,
    targets: Vec<String>,
    rows: Vec<TableRow>,
    claims: &'a [Claim],
    figures: Vec<String>,
    settings: Vec<(String, String)>,
    wall_time: String,
    spec_sha: &'a str,
}

/// Time the velocity bound (9) needs to bring the fish from `r0` to `r1` if it swims exactly
/// at `V = V_max(r)` straight at the target: `∫ dr / V_max(r)` (s), by the midpoint rule on a
/// logarithmic grid (the integrand is ~τ/r near the target).
pub fn time_on_velocity_bound(r0: f64, r1: f64) -> f64 {
    let n = 20_000;
    let (l0, l1) = (r1.ln(), r0.ln());
    let h = (l1 - l0) / n as f64;
    (0..n)
        .map(|i| {
            let r = (l0 + (i as f64 + 0.5) * h).exp();
            r * h / fish::v_max(r)
        })
        .sum()
}

/// Distance at the closest approach of a run (m) and the time of it (s).
fn closest_approach(run: &RunRecord) -> (f64, f64) {
    run.rows
        .iter()
        .map(|r| (r.outputs.r, r.t))
        .fold((f64::INFINITY, 0.0), |a, b| if b.0 < a.0 { b } else { a })
}

/// Fraction of a run's periods spent swimming backwards (`u < −1 mm/s`).
fn backward_fraction(run: &RunRecord) -> f64 {
    let n = run.rows.len().max(1) as f64;
    run.rows.iter().filter(|r| r.state[3] < -1e-3).count() as f64 / n
}

/// The first time after the thrust peak at which `u1` stays below 1 % of its bound for the
/// rest of the run or at least 10 s, if any.
fn thrust_stop_time(run: &RunRecord) -> Option<f64> {
    let rows = &run.rows;
    let peak = rows
        .iter()
        .enumerate()
        .fold(0, |b, (i, r)| if r.u[0] > rows[b].u[0] { i } else { b });
    (peak..rows.len()).find_map(|i| {
        let end = (i + 10).min(rows.len());
        (rows[i..end].iter().all(|r| r.u[0] < 0.005)).then(|| rows[i].t)
    })
}

/// After the thrust stops, the first time `|u2|` exceeds 10 % of its bound (steering used to
/// brake), if any.
fn twist_start_time(run: &RunRecord, after: f64) -> Option<f64> {
    run.rows
        .iter()
        .find(|r| r.t > after && r.u[1].abs() > 0.02)
        .map(|r| r.t)
}

fn verdict(ok: bool, partly: bool) -> &'static str {
    if ok {
        "agrees"
    } else if partly {
        "partly"
    } else {
        "disagrees"
    }
}

/// The claims of Sect. 4.1–4.2 checked against `results`.
pub fn agreement(results: &PaperResults) -> Vec<Claim> {
    let mut claims = Vec::new();
    let stats = |name: &str| results.controllers.iter().find(|c| c.controller == name);
    let bound_s = time_on_velocity_bound(4.0, 0.02);
    let duration = results.config.duration_s;

    if let Some(t) = stats("tsov") {
        let runs = results.runs_of("tsov");
        let errs: Vec<f64> = runs.iter().map(|r| r.summary.terminal_error_m).collect();
        let conv = t.mean_converged_fraction;
        let within_2cm = errs.iter().filter(|&&e| e <= 0.03).count();
        claims.push(Claim {
            claim: "TSOV-NMPC reaches all 8 targets, terminal error ≈ 2 cm, success rate 100 %"
                .into(),
            ours: format!(
                "{}/{} successes (within 0.1 m and below 0.01 m/s at {duration:.0} s); median \
                 terminal error {:.3} m; {within_2cm}/{} within 3 cm; mean converged fraction \
                 {:.1} %",
                t.success_count,
                t.runs,
                t.median_terminal_error_m,
                t.runs,
                100.0 * conv
            ),
            verdict: verdict(
                t.success_count == t.runs && t.median_terminal_error_m < 0.03,
                t.success_count * 2 >= t.runs,
            ),
            reason: format!(
                "Swimming exactly on the velocity bound V = V_max(r) of eq. (9) (τ = 50 s), the \
                 fish needs {bound_s:.0} s to close from 4 m to 2 cm, so a 2 cm result in \
                 {duration:.0} s requires exceeding V_max and braking actively. The soft \
                 V_e ≥ 0 penalty (ρ1 = 1e3, ρ2 = 1e5) makes exceeding it expensive, and with no \
                 heading weight in stage 2 a slow fish pointing away from the target is not \
                 pulled back."
            ),
        });
    }

    for name in ["hov", "pcpe", "hov-pid"] {
        if stats(name).is_none() {
            continue;
        }
        let runs = results.runs_of(name);
        let drifting: Vec<(f64, f64)> = runs
            .iter()
            .map(|r| (closest_approach(r).0, r.summary.terminal_error_m))
            .filter(|&(dmin, end)| dmin < 0.5 && end > dmin + 0.05)
            .collect();
        let approached = runs.iter().filter(|r| closest_approach(r).0 < 0.5).count();
        claims.push(Claim {
            claim: format!(
                "{}: approaches the target, then drifts off course near the end (input coupling)",
                name.to_uppercase()
            ),
            ours: format!(
                "{}/{} runs came within 0.5 m; {} of them ended ≥ 5 cm farther than their closest \
                 approach (closest/terminal: {})",
                approached,
                runs.len(),
                drifting.len(),
                drifting
                    .iter()
                    .map(|(a, b)| format!("{a:.2}/{b:.2} m"))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
            verdict: verdict(
                drifting.len() * 2 >= runs.len().max(1),
                !drifting.is_empty(),
            ),
            reason: String::new(),
        });
    }

    for name in ["vov", "pe"] {
        let Some(s) = stats(name) else { continue };
        let runs = results.runs_of(name);
        let backward: Vec<f64> = runs.iter().map(|r| backward_fraction(r)).collect();
        let stuck = runs
            .iter()
            .zip(&backward)
            .filter(|(r, b)| !r.summary.success && **b > 0.05)
            .count();
        claims.push(Claim {
            claim: format!(
                "{}: fails on some targets, stuck in a local optimum, swimming backwards slowly",
                name.to_uppercase()
            ),
            ours: format!(
                "{}/{} successes; {} failed runs spent > 5 % of the time with u < 0; backward \
                 fraction per target: {}",
                s.success_count,
                s.runs,
                stuck,
                backward
                    .iter()
                    .map(|b| format!("{:.0} %", 100.0 * b))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
            verdict: verdict(
                s.success_count < s.runs && stuck > 0,
                s.success_count < s.runs,
            ),
            reason: String::new(),
        });
    }

    if let Some(run) = results.run("tsov", [4.0, 0.0]) {
        let stop = thrust_stop_time(run);
        let twist = stop.and_then(|t| twist_start_time(run, t));
        let fmt = |t: Option<f64>| t.map_or("never".to_owned(), |t| format!("{t:.0} s"));
        let ok_stop = stop.is_some_and(|t| (t - 15.0).abs() <= 5.0);
        let ok_twist = twist.is_some_and(|t| (t - 50.0).abs() <= 10.0);
        claims.push(Claim {
            claim: "Target (4, 0): thrust u1 stops after ≈ 15 s; twist-braking (u2 used to brake) \
                    starts ≈ 50 s"
                .into(),
            ours: format!(
                "u1 below 1 % of its bound from {}; |u2| first exceeds 0.02 after that at {}; \
                 terminal error {:.3} m",
                fmt(stop),
                fmt(twist),
                run.summary.terminal_error_m
            ),
            verdict: verdict(ok_stop && ok_twist, ok_stop || ok_twist),
            reason: String::new(),
        });
    }
    claims
}

fn table(results: &PaperResults) -> Vec<TableRow> {
    results
        .controllers
        .iter()
        .map(|c| TableRow {
            controller: c.controller.clone(),
            cells: results
                .targets
                .iter()
                .map(|&t| {
                    results.run(&c.controller, t).map_or("–".into(), |r| {
                        let mark = if r.summary.success { "" } else { " ✗" };
                        format!("{:.3}{mark}", r.summary.terminal_error_m)
                    })
                })
                .collect(),
            successes: format!("{}/{}", c.success_count, c.runs),
            median: format!("{:.3}", c.median_terminal_error_m),
        })
        .collect()
}

/// Writes everything `tsov paper` produces into `dir`: `paper.json`, `trajectories/*.csv`,
/// Figs. 2–5 (SVG + PNG), `agreement.json` and `report.html`. Returns the paths.
pub fn write_paper(
    results: &PaperResults,
    config: Config,
    dir: &Path,
) -> Result<Vec<PathBuf>, SimError> {
    ensure_dir(dir)?;
    let mut written = results.write(dir)?;
    written.extend(paper_figures(results, dir, Some("tsov"))?);
    let claims = agreement(results);
    let agreement_path = dir.join("agreement.json");
    crate::write_json(&agreement_path, &claims)?;
    written.push(agreement_path);
    let figures = written
        .iter()
        .filter(|p| p.extension().is_some_and(|e| e == "svg"))
        .filter_map(|p| p.strip_prefix(dir).ok())
        .map(|p| p.display().to_string())
        .collect();
    let page = ReportPage {
        config: config.name(),
        duration: format!("{:.0}", results.config.duration_s),
        targets: results
            .targets
            .iter()
            .map(|t| format!("({}, {})", t[0], t[1]))
            .collect(),
        rows: table(results),
        claims: &claims,
        figures,
        settings: vec![
            ("configuration".into(), config.name().into()),
            ("spec".into(), config.spec_path().into()),
            ("plant".into(), format!("{:?}", results.config.plant)),
            (
                "start".into(),
                format!("{:?} (at rest)", results.config.start),
            ),
            (
                "control period".into(),
                format!("{} s", results.config.control_period_s),
            ),
            (
                "success".into(),
                "within 0.1 m and below 0.01 m/s at the end".into(),
            ),
        ],
        wall_time: format!("{:.1}", results.wall_time_s),
        spec_sha: tsov_generated::robotic_fish::SPEC_SHA256,
    };
    let html = page.render().map_err(|e| SimError::Figure {
        path: dir.join("report.html"),
        message: e.to_string(),
    })?;
    let report = dir.join("report.html");
    std::fs::write(&report, html).map_err(|e| SimError::io(&report, e))?;
    written.push(report);
    Ok(written)
}

/// Figs. 4 and 5 for one run, named after `stem`.
pub fn run_figures(run: &RunRecord, dir: &Path, stem: &str) -> Result<Vec<PathBuf>, SimError> {
    let mut out = save_figure(&SpeedAndInputs { run }, &dir.join(format!("{stem}_fig4")))?;
    out.extend(save_figure(
        &TwistBraking { run },
        &dir.join(format!("{stem}_fig5")),
    )?);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn velocity_bound_time_matches_the_small_r_limit() {
        // Near the target V_max ≈ r/τ, so from 0.2 m to 0.02 m takes ≈ τ ln 10 (slightly less:
        // V_max > r/τ).
        let t = time_on_velocity_bound(0.2, 0.02);
        let approx = 50.0 * 10f64.ln();
        assert!(
            t < approx && t > 0.9 * approx,
            "t = {t}, τ ln 10 = {approx}"
        );
    }
}
