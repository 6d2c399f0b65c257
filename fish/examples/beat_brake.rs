//! Can the whole-scaled periodic fish (`--plant periodic-whole`) brake? From 1 cm/s straight ahead (heading 0, world X), held tail
//! beats `(s, b)` of the beat configuration for 60 s (`b` switching side every 5 s so that
//! the fish does not turn away, or held on one side): the world-frame X velocity and the
//! distance travelled, against coasting (`s = 0`).
//!
//! `cargo run --release -p tsov-fish --example beat_brake`

use tsov_fish::PeriodicPlant;
use tsov_fish::nmpc::beat_inputs;
use tsov_fish::periodic::TailScaling;
use tsov_fish::plant::Plant;

fn main() {
    let probes: [(f64, f64, bool); 9] = [
        (0.0, 0.0, true),
        (0.1, 1.0, true),
        (0.2, 1.0, true),
        (0.3, 1.0, true),
        (0.45, 1.0, true),
        (0.3, 0.5, true),
        (0.1, 1.0, false),
        (0.3, 1.0, false),
        (0.45, 1.0, false),
    ];
    for (s, b, alternate) in probes {
        let mut p = PeriodicPlant::new().with_scaling(TailScaling::Whole);
        p.reset([0.0, 0.0, 0.0, 0.01, 0.0, 0.0]);
        let mut line = String::new();
        let mut reversed = None;
        for k in 1..=60 {
            let side = if alternate && (k - 1) / 5 % 2 == 1 {
                -1.0
            } else {
                1.0
            };
            p.advance(beat_inputs([s, b * side]), 1.0);
            let x = p.state();
            let vx = x[3] * x[2].cos() - x[4] * x[2].sin();
            let speed = x[3].hypot(x[4]);
            if reversed.is_none() && vx <= 0.0 {
                reversed = Some(k);
            }
            if k % 20 == 0 {
                line += &format!(
                    "  t={k:2}: X={:.3} Y={:+.3} vX={:+.4} speed={:.4}",
                    x[0], x[1], vx, speed
                );
            }
        }
        let how = if alternate {
            "side switched every 5 s"
        } else {
            "one side"
        };
        println!("(s, b) = ({s}, {b}), {how}: vX <= 0 first at {reversed:?} s;{line}");
    }
}
