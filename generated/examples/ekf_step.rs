//! The deterministic workload behind the estimator's instruction count in PERFORMANCE.md:
//! 1000 periods of `predict` and `update` of the fish's generated EKF
//! (`robotic_fish_ekf`), with measurements from a sinusoidal path. Run it under
//! `valgrind --tool=callgrind` and divide the instructions inside `predict` and `update` by
//! 1000; `--periods N` changes the count.

use tsov_generated::robotic_fish_ekf::{Estimator, NX};

fn main() {
    let mut periods = 1000usize;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        if a == "--periods" {
            periods = args.next().and_then(|v| v.parse().ok()).unwrap_or(periods);
        }
    }
    let mut f = Estimator::new();
    if f.set_state_diag(&[0.0; NX], &[0.05; NX]).is_err() {
        eprintln!("cannot set the initial state");
        std::process::exit(1);
    }
    let (mut accepted, mut refused) = (0usize, 0usize);
    for k in 0..periods {
        let t = k as f64;
        let u = [0.3, 0.05 * (0.1 * t).sin()];
        if f.predict(std::hint::black_box(&u)).is_err() {
            refused += 1;
        }
        let s = *f.state();
        let z = [
            s[0] + 0.01 * (1.3 * t).sin(),
            s[1] + 0.01 * (0.7 * t).cos(),
            s[2] + 0.01 * (0.9 * t).sin(),
        ];
        match f.update(std::hint::black_box(&z)) {
            Ok(_) => accepted += 1,
            Err(_) => refused += 1,
        }
    }
    println!(
        "{periods} periods: {accepted} updates accepted, {refused} refused; x = {:?}",
        f.state()
    );
}
