//! The per-phase clock of a solve ([`crate::settings::PhaseTimes`]): read only when
//! `Settings::phase_times` is on, so the default solve pays no extra clock reads.

use super::Controller;
use crate::model::Model;

/// Seconds from `start` to `end` (both read from the phase clock), `0` without a clock.
pub(super) fn elapsed(start: Option<f64>, end: Option<f64>) -> f64 {
    match (start, end) {
        (Some(a), Some(b)) => b - a,
        _ => 0.0,
    }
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
    /// The clock's time when phases are timed, else `None`.
    #[inline(always)]
    pub(super) fn phase_clock(&self) -> Option<f64> {
        if self.settings.phase_times {
            self.now()
        } else {
            None
        }
    }
}
