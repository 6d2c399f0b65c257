//! The factor of `H`: `H = L Lᵀ`, the dual method's starting `J = L⁻ᵀ` and the
//! unconstrained minimiser `−H⁻¹ g`.
//!
//! `DenseQp::cholesky` (its vectorised form in `fast`, its short form in `compact`) writes
//! `L` packed by rows into `rp`, where `inverse_factor` and `unconstrained_minimiser` read
//! it, and returns `false` when `H` is not numerically positive definite. It is split from
//! `inverse_factor` so that the `NotConvex` test comes first and a solve the warm shortcut
//! finishes never forms `J`. Separable variables (no off-diagonal entry in their row and
//! column of `H`, see [`DenseQp::solve`]) have a zero row and column in `L` and `L⁻ᵀ` apart
//! from the diagonal, so the products skip them: the result is the one of the dense
//! factorisation (only zero terms are left out), at the cost of the coupled block.

use super::DenseQp;

/// `v` in `(0, ∞)`: a usable Cholesky pivot (false for NaN, `≤ 0` and `+∞`). Two float
/// compares, since the equivalent `is_nan() || v <= 0 || v == ∞` compiles to integer
/// classification code, many times longer, on every pivot.
#[inline]
pub(super) fn positive_finite(v: f64) -> bool {
    v > 0.0 && v < f64::INFINITY
}

/// Offset of entry `minor ≤ major` in a packed triangle: `L[major][minor]` of a lower
/// triangle stored by rows, or `R[minor][major]` of an upper triangle stored by columns (the
/// same layout).
#[inline]
pub(super) fn tri(major: usize, minor: usize) -> usize {
    major * (major + 1) / 2 + minor
}

impl<const ND: usize, const N: usize, const M: usize, const NR: usize> DenseQp<ND, N, M, NR> {
    /// `J = L⁻ᵀ` in `jc` from the `L` of [`DenseQp::cholesky`] (the same `coupled`).
    pub(super) fn inverse_factor(&mut self, coupled: &[bool; N]) {
        let l = &self.rp;
        // Column k of L⁻ᵀ solves Lᵀ x = e_k: zero below row k (L⁻ᵀ is upper triangular).
        for k in 0..N {
            let col = &mut self.jc[k];
            *col = [0.0; N];
            col[k] = 1.0 / l[tri(k, k)];
            if !coupled[k] {
                continue;
            }
            for i in (0..k).rev() {
                if !coupled[i] {
                    continue;
                }
                let mut s = 0.0;
                for m in (i + 1)..=k {
                    s -= l[tri(m, i)] * col[m];
                }
                col[i] = s / l[tri(i, i)];
            }
        }
    }

    /// `z = −L⁻ᵀ L⁻¹ g` with the packed `L` of [`DenseQp::cholesky`]: the minimiser without
    /// constraints, where the dual method starts.
    pub(super) fn unconstrained_minimiser(&self) -> [f64; N] {
        let l = &self.rp;
        let mut z = self.data.g;
        for i in 0..N {
            let mut s = z[i];
            for k in 0..i {
                s -= l[tri(i, k)] * z[k];
            }
            z[i] = s / l[tri(i, i)];
        }
        for i in (0..N).rev() {
            let mut s = z[i];
            for k in (i + 1)..N {
                s -= l[tri(k, i)] * z[k];
            }
            z[i] = s / l[tri(i, i)];
        }
        for v in z.iter_mut() {
            *v = -*v;
        }
        z
    }

    /// The variables with an off-diagonal entry in their row or column of `H` (the others
    /// are separable, see [`DenseQp::solve`]).
    pub(super) fn coupled_vars(&self) -> [bool; N] {
        let mut coupled = [false; N];
        for (i, row) in self.data.h.iter().enumerate() {
            for k in 0..i {
                if row[k] != 0.0 {
                    coupled[i] = true;
                    coupled[k] = true;
                }
            }
        }
        coupled
    }
}
