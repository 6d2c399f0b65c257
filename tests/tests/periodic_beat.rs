//! The default spec's beat model (docs/faithful-limits.md 4.3): with the parameters the
//! harness sets for the periodic tail-beat plant (`nmpc::PERIODIC_BEAT_PARAMS`), the spec's
//! own dynamics (evaluated by the spec interpreter) reproduce the plant's beat-averaged steady
//! turn rate and surge speed; with the spec defaults they are the averaged model (4), which
//! turns 3–6 times faster than the plant. And the plant's measurement is the beat mean.

use tsov_sim::experiments::PlantKind;
use tsov_sim::nmpc::{Config, PERIODIC_BEAT_PARAMS, plant_params, workspace_root};
use tsov_sim::periodic::PeriodicPlant;
use tsov_sim::plant::Plant;
use tsov_sim::spec_ocp::SpecOcp;

/// Steady (heading rate, mean surge speed) of the default spec's dynamics with params `p`,
/// input held: RK4 at 0.01 s, 60 s transient, then 20 s measured.
fn spec_steady(ocp: &SpecOcp, p: &[f64], u: [f64; 2]) -> (f64, f64) {
    let ev = ocp.evaluator();
    let f = |x: &[f64]| ev.dynamics::<f64>(x, &u, p);
    let mut x = vec![0.0; 6];
    let h = 0.01;
    let (mut psi0, mut um) = (0.0, 0.0);
    for k in 0..8000 {
        let k1 = f(&x);
        let x2: Vec<f64> = (0..6).map(|i| x[i] + 0.5 * h * k1[i]).collect();
        let k2 = f(&x2);
        let x3: Vec<f64> = (0..6).map(|i| x[i] + 0.5 * h * k2[i]).collect();
        let k3 = f(&x3);
        let x4: Vec<f64> = (0..6).map(|i| x[i] + h * k3[i]).collect();
        let k4 = f(&x4);
        for i in 0..6 {
            x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        if k == 5999 {
            psi0 = x[2];
        }
        if k >= 6000 {
            um += x[3] / 2000.0;
        }
    }
    ((x[2] - psi0) / 20.0, um)
}

/// The periodic plant's steady beat-averaged (heading rate, surge speed), same protocol.
fn plant_steady(u: [f64; 2]) -> (f64, f64) {
    let mut p = PeriodicPlant::new();
    p.advance(u, 60.0);
    let psi0 = p.state()[2];
    let mut um = 0.0;
    for _ in 0..400 {
        p.advance(u, 0.05);
        um += p.state()[3] / 400.0;
    }
    ((p.state()[2] - psi0) / 20.0, um)
}

#[test]
fn beat_params_make_the_spec_model_match_the_periodic_plant() {
    let ocp = SpecOcp::load(workspace_root().join(Config::Default.spec_path())).unwrap();
    let names: Vec<&str> = ocp.spec().params.iter().map(|p| p.name.as_str()).collect();
    let defaults = ocp.default_params();
    let mut beat = defaults.clone();
    for (n, v) in PERIODIC_BEAT_PARAMS {
        let i = names.iter().position(|m| *m == n).unwrap();
        beat[i] = v;
    }
    for u in [
        [0.5, 0.2],
        [0.2, 0.1],
        [0.1, 0.2],
        [0.3, 0.05],
        [0.5, 0.0],
        [0.05, 0.0],
    ] {
        let (pw, pu) = plant_steady(u);
        let (bw, bu) = spec_steady(&ocp, &beat, u);
        let (aw, au) = spec_steady(&ocp, &defaults, u);
        println!(
            "u {u:?}: plant rate {pw:.4} speed {pu:.4}; beat model {bw:.4} {bu:.4}; averaged {aw:.4} {au:.4}"
        );
        // Identified to within 10 % on the rate and 8 mm/s on the speed (the fit's residuals:
        // the largest misses are 6 % and 7.6 mm/s, the latter at the lowest thrust, where the
        // sqrt(u1) amplitude proxy underestimates the beat's drag).
        assert!(
            (bw - pw).abs() <= 0.1 * pw.abs() + 1e-4,
            "rate {bw} vs {pw}"
        );
        assert!((bu - pu).abs() <= 0.008, "speed {bu} vs {pu}");
        if u[1] != 0.0 {
            assert!(
                aw.abs() > 3.0 * pw.abs(),
                "the averaged model turns faster: {aw} vs {pw}"
            );
        }
        if u[0] > 0.5 * u[1] {
            // Where the tail's steering priority adds no thrust.
            assert!(
                au > 1.2 * pu,
                "the averaged model swims faster: {au} vs {pu}"
            );
        }
    }
}

#[test]
fn beat_params_only_for_the_default_spec_on_the_periodic_plant() {
    assert_eq!(
        plant_params("tsov", Config::Default, PlantKind::Periodic).len(),
        6
    );
    assert_eq!(
        plant_params("tsov_pose", Config::Default, PlantKind::Periodic).len(),
        6
    );
    assert!(plant_params("tsov", Config::Default, PlantKind::Averaged).is_empty());
    assert!(plant_params("tsov", Config::Paper, PlantKind::Periodic).is_empty());
    assert!(plant_params("hov", Config::Default, PlantKind::Periodic).is_empty());
}

#[test]
fn periodic_measurement_is_the_beat_mean() {
    // Full thrust and steering: at the beat-synchronous control instants the instantaneous
    // yaw rate has the wrong sign; the measurement is within 2 mrad/s of the mean rate.
    let mut p = PeriodicPlant::new();
    p.advance([0.5, 0.2], 40.0);
    let psi0 = p.state()[2];
    p.advance([0.5, 0.2], 10.0);
    let mean_rate = (p.state()[2] - psi0) / 10.0;
    let m = p.measurement();
    let s = p.state();
    println!(
        "mean rate {mean_rate:.4}, measured {:.4}, instantaneous {:.4}",
        m[5], s[5]
    );
    assert!(mean_rate < 0.0 && s[5] > 0.05, "{mean_rate} {}", s[5]);
    assert!((m[5] - mean_rate).abs() < 2e-3, "{} vs {mean_rate}", m[5]);
    // The averaged plant measures its state.
    let mut a = tsov_sim::plant::AveragedPlant::new();
    a.advance([0.5, 0.2], 5.0);
    assert_eq!(a.measurement(), a.state());
}
