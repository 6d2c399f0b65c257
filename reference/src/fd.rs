//! Finite differences: derivatives with a step, for the checks that must not share a code
//! path with the derivatives they check (dual numbers, symbolic kernels, sensitivities) and
//! for the reference solver's exact Hessian (differences of its exact gradient).
//!
//! Column `j` of a central-difference Jacobian is `(f(z + h e_j) − f(z − h e_j)) / (2h)`:
//! truncation error `~h² |f'''| / 6`, rounding error `~ε |f| / h`. The second-order
//! one-sided schemes ([`Scheme::Forward`], [`Scheme::Backward`]) evaluate `f` only on one side
//! of `z_j`, for a coordinate at a bound where the function may have a kink just outside.

use crate::DMatrix;

/// The step of each coordinate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Step {
    /// The same step `h` for every coordinate (a plain `f64` converts to this).
    Absolute(f64),
    /// Step `h (1 + |z_j|)` for coordinate `j`: absolute near 0, relative for large entries.
    Relative(f64),
}

impl Step {
    /// The step of a coordinate of value `zj`.
    pub fn at(self, zj: f64) -> f64 {
        match self {
            Step::Absolute(h) => h,
            Step::Relative(h) => h * (1.0 + zj.abs()),
        }
    }
}

impl From<f64> for Step {
    fn from(h: f64) -> Self {
        Step::Absolute(h)
    }
}

/// How one coordinate is differenced.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scheme {
    /// `(f(z + h e_j) − f(z − h e_j)) / (2h)`.
    Central,
    /// `(−3 f(z) + 4 f(z + h e_j) − f(z + 2h e_j)) / (2h)`: second order, `z_j` only moves up.
    Forward,
    /// [`Scheme::Forward`] mirrored: `z_j` only moves down (step `−h`).
    Backward,
}

/// `∂f/∂z` (`f(z).len() × z.len()`) by central differences with `step`.
pub fn central_jacobian(
    z: &[f64],
    step: impl Into<Step>,
    f: impl FnMut(&[f64]) -> Vec<f64>,
) -> DMatrix<f64> {
    difference_jacobian(
        z,
        step,
        |_| Scheme::Central,
        f,
        |_, plus, minus| plus - minus,
    )
}

/// [`central_jacobian`] with the difference of the two values of row `i` taken by
/// `diff(i, f_i(z + h e_j), f_i(z − h e_j))` instead of `plus − minus` (e.g. wrapped to
/// `(−π, π]` for an angle whose values may straddle the cut).
pub fn central_jacobian_by(
    z: &[f64],
    step: impl Into<Step>,
    f: impl FnMut(&[f64]) -> Vec<f64>,
    diff: impl Fn(usize, f64, f64) -> f64,
) -> DMatrix<f64> {
    difference_jacobian(z, step, |_| Scheme::Central, f, diff)
}

/// `∇f` of a scalar `f` by central differences with `step`.
pub fn central_gradient(
    z: &[f64],
    step: impl Into<Step>,
    mut f: impl FnMut(&[f64]) -> f64,
) -> Vec<f64> {
    central_jacobian(z, step, |zz| vec![f(zz)])
        .iter()
        .copied()
        .collect()
}

/// `∂f/∂z` with coordinate `j` differenced by `scheme(j)` (central, or second-order one-sided
/// into a box for a coordinate at one of its bounds).
pub fn jacobian(
    z: &[f64],
    step: impl Into<Step>,
    scheme: impl Fn(usize) -> Scheme,
    f: impl FnMut(&[f64]) -> Vec<f64>,
) -> DMatrix<f64> {
    difference_jacobian(z, step, scheme, f, |_, plus, minus| plus - minus)
}

/// The one implementation behind the public functions. `f(z)` itself is evaluated only when a
/// one-sided column needs it, or for the number of rows when `z` is empty.
fn difference_jacobian(
    z: &[f64],
    step: impl Into<Step>,
    scheme: impl Fn(usize) -> Scheme,
    mut f: impl FnMut(&[f64]) -> Vec<f64>,
    diff: impl Fn(usize, f64, f64) -> f64,
) -> DMatrix<f64> {
    let step = step.into();
    let mut at_z: Option<Vec<f64>> = None;
    let mut jac: Option<DMatrix<f64>> = None;
    let shifted = |f: &mut dyn FnMut(&[f64]) -> Vec<f64>, j: usize, d: f64| {
        let mut zs = z.to_vec();
        zs[j] += d;
        f(&zs)
    };
    for j in 0..z.len() {
        let h = step.at(z[j]);
        let column: Vec<f64> = match scheme(j) {
            Scheme::Central => {
                let mut zp = z.to_vec();
                let mut zm = z.to_vec();
                zp[j] += h;
                zm[j] -= h;
                let (fp, fm) = (f(&zp), f(&zm));
                (0..fp.len())
                    .map(|r| diff(r, fp[r], fm[r]) / (2.0 * h))
                    .collect()
            }
            one_sided => {
                let side = if one_sided == Scheme::Forward {
                    1.0
                } else {
                    -1.0
                };
                let f0 = at_z.get_or_insert_with(|| f(z)).clone();
                let f1 = shifted(&mut f, j, side * h);
                let f2 = shifted(&mut f, j, 2.0 * side * h);
                let d = 2.0 * side * h;
                (0..f0.len())
                    .map(|r| (-3.0 * f0[r] + 4.0 * f1[r] - f2[r]) / d)
                    .collect()
            }
        };
        jac.get_or_insert_with(|| DMatrix::zeros(column.len(), z.len()))
            .column_mut(j)
            .copy_from_slice(&column);
    }
    jac.unwrap_or_else(|| DMatrix::zeros(f(z).len(), 0))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `f(z) = (z0² z1, sin z0 + z1³)` and its Jacobian.
    fn f(z: &[f64]) -> Vec<f64> {
        vec![z[0] * z[0] * z[1], z[0].sin() + z[1].powi(3)]
    }
    fn jac(z: &[f64]) -> DMatrix<f64> {
        DMatrix::from_row_slice(
            2,
            2,
            &[
                2.0 * z[0] * z[1],
                z[0] * z[0],
                z[0].cos(),
                3.0 * z[1] * z[1],
            ],
        )
    }

    #[test]
    fn central_jacobian_matches_the_analytic_one() {
        let z = [0.4, -1.3];
        for step in [Step::Absolute(1e-6), Step::Relative(1e-6)] {
            let fd = central_jacobian(&z, step, f);
            assert!((&fd - jac(&z)).amax() < 1e-9, "{step:?}: {fd}");
        }
        let g = central_gradient(&z, 1e-6, |z| f(z)[1]);
        assert!((g[0] - z[0].cos()).abs() < 1e-9 && (g[1] - 3.0 * z[1] * z[1]).abs() < 1e-9);
    }

    #[test]
    fn one_sided_schemes_stay_on_their_side() {
        // |z0| · z1 has a kink at z0 = 0: at the bound z0 = 0 of a box z0 ≥ 0, the forward
        // scheme sees the right slope z1; the central one averages the two sides.
        let g = |z: &[f64]| vec![z[0].abs() * z[1]];
        let z = [0.0, 2.0];
        let fwd = jacobian(&z, 1e-5, |j| [Scheme::Forward, Scheme::Central][j], g);
        assert!((fwd[(0, 0)] - 2.0).abs() < 1e-9 && fwd[(0, 1)].abs() < 1e-12);
        let bwd = jacobian(&z, 1e-5, |_| Scheme::Backward, g);
        assert!((bwd[(0, 0)] + 2.0).abs() < 1e-9);
        let central = central_jacobian(&z, 1e-5, g);
        assert!(central[(0, 0)].abs() < 1e-12);
        // Second order: exact on a quadratic.
        let q = |z: &[f64]| vec![z[0] * z[0]];
        let d = jacobian(&[1.0], 1e-3, |_| Scheme::Forward, q);
        assert!((d[(0, 0)] - 2.0).abs() < 1e-9);
    }

    #[test]
    fn the_row_difference_can_be_customised() {
        // An angle near the ±π cut: the plain difference jumps by 2π, the wrapped one does not.
        let angle = |z: &[f64]| vec![z[0].sin().atan2(z[0].cos())];
        let wrap = |_: usize, a: f64, b: f64| (a - b).sin().atan2((a - b).cos());
        let z = [std::f64::consts::PI];
        let fd = central_jacobian_by(&z, 1e-6, angle, wrap);
        assert!((fd[(0, 0)] - 1.0).abs() < 1e-6, "{fd}");
    }

    #[test]
    fn an_empty_point_gives_an_empty_jacobian() {
        let fd = central_jacobian(&[], 1e-6, |_| vec![1.0, 2.0]);
        assert_eq!(fd.shape(), (2, 0));
    }
}
