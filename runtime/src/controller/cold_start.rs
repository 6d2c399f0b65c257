//! Cold-start multistart: when the controller has no previous plan (the first step, after
//! [`Controller::reset`], after [`Controller::set_initial_plan`]), the OCP is solved from
//! several initial plans and the best solution kept.
//!
//! The plans, in order, up to `Settings::max_cold_starts`:
//! 1. the embedder's plan ([`Controller::set_initial_plan`]), when one is set;
//! 2. the neutral plan (every move at the input nearest zero);
//! 3. with `Settings::cold_start_corners`, for each input `j` in turn, every move with input
//!    `j` at its upper bound, then at its lower bound, the other inputs neutral (infinite
//!    bounds skipped).
//!
//! The first plan's solve ending `Solved` (a certified strict local minimum) ends the
//! multistart there, unless `Settings::cold_start_all`: the other plans run only after a
//! `Saddle`, `FirstOrderOnly`, a limit or a failure.
//!
//! The best solution is the one with the lowest cost among those meeting the hard
//! constraints (then the lowest violation), the earlier plan on ties; failed solves
//! (QP failure, non-finite values) rank last. A configured time budget (`max_time`) also
//! bounds the multistart: no plan is started after it ran out. The chosen solution is then
//! re-polished from its own end point, so the controller's stored prediction, QP working
//! set and statistics are that solution's; that solve normally stops after its first QP.
//!
//! A real-time cold start (the first preparation after a reset, or an RTI step,
//! `Settings::rti`) has no budget for a solve per plan: it ranks the same plans by the merit
//! of one simulation each (no sensitivities, no QP) and linearises at the best one
//! (`rank_cold_plans`), so a preparation followed by its feedback and the RTI
//! step start from the same plan.
// Loop counters over const-length arrays.
#![allow(clippy::indexing_slicing)]

use super::Controller;
use super::feasible::clamp_moves;
use crate::model::Model;
use crate::settings::{SolveInfo, SqpStatus};

/// How a plan or a solution ranks: its class (0 meets the hard constraints, 1 does not; a
/// failed solve adds 2), its violation (0 when it meets them) and its cost. Lower is better.
type Rank = (u8, f64, f64);

/// The best plan so far: its index, its rank and its solution.
type Best<const NW: usize> = (usize, Rank, [f64; NW]);

/// The rank of a plan or solution with hard-constraint violation `hard` and cost `cost`.
fn rank(failed: bool, hard: f64, tol_ineq: f64, cost: f64) -> Rank {
    let feasible = hard <= tol_ineq;
    (
        u8::from(failed) * 2 + u8::from(!feasible),
        if feasible { 0.0 } else { hard },
        cost,
    )
}

/// `a` ranks strictly before `b`: the lower class, then the lower violation, then the lower
/// cost (so the earlier plan wins a tie).
fn ranks_before(a: Rank, b: Rank) -> bool {
    a.0 < b.0 || (a.0 == b.0 && (a.1, a.2) < (b.1, b.2))
}

impl<
    M,
    const NX: usize,
    const NU: usize,
    const NP: usize,
    const NY: usize,
    const NH: usize,
    const N: usize,
    const TC: usize,
    const NW: usize,
    const NZ: usize,
    const NG: usize,
    const NR: usize,
> Controller<M, NX, NU, NP, NY, NH, N, TC, NW, NZ, NG, NR>
where
    M: Model<NX, NU, NP, NY, NH>,
{
    /// Initial plan number `k` of the multistart (see the module note), or `None` past the
    /// last one.
    fn cold_plan(&self, mut k: usize) -> Option<[f64; NW]> {
        if self.plan_set {
            if k == 0 {
                return Some(self.plan);
            }
            k -= 1;
        }
        let mut w = [0.0; NW];
        clamp_moves(&mut w, &M::U_LO, &M::U_HI);
        if k == 0 {
            return Some(w);
        }
        if !self.settings.cold_start_corners {
            return None;
        }
        let mut c = 1;
        for j in 0..NU {
            for bound in [M::U_HI[j], M::U_LO[j]] {
                if !bound.is_finite() {
                    continue;
                }
                if c == k {
                    for m in 0..TC {
                        w[m * NU + j] = bound;
                    }
                    return Some(w);
                }
                c += 1;
            }
        }
        None
    }

    /// The real-time cold start from `x0`: every plan of the multistart simulated once
    /// (without sensitivities) and ranked as the multistart ranks solutions (meeting the hard
    /// constraints first, then the lower total violation, then the lower cost; the earlier
    /// plan on ties; a non-finite simulation ranks last). The best plan becomes the current
    /// controls (the first plan when none simulates finitely) and the solver state is cold.
    /// Returns the number of plans ranked.
    pub(super) fn rank_cold_plans(&mut self, x0: &[f64; NX]) -> usize {
        self.x0 = *x0;
        self.load_weights();
        let mut best: Option<(Rank, [f64; NW])> = None;
        let mut first = None;
        let mut starts = 0;
        for k in 0..self.settings.max_cold_starts {
            let Some(plan) = self.cold_plan(k) else { break };
            starts += 1;
            if first.is_none() {
                first = Some(plan);
            }
            let (cost, hard) = self.merit_of(&plan);
            if !(cost.total.is_finite() && hard.is_finite()) {
                continue;
            }
            let key = rank(false, hard, self.settings.tol_ineq, cost.total);
            if best.is_none_or(|(b, _)| ranks_before(key, b)) {
                best = Some((key, plan));
            }
        }
        self.plan_set = false;
        if let Some((_, w)) = best {
            self.w = w;
        } else if let Some(w) = first {
            self.w = w;
        }
        self.has_solution = false;
        self.qp.cold_start();
        starts
    }

    /// The cold solve from `x0`: every plan solved from scratch, the best one kept.
    pub(super) fn solve_cold(&mut self, x0: &[f64; NX]) -> SolveInfo {
        let t0 = self.now();
        let mut best: Option<Best<NW>> = None;
        let mut last = 0;
        let mut iterations = 0;
        let mut qp_iterations = 0;
        let mut linearizations = 0;
        let mut starts = 0;
        for k in 0..self.settings.max_cold_starts {
            let Some(plan) = self.cold_plan(k) else { break };
            if k > 0
                && let (Some(start), Some(now)) = (t0, self.now())
                && (now - start > self.settings.max_time || (now - start).is_nan())
            {
                break;
            }
            self.w = plan;
            self.has_solution = false;
            self.qp.cold_start();
            let info = self.solve_ocp(x0);
            iterations += info.iterations;
            qp_iterations += info.qp_iterations;
            linearizations += info.linearizations;
            starts += 1;
            last = k;
            let key = rank(
                info.status.is_failed(),
                info.res_ineq,
                self.settings.tol_ineq,
                info.cost.total,
            );
            if key.2.is_finite() && best.is_none_or(|(_, b, _)| ranks_before(key, b)) {
                best = Some((k, key, self.w));
            }
            if matches!(info.status, SqpStatus::TimeBudget | SqpStatus::ClockFault) {
                // The budget ran out, or the clock cannot tell: no further plan.
                break;
            }
            if k == 0 && info.status.is_converged() && !self.settings.cold_start_all {
                // A certified strict local minimum from the first plan: the other plans
                // only run where it ended at a saddle, undecided or on a limit.
                break;
            }
        }
        self.plan_set = false;
        let mut info = self.info;
        if let Some((k, _, w)) = best
            && k != last
        {
            // Polish the best from its own end point (its stored state was overwritten).
            self.w = w;
            self.has_solution = false;
            self.qp.cold_start();
            info = self.solve_ocp(x0);
            iterations += info.iterations;
            qp_iterations += info.qp_iterations;
            linearizations += info.linearizations;
        }
        info.iterations = iterations;
        info.qp_iterations = qp_iterations;
        info.linearizations = linearizations;
        info.starts = starts;
        info.solve_time = match (t0, self.now()) {
            // A faulting clock (non-finite, backwards) times nothing.
            (Some(start), Some(now)) if now - start >= 0.0 => Some(now - start),
            _ => None,
        };
        self.info = info;
        info
    }
}
