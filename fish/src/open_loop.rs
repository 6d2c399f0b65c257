//! Open-loop comparison of the averaged and periodic plants on the same input sequences.

use serde::Serialize;

use crate::periodic::PeriodicPlant;
use crate::plant::{AveragedPlant, Plant};

/// An input sequence: one `[u1, u2]` per control period, held (zero-order hold).
#[derive(Clone, Debug, Serialize)]
pub struct InputProfile {
    /// Short name.
    pub name: String,
    /// One input per control period.
    pub inputs: Vec<[f64; 2]>,
}

impl InputProfile {
    /// A profile from a function of the period index `k` over `periods` periods.
    pub fn from_fn(name: &str, periods: usize, f: impl Fn(usize) -> [f64; 2]) -> Self {
        InputProfile {
            name: name.to_owned(),
            inputs: (0..periods).map(f).collect(),
        }
    }

    /// The five standard profiles over `periods` control periods:
    /// - `cruise`: `(0.5, 0)`, full thrust straight ahead;
    /// - `turn`: `(0.3, 0.05)`, a steady turn;
    /// - `zigzag`: `u1 = 0.4`, `u2 = ±0.1` switching every 5 periods;
    /// - `thrust-then-twist`: `(0.5, 0)` for 15 periods, then `u1 = 0`, `u2 = ±0.2` switching
    ///   every 3 periods (a twist-braking-like manoeuvre, steering without thrust);
    /// - `coast-steer`: `(0, 0.1)` from rest (steering without thrust only).
    pub fn standard(periods: usize) -> Vec<InputProfile> {
        vec![
            InputProfile::from_fn("cruise", periods, |_| [0.5, 0.0]),
            InputProfile::from_fn("turn", periods, |_| [0.3, 0.05]),
            InputProfile::from_fn("zigzag", periods, |k| {
                [0.4, if (k / 5) % 2 == 0 { 0.1 } else { -0.1 }]
            }),
            InputProfile::from_fn("thrust-then-twist", periods, |k| {
                if k < 15 {
                    [0.5, 0.0]
                } else {
                    [0.0, if ((k - 15) / 3) % 2 == 0 { 0.2 } else { -0.2 }]
                }
            }),
            InputProfile::from_fn("coast-steer", periods, |_| [0.0, 0.1]),
        ]
    }
}

/// The difference between the two plants' responses to one profile, sampled every
/// [`OpenLoopComparison::SAMPLE_S`] seconds (the samples include the periodic plant's
/// within-beat oscillation).
#[derive(Clone, Debug, Serialize)]
pub struct OpenLoopComparison {
    /// Profile name.
    pub profile: String,
    /// Length of the run (s).
    pub duration_s: f64,
    /// RMS over the samples of the position difference `|(X, Y)_avg − (X, Y)_per|` (m).
    pub position_rms_m: f64,
    /// Largest position difference (m).
    pub position_max_m: f64,
    /// RMS of the body-velocity difference `|(u, v)_avg − (u, v)_per|` (m/s).
    pub velocity_rms_mps: f64,
    /// Largest body-velocity difference (m/s).
    pub velocity_max_mps: f64,
    /// RMS of the wrapped heading difference (rad).
    pub heading_rms_rad: f64,
    /// Distance travelled from the start by the averaged plant at the end (m).
    pub averaged_displacement_m: f64,
    /// Distance travelled from the start by the periodic plant at the end (m).
    pub periodic_displacement_m: f64,
    /// Final state of the averaged plant.
    pub averaged_final: [f64; 6],
    /// Final state of the periodic plant.
    pub periodic_final: [f64; 6],
}

impl OpenLoopComparison {
    /// Sampling interval of the comparison (s).
    pub const SAMPLE_S: f64 = 0.1;
}

/// Runs [`AveragedPlant`] and `periodic` (reset to the same start, at rest at the origin) on
/// each profile with the given control period and reports the differences.
pub fn compare_open_loop(
    profiles: &[InputProfile],
    control_period: f64,
    periodic: &PeriodicPlant,
) -> Vec<OpenLoopComparison> {
    profiles
        .iter()
        .map(|profile| {
            let mut avg = AveragedPlant::new();
            let mut per = periodic.clone();
            avg.reset([0.0; 6]);
            per.reset([0.0; 6]);
            let chunks = (control_period / OpenLoopComparison::SAMPLE_S)
                .round()
                .max(1.0) as usize;
            let dt = control_period / chunks as f64;
            let (mut sp, mut sv, mut sh, mut n) = (0.0, 0.0, 0.0, 0usize);
            let (mut mp, mut mv) = (0.0_f64, 0.0_f64);
            for &u in &profile.inputs {
                for _ in 0..chunks {
                    avg.advance(u, dt);
                    per.advance(u, dt);
                    let (a, p) = (avg.state(), per.state());
                    let dp = (a[0] - p[0]).hypot(a[1] - p[1]);
                    let dv = (a[3] - p[3]).hypot(a[4] - p[4]);
                    let dh = crate::fish::wrap_angle(a[2] - p[2]);
                    sp += dp * dp;
                    sv += dv * dv;
                    sh += dh * dh;
                    mp = mp.max(dp);
                    mv = mv.max(dv);
                    n += 1;
                }
            }
            let rms = |s: f64| if n > 0 { (s / n as f64).sqrt() } else { 0.0 };
            let (a, p) = (avg.state(), per.state());
            OpenLoopComparison {
                profile: profile.name.clone(),
                duration_s: profile.inputs.len() as f64 * control_period,
                position_rms_m: rms(sp),
                position_max_m: mp,
                velocity_rms_mps: rms(sv),
                velocity_max_mps: mv,
                heading_rms_rad: rms(sh),
                averaged_displacement_m: a[0].hypot(a[1]),
                periodic_displacement_m: p[0].hypot(p[1]),
                averaged_final: a,
                periodic_final: p,
            }
        })
        .collect()
}

/// Formats comparisons as a fixed-width text table.
pub fn comparison_table(rows: &[OpenLoopComparison]) -> String {
    let mut s = format!(
        "{:<18} {:>6} {:>9} {:>9} {:>10} {:>10} {:>9} {:>9} {:>9}\n",
        "profile", "T[s]", "pos rms", "pos max", "vel rms", "vel max", "psi rms", "d avg", "d per"
    );
    for r in rows {
        s.push_str(&format!(
            "{:<18} {:>6.0} {:>9.3} {:>9.3} {:>10.4} {:>10.4} {:>9.3} {:>9.3} {:>9.3}\n",
            r.profile,
            r.duration_s,
            r.position_rms_m,
            r.position_max_m,
            r.velocity_rms_mps,
            r.velocity_max_mps,
            r.heading_rms_rad,
            r.averaged_displacement_m,
            r.periodic_displacement_m
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn open_loop_comparison_table() {
        // The whole-scaled plant, whose mean motion departs from (4) (crate::periodic).
        let rows = compare_open_loop(
            &InputProfile::standard(60),
            1.0,
            &PeriodicPlant::new().with_scaling(crate::periodic::TailScaling::Whole),
        );
        println!(
            "averaged vs periodic plant, 60 s, sampled every 0.1 s:\n{}",
            comparison_table(&rows)
        );
        assert_eq!(rows.len(), 5);
        for r in &rows {
            assert!(
                r.position_rms_m.is_finite() && r.velocity_max_mps.is_finite(),
                "{r:?}"
            );
            assert!(r.position_rms_m <= r.position_max_m + 1e-12);
        }
        // Straight cruise: both plants swim straight ahead (the periodic one only wiggles);
        // it is slower (the mean of vω, see `periodic`), but not by more than a factor 3.
        let cruise = &rows[0];
        assert!(
            cruise.heading_rms_rad < 0.15,
            "cruise heading differs: {}",
            cruise.heading_rms_rad
        );
        assert!(
            cruise.periodic_final[1].abs() < 0.5,
            "cruise drifts sideways: {:?}",
            cruise.periodic_final
        );
        let ratio = cruise.periodic_displacement_m / cruise.averaged_displacement_m;
        assert!(
            ratio > 0.33 && ratio <= 1.0,
            "cruise displacement ratio {ratio}"
        );
    }
}
