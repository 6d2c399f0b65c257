//! Fixed-size dense linear algebra on row-major nested arrays (`a[i][j]`, row `i`).
//!
//! Only what the solver needs: Cholesky, triangular solves, small products. Every index is a
//! loop counter bounded by the array's own const length, so the bounds checks the compiler
//! keeps (most are elided) can never fail; `indexing_slicing` is allowed here for that reason.
#![allow(clippy::indexing_slicing)]
// Matrix code reads best with explicit row/column counters.
#![allow(clippy::needless_range_loop)]

/// Dot product of two equal-length arrays.
#[inline]
pub fn dot<const N: usize>(a: &[f64; N], b: &[f64; N]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Infinity norm `max_i |a_i|`; a NaN entry makes the result NaN (`f64::max` alone would
/// silently drop it) so that callers' `<= tol` tests fail on NaN.
#[inline]
pub fn norm_inf<const N: usize>(a: &[f64; N]) -> f64 {
    let mut m = 0.0_f64;
    for &v in a {
        if v.is_nan() {
            return f64::NAN;
        }
        m = m.max(v.abs());
    }
    m
}

/// In-place Cholesky factorisation `A = L Lᵀ` of a symmetric matrix: on success the lower
/// triangle (diagonal included) holds `L`, the strict upper triangle is zeroed. Reads only the
/// lower triangle. Returns `false` (leaving `a` partly overwritten) when a pivot is not
/// positive and finite, i.e. `A` is not numerically positive definite.
pub fn cholesky_in_place<const N: usize>(a: &mut [[f64; N]; N]) -> bool {
    for j in 0..N {
        let mut d = a[j][j];
        for k in 0..j {
            d -= a[j][k] * a[j][k];
        }
        // `!(d > 0)` also catches NaN.
        if d.is_nan() || d <= 0.0 || d == f64::INFINITY {
            return false;
        }
        let ljj = libm::sqrt(d);
        a[j][j] = ljj;
        for i in (j + 1)..N {
            let mut s = a[i][j];
            for k in 0..j {
                s -= a[i][k] * a[j][k];
            }
            a[i][j] = s / ljj;
        }
        for k in (j + 1)..N {
            a[j][k] = 0.0;
        }
    }
    true
}

/// Solves `L y = b` in place (`b ← L⁻¹ b`) for lower-triangular `L` with non-zero diagonal.
pub fn solve_lower_in_place<const N: usize>(l: &[[f64; N]; N], b: &mut [f64; N]) {
    for i in 0..N {
        let mut s = b[i];
        for k in 0..i {
            s -= l[i][k] * b[k];
        }
        b[i] = s / l[i][i];
    }
}

/// Solves `Lᵀ x = b` in place (`b ← L⁻ᵀ b`) for lower-triangular `L` with non-zero diagonal.
pub fn solve_lower_transpose_in_place<const N: usize>(l: &[[f64; N]; N], b: &mut [f64; N]) {
    for i in (0..N).rev() {
        let mut s = b[i];
        for k in (i + 1)..N {
            s -= l[k][i] * b[k];
        }
        b[i] = s / l[i][i];
    }
}

/// `y ← A x` for a row-major `R × C` matrix.
pub fn gemv<const R: usize, const C: usize>(a: &[[f64; C]; R], x: &[f64; C], y: &mut [f64; R]) {
    for (yi, row) in y.iter_mut().zip(a) {
        *yi = dot(row, x);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cholesky_of_hand_case() {
        // A = L Lᵀ with L = [[2,0,0],[1,3,0],[-1,2,4]].
        let mut a = [[4.0, 2.0, -2.0], [2.0, 10.0, 5.0], [-2.0, 5.0, 21.0]];
        assert!(cholesky_in_place(&mut a));
        let l = [[2.0, 0.0, 0.0], [1.0, 3.0, 0.0], [-1.0, 2.0, 4.0]];
        for i in 0..3 {
            for j in 0..3 {
                assert!(
                    (a[i][j] - l[i][j]).abs() < 1e-15,
                    "L[{i}][{j}] = {}",
                    a[i][j]
                );
            }
        }
    }

    #[test]
    fn cholesky_rejects_indefinite_and_nan() {
        let mut a = [[1.0, 2.0], [2.0, 1.0]];
        assert!(!cholesky_in_place(&mut a));
        let mut b = [[f64::NAN, 0.0], [0.0, 1.0]];
        assert!(!cholesky_in_place(&mut b));
        let mut c = [[0.0, 0.0], [0.0, 1.0]];
        assert!(!cholesky_in_place(&mut c));
    }

    #[test]
    fn triangular_solves_invert_the_factor() {
        let l = [[2.0, 0.0, 0.0], [1.0, 3.0, 0.0], [-1.0, 2.0, 4.0]];
        // b = L Lᵀ x with x = [1, -2, 0.5]: A x = [4-4-1, 2-20+2.5, -2-10+10.5].
        let x = [1.0, -2.0, 0.5];
        let mut b = [-1.0, -15.5, -1.5];
        solve_lower_in_place(&l, &mut b);
        solve_lower_transpose_in_place(&l, &mut b);
        for i in 0..3 {
            assert!((b[i] - x[i]).abs() < 1e-14, "x[{i}] = {} vs {}", b[i], x[i]);
        }
    }

    #[test]
    fn gemv_dot_norm() {
        let a = [[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]];
        let mut y = [0.0; 3];
        gemv(&a, &[1.0, -1.0], &mut y);
        assert_eq!(y, [-1.0, -1.0, -1.0]);
        assert_eq!(dot(&[1.0, 2.0], &[3.0, 4.0]), 11.0);
        assert_eq!(norm_inf(&[1.0, -3.0, 2.0]), 3.0);
        assert!(norm_inf(&[1.0, f64::NAN]).is_nan());
    }
}
