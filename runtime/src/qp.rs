//! A small dense convex QP solver with static dimensions: the Goldfarb–Idnani dual active-set
//! method.
//!
//! ```text
//! minimise ½ zᵀ H z + gᵀ z   subject to   lb ≤ z ≤ ub,   al ≤ A z ≤ au
//!
//! H = [H_d 0; 0 0] + diag(d)
//! row r:   al_r ≤ a_r·z_D + c_r z_{j_r}   and   a_r·z_D − c_r z_{j_r} ≤ au_r
//! ```
//! with `H` symmetric positive definite, `z ∈ ℝᴺ`; infinite bounds are absent constraints.
//! The first `ND` variables `z_D` form the dense block (`H_d ∈ ℝᴺᴰˣᴺᴰ`, dense row parts
//! `a_r ∈ ℝᴺᴰ`); the others have only the diagonal curvature `d_i`. A row's extra entry
//! `c_r` at column `j_r` relaxes *both* sides (an elastic row, `al − c s ≤ a·z_D ≤ au + c s`);
//! `c_r = 0` is the plain two-sided row `al ≤ a·z_D ≤ au`. With `ND = N` and no extra entries
//! this is a general dense QP. The structure is the controller's: `z = [dw, s]`, each slack
//! `s` has its own curvature `2 l2` and softens its constraint's row on both sides, so a
//! dense `H` and lo/hi row pairs would hold `(N − ND)·(N + 2M)` zeros and every row twice
//! (about 10 KB of the fish's 25-variable QP), and multiply by them.
//!
//! Why a dual active-set method: the SQP needs QP solutions exact to rounding (it converges to
//! ~1e-10 in step norm, which an interior-point method reaches only with many extra
//! iterations), the problems are tiny and dense (25 variables for the fish), `H` is SPD by
//! construction, and Goldfarb–Idnani needs no feasible starting point (it starts at the
//! unconstrained minimiser and adds violated constraints), so there is no phase 1 to get wrong.
//! Warm start: the caller's previous active set is tried first whenever one of its constraints
//! is violated, which keeps the method's guarantees (any violated constraint may be chosen) and
//! usually reproduces the previous working set in `|active|` iterations. Before that, the
//! minimiser on the previous set (its bounds fix variables, its row sides are equalities) is
//! computed directly (one Cholesky of the free coupled block, a range-space solve for the
//! rows) and returned if it satisfies the KKT conditions, with a few primal–dual active-set
//! corrections when it does not (`DenseQp::solve_on_previous_set`): the same unique solution
//! without the `|active|` Givens-updated additions.
//!
//! The factorisation follows Goldfarb & Idnani (1983) and `quadprog`: with `H = L Lᵀ`,
//! `J = L⁻ᵀ Q` and `Jᵀ N_A = [R; 0]` for the active normals `N_A`, updated by Givens rotations
//! on each add/drop (O(N²) each).
//!
//! Constraint ids: `i < N` is `z_i ≥ lb_i`; `N + i` is `z_i ≤ ub_i`; `2N + r` is row `r`'s
//! lower side, `2N + M + r` its upper side.
#![allow(clippy::indexing_slicing)]
// all indices are loop counters or ids checked against N, M
// Matrix code reads best with explicit row/column counters.
#![allow(clippy::needless_range_loop)]

use crate::linalg::dot;

/// `v` in `(0, ∞)`: a usable Cholesky pivot (false for NaN, `≤ 0` and `+∞`). Two float
/// compares; the equivalent `is_nan() || v <= 0 || v == ∞` compiled to integer
/// classification code, a few dozen instructions per pivot.
#[inline]
fn positive_finite(v: f64) -> bool {
    v > 0.0 && v < f64::INFINITY
}

/// `true` when every value is finite: `x · 0` is `±0` for a finite `x` and NaN for `±∞` and
/// NaN, so the sum is 0 exactly when all are. Branch-free in four lanes: the checks run on
/// every solve (failing ones too), and the iterator form was a few instructions per value.
#[cfg(not(feature = "compact-solver"))]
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
#[cfg(not(feature = "compact-solver"))]
#[inline]
fn any_nan(values: &[f64]) -> bool {
    values.iter().fold(false, |any, v| any | v.is_nan())
}

/// Offset of entry `minor ≤ major` in a packed triangle: `L[major][minor]` of a lower
/// triangle stored by rows, or `R[minor][major]` of an upper triangle stored by columns (the
/// same layout).
#[inline]
fn tri(major: usize, minor: usize) -> usize {
    major * (major + 1) / 2 + minor
}

/// Most primal–dual active-set rounds of the warm shortcut (`DenseQp::solve_on_previous_set`)
/// before the dual method takes over.
#[cfg(not(feature = "compact-solver"))]
const SHORTCUT_ROUNDS: usize = 3;

/// Outcome of a QP solve.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum QpStatus {
    /// Not solved yet.
    #[default]
    Unsolved,
    /// Optimal to the feasibility tolerance; multipliers are dual feasible.
    Solved,
    /// The constraints are inconsistent (a violated constraint cannot be satisfied).
    Infeasible,
    /// `H` is not numerically positive definite (Cholesky failed).
    NotConvex,
    /// Non-finite data (NaN or ±inf where a finite number is required).
    NonFinite,
    /// The iteration limit was reached; the iterate is not optimal.
    MaxIterations,
}

impl QpStatus {
    /// `true` for [`QpStatus::Solved`].
    pub fn is_solved(self) -> bool {
        self == QpStatus::Solved
    }
}

/// Problem data of a QP with `N` variables, the first `ND` of them a dense block, and `M`
/// general rows (see the module docs).
#[derive(Clone, Debug)]
pub struct QpData<const ND: usize, const N: usize, const M: usize> {
    /// Hessian block `H_d` of the first `ND` variables (symmetric; only the lower triangle is
    /// read).
    pub h: [[f64; ND]; ND],
    /// Diagonal curvature `d`, added to `H_d`'s diagonal for `i < ND` (a regularisation) and
    /// the only curvature of variable `i ≥ ND`.
    pub d: [f64; N],
    /// Linear term.
    pub g: [f64; N],
    /// Variable lower bounds (`-inf` when absent).
    pub lb: [f64; N],
    /// Variable upper bounds (`+inf` when absent).
    pub ub: [f64; N],
    /// Dense parts `a_r` of the general rows (over the first `ND` variables).
    pub a: [[f64; ND]; M],
    /// Column `j_r < N` of each row's extra entry.
    pub a_col: [usize; M],
    /// Value `c_r` of each row's extra entry, which relaxes both sides (`0`: a plain row).
    pub a_val: [f64; M],
    /// Row lower bounds (`-inf` when absent).
    pub al: [f64; M],
    /// Row upper bounds (`+inf` when absent).
    pub au: [f64; M],
}

impl<const ND: usize, const N: usize, const M: usize> Default for QpData<ND, N, M> {
    fn default() -> Self {
        Self {
            h: [[0.0; ND]; ND],
            d: [0.0; N],
            g: [0.0; N],
            lb: [f64::NEG_INFINITY; N],
            ub: [f64::INFINITY; N],
            a: [[0.0; ND]; M],
            a_col: [0; M],
            a_val: [0.0; M],
            al: [f64::NEG_INFINITY; M],
            au: [f64::INFINITY; M],
        }
    }
}

impl<const ND: usize, const N: usize, const M: usize> QpData<ND, N, M> {
    /// Entry `(i, k)`, `k ≤ i`, of the full Hessian `H`.
    fn hess(&self, i: usize, k: usize) -> f64 {
        let dense = match self.h.get(i).and_then(|row| row.get(k)) {
            Some(&v) if k < ND => v,
            _ => 0.0,
        };
        if i == k { dense + self.d[i] } else { dense }
    }
}

/// Settings of the QP solver.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QpSettings {
    /// Maximum number of active-set changes (adds + drops) of the dual method. A solution
    /// the warm shortcut verifies (see [`DenseQp::solve`]) is not limited by it.
    pub max_iter: usize,
    /// A constraint counts as violated when it is violated by more than
    /// `tol_feas * (1 + |bound|)`.
    pub tol_feas: f64,
}

impl Default for QpSettings {
    fn default() -> Self {
        // 1e-12 relative: well above the rounding of a 25-term dot product (~1e-15) and far
        // below the SQP's 1e-10 step tolerance.
        Self {
            max_iter: 500,
            tol_feas: 1e-12,
        }
    }
}

/// Solver workspace and solution: allocate once, reuse for every solve.
#[derive(Clone, Debug)]
pub struct DenseQp<const ND: usize, const N: usize, const M: usize, const NR: usize> {
    /// The problem data; fill it, then call [`DenseQp::solve`].
    pub data: QpData<ND, N, M>,
    /// Primal solution.
    pub z: [f64; N],
    /// Signed bound multipliers: `> 0` lower bound active, `< 0` upper bound active, so that
    /// `H z + g = lam_box + Σ_r (lam_r [a_r; 0] + |lam_r| c_r e_{j_r})` at the solution.
    pub lam_box: [f64; N],
    /// Signed row multipliers (same sign convention). Both sides of an elastic row can be
    /// active together only where `c_r z_j = (al_r − au_r) / 2` (never for the controller:
    /// its slacks are `≥ 0` and `lo < hi`); `lam_r` is then the lower side's multiplier minus
    /// the upper side's, and the stationarity formula above does not hold for that row.
    pub lam_rows: [f64; M],
    /// Objective value `½ zᵀ H z + gᵀ z` at the solution.
    pub objective: f64,
    /// Active-set changes of the dual method in the last solve (the separable bounds the
    /// solve starts with, see [`DenseQp::solve`], are not counted; 0 when the warm shortcut
    /// solved it).
    pub iterations: usize,
    /// Status of the last solve.
    pub status: QpStatus,
    // Factorisation workspace: `jc[k]` is column `k` of `J`; `rp` is the upper-triangular `R`
    // packed by columns (`NR = N(N+1)/2` entries, see `tri`). Every hot loop (Givens rotations of two columns of `J`, `Jᵀ n`, the
    // primal step `J₂ d₂`, shifting columns of `R` on a drop) then runs over contiguous
    // memory. `rp` also holds the Cholesky factor of `H` (packed by rows) while `J = L⁻ᵀ` is
    // formed, so there
    // is no separate factor.
    jc: [[f64; N]; N],
    rp: [f64; NR],
    active: [usize; N],
    u: [f64; N],
    nact: usize,
    // Previous active set for the warm start.
    prev_active: [usize; N],
    prev_nact: usize,
}

impl<const ND: usize, const N: usize, const M: usize, const NR: usize> Default
    for DenseQp<ND, N, M, NR>
{
    fn default() -> Self {
        Self::new()
    }
}

impl<const ND: usize, const N: usize, const M: usize, const NR: usize> DenseQp<ND, N, M, NR> {
    /// An empty solver (all bounds absent, zero data). `NR = N(N+1)/2` and `ND ≤ N` are
    /// checked at compile time.
    pub fn new() -> Self {
        const {
            assert!(NR == N * (N + 1) / 2, "need NR = N * (N + 1) / 2");
            assert!(ND <= N, "need ND <= N");
        }
        Self {
            data: QpData::default(),
            z: [0.0; N],
            lam_box: [0.0; N],
            lam_rows: [0.0; M],
            objective: 0.0,
            iterations: 0,
            status: QpStatus::Unsolved,
            jc: [[0.0; N]; N],
            rp: [0.0; NR],
            active: [0; N],
            u: [0.0; N],
            nact: 0,
            prev_active: [0; N],
            prev_nact: 0,
        }
    }

    /// Forgets the warm-start active set.
    pub fn cold_start(&mut self) {
        self.prev_nact = 0;
    }

    /// Number of constraints in the active set of the last solve.
    pub fn active_count(&self) -> usize {
        self.nact
    }

    /// Bound of constraint `id` as `nᵀ z ≥ b` (`None` when the constraint is absent).
    fn bound(&self, id: usize) -> Option<f64> {
        let d = &self.data;
        let b = if id < N {
            d.lb[id]
        } else if id < 2 * N {
            -d.ub[id - N]
        } else if id < 2 * N + M {
            d.al[id - 2 * N]
        } else if id < 2 * N + 2 * M {
            -d.au[id - 2 * N - M]
        } else {
            return None;
        };
        if b == f64::NEG_INFINITY {
            None
        } else {
            Some(b)
        }
    }

    /// `nᵀ v` for the normal of constraint `id`.
    fn normal_dot(&self, id: usize, v: &[f64; N]) -> f64 {
        if id < N {
            v[id]
        } else if id < 2 * N {
            -v[id - N]
        } else if id < 2 * N + M {
            let (dense, extra) = self.row_parts(id - 2 * N, v);
            dense + extra
        } else if id < 2 * N + 2 * M {
            let (dense, extra) = self.row_parts(id - 2 * N - M, v);
            extra - dense
        } else {
            0.0
        }
    }

    /// `(a_r · v_D, c_r v_j)`: the dense part and the extra entry of row `r` at `v`.
    fn row_parts(&self, r: usize, v: &[f64; N]) -> (f64, f64) {
        let d = &self.data;
        let dense: f64 = d.a[r].iter().zip(v.iter()).map(|(a, x)| a * x).sum();
        let extra = match v.get(d.a_col[r]) {
            Some(x) if d.a_val[r] != 0.0 => d.a_val[r] * x,
            _ => 0.0,
        };
        (dense, extra)
    }

    /// `Jᵀ n_id`.
    fn compute_d(&self, id: usize) -> [f64; N] {
        let mut d = [0.0; N];
        if id < 2 * N {
            let (i, s) = if id < N { (id, 1.0) } else { (id - N, -1.0) };
            for (dk, col) in d.iter_mut().zip(self.jc.iter()) {
                *dk = s * col[i];
            }
        } else {
            // Lower side: [a; +c e_j]; upper side (as ≥): [−a; +c e_j].
            let (row, s) = if id < 2 * N + M {
                (id - 2 * N, 1.0)
            } else {
                (id - 2 * N - M, -1.0)
            };
            let a = &self.data.a[row];
            let (j, c) = (self.data.a_col[row], self.data.a_val[row]);
            for (dk, col) in d.iter_mut().zip(self.jc.iter()) {
                let dense: f64 = a.iter().zip(col.iter()).map(|(a, x)| a * x).sum();
                let extra = match col.get(j) {
                    Some(x) if c != 0.0 => c * x,
                    _ => 0.0,
                };
                *dk = s * dense + extra;
            }
        }
        d
    }

    /// Solves the QP in `self.data`, warm-started from the active set of the last solve
    /// unless [`DenseQp::cold_start`] was called or that solve failed (a `NotConvex` failure
    /// keeps the set before it). Never panics; the outcome is `self.status`.
    ///
    /// Every *separable* variable (no off-diagonal entry in its row and column of `H`) whose
    /// own minimiser `−g_i / H_ii` lies on or beyond a finite bound starts with that bound
    /// active: fixing it there keeps the iterate the minimiser on the active set with a
    /// non-negative multiplier `±(H_ii b_i + g_i)`, which is all the dual method needs, and
    /// the factorisation of that start is known in closed form. For the controller's slacks
    /// (`s ≥ 0`, linear cost `l1 > 0`, diagonal curvature) this replaces one Givens-updated
    /// addition per slack by nothing.
    ///
    /// Before the dual method, a warm solve tries the previous active set (bounds and row
    /// sides, and up to a few primal–dual corrections of it) directly and returns when the
    /// KKT conditions hold to the same tolerances; see `solve_on_previous_set` (left out with
    /// the crate feature `compact-solver`, which only the dual method then solves).
    pub fn solve(&mut self, settings: &QpSettings) -> QpStatus {
        self.iterations = 0;
        self.nact = 0;
        self.lam_box = [0.0; N];
        self.lam_rows = [0.0; M];
        self.status = self.solve_inner(settings);
        if self.status == QpStatus::Solved {
            self.prev_active = self.active;
            self.prev_nact = self.nact;
            for a in 0..self.nact {
                let id = self.active[a];
                let u = self.u[a];
                if id < N {
                    self.lam_box[id] += u;
                } else if id < 2 * N {
                    self.lam_box[id - N] -= u;
                } else if id < 2 * N + M {
                    self.lam_rows[id - 2 * N] += u;
                } else {
                    self.lam_rows[id - 2 * N - M] -= u;
                }
            }
        } else if self.status != QpStatus::NotConvex {
            self.prev_nact = 0;
        }
        // (A Hessian that is not positive definite says nothing about the constraints: the
        // last solved set stays the warm start, e.g. of a retry with more regularisation.)
        #[cfg(not(feature = "compact-solver"))]
        if self.status == QpStatus::NotConvex {
            // `z = 0` on finite data: the sums below are exactly +0 (starting from +0, adding
            // ±0 terms). The controller's regularisation retries fail here often.
            self.objective = 0.0;
            return self.status;
        }
        // ½ zᵀ H z from the lower triangle: Σ_i z_i (½ H_ii z_i + Σ_{k<i} H_ik z_k).
        let mut quad = 0.0;
        for (i, row) in self.data.h.iter().enumerate() {
            let off: f64 = row
                .iter()
                .zip(self.z.iter())
                .take(i)
                .map(|(h, z)| h * z)
                .sum();
            quad += self.z[i] * (0.5 * row[i] * self.z[i] + off);
        }
        for (di, zi) in self.data.d.iter().zip(self.z.iter()) {
            quad += 0.5 * di * zi * zi;
        }
        self.objective = quad + dot(&self.data.g, &self.z);
        self.status
    }

    /// The separable bound variable `i` starts at: `Some(id)` of its lower (`i`) or upper
    /// (`N + i`) bound when its own minimiser lies on or beyond it.
    fn separable_start(&self, i: usize) -> Option<usize> {
        let h = &self.data.h;
        let coupled =
            i < ND && ((0..i).any(|k| h[i][k] != 0.0) || ((i + 1)..ND).any(|k| h[k][i] != 0.0));
        if coupled {
            return None;
        }
        let (hii, gi) = (self.data.hess(i, i), self.data.g[i]);
        let (lb, ub) = (self.data.lb[i], self.data.ub[i]);
        if lb.is_finite() && hii * lb + gi >= 0.0 {
            Some(i)
        } else if ub.is_finite() && hii * ub + gi <= 0.0 {
            Some(N + i)
        } else {
            None
        }
    }

    /// Every Hessian entry that is read (lower triangle, `d`), `g`, row entry and extra
    /// entry finite, and no bound NaN.
    #[cfg(not(feature = "compact-solver"))]
    fn data_finite(&self) -> bool {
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

    /// [`DenseQp::data_finite`] in its shortest form, for flash (`compact-solver`).
    #[cfg(feature = "compact-solver")]
    fn data_finite(&self) -> bool {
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

    fn solve_inner(&mut self, settings: &QpSettings) -> QpStatus {
        let data = &self.data;
        // An extra entry outside `z` is malformed data, reported like non-finite data.
        let cols_ok = data
            .a_col
            .iter()
            .zip(&data.a_val)
            .all(|(&j, &c)| j < N || c == 0.0);
        if !self.data_finite() || !cols_ok {
            self.z = [0.0; N];
            return QpStatus::NonFinite;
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
            self.z = [0.0; N];
            return QpStatus::Infeasible;
        }
        let coupled = self.coupled_vars();
        // The warm shortcut certifies `H` itself with its own factor, so it usually comes
        // first and a solve it finishes factors once. Right after a `NotConvex` failure (the
        // controller's regularisation retries, mostly failing again) the cheaper `cholesky`
        // test comes first instead. Either order gives the same result: the shortcut's
        // solves use only the free columns, computed the same way in both.
        #[cfg(not(feature = "compact-solver"))]
        let retry = self.status == QpStatus::NotConvex;
        #[cfg(not(feature = "compact-solver"))]
        if !retry && self.prev_nact > 0 && self.solve_on_previous_set(settings, &coupled, true) {
            return QpStatus::Solved;
        }
        if !self.cholesky(&coupled) {
            self.z = [0.0; N];
            return QpStatus::NotConvex;
        }
        #[cfg(not(feature = "compact-solver"))]
        if retry && self.prev_nact > 0 && self.solve_on_previous_set(settings, &coupled, false) {
            return QpStatus::Solved;
        }
        self.inverse_factor(&coupled);
        // z = −L⁻ᵀ L⁻¹ g with the packed L.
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
        self.z = z;
        self.nact = 0;
        self.start_separable_bounds();

        let n_cons = 2 * N + 2 * M;
        loop {
            // Step 1: choose a violated constraint, previous active set first.
            let mut p = usize::MAX;
            let mut worst = 0.0;
            // Which constraints are active, so the scan tests membership in O(1).
            // Bit 1: lower side, bit 2: upper side (both sides of an elastic row can be
            // active together).
            let mut box_on = [0u8; N];
            let mut rows_on = [0u8; M];
            for &id in self.active.iter().take(self.nact) {
                if let Some(on) = side_flags(&mut box_on, &mut rows_on, id) {
                    *on |= side_bit::<N, M>(id);
                }
            }
            for pass in 0..2 {
                let count = if pass == 0 {
                    self.prev_nact.min(N)
                } else {
                    n_cons
                };
                for c in 0..count {
                    let id = if pass == 0 { self.prev_active[c] } else { c };
                    let on = side_flags(&mut box_on, &mut rows_on, id)
                        .is_none_or(|on| *on & side_bit::<N, M>(id) != 0);
                    if on {
                        continue;
                    }
                    let Some(b) = self.bound(id) else { continue };
                    let viol = b - self.normal_dot(id, &self.z);
                    if viol > settings.tol_feas * (1.0 + b.abs()) && viol > worst {
                        worst = viol;
                        p = id;
                    }
                }
                if p != usize::MAX {
                    break;
                }
            }
            if p == usize::MAX {
                return if self.z.iter().all(|v| v.is_finite()) {
                    QpStatus::Solved
                } else {
                    QpStatus::NonFinite
                };
            }
            let Some(bp) = self.bound(p) else {
                return QpStatus::NonFinite;
            };
            let mut u_plus = 0.0;
            // Step 2: move towards satisfying constraint p, dropping blocking constraints.
            loop {
                if self.iterations >= settings.max_iter {
                    return QpStatus::MaxIterations;
                }
                let mut d = self.compute_d(p);
                let q = self.nact;
                // Primal direction z = J₂ d₂ (columns q.. of J).
                let mut step = [0.0; N];
                for k in q..N {
                    let dk = d[k];
                    if dk != 0.0 {
                        for (si, jik) in step.iter_mut().zip(self.jc[k].iter()) {
                            *si += jik * dk;
                        }
                    }
                }
                // Dual direction r = R⁻¹ d₁ (back substitution by columns of R).
                let mut rdual = [0.0; N];
                rdual[..q].copy_from_slice(&d[..q]);
                for k in (0..q).rev() {
                    let rk = rdual[k] / self.rp[tri(k, k)];
                    rdual[k] = rk;
                    for a in 0..k {
                        rdual[a] -= self.rp[tri(k, a)] * rk;
                    }
                }
                // Partial step: largest dual step keeping active multipliers ≥ 0.
                let mut t1 = f64::INFINITY;
                let mut drop_at = usize::MAX;
                for a in 0..q {
                    if rdual[a] > 0.0 {
                        let ratio = self.u[a] / rdual[a];
                        if ratio < t1 {
                            t1 = ratio;
                            drop_at = a;
                        }
                    }
                }
                // Full step: makes constraint p active. nᵀ step = ‖d₂‖².
                let zn: f64 = d.iter().skip(q).map(|v| v * v).sum();
                let dn: f64 = d.iter().map(|v| v * v).sum();
                let slack = self.normal_dot(p, &self.z) - bp;
                let t2 = if zn > 1e-14 * dn && zn > 0.0 {
                    -slack / zn
                } else {
                    f64::INFINITY
                };
                let t = t1.min(t2);
                if !t.is_finite() {
                    // No primal direction and no multiplier limits the dual step.
                    return if t.is_nan() {
                        QpStatus::NonFinite
                    } else {
                        QpStatus::Infeasible
                    };
                }
                self.iterations += 1;
                if t2.is_finite() {
                    for (zi, si) in self.z.iter_mut().zip(step.iter()) {
                        *zi += t * si;
                    }
                }
                for a in 0..q {
                    self.u[a] -= t * rdual[a];
                }
                u_plus += t;
                if t == t2 {
                    self.add_constraint(p, u_plus, &mut d);
                    break;
                }
                self.drop_constraint(drop_at);
            }
        }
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
    /// dual method, warm-started from the previous set as before.
    ///
    /// `H` itself, not only its free block, must be positive definite, so that a `NotConvex`
    /// problem never gets a `Solved` here: with `certify`, the first round's factor is
    /// completed over the fixed variables (free first, then fixed: the free columns are the
    /// same numbers either way) before anything is solved; without, [`DenseQp::cholesky`]
    /// has already checked `H`, the dual method's own test. Separable variables are
    /// diagonal, as in `cholesky`.
    #[cfg(not(feature = "compact-solver"))]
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
    /// `p.sides` and the free columns of `p.fac`). `false` when `set` holds both bounds of a
    /// variable, both sides of a row or an absent constraint, when the free coupled block of
    /// `H` is not numerically positive definite (with `certify`, the whole coupled block),
    /// when the set's row normals are numerically dependent on
    /// the free variables, or when the result is not finite.
    ///
    /// Bounds fix their variables; with `H_FF = L Lᵀ` on the free ones and `z₀` the
    /// minimiser with only the bounds, the rows `n_kᵀ z = b_k` get `λ = (YᵀY)⁻¹ (b − N z₀)`
    /// with `Y = L⁻¹ N_F` (range space), `z = z₀ + L⁻ᵀ Y λ`, and a fixed variable's multiplier
    /// is its component of `H z + g − N λ` (signed for an upper bound).
    #[cfg(not(feature = "compact-solver"))]
    fn point_on_set(
        &self,
        full: &[[f64; ND]; ND],
        coupled: &[bool; N],
        set: &[usize],
        certify: bool,
        p: &mut SetPoint<ND, N, M>,
    ) -> bool {
        let data = &self.data;
        p.fixed = [false; N];
        p.sides = [0; M];
        let mut value = [0.0; N];
        // The set's row sides: slot in `set`, row, sign of the dense part.
        let mut rows = [(0usize, 0usize, 0.0); M];
        let mut m = 0;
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
                value[i] = if id < N { b } else { -b };
            } else {
                let lower = id < 2 * N + M;
                let r = if lower { id - 2 * N } else { id - 2 * N - M };
                if p.sides[r] != 0 || m >= M {
                    return false;
                }
                p.sides[r] = if lower { 1 } else { 2 };
                rows[m] = (a, r, if lower { 1.0 } else { -1.0 });
                m += 1;
            }
        }
        // Coupled variables in the order free, then fixed; `nf` of them free, and only
        // their columns of `L` are needed.
        let f = &mut p.fac;
        let mut nc = 0;
        for i in 0..ND {
            if coupled[i] && !p.fixed[i] {
                f.perm[nc] = i;
                nc += 1;
            }
        }
        let nf = nc;
        for i in 0..ND {
            if coupled[i] && p.fixed[i] {
                f.perm[nc] = i;
                nc += 1;
            }
        }
        f.nf = nf;
        f.nc = nc;
        for j in 0..nf {
            if !f.column(full, j) {
                return false;
            }
        }
        // With `certify`, the whole coupled block positive definite (any order of the
        // variables certifies `H`), before any solve: most failures are `NotConvex` ones.
        if certify && !f.finish(full) {
            return false;
        }
        let (l, perm) = (&f.l, &f.perm);
        let z = &mut p.z;
        for i in 0..N {
            // Every separable curvature, fixed variables' too: `cholesky` rejects any (part
            // of the certificate; without `certify` it has checked already).
            let hii = data.hess(i, i);
            if !coupled[i] && !positive_finite(hii) {
                return false;
            }
            if p.fixed[i] {
                z[i] = value[i];
            } else if !coupled[i] {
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
        // Rows: y_k = L⁻¹ n_k on the free variables, the dense ones in `yd[k]` (by variable)
        // and the extra entry of a separable column `j ≥ ND` in `ye[k]`.
        let mut lam = [0.0; M];
        if m > 0 {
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
                let Some(b) = self.bound(set[a]) else {
                    return false;
                };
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
                            return false;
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
        }
        if !z.iter().all(|v| v.is_finite()) {
            return false;
        }
        // Multipliers: u = ±(H z + g − N λ)_i for the lower/upper bound of variable i, λ_k
        // for row side k.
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
        true
    }

    /// `H = L Lᵀ` (`L` packed by rows in `rp` for the moment); `false` when `H` is not
    /// numerically positive definite. Separable variables (see [`DenseQp::solve`]) have a
    /// zero row and column in `L` and `L⁻ᵀ` apart from the diagonal, so the inner products
    /// skip them: the result is the one of the dense factorisation (only zero terms are left
    /// out), at the cost of the coupled block. Split from [`DenseQp::inverse_factor`] so that
    /// the `NotConvex` test comes first and a solve the warm shortcut finishes never forms `J`.
    #[cfg(feature = "compact-solver")]
    fn cholesky(&mut self, coupled: &[bool; N]) -> bool {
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

    /// [`DenseQp::cholesky`] left-looking by columns over the coupled block (as
    /// `SetFactor::column`): each entry sees the same subtractions in the same order as the
    /// dot-product form, so `L` is the same to the bit, with a fixed-length vectorised inner
    /// loop instead of short scalar ones and no per-entry `QpData::hess`. `rp` is not cleared
    /// first: the zeros of `L` (the rows and columns of separable variables) are written where
    /// they are met, since clearing all `NR` entries (a `memset` past the size where it
    /// becomes a `rep stos`, one instruction per byte under callgrind) cost more than the
    /// factorisation of a failing (`NotConvex`) block.
    #[cfg(not(feature = "compact-solver"))]
    fn cholesky(&mut self, coupled: &[bool; N]) -> bool {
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

    /// `J = L⁻ᵀ` in `jc` from the `L` of [`DenseQp::cholesky`] (the same `coupled`).
    fn inverse_factor(&mut self, coupled: &[bool; N]) {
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

    /// The variables with an off-diagonal entry in their row or column of `H` (the others
    /// are separable, see [`DenseQp::solve`]).
    fn coupled_vars(&self) -> [bool; N] {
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

    /// Makes the separable bounds of [`DenseQp::solve`] active, with `z`, `J`, `R` and the
    /// multipliers of that start. Column `i` of `J = L⁻ᵀ` is `e_i / √H_ii` for a separable
    /// `i` and every other column is zero in row `i`, so moving these columns to the front
    /// (negated for an upper bound, whose normal is `−e_i`) gives `Jᵀ N_A = [R; 0]` with a
    /// diagonal `R` directly; no rotation is needed.
    fn start_separable_bounds(&mut self) {
        let mut q = 0;
        for i in 0..N {
            let Some(id) = self.separable_start(i) else {
                continue;
            };
            let (b, sign) = if id < N {
                (self.data.lb[i], 1.0)
            } else {
                (self.data.ub[i], -1.0)
            };
            self.z[i] = b;
            // Columns q..i-1 hold the non-separable columns seen so far: rotate column i in
            // front of them (a cyclic shift keeps the order of the others).
            self.jc[q..=i].rotate_right(1);
            for v in self.jc[q].iter_mut() {
                *v *= sign;
            }
            self.active[q] = id;
            self.u[q] = sign * (self.data.hess(i, i) * b + self.data.g[i]);
            q += 1;
        }
        self.nact = q;
        for a in 0..q {
            let d = self.compute_d(self.active[a]);
            self.rp[tri(a, 0)..=tri(a, a)].copy_from_slice(&d[..=a]);
        }
    }

    /// Adds constraint `id` with `d = Jᵀ n` (rotated here) and multiplier `u`.
    fn add_constraint(&mut self, id: usize, u: f64, d: &mut [f64; N]) {
        let q = self.nact;
        if q >= N {
            return;
        }
        // Rotate d[q+1..] into d[q], applying the same rotations to the columns of J.
        for k in ((q + 1)..N).rev() {
            let (a, b) = (d[k - 1], d[k]);
            if b == 0.0 {
                continue;
            }
            let h = libm::hypot(a, b);
            let (c, s) = (a / h, b / h);
            d[k - 1] = h;
            d[k] = 0.0;
            let (left, right) = self.jc.split_at_mut(k);
            let (Some(x), Some(y)) = (left.last_mut(), right.first_mut()) else {
                continue;
            };
            rotate(x, y, c, s);
        }
        self.rp[tri(q, 0)..=tri(q, q)].copy_from_slice(&d[..=q]);
        self.active[q] = id;
        self.u[q] = u;
        self.nact = q + 1;
    }

    /// Drops the active constraint at position `at`, restoring the triangular `R`.
    fn drop_constraint(&mut self, at: usize) {
        let q = self.nact;
        if at >= q {
            return;
        }
        self.active[at..q].rotate_left(1);
        self.u[at..q].rotate_left(1);
        // Column c+1 of R moves to position c (c = at..q-2) with one sub-diagonal entry; the
        // rotation G_c of rows (c, c+1) removes it and applies to every later column too.
        // Column by column: the old column c+1 gets G_at..G_{c-1}, then defines G_c. Slot c
        // ends where slot c+1 begins, so writing it never overwrites a column still unread.
        let mut cs = [0.0; N];
        let mut sn = [0.0; N];
        for c in at..(q - 1) {
            let mut col = [0.0; N];
            col[..=c + 1].copy_from_slice(&self.rp[tri(c + 1, 0)..=tri(c + 1, c + 1)]);
            for g in at..c {
                let (x, y) = (col[g], col[g + 1]);
                col[g] = cs[g] * x + sn[g] * y;
                col[g + 1] = -sn[g] * x + cs[g] * y;
            }
            let (a, b) = (col[c], col[c + 1]);
            (cs[c], sn[c]) = (1.0, 0.0);
            if b != 0.0 {
                let h = libm::hypot(a, b);
                (cs[c], sn[c]) = (a / h, b / h);
                // The rotated entry itself (not `h`): the same rounding as rotating the
                // whole column, as the unpacked version did.
                col[c] = cs[c] * a + sn[c] * b;
                let (left, right) = self.jc.split_at_mut(c + 1);
                if let (Some(x), Some(y)) = (left.last_mut(), right.first_mut()) {
                    rotate(x, y, cs[c], sn[c]);
                }
            }
            self.rp[tri(c, 0)..=tri(c, c)].copy_from_slice(&col[..=c]);
        }
        self.nact = q - 1;
    }
}

/// The factor of the shortcut's free coupled block (`DenseQp::point_on_set`), the free
/// variables in `perm[..nf]`, the fixed coupled ones after them.
#[cfg(not(feature = "compact-solver"))]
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

#[cfg(not(feature = "compact-solver"))]
impl<const ND: usize> SetFactor<ND> {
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
#[cfg(not(feature = "compact-solver"))]
struct SetPoint<const ND: usize, const N: usize, const M: usize> {
    /// The minimiser on the set.
    z: [f64; N],
    /// The multiplier of each constraint of the set, in the set's order.
    mult: [f64; N],
    /// Variables the set holds at a bound.
    fixed: [bool; N],
    /// Sides of each row in the set (bit 1 lower, bit 2 upper).
    sides: [u8; M],
    fac: SetFactor<ND>,
}

#[cfg(not(feature = "compact-solver"))]
impl<const ND: usize, const N: usize, const M: usize> SetPoint<ND, N, M> {
    fn new() -> Self {
        Self {
            z: [0.0; N],
            mult: [0.0; N],
            fixed: [false; N],
            sides: [0; M],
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

/// The flag byte of constraint `id` (its variable's or row's), `None` past the last id.
fn side_flags<'a, const N: usize, const M: usize>(
    box_on: &'a mut [u8; N],
    rows_on: &'a mut [u8; M],
    id: usize,
) -> Option<&'a mut u8> {
    if id < 2 * N {
        box_on.get_mut(id % N)
    } else {
        let r = id - 2 * N;
        rows_on.get_mut(if r >= M { r - M } else { r })
    }
}

/// `1` for a lower side (`z_i ≥ lb_i`, `2N + r`), `2` for an upper side.
fn side_bit<const N: usize, const M: usize>(id: usize) -> u8 {
    if id < N || (2 * N..2 * N + M).contains(&id) {
        1
    } else {
        2
    }
}

/// The Givens rotation `(x, y) ← (c x + s y, −s x + c y)` of two columns.
fn rotate<const N: usize>(x: &mut [f64; N], y: &mut [f64; N], c: f64, s: f64) {
    for (xi, yi) in x.iter_mut().zip(y.iter_mut()) {
        let (a, b) = (*xi, *yi);
        *xi = c * a + s * b;
        *yi = -s * a + c * b;
    }
}

#[cfg(all(test, not(feature = "compact-solver")))]
mod tests {
    use super::*;

    /// A seeded linear congruential generator: uniform in `[-1, 1)`.
    struct Lcg(u64);
    impl Lcg {
        fn next(&mut self) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        }
    }

    /// A random SPD `H = BᵀB + 0.1 I` over the first `ND` variables (the rest separable with
    /// curvature in `d`), box bounds `[-1, 1]` and plain rows `|a·z| ≤ 1.5`.
    fn random_problem<const ND: usize, const N: usize, const M: usize, const NR: usize>(
        rng: &mut Lcg,
    ) -> DenseQp<ND, N, M, NR> {
        let mut qp = DenseQp::<ND, N, M, NR>::new();
        let mut b = [[0.0; ND]; ND];
        for row in b.iter_mut() {
            for v in row.iter_mut() {
                *v = rng.next();
            }
        }
        for i in 0..ND {
            for k in 0..ND {
                qp.data.h[i][k] = (0..ND).map(|m| b[m][i] * b[m][k]).sum::<f64>();
            }
        }
        for i in 0..N {
            qp.data.d[i] = if i < ND { 0.1 } else { 0.5 + rng.next().abs() };
            qp.data.g[i] = 3.0 * rng.next();
            qp.data.lb[i] = -1.0;
            qp.data.ub[i] = 1.0;
        }
        for r in 0..M {
            for k in 0..ND {
                qp.data.a[r][k] = rng.next();
            }
            qp.data.al[r] = -1.5;
            qp.data.au[r] = 1.5;
        }
        qp
    }

    /// A warm solve on slightly moved data (the SQP's situation) against a cold solve of the
    /// same data: the shortcut over the previous bound set must give the dual method's
    /// solution and multipliers, and be taken on some cases and refused on others (a
    /// bound or row that became active, a multiplier that turned negative).
    fn shortcut_matches<const ND: usize, const N: usize, const M: usize, const NR: usize>(
        seed: u64,
    ) {
        let (taken, refused, _) = warm_matches_cold::<ND, N, M, NR>(seed, random_problem);
        println!("seed {seed:#x}: shortcut taken {taken}, refused {refused}");
        assert!(
            taken > 50 && refused > 20,
            "seed {seed:#x}: shortcut taken {taken}, refused {refused}"
        );
    }

    /// 400 warm solves on slightly moved data against cold solves of the same data (same
    /// solution and multipliers), from problems of `problem`: returns the warm solves the
    /// shortcut took on a bound-only previous set, the others, and the ones it took with a
    /// row in the solution's set (the dual method never ends with a row active after no
    /// iteration: its start holds bounds only).
    fn warm_matches_cold<const ND: usize, const N: usize, const M: usize, const NR: usize>(
        seed: u64,
        problem: fn(&mut Lcg) -> DenseQp<ND, N, M, NR>,
    ) -> (usize, usize, usize) {
        let mut rng = Lcg(seed);
        let (mut taken, mut refused, mut taken_rows) = (0, 0, 0);
        for case in 0..400 {
            let mut warm = problem(&mut rng);
            assert_eq!(warm.solve(&QpSettings::default()), QpStatus::Solved);
            let scale = [1e-6, 1e-2, 1.0, 30.0][case % 4];
            for i in 0..N {
                warm.data.g[i] += scale * rng.next();
            }
            for i in 0..ND {
                for k in 0..=i {
                    let v = 1e-3 * scale.min(1.0) * rng.next();
                    warm.data.h[i][k] += v;
                    warm.data.h[k][i] = warm.data.h[i][k];
                }
            }
            let mut cold = warm.clone();
            cold.cold_start();
            let prev_rows = warm.prev_active[..warm.prev_nact]
                .iter()
                .any(|&id| id >= 2 * N);
            assert_eq!(warm.solve(&QpSettings::default()), QpStatus::Solved);
            assert_eq!(cold.solve(&QpSettings::default()), QpStatus::Solved);
            if warm.iterations == 0 && warm.prev_nact > 0 && !prev_rows {
                taken += 1;
            } else {
                refused += 1;
            }
            let rows_now = warm.active[..warm.nact].iter().any(|&id| id >= 2 * N);
            if warm.iterations == 0 && rows_now {
                taken_rows += 1;
            }
            for i in 0..N {
                let (a, b) = (warm.z[i], cold.z[i]);
                assert!(
                    (a - b).abs() <= 1e-10 * (1.0 + b.abs()),
                    "seed {seed:#x} case {case}: z[{i}] warm {a:e} cold {b:e}"
                );
                let (a, b) = (warm.lam_box[i], cold.lam_box[i]);
                assert!(
                    (a - b).abs() <= 1e-9 * (1.0 + b.abs()),
                    "seed {seed:#x} case {case}: lam_box[{i}] warm {a:e} cold {b:e}"
                );
            }
            for r in 0..M {
                let (a, b) = (warm.lam_rows[r], cold.lam_rows[r]);
                assert!(
                    (a - b).abs() <= 1e-9 * (1.0 + b.abs()),
                    "seed {seed:#x} case {case}: lam_rows[{r}] warm {a:e} cold {b:e}"
                );
            }
            assert!(
                (warm.objective - cold.objective).abs() <= 1e-10 * (1.0 + cold.objective.abs()),
                "seed {seed:#x} case {case}: objective"
            );
        }
        (taken, refused, taken_rows)
    }

    /// The paper fish's shape: `ND` dense moves in `[-1, 1]`, then one slack per row
    /// (`s ≥ 0`, cost `l1 s + l2 s²`) relaxing both sides of its row
    /// `lo − s ≤ a·z_D ≤ hi + s`, every fourth slack fixed at 0 (a hard row), the bounds
    /// tight enough that rows are active at most solutions.
    fn random_elastic_problem<const ND: usize, const N: usize, const M: usize, const NR: usize>(
        rng: &mut Lcg,
    ) -> DenseQp<ND, N, M, NR> {
        let mut qp = random_problem::<ND, N, M, NR>(rng);
        for i in ND..N {
            qp.data.d[i] = 0.2 + 2.0 * rng.next().abs();
            qp.data.g[i] = 0.5 + rng.next().abs();
            qp.data.lb[i] = 0.0;
            qp.data.ub[i] = if i % 4 == 0 { 0.0 } else { f64::INFINITY };
        }
        for r in 0..M {
            if ND + r < N {
                qp.data.a_col[r] = ND + r;
                qp.data.a_val[r] = 1.0;
            }
            qp.data.al[r] = -0.3 - 0.5 * rng.next().abs();
            qp.data.au[r] = 0.3 + 0.5 * rng.next().abs();
        }
        qp
    }

    #[test]
    fn previous_row_set_shortcut_matches_the_dual_method() {
        // Elastic rows (the paper fish's), and plain rows with separable variables.
        for seed in [0x5EED_0C03, 0x5EED_0C04] {
            let (taken, refused, rows) =
                warm_matches_cold::<6, 16, 10, 136>(seed, random_elastic_problem);
            println!(
                "seed {seed:#x}: taken {taken} (bounds), {rows} (with rows), refused {refused}"
            );
            assert!(
                rows > 50,
                "seed {seed:#x}: shortcut taken with rows only {rows} times"
            );
        }
        let (_, _, rows) = warm_matches_cold::<6, 10, 4, 55>(0x5EED_0C05, random_problem);
        println!("seed 0x5eed0c05: {rows} with rows");
        assert!(
            rows > 20,
            "seed 0x5eed0c05: shortcut taken with rows only {rows} times"
        );
    }

    #[test]
    fn previous_bound_set_shortcut_matches_the_dual_method() {
        // Dense box QP (the default fish's shape) and a structured one with separable
        // variables and rows (the paper fish's shape).
        shortcut_matches::<12, 12, 0, 78>(0x5EED_0C01);
        shortcut_matches::<6, 10, 4, 55>(0x5EED_0C02);
    }

    #[test]
    fn a_not_convex_failure_keeps_the_warm_set() {
        // The controller's regularisation retry: an indefinite Hessian fails, the same data
        // with a definite one is solved warm from the set before the failure (the shortcut
        // with the `cholesky`-first order), to the cold solution.
        let seed = 0x5EED_0C06;
        let mut rng = Lcg(seed);
        let (mut warm_hits, mut cases) = (0, 0);
        for case in 0..100 {
            let mut qp = random_elastic_problem::<6, 16, 10, 136>(&mut rng);
            assert_eq!(qp.solve(&QpSettings::default()), QpStatus::Solved);
            let d0 = qp.data.d[0];
            qp.data.d[0] = -1e3;
            assert_eq!(
                qp.solve(&QpSettings::default()),
                QpStatus::NotConvex,
                "seed {seed:#x} case {case}"
            );
            assert_eq!(qp.objective, 0.0);
            qp.data.d[0] = d0;
            for g in qp.data.g.iter_mut() {
                *g += 1e-3 * rng.next();
            }
            let mut cold = qp.clone();
            cold.cold_start();
            assert_eq!(qp.solve(&QpSettings::default()), QpStatus::Solved);
            assert_eq!(cold.solve(&QpSettings::default()), QpStatus::Solved);
            cases += 1;
            if qp.iterations == 0 && qp.active[..qp.nact].iter().any(|&id| id >= 2 * 16) {
                warm_hits += 1;
            }
            for i in 0..16 {
                let (a, b) = (qp.z[i], cold.z[i]);
                assert!(
                    (a - b).abs() <= 1e-10 * (1.0 + b.abs()),
                    "seed {seed:#x} case {case}: z[{i}] warm {a:e} cold {b:e}"
                );
            }
            for r in 0..10 {
                let (a, b) = (qp.lam_rows[r], cold.lam_rows[r]);
                assert!(
                    (a - b).abs() <= 1e-9 * (1.0 + b.abs()),
                    "seed {seed:#x} case {case}: lam_rows[{r}] warm {a:e} cold {b:e}"
                );
            }
        }
        assert!(
            warm_hits > 30,
            "seed {seed:#x}: warm after NotConvex only {warm_hits} of {cases}"
        );
    }

    #[test]
    fn shortcut_never_hides_a_singular_separable_variable() {
        // Variable 1 is separable and held at its lower bound; then its curvature vanishes.
        let mut qp = DenseQp::<1, 2, 0, 3>::new();
        qp.data.h = [[1.0]];
        qp.data.d = [0.0, 1.0];
        qp.data.g = [-0.5, 5.0];
        qp.data.lb = [-1.0, -1.0];
        qp.data.ub = [1.0, 1.0];
        assert_eq!(qp.solve(&QpSettings::default()), QpStatus::Solved);
        assert_eq!((qp.z[0], qp.z[1]), (0.5, -1.0));
        qp.data.d = [0.0, 0.0];
        assert_eq!(qp.solve(&QpSettings::default()), QpStatus::NotConvex);
    }

    #[test]
    fn shortcut_never_hides_an_indefinite_hessian() {
        // z0 free at 0.5, z1 at its lower bound with multiplier 4.
        let mut qp = DenseQp::<2, 2, 0, 3>::new();
        qp.data.h = [[1.0, 0.0], [0.0, 1.0]];
        qp.data.g = [-0.5, 5.0];
        qp.data.lb = [-1.0, -1.0];
        qp.data.ub = [1.0, 1.0];
        assert_eq!(qp.solve(&QpSettings::default()), QpStatus::Solved);
        assert_eq!((qp.z[0], qp.z[1]), (0.5, -1.0));
        // Indefinite (eigenvalues 3 and −1) while the free block [1] is definite; a KKT point
        // on the previous set exists (z0 = 2.5 violates its bound, so move g too: z0 = 0.5).
        qp.data.h = [[1.0, 2.0], [2.0, 1.0]];
        qp.data.g = [1.5, 5.0];
        assert_eq!(qp.solve(&QpSettings::default()), QpStatus::NotConvex);
    }
}
