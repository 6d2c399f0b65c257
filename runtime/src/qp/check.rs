//! The data checks every solve begins with: non-finite data, a malformed extra entry and
//! inverted bounds are statuses, reported before anything is factored.

use super::{DenseQp, QpStatus};

impl<const ND: usize, const N: usize, const M: usize, const NR: usize> DenseQp<ND, N, M, NR> {
    /// `Some(NonFinite)` for non-finite data or an extra entry outside `z`, `Some(Infeasible)`
    /// for inverted bounds (absent or not), `None` for data the solve can start from.
    pub(super) fn check_data(&self) -> Option<QpStatus> {
        let data = &self.data;
        // An extra entry outside `z` is malformed data, reported like non-finite data.
        let cols_ok = data
            .a_col
            .iter()
            .zip(&data.a_val)
            .all(|(&j, &c)| j < N || c == 0.0);
        if !self.data_finite() || !cols_ok {
            return Some(QpStatus::NonFinite);
        }
        // Absent-but-inverted bounds are an inconsistent problem.
        if data.lb.iter().zip(&data.ub).any(|(l, u)| l > u)
            || data
                .al
                .iter()
                .zip(&data.au)
                .zip(&data.a_val)
                .any(|((l, u), &c)| c == 0.0 && l > u)
        {
            return Some(QpStatus::Infeasible);
        }
        None
    }
}
