//! The fault campaign's summary: success against each plant-side fault's size, on both plants
//! (`docs/robustness.md`), from the `sweep.json` of sweeps that each change one fault.
//!
//! A sweep belongs to the family of the one fault it sets ([`Family::of`]); a sweep without
//! any fault is the size-0 point of every family. [`CampaignFigure`] draws one panel per
//! family, success rate (%) against the fault's size, one line per plant.

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::experiments::PlantKind;
use crate::faults::Faults;
use crate::figures::{DrawResult, Figure};
use crate::sweep::{SweepResults, plant_name};

/// The kinds of fault a campaign varies, one at a time.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Family {
    /// Measurement-noise standard deviation (m).
    Noise,
    /// Water-current speed (m/s).
    Current,
    /// Relative parameter mismatch (±).
    Mismatch,
    /// Measurement delay (s).
    Delay,
    /// Actuator limit (fraction of the spec's bounds).
    Actuator,
    /// Dropped-measurement rate.
    Drops,
}

/// Every family, in the order of the figure's panels.
pub const FAMILIES: [Family; 6] = [
    Family::Noise,
    Family::Current,
    Family::Mismatch,
    Family::Delay,
    Family::Actuator,
    Family::Drops,
];

impl Family {
    /// The axis label of the fault's size.
    pub fn label(self) -> &'static str {
        match self {
            Family::Noise => "measurement noise σ (m; velocities σ/10)",
            Family::Current => "water current (m/s, random direction)",
            Family::Mismatch => "plant parameter mismatch (± fraction, every Table 1 value)",
            Family::Delay => "measurement delay (s)",
            Family::Actuator => "actuator limit (fraction of the spec's input bounds)",
            Family::Drops => "dropped-measurement rate",
        }
    }

    /// The size of this family's fault in a sweep with `faults` and a current of
    /// `current_mps`.
    fn size(self, faults: &Faults, current_mps: f64) -> f64 {
        match self {
            Family::Noise => faults.noise_sigma,
            Family::Current => current_mps,
            Family::Mismatch => faults.mismatch,
            Family::Delay => faults.delay_s,
            Family::Actuator => faults.actuator_limit,
            Family::Drops => faults.drop_rate,
        }
    }

    /// The size of no fault.
    fn nominal(self) -> f64 {
        if self == Family::Actuator { 1.0 } else { 0.0 }
    }

    /// The family of the one fault `results` sets: `Ok(None)` for none, `Err` for several
    /// or for absolute plant-parameter overrides (not a size on an axis).
    pub fn of(results: &SweepResults) -> Result<Option<Family>, String> {
        let f = &results.spec.faults;
        if !f.plant_params.is_empty() {
            return Err("absolute plant parameters are not a campaign axis".into());
        }
        let set: Vec<Family> = FAMILIES
            .iter()
            .copied()
            .filter(|fam| fam.size(f, results.spec.current_speed_mps) != fam.nominal())
            .collect();
        match set.as_slice() {
            [] => Ok(None),
            [one] => Ok(Some(*one)),
            more => Err(format!("the sweep changes {} faults at once", more.len())),
        }
    }
}

/// One sweep of the campaign.
#[derive(Clone, Debug, PartialEq)]
pub struct Point {
    /// The plant.
    pub plant: PlantKind,
    /// The fault family (`None`: the fault-free sweep).
    pub family: Option<Family>,
    /// The fault's size in its family's unit (0, or 1 for the actuator, without a fault).
    pub size: f64,
    /// Cases.
    pub cases: usize,
    /// Successful cases.
    pub successes: usize,
    /// Cases that arrive at some time.
    pub arrivals: usize,
    /// Median terminal error (m).
    pub median_terminal_error_m: f64,
    /// 95th percentile of the terminal error (m).
    pub p95_terminal_error_m: f64,
    /// Median time to arrive over arrived cases (s).
    pub median_time_to_arrive_s: Option<f64>,
    /// Fraction of solves that ended `Solved`.
    pub solved_fraction: f64,
}

impl Point {
    /// The point of one sweep.
    pub fn of(results: &SweepResults) -> Result<Self, String> {
        let family = Family::of(results)?;
        let s = &results.summary;
        Ok(Point {
            plant: results.spec.plant,
            family,
            size: family.map_or(0.0, |f| {
                f.size(&results.spec.faults, results.spec.current_speed_mps)
            }),
            cases: s.cases,
            successes: s.successes,
            arrivals: s.arrivals,
            median_terminal_error_m: s.median_terminal_error_m,
            p95_terminal_error_m: s.p95_terminal_error_m,
            median_time_to_arrive_s: s.median_time_to_arrive_s,
            solved_fraction: s.solved_fraction,
        })
    }

    /// Success rate (%).
    pub fn success_percent(&self) -> f64 {
        100.0 * self.successes as f64 / self.cases.max(1) as f64
    }

    /// Whether this point is on `family`'s curve (its own family, or the fault-free sweep).
    fn on(&self, family: Family) -> bool {
        self.family.is_none_or(|f| f == family)
    }

    /// The point's size on `family`'s axis.
    fn x(&self, family: Family) -> f64 {
        if self.family.is_none() {
            family.nominal()
        } else {
            self.size
        }
    }
}

/// The campaign as a Markdown table: one row per sweep, by plant, family and size.
pub fn markdown_table(points: &[Point]) -> String {
    let mut rows: Vec<&Point> = points.iter().collect();
    rows.sort_by(|a, b| {
        (plant_name(a.plant), a.family, a.size)
            .partial_cmp(&(plant_name(b.plant), b.family, b.size))
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    let mut s = String::from(
        "| plant | fault | size | success | arrived | median error (m) | p95 error (m) | median arrival (s) | solves Solved |\n\
         |---|---|---|---|---|---|---|---|---|\n",
    );
    for p in rows {
        let fault = match p.family {
            None => "none",
            Some(Family::Noise) => "noise",
            Some(Family::Current) => "current",
            Some(Family::Mismatch) => "mismatch",
            Some(Family::Delay) => "delay",
            Some(Family::Actuator) => "actuator limit",
            Some(Family::Drops) => "drops",
        };
        s.push_str(&format!(
            "| {} | {fault} | {} | {}/{} ({:.1} %) | {} | {:.4} | {:.4} | {} | {:.1} % |\n",
            plant_name(p.plant),
            if p.family.is_none() {
                "–".to_owned()
            } else {
                format!("{}", p.size)
            },
            p.successes,
            p.cases,
            p.success_percent(),
            p.arrivals,
            p.median_terminal_error_m,
            p.p95_terminal_error_m,
            p.median_time_to_arrive_s
                .map_or("–".to_owned(), |t| format!("{t:.1}")),
            100.0 * p.solved_fraction
        ));
    }
    s
}

/// Success against each fault's size, one panel per family, one line per plant.
pub struct CampaignFigure<'a> {
    /// The sweeps.
    pub points: &'a [Point],
}

const PLANTS: [(PlantKind, RGBColor); 2] = [
    (PlantKind::Averaged, RGBColor(31, 119, 180)),
    (PlantKind::Periodic, RGBColor(214, 39, 40)),
];

impl Figure for CampaignFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (1200, 1150)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let (title, body) = root.split_vertically(40);
        title.titled(
            "Default configuration (TSOV), success (at the target and at rest over ground) against each fault",
            ("sans-serif", 20),
        )?;
        let panels = body.split_evenly((3, 2));
        for (area, family) in panels.iter().zip(FAMILIES) {
            let on: Vec<&Point> = self.points.iter().filter(|p| p.on(family)).collect();
            let (lo, hi) = on
                .iter()
                .map(|p| p.x(family))
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| {
                    (lo.min(x), hi.max(x))
                });
            let (lo, hi) = if lo < hi { (lo, hi) } else { (0.0, 1.0) };
            let pad = 0.05 * (hi - lo);
            let mut chart = ChartBuilder::on(area)
                .margin(12)
                .x_label_area_size(40)
                .y_label_area_size(48)
                .build_cartesian_2d((lo - pad)..(hi + pad), 0.0..102.0)?;
            chart
                .configure_mesh()
                .x_desc(family.label())
                .y_desc("success (%)")
                .draw()?;
            for (plant, color) in PLANTS {
                let mut line: Vec<(f64, f64)> = on
                    .iter()
                    .filter(|p| p.plant == plant)
                    .map(|p| (p.x(family), p.success_percent()))
                    .collect();
                line.sort_by(|a, b| a.0.total_cmp(&b.0));
                if line.is_empty() {
                    continue;
                }
                chart
                    .draw_series(LineSeries::new(line.clone(), color.stroke_width(2)))?
                    .label(plant_name(plant))
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                    });
                chart.draw_series(
                    line.iter()
                        .map(|&(x, y)| Circle::new((x, y), 4, color.filled())),
                )?;
            }
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::LowerLeft)
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .draw()?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sweep::{SweepSpec, summarise};

    fn results(spec: SweepSpec) -> SweepResults {
        SweepResults {
            controller: "tsov".into(),
            config: "default".into(),
            duration_rule: String::new(),
            summary: summarise(&[]),
            spec,
            results: Vec::new(),
            timing: Default::default(),
        }
    }

    #[test]
    fn sweeps_are_classified_by_their_one_fault() {
        let mut spec = SweepSpec::new(10, 1);
        assert_eq!(Family::of(&results(spec.clone())), Ok(None));
        spec.faults.delay_s = 1.0;
        let r = results(spec.clone());
        assert_eq!(Family::of(&r), Ok(Some(Family::Delay)));
        assert_eq!(Point::of(&r).map(|p| p.size), Ok(1.0));
        spec.current_speed_mps = 0.02;
        assert!(Family::of(&results(spec.clone())).is_err());
        let mut spec = SweepSpec::new(10, 1);
        spec.faults.actuator_limit = 0.7;
        assert_eq!(Family::of(&results(spec)), Ok(Some(Family::Actuator)));
    }
}
