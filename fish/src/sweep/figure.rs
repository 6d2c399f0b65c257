//! The sweep's figure: every case's target in the start's body frame, coloured by terminal
//! error.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::{MAX_DISTANCE_M, SweepResults};
use crate::figures::{DrawResult, Figure};

/// The sweep over the target plane: every case's target in the start's body frame (the fish
/// starts at the origin facing +x), coloured by terminal error (log scale, green ≤ 1 cm to red
/// ≥ 1 m); failures drawn as black crosses.
pub struct SweepFigure<'a> {
    /// The sweep.
    pub results: &'a SweepResults,
    /// The caption.
    pub title: String,
}

/// Colour of a terminal error on the log scale 1 cm (green) – 1 m (red).
fn error_color(e: f64) -> RGBColor {
    let t = ((e.max(1e-3).log10() + 2.0) / 2.0).clamp(0.0, 1.0);
    let lerp = |a: f64, b: f64| (a + (b - a) * t).round() as u8;
    RGBColor(lerp(30.0, 220.0), lerp(160.0, 40.0), lerp(60.0, 40.0))
}

impl Figure for SweepFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (720, 760)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let h = MAX_DISTANCE_M + 0.5;
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(48)
            .build_cartesian_2d(-h..h, -h..h)?;
        chart
            .configure_mesh()
            .x_desc("target x in the start frame (m), fish facing +x")
            .y_desc("target y in the start frame (m)")
            .draw()?;
        for r in &self.results.results {
            let (s, c) = r.case.relative_bearing.sin_cos();
            let p = (r.case.distance_m * c, r.case.distance_m * s);
            if r.success {
                chart.draw_series(std::iter::once(Circle::new(
                    p,
                    4,
                    error_color(r.terminal_error_m).filled(),
                )))?;
            } else {
                chart.draw_series(std::iter::once(Cross::new(p, 6, BLACK.stroke_width(2))))?;
            }
        }
        // The fish at the origin.
        chart.draw_series(std::iter::once(TriangleMarker::new((0.0, 0.0), 8, BLUE)))?;
        let legend = [
            ("terminal error 1 cm", error_color(0.01)),
            ("terminal error 10 cm", error_color(0.1)),
            ("terminal error 1 m", error_color(1.0)),
        ];
        for (i, (label, color)) in legend.iter().enumerate() {
            let y = h - 0.6 - 0.6 * i as f64;
            chart.draw_series(std::iter::once(Circle::new(
                (-h + 0.5, y),
                4,
                color.filled(),
            )))?;
            chart.draw_series(std::iter::once(Text::new(
                (*label).to_owned(),
                (-h + 0.8, y + 0.2),
                ("sans-serif", 13),
            )))?;
        }
        chart.draw_series(std::iter::once(Cross::new(
            (-h + 0.5, h - 2.4),
            6,
            BLACK.stroke_width(2),
        )))?;
        chart.draw_series(std::iter::once(Text::new(
            "failure".to_owned(),
            (-h + 0.8, h - 2.2),
            ("sans-serif", 13),
        )))?;
        Ok(())
    }
}
