//! The warm shortcut: the minimiser on the previous active set, solved directly and returned
//! when it satisfies the KKT conditions (see [`DenseQp::solve`]). The build with the crate
//! feature `compact-solver` leaves this module out for flash (`compact` has its one-line
//! stand-in); the dual method alone then solves every QP, to the same solution up to rounding.

use super::factor::positive_finite;
use super::{DenseQp, QpSettings};
use crate::linalg::dot;

#[cfg(test)]
mod tests;

/// Most primal–dual active-set rounds of the warm shortcut (`DenseQp::solve_on_previous_set`)
/// before the dual method takes over.
const SHORTCUT_ROUNDS: usize = 3;

impl<const ND: usize, const N: usize, const M: usize, const NR: usize> DenseQp<ND, N, M, NR> {
    /// The warm start's shortcut (`DenseQp::solve_on_previous_set`) when there is a previous
    /// active set; `true` when it solved the QP.
    pub(super) fn warm_shortcut(
        &mut self,
        settings: &QpSettings,
        coupled: &[bool; N],
        certify: bool,
    ) -> bool {
        self.prev_nact > 0 && self.solve_on_previous_set(settings, coupled, certify)
    }

    /// The warm start's shortcut: the minimiser with exactly the previous active set active
    /// (its bounds and row sides as equalities) is one Cholesky of the free block plus, when
    /// the set holds rows, a range-space solve with that factor (`DenseQp::point_on_set`).
    /// When it is primal feasible (every other constraint within `tol_feas`, the test of the
    /// dual method's own termination) and dual feasible (every multiplier `≥ 0`) it is the
    /// QP's unique solution, which the dual method would only rebuild by re-adding the same
    /// constraints one Givens-updated step at a time. When it is not, the constraints with a
    /// negative multiplier are released and the violated ones added, and the test repeats (a
    /// primal–dual active-set step), at most [`SHORTCUT_ROUNDS`] times: the SQP's late
    /// iterations and the shifted RTI problem usually differ from the previous set by a
    /// constraint or two. `false` (a set this cannot solve: both bounds of a variable, both
    /// sides of a row, numerically dependent normals; or no verified set within the rounds)
    /// leaves `z`, the active set and the multipliers unspecified, and the caller runs the
    /// dual method, warm-started from the previous set all the same.
    ///
    /// `H` itself, not only its free block, must be positive definite, so that a `NotConvex`
    /// problem never gets a `Solved` here: with `certify`, the first round's factor is
    /// completed over the fixed variables (free first, then fixed: the free columns are the
    /// same numbers either way) before anything is solved; without, [`DenseQp::cholesky`]
    /// has already checked `H`, the dual method's own test. Separable variables are
    /// diagonal, as in `cholesky`.
    fn solve_on_previous_set(
        &mut self,
        settings: &QpSettings,
        coupled: &[bool; N],
        certify: bool,
    ) -> bool {
        let mut q = self.prev_nact;
        if q > N {
            return false;
        }
        let mut set = [0usize; N];
        set[..q].copy_from_slice(&self.prev_active[..q]);
        let data = &self.data;
        // The dense block with both triangles and `d` on the diagonal, once for every round
        // (the numbers `QpData::hess` gives, without its branches in the inner loops).
        let mut full = [[0.0; ND]; ND];
        for i in 0..ND {
            for k in 0..i {
                let v = data.h[i][k];
                full[i][k] = v;
                full[k][i] = v;
            }
            full[i][i] = data.h[i][i] + data.d[i];
        }
        let tol = settings.tol_feas;
        let mut p = SetPoint::<ND, N, M>::new();
        for round in 0..SHORTCUT_ROUNDS {
            // The first round certifies `H` unless `cholesky` has.
            if !self.point_on_set(&full, coupled, &set[..q], certify && round == 0, &mut p) {
                return false;
            }
            // Dual feasibility: a constraint with a negative multiplier is released.
            let mut next = [0usize; N];
            let mut nq = 0;
            let mut changed = false;
            for a in 0..q {
                let u = p.mult[a];
                if u.is_nan() {
                    return false;
                }
                if u < 0.0 {
                    changed = true;
                } else {
                    next[nq] = set[a];
                    nq += 1;
                }
            }
            // Primal feasibility of everything else, by the dual method's own test (the
            // `bound` and `normal_dot` of each id, spelled out); a violated constraint is
            // added next round.
            let z = &p.z;
            for i in 0..N {
                if p.fixed[i] {
                    continue;
                }
                for (id, b, nz) in [(i, data.lb[i], z[i]), (N + i, -data.ub[i], -z[i])] {
                    if b != f64::NEG_INFINITY && b - nz > tol * (1.0 + b.abs()) {
                        if nq >= N {
                            return false;
                        }
                        changed = true;
                        next[nq] = id;
                        nq += 1;
                    }
                }
            }
            for r in 0..M {
                let (al, au) = (data.al[r], data.au[r]);
                if al == f64::NEG_INFINITY && au == f64::INFINITY {
                    continue;
                }
                // One dense product for both sides.
                let (dense, extra) = self.row_parts(r, z);
                for (id, bit, b, nz) in [
                    (2 * N + r, 1, al, dense + extra),
                    (2 * N + M + r, 2, -au, extra - dense),
                ] {
                    if b == f64::NEG_INFINITY || p.sides[r] & bit != 0 {
                        continue;
                    }
                    if b - nz > tol * (1.0 + b.abs()) {
                        // Both sides of one row are the dual method's business.
                        if p.sides[r] != 0 || nq >= N {
                            return false;
                        }
                        changed = true;
                        next[nq] = id;
                        nq += 1;
                    }
                }
            }
            if !changed {
                self.z = p.z;
                self.u = p.mult;
                self.active = set;
                self.nact = q;
                return true;
            }
            set = next;
            q = nq;
        }
        false
    }
    /// The minimiser of the QP's objective subject to the constraints of `set` as equalities,
    /// and their multipliers (in `p.z`, `p.mult` in the order of `set`, with `p.fixed`,
    /// `p.sides`, `p.rows` and the free columns of `p.fac`). `false` when `set` holds both
    /// bounds of a variable, both sides of a row or an absent constraint, when the free
    /// coupled block of `H` is not numerically positive definite (with `certify`, the whole
    /// coupled block), when the set's row normals are numerically dependent on the free
    /// variables, or when the result is not finite.
    ///
    /// Bounds fix their variables; with `H_FF = L Lᵀ` on the free ones and `z₀` the
    /// minimiser with only the bounds, the rows `n_kᵀ z = b_k` get `λ = (YᵀY)⁻¹ (b − N z₀)`
    /// with `Y = L⁻¹ N_F` (range space), `z = z₀ + L⁻ᵀ Y λ`, and a fixed variable's multiplier
    /// is its component of `H z + g − N λ` (signed for an upper bound).
    fn point_on_set(
        &self,
        full: &[[f64; ND]; ND],
        coupled: &[bool; N],
        set: &[usize],
        certify: bool,
        p: &mut SetPoint<ND, N, M>,
    ) -> bool {
        if !self.set_layout(set, p) {
            return false;
        }
        // With `certify`, the whole coupled block positive definite (any order of the
        // variables certifies `H`), before any solve: most failures are `NotConvex` ones.
        if !p.fac.factor(full, coupled, &p.fixed, certify) {
            return false;
        }
        if !self.bound_minimiser(full, coupled, p) {
            return false;
        }
        let mut lam = [0.0; M];
        if p.m > 0 {
            let Some(rows_lam) = self.row_correction(coupled, set, p) else {
                return false;
            };
            lam = rows_lam;
        }
        if !p.z.iter().all(|v| v.is_finite()) {
            return false;
        }
        self.set_multipliers(full, coupled, set, &lam, p);
        true
    }

    /// Reads `set` into `p.fixed` (with the fixed variables' values in `p.z`), `p.sides` and
    /// `p.rows`; `false` when it holds both bounds of a variable, both sides of a row or an
    /// absent constraint.
    fn set_layout(&self, set: &[usize], p: &mut SetPoint<ND, N, M>) -> bool {
        p.fixed = [false; N];
        p.sides = [0; M];
        p.m = 0;
        for (a, &id) in set.iter().enumerate() {
            let Some(b) = self.bound(id) else {
                return false;
            };
            if id < 2 * N {
                let i = id % N;
                if p.fixed[i] {
                    return false;
                }
                p.fixed[i] = true;
                // The stored bound value itself (`bound` negates an upper bound).
                p.z[i] = if id < N { b } else { -b };
            } else {
                let lower = id < 2 * N + M;
                let r = if lower { id - 2 * N } else { id - 2 * N - M };
                if p.sides[r] != 0 || p.m >= M {
                    return false;
                }
                p.sides[r] = if lower { 1 } else { 2 };
                p.rows[p.m] = (a, r, if lower { 1.0 } else { -1.0 });
                p.m += 1;
            }
        }
        true
    }

    /// `p.z` with the set's bounds alone (`z₀`): the fixed variables at their values (from
    /// `set_layout`), the free separable ones at `−g_i / H_ii`, the free coupled ones from
    /// `L_F L_Fᵀ z_F = −g_F − H_FA b_A`. `false` when a separable curvature is not positive
    /// and finite.
    fn bound_minimiser(
        &self,
        full: &[[f64; ND]; ND],
        coupled: &[bool; N],
        p: &mut SetPoint<ND, N, M>,
    ) -> bool {
        let data = &self.data;
        let f = &p.fac;
        let (l, perm, nf, nc) = (&f.l, &f.perm, f.nf, f.nc);
        let z = &mut p.z;
        for i in 0..N {
            // Every separable curvature, fixed variables' too: `cholesky` rejects any (part
            // of the certificate; without `certify` it has checked already).
            let hii = data.hess(i, i);
            if !coupled[i] && !positive_finite(hii) {
                return false;
            }
            if !p.fixed[i] && !coupled[i] {
                z[i] = -data.g[i] / hii;
            }
        }
        // L_F L_Fᵀ z_F = −g_F − H_FA b_A.
        let mut y = [0.0; ND];
        for q in 0..nf {
            let i = perm[q];
            let mut v = -data.g[i];
            for &k in perm.iter().take(nc).skip(nf) {
                v -= full[i][k] * z[k];
            }
            for t in 0..q {
                v -= l[q][t] * y[t];
            }
            y[q] = v / l[q][q];
        }
        for q in (0..nf).rev() {
            let mut v = y[q];
            for t in (q + 1)..nf {
                v -= l[t][q] * y[t];
            }
            y[q] = v / l[q][q];
        }
        for q in 0..nf {
            z[perm[q]] = y[q];
        }
        true
    }

    /// The rows of the set (at least one) on top of `z₀` in `p.z`: their multipliers `λ`,
    /// with `p.z` moved to `z₀ + L⁻ᵀ Y λ`. `None` when the row normals are numerically
    /// dependent on the free variables.
    fn row_correction(
        &self,
        coupled: &[bool; N],
        set: &[usize],
        p: &mut SetPoint<ND, N, M>,
    ) -> Option<[f64; M]> {
        let data = &self.data;
        let f = &p.fac;
        let (l, perm, nf) = (&f.l, &f.perm, f.nf);
        let (rows, m) = (&p.rows, p.m);
        let z = &mut p.z;
        // Rows: y_k = L⁻¹ n_k on the free variables, the dense ones in `yd[k]` (by variable)
        // and the extra entry of a separable column `j ≥ ND` in `ye[k]`.
        let mut lam = [0.0; M];
        let mut yd = [[0.0; ND]; M];
        let mut ye = [(usize::MAX, 0.0); M];
        let mut res = [0.0; M];
        for k in 0..m {
            let (a, r, s) = rows[k];
            let (j, c) = (data.a_col[r], data.a_val[r]);
            let mut n = [0.0; ND];
            for i in 0..ND {
                n[i] = s * data.a[r][i];
            }
            if c != 0.0 && !p.fixed[j] {
                if j < ND {
                    n[j] += c;
                } else {
                    ye[k] = (j, c / libm::sqrt(data.hess(j, j)));
                }
            }
            let mut t = [0.0; ND];
            for q in 0..nf {
                let mut v = n[perm[q]];
                for u in 0..q {
                    v -= l[q][u] * t[u];
                }
                t[q] = v / l[q][q];
                yd[k][perm[q]] = t[q];
            }
            for i in 0..ND {
                if !coupled[i] && !p.fixed[i] {
                    yd[k][i] = n[i] / libm::sqrt(data.hess(i, i));
                }
            }
            let b = self.bound(set[a])?;
            res[k] = b - self.normal_dot(set[a], z);
        }
        // S = YᵀY = Ls Lsᵀ; a pivot that lost all but 1e-14 of its row's norm is a
        // normal (numerically) in the span of the others, which the dual method never
        // makes active together.
        let mut ls = [[0.0; M]; M];
        for k in 0..m {
            for q in 0..=k {
                let mut v = dot(&yd[k], &yd[q]);
                if ye[k].0 == ye[q].0 {
                    v += ye[k].1 * ye[q].1;
                }
                for t in 0..q {
                    v -= ls[k][t] * ls[q][t];
                }
                if q < k {
                    ls[k][q] = v / ls[q][q];
                } else {
                    let skk = dot(&yd[k], &yd[k]) + ye[k].1 * ye[k].1;
                    if !positive_finite(v) || v <= 1e-14 * skk {
                        return None;
                    }
                    ls[k][k] = libm::sqrt(v);
                }
            }
        }
        for k in 0..m {
            let mut v = res[k];
            for t in 0..k {
                v -= ls[k][t] * lam[t];
            }
            lam[k] = v / ls[k][k];
        }
        for k in (0..m).rev() {
            let mut v = lam[k];
            for t in (k + 1)..m {
                v -= ls[t][k] * lam[t];
            }
            lam[k] = v / ls[k][k];
        }
        // z += L⁻ᵀ Y λ.
        let mut w = [0.0; ND];
        for k in 0..m {
            for i in 0..ND {
                w[i] += lam[k] * yd[k][i];
            }
            let (j, e) = ye[k];
            if let Some(zj) = z.get_mut(j) {
                *zj += lam[k] * e / libm::sqrt(data.hess(j, j));
            }
        }
        let mut y = [0.0; ND];
        for q in (0..nf).rev() {
            let mut v = w[perm[q]];
            for t in (q + 1)..nf {
                v -= l[t][q] * y[t];
            }
            y[q] = v / l[q][q];
        }
        for q in 0..nf {
            z[perm[q]] += y[q];
        }
        for i in 0..ND {
            if !coupled[i] && !p.fixed[i] {
                z[i] += w[i] / libm::sqrt(data.hess(i, i));
            }
        }
        Some(lam)
    }

    /// `p.mult` at `p.z` with the rows' multipliers `lam`: u = ±(H z + g − N λ)_i for the
    /// lower/upper bound of variable i, λ_k for row side k.
    fn set_multipliers(
        &self,
        full: &[[f64; ND]; ND],
        coupled: &[bool; N],
        set: &[usize],
        lam: &[f64; M],
        p: &mut SetPoint<ND, N, M>,
    ) {
        let data = &self.data;
        let (rows, m, z) = (&p.rows, p.m, &p.z);
        for (a, &id) in set.iter().enumerate() {
            if id >= 2 * N {
                continue;
            }
            let i = id % N;
            let mut r = data.g[i] + data.hess(i, i) * z[i];
            if coupled[i] {
                for k in 0..ND {
                    if k != i && coupled[k] {
                        r += full[i][k] * z[k];
                    }
                }
            }
            for k in 0..m {
                let (_, row, s) = rows[k];
                let mut n = if i < ND { s * data.a[row][i] } else { 0.0 };
                if data.a_col[row] == i {
                    n += data.a_val[row];
                }
                r -= lam[k] * n;
            }
            p.mult[a] = if id < N { r } else { -r };
        }
        for k in 0..m {
            p.mult[rows[k].0] = lam[k];
        }
    }
}

/// The factor of the shortcut's free coupled block (`DenseQp::point_on_set`), the free
/// variables in `perm[..nf]`, the fixed coupled ones after them.
struct SetFactor<const ND: usize> {
    /// `L` by rows, in the permuted order.
    l: [[f64; ND]; ND],
    /// `lt[k]` is column `k` of `L` over the block's original indices (0, or a stale value
    /// of an earlier round, at variables not below `k`, whose entries of the update are never
    /// read).
    lt: [[f64; ND]; ND],
    /// Variable of each position.
    perm: [usize; ND],
    /// Free coupled variables (the factored positions).
    nf: usize,
    /// Coupled variables.
    nc: usize,
}

impl<const ND: usize> SetFactor<ND> {
    /// Orders the coupled variables free first, then `fixed`, and factors the free columns
    /// (with `certify`, all of them): `false` when that block is not numerically positive
    /// definite. Only the free columns of `L` are needed for the solves.
    fn factor<const N: usize>(
        &mut self,
        full: &[[f64; ND]; ND],
        coupled: &[bool; N],
        fixed: &[bool; N],
        certify: bool,
    ) -> bool {
        let mut nc = 0;
        for i in 0..ND {
            if coupled[i] && !fixed[i] {
                self.perm[nc] = i;
                nc += 1;
            }
        }
        let nf = nc;
        for i in 0..ND {
            if coupled[i] && fixed[i] {
                self.perm[nc] = i;
                nc += 1;
            }
        }
        self.nf = nf;
        self.nc = nc;
        for j in 0..nf {
            if !self.column(full, j) {
                return false;
            }
        }
        !certify || self.finish(full)
    }

    /// Column `j` of `L`: column `perm[j]` of the block less `L_{·k} l_jk` for every earlier
    /// column `k`, all its entries at once over the block's original indices. Each entry sees
    /// the same subtractions in the same order as the dot-product form `full − Σ_k l_ik l_jk`,
    /// so `L` is the same to the bit, but the inner loop is a fixed-length vectorised update
    /// instead of a short scalar one. `false` when the pivot is not positive and finite.
    fn column(&mut self, full: &[[f64; ND]; ND], j: usize) -> bool {
        let pj = self.perm[j];
        // Column `pj` of the (exactly symmetric) block.
        let mut v = full[pj];
        for k in 0..j {
            let ljk = self.l[j][k];
            for c in 0..ND {
                v[c] -= self.lt[k][c] * ljk;
            }
        }
        let d = v[pj];
        if !positive_finite(d) {
            return false;
        }
        let ljj = libm::sqrt(d);
        self.l[j][j] = ljj;
        for i in (j + 1)..self.nc {
            let pi = self.perm[i];
            let lij = v[pi] / ljj;
            self.l[i][j] = lij;
            self.lt[j][pi] = lij;
        }
        true
    }

    /// The fixed variables' columns: `false` when the whole coupled block is not numerically
    /// positive definite. Left-looking, so the free columns are not touched.
    fn finish(&mut self, full: &[[f64; ND]; ND]) -> bool {
        (self.nf..self.nc).all(|j| self.column(full, j))
    }
}

/// The shortcut's point on one working set (`DenseQp::point_on_set`).
struct SetPoint<const ND: usize, const N: usize, const M: usize> {
    /// The minimiser on the set.
    z: [f64; N],
    /// The multiplier of each constraint of the set, in the set's order.
    mult: [f64; N],
    /// Variables the set holds at a bound.
    fixed: [bool; N],
    /// Sides of each row in the set (bit 1 lower, bit 2 upper).
    sides: [u8; M],
    /// The set's row sides (`rows[..m]`): slot in the set, row, sign of the dense part.
    rows: [(usize, usize, f64); M],
    /// Row sides in the set.
    m: usize,
    /// The factor of the free coupled block.
    fac: SetFactor<ND>,
}

impl<const ND: usize, const N: usize, const M: usize> SetPoint<ND, N, M> {
    fn new() -> Self {
        Self {
            z: [0.0; N],
            mult: [0.0; N],
            fixed: [false; N],
            sides: [0; M],
            rows: [(0, 0, 0.0); M],
            m: 0,
            fac: SetFactor {
                l: [[0.0; ND]; ND],
                lt: [[0.0; ND]; ND],
                perm: [0; ND],
                nf: 0,
                nc: 0,
            },
        }
    }
}
