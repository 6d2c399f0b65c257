//! Merging the shards of a sweep (`tsov merge`): the per-case results of every shard, checked
//! to come from the same sweep and to cover every case exactly once, in case order, with the
//! summary recomputed — the `sweep.json` the unsharded run writes.

use super::{SweepResults, SweepTiming, summarise};

/// Why shards could not be merged.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MergeError(pub String);

impl std::fmt::Display for MergeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for MergeError {}

/// Merges the results of the shards `parts` of one sweep (in any order) into the results of
/// the unsharded sweep. Every part must have the same controller, configuration and settings
/// apart from the shard, and together they must hold each case of the sweep exactly once.
pub fn merge(parts: Vec<SweepResults>) -> Result<SweepResults, MergeError> {
    let Some(first) = parts.first() else {
        return Err(MergeError("nothing to merge".into()));
    };
    let mut spec = first.spec.clone();
    spec.shard = None;
    let (controller, config, rule) = (
        first.controller.clone(),
        first.config.clone(),
        first.duration_rule.clone(),
    );
    for (i, p) in parts.iter().enumerate() {
        let mut other = p.spec.clone();
        other.shard = None;
        other.progress = spec.progress;
        if other != spec || p.controller != controller || p.config != config {
            return Err(MergeError(format!(
                "part {} is from another sweep (controller `{}`, configuration `{}`, {} cases \
                 from seed {}) than part 1 (controller `{controller}`, configuration \
                 `{config}`, {} cases from seed {}), or its settings differ",
                i + 1,
                p.controller,
                p.config,
                p.spec.cases,
                p.spec.seed,
                spec.cases,
                spec.seed
            )));
        }
    }
    let mut slots: Vec<Option<super::CaseResult>> = vec![None; spec.cases];
    let mut timing = SweepTiming::default();
    for (i, p) in parts.into_iter().enumerate() {
        timing.wall_time_s += p.timing.wall_time_s;
        timing.max_solve_us = timing.max_solve_us.max(p.timing.max_solve_us);
        timing.cases.extend(p.timing.cases);
        for r in p.results {
            let index = r.case.index;
            let Some(slot) = slots.get_mut(index) else {
                return Err(MergeError(format!(
                    "part {} holds case {index}, but the sweep has {} cases",
                    i + 1,
                    spec.cases
                )));
            };
            if slot.is_some() {
                return Err(MergeError(format!(
                    "case {index} is in more than one part (part {} repeats it)",
                    i + 1
                )));
            }
            *slot = Some(r);
        }
    }
    let missing: Vec<usize> = slots
        .iter()
        .enumerate()
        .filter(|(_, s)| s.is_none())
        .map(|(i, _)| i)
        .collect();
    if let Some(&m) = missing.first() {
        return Err(MergeError(format!(
            "{} of {} cases are missing (the first is case {m}): a shard is absent or incomplete",
            missing.len(),
            spec.cases
        )));
    }
    let results: Vec<super::CaseResult> = slots.into_iter().flatten().collect();
    timing.cases.sort_by_key(|c| c.0);
    Ok(SweepResults {
        controller,
        config,
        duration_rule: rule,
        summary: summarise(&results),
        spec,
        results,
        timing,
    })
}
