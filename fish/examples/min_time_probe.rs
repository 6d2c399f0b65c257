//! The best open-loop time to arrive ([`tsov_fish::min_time`]) for targets given on the
//! command line as `DISTANCE BEARING_DEG` pairs, next to the provable lower bound:
//! `cargo run --release -p tsov-fish --example min_time_probe -- 4 0 8 180`.
//! `MT_ITER`, `MT_N` and `MT_SPEED` (arrival speed, m/s) override the settings.
use tsov_fish::min_time::{MinTimeSettings, min_time};

fn main() {
    let args: Vec<f64> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let mut st = MinTimeSettings::default();
    let env = |k: &str| std::env::var(k).ok().and_then(|v| v.parse::<f64>().ok());
    if let Some(v) = env("MT_ITER") {
        st.max_iterations = v as usize;
    }
    if let Some(v) = env("MT_N") {
        st.intervals = v as usize;
    }
    if let Some(v) = env("MT_SPEED") {
        st.arrive_speed_mps = v;
        st.s_in_mps = 0.95 * v;
    }
    for pair in args.chunks_exact(2) {
        let t0 = std::time::Instant::now();
        let s = min_time(pair[0], pair[1].to_radians(), &[], &st);
        let lb = tsov_fish::sweep::time_lower_bound(pair[0], 0.0);
        match s {
            Some(s) => println!(
                "d {} b {}: best open-loop {:.1} s (horizon {:.1}), lower bound {lb:.1} s, \
                 start {}, solves {}, iterations {}, {:.2} s; inputs {:?}",
                pair[0],
                pair[1],
                s.time_s,
                s.horizon_s,
                s.start,
                s.solves,
                s.iterations,
                t0.elapsed().as_secs_f64(),
                s.inputs
                    .iter()
                    .map(|u| format!("{:.2},{:.2}", u[0], u[1]))
                    .collect::<Vec<_>>()
            ),
            None => println!("d {} b {}: none", pair[0], pair[1]),
        }
    }
}
