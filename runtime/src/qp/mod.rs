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
//!
//! The parts: `check` holds the data checks every solve begins with; `factor` the factor of
//! `H` and `J = L⁻ᵀ`; `dual` the dual method itself (the violated-constraint scan, the step,
//! the Givens-updated adds and drops); `warm` the warm shortcut. The crate feature
//! `compact-solver` (the firmware's flash-for-speed choice) selects whole modules: without
//! it, `fast` (the vectorised data check and Cholesky) and `warm`; with it, `compact` (the
//! short forms of both, with the same results, and no shortcut).
#![allow(clippy::indexing_slicing)]
// all indices are loop counters or ids checked against N, M
// Matrix code reads best with explicit row/column counters.
#![allow(clippy::needless_range_loop)]

mod check;
#[cfg(feature = "compact-solver")]
mod compact;
mod dual;
mod factor;
#[cfg(not(feature = "compact-solver"))]
mod fast;
#[cfg(not(feature = "compact-solver"))]
mod warm;

use crate::linalg::dot;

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
    // packed by columns (`NR = N(N+1)/2` entries, see `factor::tri`). Every hot loop (Givens
    // rotations of two columns of `J`, `Jᵀ n`, the primal step `J₂ d₂`, shifting columns of
    // `R` on a drop) then runs over contiguous memory. `rp` also holds the Cholesky factor of
    // `H` (packed by rows) while `J = L⁻ᵀ` is formed, so there is no separate factor.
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
    /// KKT conditions hold to the same tolerances (the warm shortcut, left out with the crate
    /// feature `compact-solver`, which only the dual method then solves).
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
        if self.status == QpStatus::NotConvex {
            // `z = 0` on finite data: the sums below would be exactly +0 (starting from +0,
            // adding ±0 terms). The controller's regularisation retries fail here often.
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

    /// The solve of [`DenseQp::solve`] up to its status: the data checks, the warm shortcut,
    /// the factorisation, the unconstrained minimiser and its separable bounds, then the dual
    /// method.
    fn solve_inner(&mut self, settings: &QpSettings) -> QpStatus {
        if let Some(status) = self.check_data() {
            self.z = [0.0; N];
            return status;
        }
        let coupled = self.coupled_vars();
        // The warm shortcut certifies `H` itself with its own factor, so it usually comes
        // first and a solve it finishes factors once. Right after a `NotConvex` failure (the
        // controller's regularisation retries, mostly failing again) the cheaper `cholesky`
        // test comes first instead. Either order gives the same result: the shortcut's
        // solves use only the free columns, computed the same way in both.
        let retry = self.status == QpStatus::NotConvex;
        if !retry && self.warm_shortcut(settings, &coupled, true) {
            return QpStatus::Solved;
        }
        if !self.cholesky(&coupled) {
            self.z = [0.0; N];
            return QpStatus::NotConvex;
        }
        if retry && self.warm_shortcut(settings, &coupled, false) {
            return QpStatus::Solved;
        }
        self.inverse_factor(&coupled);
        self.z = self.unconstrained_minimiser();
        self.nact = 0;
        self.start_separable_bounds();
        self.dual_method(settings)
    }
}
