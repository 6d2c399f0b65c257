//! Steady beat-averaged responses of the periodic tail-beat plant against the averaged model
//! (issue 5): mean surge speed and mean yaw rate for held inputs, after a 60 s transient,
//! averaged over 20 whole beats. `cargo run --release -p tsov-sim --example identify_periodic`
use tsov_sim::periodic::PeriodicPlant;
use tsov_sim::plant::{AveragedPlant, Plant};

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
    match std::env::args().nth(1).as_deref() {
        Some("fit") => return fit(),
        Some("brake") => return brake(),
        _ => {}
    }
    println!("u1,u2,periodic_rate,averaged_rate,periodic_u,averaged_u,periodic_v,averaged_v");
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
        let (pr, pu, pv) = steady(&mut PeriodicPlant::new(), u);
        let (ar, au, av) = steady(&mut AveragedPlant::new(), u);
        println!(
            "{},{},{pr:.5},{ar:.5},{pu:.5},{au:.5},{pv:.5},{av:.5}",
            u[0], u[1]
        );
    }
}

/// The default spec's beat model (`robotic_fish_default.nmpc`, "Beat model"): the smooth
/// effective thrust and beat amplitude, mirrored here for the fit.
fn beat_terms(u: [f64; 2]) -> (f64, f64) {
    let e = 0.01;
    let u2a = (u[1] * u[1] + e * e).sqrt() - e;
    let g = 0.5 * u2a - u[0];
    let u1e = u[0] + 0.5 * ((g * g + e * e).sqrt() + g);
    (u1e, (u1e + e * e).sqrt() - e)
}

/// Least squares of `y ≈ a p + b q` (two unknowns).
fn lsq2(rows: &[(f64, f64, f64)]) -> (f64, f64) {
    let (mut spp, mut spq, mut sqq, mut spy, mut sqy) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for &(p, q, y) in rows {
        spp += p * p;
        spq += p * q;
        sqq += q * q;
        spy += p * y;
        sqy += q * y;
    }
    let det = spp * sqq - spq * spq;
    ((sqq * spy - spq * sqy) / det, (spp * sqy - spq * spy) / det)
}

/// Fits the beat model's parameters (k_thrust, k_turn, d_surge, d_yaw, d_sway, with
/// k_couple = 1) to the periodic plant's steady beat-averaged responses over a grid of held
/// inputs: each steady state of the spec's mean dynamics is linear in the parameters.
/// `cargo run --release -p tsov-sim --example identify_periodic -- fit`
fn fit() {
    use tsov_sim::fish::{K_FORCE, K_MOMENT, K_T, K_TAU, K_X, K_Y, LAMBDA_Z, M_X, M_Y, R_BT};
    let a_thrust = K_FORCE * K_T / (2.0 * M_X);
    let a_sway = K_FORCE * K_T / (2.0 * M_Y);
    let a_yaw = K_MOMENT * K_T * R_BT / (2.0 * LAMBDA_Z);
    let (mut surge, mut yaw, mut pts) = (Vec::new(), Vec::new(), Vec::new());
    for u1 in [0.0, 0.05, 0.1, 0.2, 0.3, 0.4, 0.5] {
        for u2 in [0.0, 0.02, 0.05, 0.1, 0.15, 0.2] {
            if u1 == 0.0 && u2 == 0.0 {
                continue;
            }
            let (w, um, vm) = steady(&mut PeriodicPlant::new(), [u1, u2]);
            let (u1e, a) = beat_terms([u1, u2]);
            // 0 = v w − K_x/M_x u² − d_surge a u + k_thrust A u1e
            surge.push((
                a_thrust * u1e,
                -a * um,
                -(vm * w) + K_X / M_X * um.abs() * um,
            ));
            if u2 > 0.0 {
                // 0 = −K_τ/Λ |w| w − d_yaw a w − k_turn B u2
                yaw.push((-a_yaw * u2, -a * w, K_TAU / LAMBDA_Z * w.abs() * w));
            }
            pts.push(([u1, u2], w, um, vm, u1e, a));
        }
    }
    // The surge balance at the means is ill-conditioned (the mean of v w is not the product
    // of the means and takes most of the thrust), so the surge pair is fitted on the steady
    // mean speed itself: a grid search with d_surge >= 0 (a negative damping would make rest
    // an unstable equilibrium of the model).
    let _ = &surge;
    // The model's own v w (at the plant's mean v and w) stays in the balance.
    let steady_u = |k: f64, d: f64, u1e: f64, a: f64, vw: f64| {
        let (sa, sb, sc) = (K_X / M_X, d * a, -k * a_thrust * u1e - vw);
        (-sb + (sb * sb - 4.0 * sa * sc).sqrt()) / (2.0 * sa)
    };
    // Jointly, k_thrust and d_surge trade off against each other (the fit drifts along a
    // valley); the plant's mean tail thrust matches (4) by construction (module docs of
    // `periodic`), so k_thrust = 1 and the loss is fitted as the beat-induced damping.
    let k_thrust = 1.0;
    let (mut best, mut d_surge) = (f64::INFINITY, 0.0);
    for j in 0..=1000 {
        let d = f64::from(j) * 0.001;
        let e: f64 = pts
            .iter()
            .map(|&(_, w, um, vm, u1e, a)| (steady_u(k_thrust, d, u1e, a, vm * w) - um).powi(2))
            .sum();
        if e < best {
            (best, d_surge) = (e, d);
        }
    }
    let (k_turn, d_yaw) = lsq2(&yaw);
    // Sway: 0 = −u w − K_y/M_y |v| v − d_sway a v + k_turn C u2, one unknown.
    let (mut num, mut den) = (0.0, 0.0);
    for &(u, w, um, vm, _, a) in &pts {
        if u[1] > 0.0 {
            let y = -um * w - K_Y / M_Y * vm.abs() * vm + k_turn * a_sway * u[1];
            num += a * vm * y;
            den += a * vm * a * vm;
        }
    }
    let d_sway = num / den;
    println!(
        "k_thrust = {k_thrust:.4}, k_turn = {k_turn:.4}, d_surge = {d_surge:.4}, d_yaw = {d_yaw:.4}, d_sway = {d_sway:.4}, k_couple = 1"
    );
    // Check: steady responses of the fitted mean model against the plant.
    println!("u1,u2,periodic_rate,fitted_rate,periodic_u,fitted_u");
    for &(u, w, um, vm, u1e, a) in &pts {
        // Steady yaw: K_τ/Λ w² + d_yaw a w − k_turn B u2 = 0 (w < 0 for u2 > 0: mirror).
        let (qa, qb, qc) = (K_TAU / LAMBDA_Z, d_yaw * a, -k_turn * a_yaw.abs() * u[1]);
        let wf = -(-qb + (qb * qb - 4.0 * qa * qc).sqrt()) / (2.0 * qa);
        let uf = steady_u(k_thrust, d_surge, u1e, a, vm * w);
        println!("{},{},{w:.5},{wf:.5},{um:.5},{uf:.5}", u[0], u[1]);
    }
}

/// How fast the periodic plant can brake from cruise: from the steady state at `u = (0.5, 0)`,
/// each held input `(u1, u2)` is applied until the speed over ground (instantaneous, as the
/// sweep judges it) stays below 1 cm/s for a whole beat; prints the time and the distance
/// swum. `cargo run --release -p tsov-sim --example identify_periodic -- brake`
fn brake() {
    println!("u1,u2,time_below_1cm_s,distance_m");
    for u in [
        [0.0, 0.0],
        [0.0, 0.01],
        [0.0, 0.02],
        [0.0, 0.05],
        [0.0, 0.1],
        [0.0, 0.2],
        [0.01, 0.0],
    ] {
        let mut p = PeriodicPlant::new();
        p.advance([0.5, 0.0], 60.0);
        let (x0, mut path, mut last) = (p.state(), 0.0, p.state());
        let _ = x0;
        let (mut t, mut below_since) = (0.0, None::<f64>);
        while t < 600.0 {
            p.advance(u, 0.05);
            t += 0.05;
            let s = p.state();
            path += (s[0] - last[0]).hypot(s[1] - last[1]);
            last = s;
            if s[3].hypot(s[4]) < 0.01 {
                let since = *below_since.get_or_insert(t);
                if t - since >= 1.0 {
                    break;
                }
            } else {
                below_since = None;
            }
        }
        match below_since {
            Some(s) if t < 600.0 => println!("{},{},{s:.1},{path:.2}", u[0], u[1]),
            _ => println!("{},{},>600,{path:.2}", u[0], u[1]),
        }
    }
}
