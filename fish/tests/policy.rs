//! `nmpc::factory_with_policy`, what `tsov sweep --policy` flies: the real-time policy reaches
//! the sweep's first cases, and a controller without a solver refuses a policy.

use tsov_fish::nmpc::{Config, factory_with_policy};
use tsov_fish::sweep::{SweepSpec, cases, run_case};
use tsov_runtime::Policy;

#[test]
fn realtime_policy_flies_the_first_sweep_cases() {
    let seed = 1;
    let factory = factory_with_policy(
        "tsov",
        Config::Default,
        &[],
        Policy::RealTime { iterations: 2 },
    )
    .unwrap();
    let mut spec = SweepSpec::new(3, seed);
    spec.min_time_cases = 0;
    for case in cases(&spec) {
        let (r, _) = run_case(&factory, &spec, &case);
        assert!(
            r.success,
            "seed {seed}, case {}: {} m, {} m/s",
            case.index, r.terminal_error_m, r.final_speed_mps
        );
    }
}

#[test]
fn the_pid_has_no_policy() {
    let e = factory_with_policy(
        "hov-pid",
        Config::Default,
        &[],
        Policy::RealTime { iterations: 2 },
    )
    .err()
    .unwrap();
    assert!(e.0.contains("no solver policy"), "{}", e.0);
    assert!(factory_with_policy("hov-pid", Config::Default, &[], Policy::Converged).is_ok());
}
