//! How well the beat model (`robotic_fish_beat.nmpc`) predicts the whole-scaled periodic plant, against
//! the averaged model of the default configuration: the same held inputs for 20 s from the
//! same state, through the plant and through each model with its spec's integrator settings
//! (RK4, the spec's substeps per 1 s interval).
//!
//! `cargo run --release -p tsov-fish --example beat_prediction`

use tsov_fish::PeriodicPlant;
use tsov_fish::nmpc::{beat_inputs, beat_phase};
use tsov_fish::periodic::TailScaling;
use tsov_fish::plant::Plant;
use tsov_generated::{robotic_fish_beat as beat, robotic_fish_default as avg};
use tsov_runtime::integrator::Rk4;
use tsov_runtime::model::Model;

fn main() {
    // (start, beat input (s, b) held for 20 s), from rest and from a cruise.
    let cases: [([f64; 6], [f64; 2]); 5] = [
        ([0.0; 6], [0.707, 0.0]),
        ([0.0; 6], [0.707, 0.5]),
        ([0.0; 6], [0.3, 1.0]),
        ([0.0, 0.0, 0.3, 0.09, 0.0, 0.0], [0.0, 0.0]),
        ([0.0, 0.0, 0.3, 0.09, 0.0, 0.0], [0.2, -1.0]),
    ];
    let bm = beat::Model;
    let am = avg::Model;
    let bp = <beat::Model as Model<7, 2, { beat::NP }, { beat::NY }, { beat::NH }>>::DEFAULT_PARAMS;
    let ap = <avg::Model as Model<6, 2, { avg::NP }, { avg::NY }, { avg::NH }>>::DEFAULT_PARAMS;
    let (nb, na) = (
        <beat::Model as Model<7, 2, { beat::NP }, { beat::NY }, { beat::NH }>>::SUBSTEPS,
        <avg::Model as Model<6, 2, { avg::NP }, { avg::NY }, { avg::NH }>>::SUBSTEPS,
    );
    for (x0, w) in cases {
        let u = beat_inputs(w);
        // The beat spec models the whole-scaled plant.
        let mut plant = PeriodicPlant::new().with_scaling(TailScaling::Whole);
        plant.reset(x0);
        let [a, b, c, d, e, f] = x0;
        let mut xb = [a, b, c, d, e, f, beat_phase(0.0)];
        let mut xa = x0;
        let (mut eb, mut ea) = ((0.0_f64, 0.0_f64), (0.0_f64, 0.0_f64));
        for _ in 0..20 {
            plant.advance(u, 1.0);
            Rk4::integrate(&bm, &mut xb, &w, &bp, 1.0, nb);
            Rk4::integrate(&am, &mut xa, &u, &ap, 1.0, na);
            let x = plant.state();
            eb = (
                eb.0.max((x[0] - xb[0]).hypot(x[1] - xb[1])),
                eb.1.max((x[2] - xb[2]).abs()),
            );
            ea = (
                ea.0.max((x[0] - xa[0]).hypot(x[1] - xa[1])),
                ea.1.max((x[2] - xa[2]).abs()),
            );
        }
        let x = plant.state();
        println!(
            "start {x0:?}, (s, b) = {w:?}, (u1, u2) = ({:.4}, {:.4}): plant ends at ({:.3}, {:.3}), speed {:.4} m/s",
            u[0],
            u[1],
            x[0],
            x[1],
            x[3].hypot(x[4])
        );
        println!(
            "  beat model:     worst position error {:.2e} m, heading {:.2e} rad",
            eb.0, eb.1
        );
        println!(
            "  averaged model: worst position error {:.2e} m, heading {:.2e} rad",
            ea.0, ea.1
        );
    }
}
