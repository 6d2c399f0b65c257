//! Sharded sweeps: each case is the same whatever the number of shards, and the merged
//! shards, read back from their JSON, give the unsharded `sweep.json` byte for byte — with
//! faults whose random draws come from each case's own seed.

use tsov_fish::nmpc::{Config, factory};
use tsov_fish::sweep::{Shard, SweepResults, SweepSpec, cases, merge, run_sweep};

fn spec() -> SweepSpec {
    let mut spec = SweepSpec::new(7, 3);
    spec.duration_scale = 0.05;
    spec.min_time_cases = 0;
    spec.faults.noise_sigma = 0.01;
    spec.faults.mismatch = 0.2;
    spec.faults.drop_rate = 0.2;
    spec.faults.delay_s = 0.5;
    spec
}

fn sharded(k: usize, n: usize) -> SweepSpec {
    let mut s = spec();
    s.shard = Some(Shard { index: k, count: n });
    s
}

#[test]
fn cases_do_not_depend_on_the_shard_count() {
    let all = cases(&spec());
    for n in [1, 2, 3, 5] {
        for k in 0..n {
            for c in cases(&sharded(k, n)) {
                assert_eq!(c, all[c.index], "case {} of shard {k}/{n}", c.index);
                assert_eq!(c.index % n, k);
            }
        }
    }
    // More cases do not change the first ones.
    let mut more = spec();
    more.cases = 20;
    assert_eq!(cases(&more)[..7], all[..]);
}

#[test]
fn merged_shards_equal_the_unsharded_sweep_byte_for_byte() {
    let f = factory("tsov", Config::Default).expect("the default TSOV");
    let full = run_sweep(&f, "default", &spec());
    let full_json = serde_json::to_string_pretty(&full).unwrap();
    // Shards in scrambled order, through their JSON, as `tsov merge` reads them.
    let parts: Vec<SweepResults> = [2, 0, 1]
        .iter()
        .map(|&k| {
            let part = run_sweep(&f, "default", &sharded(k, 3));
            serde_json::from_str(&serde_json::to_string_pretty(&part).unwrap()).unwrap()
        })
        .collect();
    let merged = merge(parts.clone()).expect("the shards merge");
    assert_eq!(serde_json::to_string_pretty(&merged).unwrap(), full_json);
    assert!(
        full.summary.dropped_measurements > 0,
        "the drop fault acted"
    );

    // Missing, repeated and foreign shards are refused.
    let e = merge(parts[..2].to_vec()).unwrap_err().to_string();
    assert!(e.contains("missing"), "{e}");
    let mut twice = parts.clone();
    twice.push(parts[0].clone());
    assert!(
        merge(twice)
            .unwrap_err()
            .to_string()
            .contains("more than one part")
    );
    let mut foreign = parts.clone();
    foreign[1].spec.seed = 4;
    assert!(
        merge(foreign)
            .unwrap_err()
            .to_string()
            .contains("another sweep")
    );
}
