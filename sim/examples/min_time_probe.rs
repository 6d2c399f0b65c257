//! Probe: the best open-loop time to arrive for a few targets (development aid).
use tsov_sim::min_time::{MinTimeSettings, min_time};
fn main() {
    let args: Vec<f64> = std::env::args().skip(1).filter_map(|a| a.parse().ok()).collect();
    let mut st = MinTimeSettings::default();
    let env = |k: &str| std::env::var(k).ok().and_then(|v| v.parse::<f64>().ok());
    if let Some(v) = env("MT_TOL") { st.tol = v; }
    if let Some(v) = env("MT_ITER") { st.max_iterations = v as usize; }
    if let Some(v) = env("MT_N") { st.intervals = v as usize; }
    if let Some(v) = env("MT_STEP") { st.max_step_s = v; }
    for pair in args.chunks_exact(2) {
        let t0 = std::time::Instant::now();
        let s = min_time(pair[0], pair[1].to_radians(), &[], &st);
        let lb = tsov_sim::sweep::time_lower_bound(pair[0], 0.0);
        match s {
            Some(s) => println!(
                "d {} b {}: T {:.1} (horizon {:.1}), lb {:.1}, start {}, solves {}, iters {}, {:.2} s",
                pair[0], pair[1], s.time_s, s.horizon_s, lb, s.start, s.solves, s.iterations,
                t0.elapsed().as_secs_f64()
            ),
            None => println!("d {} b {}: none, {:.2} s", pair[0], pair[1], t0.elapsed().as_secs_f64()),
        }
    }
}
