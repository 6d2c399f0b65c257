//! The build with the crate feature `compact-solver` (the firmware's flash-for-speed choice):
//! the data check and the Cholesky factor of `H` in their short forms, with the same results
//! as the vectorised ones in `fast`, and no warm shortcut, so the dual method solves every QP
//! (to the same solution up to rounding).

use super::factor::{positive_finite, tri};
use super::{DenseQp, QpSettings};

impl<const ND: usize, const N: usize, const M: usize, const NR: usize> DenseQp<ND, N, M, NR> {
    /// Every Hessian entry that is read (lower triangle, `d`), `g`, row entry and extra
    /// entry finite, and no bound NaN (see `check`): the test of `fast` as iterator chains.
    pub(super) fn data_finite(&self) -> bool {
        let data = &self.data;
        let finite_h = data
            .h
            .iter()
            .enumerate()
            .all(|(i, row)| row.iter().take(i + 1).all(|v| v.is_finite()))
            && data.d.iter().all(|v| v.is_finite());
        let finite_g = data
            .g
            .iter()
            .chain(data.a.iter().flatten())
            .chain(&data.a_val)
            .all(|v| v.is_finite());
        let nan_bounds = data
            .lb
            .iter()
            .chain(&data.ub)
            .chain(&data.al)
            .chain(&data.au)
            .any(|v| v.is_nan());
        finite_h && finite_g && !nan_bounds
    }

    /// `H = L Lᵀ` (see `factor`) in the dot-product form, `rp` cleared first; the inner
    /// products skip the separable variables, whose terms are zero.
    pub(super) fn cholesky(&mut self, coupled: &[bool; N]) -> bool {
        let data = &self.data;
        let l = &mut self.rp;
        *l = [0.0; NR];
        for j in 0..N {
            let mut d = data.hess(j, j);
            if coupled[j] {
                for k in 0..j {
                    if coupled[k] {
                        d -= l[tri(j, k)] * l[tri(j, k)];
                    }
                }
            }
            if !positive_finite(d) {
                return false;
            }
            let ljj = libm::sqrt(d);
            l[tri(j, j)] = ljj;
            if !coupled[j] {
                continue;
            }
            for i in (j + 1)..N {
                if !coupled[i] {
                    continue;
                }
                let mut s = data.hess(i, j);
                for k in 0..j {
                    if coupled[k] {
                        s -= l[tri(i, k)] * l[tri(j, k)];
                    }
                }
                l[tri(i, j)] = s / ljj;
            }
        }
        true
    }

    /// Never solves: without the warm shortcut every QP goes to the dual method.
    #[inline(always)]
    pub(super) fn warm_shortcut(&mut self, _: &QpSettings, _: &[bool; N], _: bool) -> bool {
        false
    }
}
