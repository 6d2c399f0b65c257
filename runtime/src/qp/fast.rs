//! The fast forms of the data check and the Cholesky factor of `H`, the build without the
//! crate feature `compact-solver`: vectorised, since every solve runs both. `compact` holds
//! their short forms, with the same results in less flash.

use super::DenseQp;
use super::factor::{positive_finite, tri};

/// `true` when every value is finite: `x · 0` is `±0` for a finite `x` and NaN for `±∞` and
/// NaN, so the sum is 0 exactly when all are. Branch-free in four lanes, so that it
/// vectorises: the checks run on every solve (failing ones too).
#[inline]
fn all_finite(values: &[f64]) -> bool {
    let mut acc = [0.0; 4];
    let mut chunks = values.chunks_exact(4);
    for c in &mut chunks {
        for (a, v) in acc.iter_mut().zip(c) {
            *a += v * 0.0;
        }
    }
    for v in chunks.remainder() {
        acc[0] += v * 0.0;
    }
    acc.iter().sum::<f64>() == 0.0
}

/// `true` when some value is NaN (branch-free, as `all_finite`).
#[inline]
fn any_nan(values: &[f64]) -> bool {
    values.iter().fold(false, |any, v| any | v.is_nan())
}

impl<const ND: usize, const N: usize, const M: usize, const NR: usize> DenseQp<ND, N, M, NR> {
    /// Every Hessian entry that is read (lower triangle, `d`), `g`, row entry and extra
    /// entry finite, and no bound NaN (see `check`).
    pub(super) fn data_finite(&self) -> bool {
        let data = &self.data;
        // The whole block first (contiguous, so vectorised); only when that fails, the lower
        // triangle, the part that is read.
        let finite_h = (all_finite(data.h.as_flattened())
            || data
                .h
                .iter()
                .enumerate()
                .all(|(i, row)| row.iter().take(i + 1).all(|v| v.is_finite())))
            && all_finite(&data.d);
        let finite_g =
            all_finite(&data.g) && all_finite(data.a.as_flattened()) && all_finite(&data.a_val);
        let nan_bounds =
            any_nan(&data.lb) | any_nan(&data.ub) | any_nan(&data.al) | any_nan(&data.au);
        finite_h && finite_g && !nan_bounds
    }

    /// `H = L Lᵀ` (see `factor`), left-looking by columns over the coupled block (as the warm
    /// shortcut's `SetFactor::column`): each entry sees the same subtractions in the same
    /// order as the dot-product form of `compact`, so `L` is the same to the bit, with a
    /// fixed-length vectorised inner loop instead of short scalar ones and no per-entry
    /// `QpData::hess`. `rp` is not cleared first: the zeros of `L` (the rows and columns of
    /// separable variables) are written where they are met, since clearing all `NR` entries
    /// costs more than the factorisation of a failing (`NotConvex`) block.
    pub(super) fn cholesky(&mut self, coupled: &[bool; N]) -> bool {
        let data = &self.data;
        let l = &mut self.rp;
        // The coupled variables (all in the dense block), in order.
        let mut perm = [0usize; ND];
        let mut nc = 0;
        for i in 0..ND {
            if coupled[i] {
                perm[nc] = i;
                nc += 1;
            }
        }
        // lt[k]: column k of L over the block's variables (entries not below k unread).
        let mut lt = [[0.0; ND]; ND];
        for j in 0..nc {
            let pj = perm[j];
            // Column pj of the lower triangle below the diagonal (what is read of it).
            let mut v = [0.0; ND];
            for i in (pj + 1)..ND {
                v[i] = data.h[i][pj];
            }
            v[pj] = data.h[pj][pj] + data.d[pj];
            for k in 0..j {
                let ljk = lt[k][pj];
                for c in 0..ND {
                    v[c] -= lt[k][c] * ljk;
                }
            }
            let d = v[pj];
            if !positive_finite(d) {
                return false;
            }
            let ljj = libm::sqrt(d);
            l[tri(pj, pj)] = ljj;
            for &pi in perm.iter().take(nc).skip(j + 1) {
                let lij = v[pi] / ljj;
                lt[j][pi] = lij;
                l[tri(pi, pj)] = lij;
            }
        }
        for j in 0..N {
            if coupled[j] {
                continue;
            }
            let d = data.hess(j, j);
            if !positive_finite(d) {
                return false;
            }
            l[tri(j, j)] = libm::sqrt(d);
            l[tri(j, 0)..tri(j, j)].fill(0.0);
            for i in (j + 1)..N {
                if coupled[i] {
                    l[tri(i, j)] = 0.0;
                }
            }
        }
        true
    }
}
