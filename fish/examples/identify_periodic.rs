//! Steady beat-averaged responses of the periodic tail-beat plant (both tail scalings:
//! `whole` = `TailScaling::Whole`, `periodic` = the default `MeanOnly`) against the averaged model:
//! mean surge speed and mean yaw rate for held inputs, after a 60 s transient,
//! averaged over 20 whole beats. `cargo run --release -p tsov-fish --example identify_periodic`
use tsov_fish::periodic::{PeriodicPlant, TailScaling};
use tsov_fish::plant::{AveragedPlant, Plant};

fn steady(p: &mut dyn Plant, u: [f64; 2]) -> (f64, f64, f64) {
    p.reset([0.0; 6]);
    p.advance(u, 60.0);
    let s0 = p.state();
    let n = 20;
    let (mut um, mut vm) = (0.0, 0.0);
    for _ in 0..n * 20 {
        p.advance(u, 0.05);
        let s = p.state();
        um += s[3] / f64::from(n * 20);
        vm += s[4] / f64::from(n * 20);
    }
    let s1 = p.state();
    ((s1[2] - s0[2]) / f64::from(n), um, vm)
}

fn main() {
    println!(
        "u1,u2,whole_rate,periodic_rate,averaged_rate,whole_u,periodic_u,averaged_u,whole_v,periodic_v,averaged_v"
    );
    for u in [
        [0.05, 0.0],
        [0.1, 0.0],
        [0.25, 0.0],
        [0.5, 0.0],
        [0.025, 0.05],
        [0.05, 0.1],
        [0.1, 0.2],
        [0.25, 0.1],
        [0.5, 0.05],
        [0.5, 0.1],
        [0.5, 0.2],
        [0.25, 0.2],
    ] {
        let (pr, pu, pv) = steady(
            &mut PeriodicPlant::new().with_scaling(TailScaling::Whole),
            u,
        );
        let (mr, mu, mv) = steady(
            &mut PeriodicPlant::new().with_scaling(TailScaling::MeanOnly),
            u,
        );
        let (ar, au, av) = steady(&mut AveragedPlant::new(), u);
        println!(
            "{},{},{pr:.5},{mr:.5},{ar:.5},{pu:.5},{mu:.5},{au:.5},{pv:.5},{mv:.5},{av:.5}",
            u[0], u[1]
        );
    }
}
