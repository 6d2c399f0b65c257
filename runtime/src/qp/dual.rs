//! The Goldfarb–Idnani dual method: from the unconstrained minimiser (with the separable
//! bounds of [`DenseQp::solve`] already active), the most violated constraint is added, each
//! blocking multiplier dropped on the way; the factors `J` and `R` follow every add and drop
//! by Givens rotations.

use super::factor::tri;
use super::{DenseQp, QpSettings, QpStatus};

impl<const ND: usize, const N: usize, const M: usize, const NR: usize> DenseQp<ND, N, M, NR> {
    /// Runs the dual method from the start of [`DenseQp::solve`] (`z`, `J`, `R` and the
    /// active set of the separable bounds) to its end: optimal, infeasible, non-finite or out
    /// of iterations.
    pub(super) fn dual_method(&mut self, settings: &QpSettings) -> QpStatus {
        loop {
            // Step 1: choose a violated constraint, previous active set first.
            let Some(p) = self.most_violated(settings) else {
                return if self.z.iter().all(|v| v.is_finite()) {
                    QpStatus::Solved
                } else {
                    QpStatus::NonFinite
                };
            };
            let Some(bp) = self.bound(p) else {
                return QpStatus::NonFinite;
            };
            // Step 2: move towards satisfying constraint p, dropping blocking constraints.
            if let Err(status) = self.satisfy(p, bp, settings) {
                return status;
            }
        }
    }

    /// The most violated constraint outside the active set (by more than `tol_feas` relative
    /// to its bound), taken from the previous active set when some constraint of it is
    /// violated, else from all constraints; `None` when none is violated.
    fn most_violated(&self, settings: &QpSettings) -> Option<usize> {
        let n_cons = 2 * N + 2 * M;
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
        (p != usize::MAX).then_some(p)
    }

    /// Adds the violated constraint `p` (bound `bp`): steps in `z` and the multipliers, each
    /// partial step dropping the active constraint that blocks it, until the full step makes
    /// `p` active. `Err` with the status that ends the solve (no step possible, the iteration
    /// limit).
    fn satisfy(&mut self, p: usize, bp: f64, settings: &QpSettings) -> Result<(), QpStatus> {
        let mut u_plus = 0.0;
        loop {
            if self.iterations >= settings.max_iter {
                return Err(QpStatus::MaxIterations);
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
                return Err(if t.is_nan() {
                    QpStatus::NonFinite
                } else {
                    QpStatus::Infeasible
                });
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
                return Ok(());
            }
            self.drop_constraint(drop_at);
        }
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

    /// Makes the separable bounds of [`DenseQp::solve`] active, with `z`, `J`, `R` and the
    /// multipliers of that start. Column `i` of `J = L⁻ᵀ` is `e_i / √H_ii` for a separable
    /// `i` and every other column is zero in row `i`, so moving these columns to the front
    /// (negated for an upper bound, whose normal is `−e_i`) gives `Jᵀ N_A = [R; 0]` with a
    /// diagonal `R` directly; no rotation is needed.
    pub(super) fn start_separable_bounds(&mut self) {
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
                // whole column.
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
