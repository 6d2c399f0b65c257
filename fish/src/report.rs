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

/// One target of the side-by-side comparison of the two configurations' TSOV.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ComparisonRow {
    /// Target `(x, y)`.
    pub target: String,
    /// Paper configuration: terminal error (m), final speed (m/s), arrival (s or `–`).
    pub paper: (String, String, String),
    /// Default configuration: the same three.
    pub default: (String, String, String),
    /// The best open-loop time to arrive ([`crate::min_time`]) (s or `–`).
    pub min_time: String,
}

/// The report section comparing the paper-faithful and default configurations:
/// TSOV on the 8 paper targets with both, and a seeded random sweep with both.
pub struct Comparison {
    /// TSOV of the paper configuration on the paper targets.
    pub paper_runs: Vec<RunRecord>,
    /// TSOV of the default configuration on the same targets.
    pub default_runs: Vec<RunRecord>,
    /// The sweep with the paper configuration.
    pub paper_sweep: crate::sweep::SweepResults,
    /// The same sweep with the default configuration.
    pub default_sweep: crate::sweep::SweepResults,
    /// The best open-loop time to arrive at each target from rest facing +x (s), from the
    /// generic starts of [`crate::min_time::min_time`] only (no controller's inputs).
    pub min_times: Vec<Option<f64>>,
}

impl Comparison {
    /// Runs TSOV of both configurations on `targets` for `duration_s` (averaged plant, from
    /// rest at the origin) and the sweep of `cases` cases from `seed` with both.
    pub fn run(targets: &[[f64; 2]], duration_s: f64, cases: usize, seed: u64) -> Self {
        use rayon::prelude::*;
        let run_all = |config: Config| -> Vec<RunRecord> {
            let Ok(f) = crate::nmpc::factory("tsov", config) else {
                return Vec::new();
            };
            targets
                .par_iter()
                .map(|&t| {
                    let mut c = f.build();
                    let mut p = crate::AveragedPlant::new();
                    crate::run_closed_loop(c.as_mut(), &mut p, t, [0.0; 6], duration_s, 1.0, 0.0, 0)
                })
                .collect()
        };
        let sweep = |config: Config| {
            let f = crate::nmpc::factory("tsov", config)
                .unwrap_or_else(|_| crate::experiments::ControllerFactory::pid());
            crate::sweep::run_sweep(
                &f,
                config.name(),
                &crate::sweep::SweepSpec::new(cases, seed),
            )
        };
        let min_times = targets
            .par_iter()
            .map(|t| {
                crate::min_time::min_time(
                    t[0].hypot(t[1]),
                    t[1].atan2(t[0]),
                    &[],
                    &crate::min_time::MinTimeSettings::default(),
                )
                .map(|m| m.time_s)
            })
            .collect();
        Comparison {
            min_times,
            paper_runs: run_all(Config::Paper),
            default_runs: run_all(Config::Default),
            paper_sweep: sweep(Config::Paper),
            default_sweep: sweep(Config::Default),
        }
    }

    fn rows(&self) -> Vec<ComparisonRow> {
        let cell = |r: &RunRecord| {
            (
                format!("{:.4}", r.summary.terminal_error_m),
                format!("{:.4}", r.summary.final_speed_mps),
                r.summary
                    .time_to_arrive_s
                    .map_or("–".to_owned(), |t| format!("{t:.0}")),
            )
        };
        self.paper_runs
            .iter()
            .zip(&self.default_runs)
            .enumerate()
            .map(|(i, (p, d))| ComparisonRow {
                target: format!("({}, {})", p.summary.target[0], p.summary.target[1]),
                paper: cell(p),
                default: cell(d),
                min_time: self
                    .min_times
                    .get(i)
                    .copied()
                    .flatten()
                    .map_or("–".to_owned(), |t| format!("{t:.0}")),
            })
            .collect()
    }

    fn sweep_rows(&self) -> Vec<(String, String, String)> {
        let (p, d) = (&self.paper_sweep.summary, &self.default_sweep.summary);
        let opt = |v: Option<f64>| v.map_or("–".to_owned(), |v| format!("{v:.2}"));
        vec![
            (
                "successes (5 cm, 1 cm/s at the end)".into(),
                format!("{}/{}", p.successes, p.cases),
                format!("{}/{}", d.successes, d.cases),
            ),
            (
                "solves Solved".into(),
                format!("{:.1} %", 100.0 * p.solved_fraction),
                format!("{:.1} %", 100.0 * d.solved_fraction),
            ),
            (
                "median terminal error (m)".into(),
                format!("{:.4}", p.median_terminal_error_m),
                format!("{:.4}", d.median_terminal_error_m),
            ),
            (
                "median arrival / lower bound".into(),
                opt(p.median_time_ratio),
                opt(d.median_time_ratio),
            ),
            (
                "median arrival / best open-loop time".into(),
                opt(p.median_min_time_ratio),
                opt(d.median_min_time_ratio),
            ),
            (
                "90th percentile arrival / best open-loop time".into(),
                opt(p.p90_min_time_ratio),
                opt(d.p90_min_time_ratio),
            ),
            (
                "largest solve time (ms)".into(),
                format!("{:.0}", self.paper_sweep.timing.max_solve_us / 1e3),
                format!("{:.0}", self.default_sweep.timing.max_solve_us / 1e3),
            ),
        ]
    }

    /// The account of what limits the paper configuration, from the measured runs.
    fn account(&self) -> Vec<String> {
        let still = self
            .paper_runs
            .iter()
            .filter(|r| r.summary.path_length_m < 0.1)
            .map(|r| format!("({}, {})", r.summary.target[0], r.summary.target[1]))
            .collect::<Vec<_>>();
        let bound = time_on_velocity_bound(4.0, 0.02);
        vec![
            format!(
                "Velocity bound: swimming exactly at V_max(r) with τ = 50 s takes {bound:.0} s \
                 from 4 m to 2 cm, so the faithful V_e ≥ 0 penalty forbids a 2 cm result in 100 s \
                 (the default spec makes τ a parameter, 8 s)."
            ),
            format!(
                "Stand-still optimum: the faithful TSOV never moved toward {} (path < 0.1 m). \
                 From rest the cold start w = 0 converges, in both the generated and the \
                 reference solver, to a local optimum about twice the cost of turning and \
                 swimming (docs/faithful-limits.md: multi-start); the α_v = atan2(·) of the \
                 regularised surge u + ε jumps by ±45° for a sway of 1 mm/s, which builds the \
                 barrier around w = 0.",
                if still.is_empty() {
                    "no target".to_owned()
                } else {
                    still.join(", ")
                }
            ),
            "No heading weight in stage 2 (Q = diag(100, 0, 10)): a fish that overshoots or whose \
             velocity points away is not pulled back; the default formulation keeps a distance- \
             faded heading residual and tracks a velocity vector aimed at the target."
                .to_owned(),
        ]
    }
}

/// Both configurations' TSOV trajectories on the paper targets, side by side.
struct ComparisonFigure<'a> {
    cmp: &'a Comparison,
}

impl crate::figures::Figure for ComparisonFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (1000, 520)
    }

    fn draw<DB: plotters::prelude::DrawingBackend>(
        &self,
        root: &plotters::prelude::DrawingArea<DB, plotters::coord::Shift>,
    ) -> crate::figures::DrawResult
    where
        DB::ErrorType: 'static,
    {
        use plotters::prelude::*;
        let panels = root.split_evenly((1, 2));
        for (panel, (runs, title)) in panels.iter().zip([
            (&self.cmp.paper_runs, "TSOV, paper configuration"),
            (&self.cmp.default_runs, "TSOV, default configuration"),
        ]) {
            let mut chart = ChartBuilder::on(panel)
                .caption(title, ("sans-serif", 18))
                .margin(10)
                .x_label_area_size(35)
                .y_label_area_size(40)
                .build_cartesian_2d(-5.5f64..5.5f64, -5.5f64..5.5f64)?;
            chart
                .configure_mesh()
                .x_desc("X (m)")
                .y_desc("Y (m)")
                .draw()?;
            for (i, run) in runs.iter().enumerate() {
                let color = Palette99::pick(i).to_rgba();
                let mut pts: Vec<(f64, f64)> =
                    run.rows.iter().map(|r| (r.state[0], r.state[1])).collect();
                pts.push((run.summary.final_state[0], run.summary.final_state[1]));
                chart.draw_series(LineSeries::new(pts, color.stroke_width(2)))?;
                let t = run.summary.target;
                chart.draw_series(std::iter::once(Cross::new((t[0], t[1]), 6, RED)))?;
            }
        }
        Ok(())
    }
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
    /// The comparison section: per-target rows, sweep rows, account, figure, sweep figures.
    comparison: Option<ComparisonView>,
}

/// The comparison section as the template shows it.
struct ComparisonView {
    rows: Vec<ComparisonRow>,
    sweep_rows: Vec<(String, String, String)>,
    sweep_cases: usize,
    sweep_seed: u64,
    account: Vec<String>,
    figures: Vec<String>,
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

/// Why failed runs that did not drift ended short: still closing on the target in the last
/// 10 s, at a speed compared with the velocity bound `V_max(r)` of eq. (9) at the end. Empty
/// when there is no such run.
fn creeping_reason(runs: &[&RunRecord]) -> String {
    let creeping: Vec<(f64, f64)> = runs
        .iter()
        .filter(|r| !r.summary.success)
        .filter_map(|r| {
            let n = r.rows.len();
            let earlier = r.rows.get(n.checked_sub(11)?)?.outputs.r;
            let end = r.summary.terminal_error_m;
            let ratio = r.summary.final_speed_mps / fish::v_max(end);
            (end < earlier && end <= closest_approach(r).0 + 0.05).then_some((end, ratio))
        })
        .collect();
    if creeping.is_empty() {
        return String::new();
    }
    let mut ratios: Vec<f64> = creeping.iter().map(|c| c.1).collect();
    ratios.sort_by(f64::total_cmp);
    let median = ratios[ratios.len() / 2];
    let why = if median <= 2.0 {
        "They creep along the velocity bound (9), which near the target allows only ≈ r/τ with \
         τ = 50 s, so they run out of time rather than drift."
    } else {
        "They are not held back by the velocity bound: they are still converging when the run \
         ends."
    };
    format!(
        "{} failed runs did not drift: they were still closing on the target over the last 10 s, \
         ending {:.2}–{:.2} m short at a speed of {:.2}–{:.2} × V_max(r) (median {:.2}). {why}",
        creeping.len(),
        creeping.iter().map(|c| c.0).fold(f64::INFINITY, f64::min),
        creeping.iter().map(|c| c.0).fold(0.0, f64::max),
        ratios[0],
        ratios[ratios.len() - 1],
        median,
    )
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
                "{}/{} successes (within 5 cm and below 1 cm/s over ground at {duration:.0} s); median \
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
            reason: if drifting.len() * 2 >= runs.len().max(1) {
                String::new()
            } else {
                creeping_reason(&runs)
            },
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
    write_paper_with_comparison(results, config, dir, None)
}

/// As [`write_paper`], plus the section comparing the paper-faithful and default
/// configurations when `comparison` is given (`comparison/` holds its JSON and figures).
pub fn write_paper_with_comparison(
    results: &PaperResults,
    config: Config,
    dir: &Path,
    comparison: Option<&Comparison>,
) -> Result<Vec<PathBuf>, SimError> {
    ensure_dir(dir)?;
    let mut comparison_view = None;
    let mut comparison_files = Vec::new();
    if let Some(cmp) = comparison {
        let cdir = dir.join("comparison");
        ensure_dir(&cdir)?;
        comparison_files.extend(cmp.paper_sweep.write(&cdir.join("sweep_paper"))?);
        comparison_files.extend(cmp.default_sweep.write(&cdir.join("sweep_default"))?);
        comparison_files.extend(save_figure(
            &ComparisonFigure { cmp },
            &cdir.join("trajectories_paper_vs_default"),
        )?);
        let rows = cmp.rows();
        let table_path = cdir.join("comparison.json");
        crate::write_json(&table_path, &rows)?;
        comparison_files.push(table_path);
        comparison_view = Some(ComparisonView {
            rows,
            sweep_rows: cmp.sweep_rows(),
            sweep_cases: cmp.default_sweep.spec.cases,
            sweep_seed: cmp.default_sweep.spec.seed,
            account: cmp.account(),
            figures: comparison_files
                .iter()
                .filter(|p| p.extension().is_some_and(|e| e == "svg"))
                .filter_map(|p| p.strip_prefix(dir).ok())
                .map(|p| p.display().to_string())
                .collect(),
        });
    }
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
        comparison: comparison_view,
    };
    let html = page.render().map_err(|e| SimError::Figure {
        path: dir.join("report.html"),
        message: e.to_string(),
    })?;
    let report = dir.join("report.html");
    std::fs::write(&report, html).map_err(|e| SimError::io(&report, e))?;
    written.push(report);
    written.extend(comparison_files);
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
