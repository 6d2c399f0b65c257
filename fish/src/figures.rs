//! Figures 2–6 of the paper from our runs, each written as SVG and PNG with `plotters`.
//!
//! Each figure is a small struct implementing [`Figure`], drawn once per backend by
//! [`save_figure`]. PNG text is rendered with the system's DejaVu Sans through plotters'
//! default `ttf` feature (font-kit + fontconfig).

use std::error::Error;
use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::SimError;
use crate::closed_loop::RunRecord;
use crate::deploy::DeployResults;
use crate::experiments::PaperResults;
use crate::fish::{ErrorOutputs, free_deceleration, free_distance, v_max};

/// What a figure's drawing returns.
pub type DrawResult = Result<(), Box<dyn Error>>;

/// Font family used for all text.
const FONT: &str = "sans-serif";

/// Distinct line colours (the "tab10" palette).
const COLORS: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// A figure that can draw itself on any plotters backend.
pub trait Figure {
    /// Size in pixels.
    fn size(&self) -> (u32, u32);
    /// Draws on `root` (already filled white).
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static;
}

/// Draws `fig` to `{stem}.svg` and `{stem}.png`; returns both paths.
pub fn save_figure(fig: &impl Figure, stem: &Path) -> Result<Vec<PathBuf>, SimError> {
    let svg = stem.with_extension("svg");
    let png = stem.with_extension("png");
    let err = |path: &Path, e: Box<dyn Error>| SimError::Figure {
        path: path.to_owned(),
        message: e.to_string(),
    };
    {
        let root = SVGBackend::new(&svg, fig.size()).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(&svg, e.into()))?;
        fig.draw(&root).map_err(|e| err(&svg, e))?;
        root.present().map_err(|e| err(&svg, e.into()))?;
    }
    {
        let root = BitMapBackend::new(&png, fig.size()).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(&png, e.into()))?;
        fig.draw(&root).map_err(|e| err(&png, e))?;
        root.present().map_err(|e| err(&png, e.into()))?;
    }
    Ok(vec![svg, png])
}

/// A five-pointed star (the paper's "red pentagram") of outer radius `r` at `c`.
fn star(c: (f64, f64), r: f64) -> Vec<(f64, f64)> {
    (0..10)
        .map(|k| {
            let a = std::f64::consts::FRAC_PI_2 + f64::from(k) * std::f64::consts::PI / 5.0;
            let rad = if k % 2 == 0 { r } else { 0.4 * r };
            (c.0 + rad * a.cos(), c.1 + rad * a.sin())
        })
        .collect()
}

/// The trajectory of a run (every control instant and the final state) as `(X, Y)` points.
fn xy_path(run: &RunRecord) -> Vec<(f64, f64)> {
    let mut pts: Vec<(f64, f64)> = run.rows.iter().map(|r| (r.state[0], r.state[1])).collect();
    pts.push((run.summary.final_state[0], run.summary.final_state[1]));
    pts
}

/// A square axis range `[−h, h]` covering all points, at least `[−min_h, min_h]`.
fn square_range<'a>(points: impl Iterator<Item = &'a (f64, f64)>, min_h: f64) -> f64 {
    let m = points.fold(min_h, |m, p| m.max(p.0.abs()).max(p.1.abs()));
    (m * 1.08).ceil()
}

/// Fig. 2: one panel per controller with its trajectories to every target (targets as red
/// stars).
pub struct TrajectoryGrid<'a> {
    /// The sweep.
    pub results: &'a PaperResults,
}

impl Figure for TrajectoryGrid<'_> {
    fn size(&self) -> (u32, u32) {
        let n = self.results.controller_names.len().max(1);
        let cols = n.min(3) as u32;
        let rows = n.div_ceil(3) as u32;
        (cols * 480, rows * 500)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let names = &self.results.controller_names;
        let n = names.len().max(1);
        let panels = root.split_evenly((n.div_ceil(3), n.min(3)));
        let all: Vec<(f64, f64)> = self.results.runs.iter().flat_map(xy_path).collect();
        let targets: Vec<(f64, f64)> = self.results.targets.iter().map(|t| (t[0], t[1])).collect();
        let h = square_range(all.iter().chain(&targets), 5.0);
        for (k, (name, area)) in names.iter().zip(panels.iter()).enumerate() {
            let stats = self
                .results
                .controllers
                .iter()
                .find(|c| &c.controller == name);
            let caption = match stats {
                Some(s) => format!(
                    "({}) {}: {}/{} success",
                    (b'a' + k as u8) as char,
                    name,
                    s.success_count,
                    s.runs
                ),
                None => name.clone(),
            };
            let mut chart = ChartBuilder::on(area)
                .caption(caption, (FONT, 20))
                .margin(12)
                .margin_right(28)
                .x_label_area_size(36)
                .y_label_area_size(44)
                .build_cartesian_2d(-h..h, -h..h)?;
            chart
                .configure_mesh()
                .x_desc("X [m]")
                .y_desc("Y [m]")
                .label_style((FONT, 14))
                .draw()?;
            for (i, run) in self.results.runs_of(name).iter().enumerate() {
                chart.draw_series(LineSeries::new(
                    xy_path(run),
                    COLORS[i % COLORS.len()].stroke_width(2),
                ))?;
            }
            for t in &targets {
                chart.draw_series(std::iter::once(Polygon::new(
                    star(*t, 0.025 * 2.0 * h),
                    RED.filled(),
                )))?;
            }
            chart.draw_series(std::iter::once(Circle::new((0.0, 0.0), 4, BLACK.filled())))?;
        }
        Ok(())
    }
}

/// Fig. 3: terminal error per controller as a box plot on a log scale, with every run as a
/// dot (box: quartiles; line: median; whiskers: min and max).
pub struct TerminalErrorBoxplot<'a> {
    /// The sweep.
    pub results: &'a PaperResults,
}

/// Quartiles by linear interpolation between order statistics: `[min, q1, median, q3, max]`.
fn quartiles(values: &[f64]) -> [f64; 5] {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let q = |p: f64| {
        let pos = p * (v.len() - 1) as f64;
        let (i, f) = (pos.floor() as usize, pos.fract());
        if i + 1 < v.len() {
            v[i] * (1.0 - f) + v[i + 1] * f
        } else {
            v[i]
        }
    };
    [q(0.0), q(0.25), q(0.5), q(0.75), q(1.0)]
}

impl Figure for TerminalErrorBoxplot<'_> {
    fn size(&self) -> (u32, u32) {
        (160 * self.results.controller_names.len().max(4) as u32, 600)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let names = self.results.controller_names.clone();
        let floor = 1e-3;
        let errors: Vec<Vec<f64>> = names
            .iter()
            .map(|n| {
                self.results
                    .records
                    .iter()
                    .filter(|r| &r.controller == n)
                    .map(|r| r.terminal_error_m.max(floor))
                    .collect()
            })
            .collect();
        let top = errors.iter().flatten().fold(1.0_f64, |m, &e| m.max(e)) * 2.0;
        let n = names.len() as f64;
        let mut chart = ChartBuilder::on(root)
            .caption("Terminal error per controller", (FONT, 22))
            .margin(15)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(-0.5..(n - 0.5), (floor..top).log_scale())?;
        let label_names = names.clone();
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(names.len())
            .x_label_formatter(&move |x| {
                let i = x.round();
                if (x - i).abs() < 1e-6 && i >= 0.0 {
                    label_names.get(i as usize).cloned().unwrap_or_default()
                } else {
                    String::new()
                }
            })
            .y_desc("terminal error [m] (log; floored at 1 mm)")
            .label_style((FONT, 15))
            .draw()?;
        for (i, e) in errors.iter().enumerate() {
            if e.is_empty() {
                continue;
            }
            let x = i as f64;
            let color = COLORS[i % COLORS.len()];
            let [lo, q1, med, q3, hi] = quartiles(e);
            chart.draw_series(std::iter::once(PathElement::new(
                vec![(x, lo), (x, q1)],
                BLACK,
            )))?;
            chart.draw_series(std::iter::once(PathElement::new(
                vec![(x, q3), (x, hi)],
                BLACK,
            )))?;
            for w in [lo, hi] {
                chart.draw_series(std::iter::once(PathElement::new(
                    vec![(x - 0.12, w), (x + 0.12, w)],
                    BLACK,
                )))?;
            }
            chart.draw_series(std::iter::once(Rectangle::new(
                [(x - 0.25, q1), (x + 0.25, q3)],
                color.mix(0.35).filled(),
            )))?;
            chart.draw_series(std::iter::once(Rectangle::new(
                [(x - 0.25, q1), (x + 0.25, q3)],
                color.stroke_width(2),
            )))?;
            chart.draw_series(std::iter::once(PathElement::new(
                vec![(x - 0.25, med), (x + 0.25, med)],
                BLACK.stroke_width(3),
            )))?;
            chart.draw_series(e.iter().enumerate().map(|(k, &v)| {
                Circle::new((x + 0.32 + 0.015 * (k % 4) as f64, v), 3, color.filled())
            }))?;
        }
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(-0.5, 0.1), (n - 0.5, 0.1)],
                RED.stroke_width(1),
            )))?
            .label("success radius 0.1 m")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED));
        chart
            .configure_series_labels()
            .label_font((FONT, 14))
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()?;
        Ok(())
    }
}

/// The braking phase of a run: from the instant of largest surge speed to the end.
/// Returns the row index where it starts.
pub fn braking_start(run: &RunRecord) -> usize {
    run.rows.iter().enumerate().fold(0, |best, (i, r)| {
        if r.state[3] > run.rows[best].state[3] {
            i
        } else {
            best
        }
    })
}

/// Step-plot points of an input held over each period.
fn held(run: &RunRecord, k: usize) -> Vec<(f64, f64)> {
    let mut pts = Vec::with_capacity(2 * run.rows.len());
    for (i, r) in run.rows.iter().enumerate() {
        let t1 = run.rows.get(i + 1).map_or(run.summary.duration_s, |n| n.t);
        pts.push((r.t, r.u[k]));
        pts.push((t1, r.u[k]));
    }
    pts
}

/// Fig. 4: surge velocity `u` with `V_max(r(t))` and the free-deceleration curve (6) from the
/// instant of largest surge speed, and the inputs `u1`, `u2`, against time.
pub struct SpeedAndInputs<'a> {
    /// The run (the paper: TSOV toward (4, 0)).
    pub run: &'a RunRecord,
}

impl Figure for SpeedAndInputs<'_> {
    fn size(&self) -> (u32, u32) {
        (1000, 950)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let run = self.run;
        let t_end = run.summary.duration_s.max(1.0);
        let title = format!(
            "{} toward ({}, {})",
            run.summary.controller, run.summary.target[0], run.summary.target[1]
        );
        let (top, rest) = root.split_vertically(430);
        let (mid, bottom) = rest.split_vertically(260);
        let mut samples: Vec<(f64, [f64; 6])> = run.rows.iter().map(|r| (r.t, r.state)).collect();
        samples.push((run.summary.duration_s, run.summary.final_state));
        let u: Vec<(f64, f64)> = samples.iter().map(|(t, s)| (*t, s[3])).collect();
        let vmax: Vec<(f64, f64)> = samples
            .iter()
            .map(|(t, s)| (*t, v_max(ErrorOutputs::at(s, run.summary.target).r)))
            .collect();
        let k0 = braking_start(run);
        let (t0, v0) = (
            run.rows.get(k0).map_or(0.0, |r| r.t),
            run.rows.get(k0).map_or(0.0, |r| r.state[3]),
        );
        let free: Vec<(f64, f64)> = (0..=200)
            .map(|i| t0 + (t_end - t0) * f64::from(i) / 200.0)
            .map(|t| (t, free_deceleration(v0, t - t0)))
            .collect();
        let u_top = u.iter().chain(&free).fold(0.02_f64, |m, p| m.max(p.1)) * 1.25;
        let u_bottom = u.iter().fold(0.0_f64, |m, p| m.min(p.1)) * 1.25;
        let mut c = ChartBuilder::on(&top)
            .caption(format!("(a) surge velocity, {title}"), (FONT, 20))
            .margin(12)
            .margin_right(28)
            .x_label_area_size(30)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..t_end, u_bottom..u_top)?;
        c.configure_mesh()
            .y_desc("u [m/s]")
            .label_style((FONT, 14))
            .draw()?;
        c.draw_series(LineSeries::new(u.clone(), COLORS[3].stroke_width(2)))?
            .label("u")
            .legend(|(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], COLORS[3].stroke_width(2))
            });
        let vmax_clipped: Vec<(f64, f64)> = vmax.iter().map(|&(t, v)| (t, v.min(u_top))).collect();
        c.draw_series(DashedLineSeries::new(
            vmax_clipped,
            3,
            4,
            COLORS[2].stroke_width(2),
        ))?
        .label("V_max(r(t)), eq. (9)")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], COLORS[2].stroke_width(2)));
        c.draw_series(DashedLineSeries::new(
            free,
            14,
            5,
            COLORS[0].stroke_width(2),
        ))?
        .label(format!("free deceleration (6) from t = {t0:.0} s"))
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], COLORS[0].stroke_width(2)));
        c.configure_series_labels()
            .label_font((FONT, 14))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()?;

        for (area, k, name, lo, hi) in [
            (&mid, 0usize, "(b) thrust u1", -0.02, 0.52),
            (&bottom, 1, "(c) steering u2", -0.21, 0.21),
        ] {
            let mut c = ChartBuilder::on(area)
                .caption(name, (FONT, 20))
                .margin(12)
                .margin_right(28)
                .x_label_area_size(36)
                .y_label_area_size(60)
                .build_cartesian_2d(0.0..t_end, lo..hi)?;
            let desc = if k == 0 { "u1" } else { "u2" };
            let mut mesh = c.configure_mesh();
            mesh.y_desc(desc).label_style((FONT, 14));
            if k == 1 {
                mesh.x_desc("t [s]");
            }
            mesh.draw()?;
            c.draw_series(LineSeries::new(held(run, k), COLORS[k].stroke_width(2)))?;
        }
        Ok(())
    }
}

/// Fig. 5: the twist-braking view over the braking phase ([`braking_start`] to the end): the
/// path with the body axis drawn along it next to the reference case (free deceleration (7)
/// along the heading at the start of braking), and the sway velocity `v`, yaw rate `ω` and
/// heading `ψ` against time.
pub struct TwistBraking<'a> {
    /// The run (the paper: TSOV toward (4, 0)).
    pub run: &'a RunRecord,
}

impl Figure for TwistBraking<'_> {
    fn size(&self) -> (u32, u32) {
        (1200, 900)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let run = self.run;
        let k0 = braking_start(run);
        let mut samples: Vec<(f64, [f64; 6])> = run.rows[k0.min(run.rows.len())..]
            .iter()
            .map(|r| (r.t, r.state))
            .collect();
        samples.push((run.summary.duration_s, run.summary.final_state));
        let (t0, s0) = samples[0];
        let t_end = run.summary.duration_s.max(t0 + 1.0);
        let areas = root.split_evenly((2, 2));

        // (a) path with body axes and the reference free-deceleration path.
        let path: Vec<(f64, f64)> = samples.iter().map(|(_, s)| (s[0], s[1])).collect();
        let reference: Vec<(f64, f64)> = (0..=100)
            .map(|i| {
                let d = free_distance(s0[3], (t_end - t0) * f64::from(i) / 100.0);
                (s0[0] + d * s0[2].cos(), s0[1] + d * s0[2].sin())
            })
            .collect();
        let target = (run.summary.target[0], run.summary.target[1]);
        let pts: Vec<(f64, f64)> = path
            .iter()
            .chain(&reference)
            .chain(std::iter::once(&target))
            .copied()
            .collect();
        let (xmin, xmax) = pts
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
                (a.min(p.0), b.max(p.0))
            });
        let (ymin, ymax) = pts
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
                (a.min(p.1), b.max(p.1))
            });
        let half = (0.5 * (xmax - xmin).max(ymax - ymin)).max(0.1) * 1.15;
        let (cx, cy) = (0.5 * (xmin + xmax), 0.5 * (ymin + ymax));
        let mut c = ChartBuilder::on(&areas[0])
            .caption(
                format!("(a) path from t = {t0:.0} s (largest surge speed)"),
                (FONT, 18),
            )
            .margin(12)
            .margin_right(28)
            .x_label_area_size(36)
            .y_label_area_size(56)
            .build_cartesian_2d((cx - half)..(cx + half), (cy - half)..(cy + half))?;
        c.configure_mesh()
            .x_desc("X [m]")
            .y_desc("Y [m]")
            .label_style((FONT, 13))
            .draw()?;
        c.draw_series(LineSeries::new(path, COLORS[3].stroke_width(2)))?
            .label(run.summary.controller.clone())
            .legend(|(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], COLORS[3].stroke_width(2))
            });
        c.draw_series(DashedLineSeries::new(
            reference,
            8,
            4,
            COLORS[0].stroke_width(2),
        ))?
        .label("reference: viscous braking only")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], COLORS[0].stroke_width(2)));
        // Body axes (heading), spaced so that consecutive ones do not overlap.
        let axis = 0.04 * half;
        let mut ticks: Vec<[f64; 6]> = Vec::new();
        for (_, s) in &samples {
            let far = ticks
                .last()
                .is_none_or(|l| (s[0] - l[0]).hypot(s[1] - l[1]) >= 3.0 * axis);
            if far {
                ticks.push(*s);
            }
        }
        c.draw_series(ticks.iter().map(|s| {
            let (dx, dy) = (axis * s[2].cos(), axis * s[2].sin());
            PathElement::new(
                vec![(s[0] - dx, s[1] - dy), (s[0] + dx, s[1] + dy)],
                BLACK.stroke_width(2),
            )
        }))?
        .label("body axis")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(2)));
        c.draw_series(std::iter::once(Polygon::new(
            star(target, 0.04 * half),
            RED.filled(),
        )))?;
        c.configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .label_font((FONT, 13))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()?;

        for (area, idx, name, unit) in [
            (&areas[1], 4usize, "(b) sway velocity v", "v [m/s]"),
            (&areas[2], 5, "(c) yaw rate ω", "ω [rad/s]"),
            (&areas[3], 2, "(d) heading ψ", "ψ [rad]"),
        ] {
            let series: Vec<(f64, f64)> = samples.iter().map(|(t, s)| (*t, s[idx])).collect();
            let (lo, hi) = series
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
                    (a.min(p.1), b.max(p.1))
                });
            let pad = ((hi - lo) * 0.1).max(1e-3);
            let mut c = ChartBuilder::on(area)
                .caption(name, (FONT, 18))
                .margin(12)
                .margin_right(28)
                .x_label_area_size(36)
                .y_label_area_size(64)
                .build_cartesian_2d(t0..t_end, (lo - pad)..(hi + pad))?;
            c.configure_mesh()
                .x_desc("t [s]")
                .y_desc(unit)
                .label_style((FONT, 13))
                .draw()?;
            c.draw_series(LineSeries::new(
                series,
                COLORS[idx % COLORS.len()].stroke_width(2),
            ))?;
        }
        Ok(())
    }
}

/// Fig. 6: the deployment mission — the path with the sensors (numbered in visiting order),
/// `x(t)` and `y(t)` with the leg targets, and the speed.
pub struct Deployment<'a> {
    /// The mission.
    pub results: &'a DeployResults,
}

impl Figure for Deployment<'_> {
    fn size(&self) -> (u32, u32) {
        (1200, 1000)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let d = self.results;
        let mut samples: Vec<(f64, [f64; 6], usize)> = d
            .rows
            .iter()
            .zip(&d.row_legs)
            .map(|(r, &l)| (r.t, r.state, l))
            .collect();
        samples.push((
            d.final_sample.0,
            d.final_sample.1,
            d.legs.len().saturating_sub(1),
        ));
        let t_end = d.total_time_s.max(1.0);
        let areas = root.split_evenly((2, 2));

        let path: Vec<(f64, f64)> = samples.iter().map(|(_, s, _)| (s[0], s[1])).collect();
        let sensors: Vec<(f64, f64)> = d.sensors.iter().map(|s| (s[0], s[1])).collect();
        let h = square_range(path.iter().chain(&sensors), 1.0);
        let mut c = ChartBuilder::on(&areas[0])
            .caption(
                format!("(a) path, {} ({} sensors)", d.controller, d.sensors.len()),
                (FONT, 18),
            )
            .margin(12)
            .margin_right(28)
            .x_label_area_size(36)
            .y_label_area_size(48)
            .build_cartesian_2d(-h..h, -h..h)?;
        c.configure_mesh()
            .x_desc("X [m]")
            .y_desc("Y [m]")
            .label_style((FONT, 13))
            .draw()?;
        let mut tour = vec![(0.0, 0.0)];
        tour.extend(d.order.iter().map(|&i| sensors[i]));
        tour.push((0.0, 0.0));
        c.draw_series(DashedLineSeries::new(tour, 5, 5, COLORS[7].stroke_width(1)))?
            .label(format!("GA tour {:.2} m", d.tour_length_m))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], COLORS[7]));
        c.draw_series(LineSeries::new(path, COLORS[0].stroke_width(2)))?
            .label(format!("path {:.2} m", d.path_length_m))
            .legend(|(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], COLORS[0].stroke_width(2))
            });
        for (k, &i) in d.order.iter().enumerate() {
            let p = sensors[i];
            c.draw_series(std::iter::once(Polygon::new(
                star(p, 0.04 * h),
                RED.filled(),
            )))?;
            c.draw_series(std::iter::once(Text::new(
                format!("{}", k + 1),
                (p.0 + 0.05 * h, p.1 + 0.03 * h),
                (FONT, 16),
            )))?;
        }
        c.draw_series(std::iter::once(Circle::new((0.0, 0.0), 5, BLACK.filled())))?;
        c.configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .label_font((FONT, 13))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()?;

        for (area, idx, name) in [
            (&areas[1], 0usize, "(b) x-direction displacement"),
            (&areas[2], 1, "(c) y-direction displacement"),
        ] {
            let series: Vec<(f64, f64)> = samples.iter().map(|(t, s, _)| (*t, s[idx])).collect();
            let goal: Vec<(f64, f64)> = samples
                .iter()
                .map(|(t, _, l)| (*t, d.leg_target(*l)[idx]))
                .collect();
            let mut c = ChartBuilder::on(area)
                .caption(name, (FONT, 18))
                .margin(12)
                .margin_right(28)
                .x_label_area_size(36)
                .y_label_area_size(48)
                .build_cartesian_2d(0.0..t_end, -h..h)?;
            let unit = if idx == 0 { "X [m]" } else { "Y [m]" };
            c.configure_mesh()
                .x_desc("t [s]")
                .y_desc(unit)
                .label_style((FONT, 13))
                .draw()?;
            c.draw_series(DashedLineSeries::new(goal, 6, 4, RED.stroke_width(1)))?
                .label("target")
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED));
            c.draw_series(LineSeries::new(series, COLORS[idx].stroke_width(2)))?
                .label(if idx == 0 { "X" } else { "Y" })
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], COLORS[idx].stroke_width(2))
                });
            c.configure_series_labels()
                .position(SeriesLabelPosition::UpperLeft)
                .label_font((FONT, 13))
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .draw()?;
        }

        let speed: Vec<(f64, f64)> = samples
            .iter()
            .map(|(t, s, _)| (*t, s[3].hypot(s[4])))
            .collect();
        let top = speed.iter().fold(0.01_f64, |m, p| m.max(p.1)) * 1.15;
        let mut c = ChartBuilder::on(&areas[3])
            .caption("(d) resultant velocity", (FONT, 18))
            .margin(12)
            .margin_right(28)
            .x_label_area_size(36)
            .y_label_area_size(56)
            .build_cartesian_2d(0.0..t_end, (-0.02 * top)..top)?;
        c.configure_mesh()
            .x_desc("t [s]")
            .y_desc("|V| [m/s]")
            .label_style((FONT, 13))
            .draw()?;
        c.draw_series(LineSeries::new(speed, COLORS[2].stroke_width(2)))?;
        let ends: Vec<f64> = d.legs.iter().map(|l| l.end_time_s).collect();
        c.draw_series(
            ends.iter()
                .map(|&t| PathElement::new(vec![(t, 0.0), (t, top)], RED.stroke_width(1))),
        )?
        .label("leg ends (target switch)")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED));
        c.configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .label_font((FONT, 13))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()?;
        Ok(())
    }
}

/// Writes Figs. 2–5 for a sweep into `dir` (`fig2_trajectories`, `fig3_terminal_error`,
/// `fig4_speed_inputs`, `fig5_twist_braking`, each `.svg` and `.png`). Figs. 4–5 use the
/// run of `focus_controller` (or the first controller) toward `(4, 0)` (or the first target).
pub fn paper_figures(
    results: &PaperResults,
    dir: &Path,
    focus_controller: Option<&str>,
) -> Result<Vec<PathBuf>, SimError> {
    crate::ensure_dir(dir)?;
    let mut out = save_figure(&TrajectoryGrid { results }, &dir.join("fig2_trajectories"))?;
    out.extend(save_figure(
        &TerminalErrorBoxplot { results },
        &dir.join("fig3_terminal_error"),
    )?);
    let name = focus_controller
        .filter(|n| results.controller_names.iter().any(|c| c == n))
        .or_else(|| results.controller_names.first().map(String::as_str));
    if let Some(name) = name {
        let run = results
            .run(name, [4.0, 0.0])
            .or_else(|| results.runs_of(name).into_iter().next());
        if let Some(run) = run.filter(|r| !r.rows.is_empty()) {
            out.extend(save_figure(
                &SpeedAndInputs { run },
                &dir.join("fig4_speed_inputs"),
            )?);
            out.extend(save_figure(
                &TwistBraking { run },
                &dir.join("fig5_twist_braking"),
            )?);
        }
    }
    Ok(out)
}

/// Writes Fig. 6 for a mission into `dir` (`fig6_deployment.svg` and `.png`).
pub fn deploy_figures(results: &DeployResults, dir: &Path) -> Result<Vec<PathBuf>, SimError> {
    crate::ensure_dir(dir)?;
    save_figure(&Deployment { results }, &dir.join("fig6_deployment"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quartiles_of_five() {
        assert_eq!(
            quartiles(&[5.0, 1.0, 3.0, 2.0, 4.0]),
            [1.0, 2.0, 3.0, 4.0, 5.0]
        );
    }

    #[test]
    fn star_has_ten_vertices_around_centre() {
        let s = star((1.0, 2.0), 0.5);
        assert_eq!(s.len(), 10);
        assert!(
            s.iter()
                .all(|p| ((p.0 - 1.0).hypot(p.1 - 2.0) - 0.5).abs() < 1e-12
                    || ((p.0 - 1.0).hypot(p.1 - 2.0) - 0.2).abs() < 1e-12)
        );
    }
}
