//! Forward-mode dual numbers: exact derivatives (up to rounding) of anything written over
//! [`Real`], in particular of the spec interpreter (`tsov_model_spec::eval`).
//!
//! A [`Dual<K>`] carries a value and its derivatives along `K` directions;
//! [`dual_jacobian`] seeds [`DUAL_WIDTH`] unit directions a pass, so a Jacobian with `n`
//! columns takes `⌈n / DUAL_WIDTH⌉` passes.
//!
//! # Rules at the singular points
//! - `sqrt` at 0: the local slope `1 / (2 · 0)` is `+∞`, so a direction that moves the argument
//!   gets `±∞` (the one-sided derivative) and a direction that does not stays 0. In particular
//!   `sqrt(a² + b²)` at the origin has derivative 0: the square's derivative is exactly 0 there.
//!   `ln` at 0 and a division by 0 behave the same way.
//! - `atan2(0, 0)`: the value is `f64::atan2`'s (0 or ±π), the derivative 0 in every direction.
//! - `abs` at 0: derivative 0 (the interpreter's `sign(0) = 0`, so `abs(a) · a` has
//!   derivative 0 at 0, not NaN).
//! - `hypot(0, 0)`: value 0, derivative 0 in every direction.
//! - `powi(a, 0)` is the constant 1; `min` and `max` take the selected argument's derivative
//!   (ties: the first), so a NaN in the unselected branch does not leak.

use std::ops::{Add, Div, Mul, Neg, Sub};

use crate::DMatrix;
use tsov_model_spec::Real;

/// Directions carried by one [`Dual`] pass.
pub const DUAL_WIDTH: usize = 8;

/// A forward-mode dual number: value `v` and the derivatives `d` along `K` directions.
///
/// The usual chain rule, except that a direction whose incoming derivative is exactly 0 stays
/// exactly 0: `0 · ∞` and `0 · NaN` are never formed, so an infinite local derivative does not
/// poison directions that do not move the argument. The rules at the singular points (module
/// docs) follow from that and from the interpreter's conventions.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dual<const K: usize> {
    /// The value.
    pub v: f64,
    /// `∂v/∂(direction i)`.
    pub d: [f64; K],
}

impl<const K: usize> Dual<K> {
    /// A constant (all derivatives 0).
    pub fn constant(v: f64) -> Self {
        Self { v, d: [0.0; K] }
    }

    /// The `i`-th seed: value `v`, derivative 1 along direction `i` (none if `i >= K`).
    pub fn seed(v: f64, i: usize) -> Self {
        let mut d = [0.0; K];
        if let Some(slot) = d.get_mut(i) {
            *slot = 1.0;
        }
        Self { v, d }
    }

    /// `value` with derivatives `self.d · slope` (structural zeros kept).
    fn chain(self, value: f64, slope: f64) -> Self {
        Self {
            v: value,
            d: self.d.map(|di| if di == 0.0 { 0.0 } else { di * slope }),
        }
    }

    /// `value` with derivatives `a.d · sa + b.d · sb` (structural zeros kept per term).
    fn chain2(value: f64, a: Self, sa: f64, b: Self, sb: f64) -> Self {
        let mut d = [0.0; K];
        for (i, di) in d.iter_mut().enumerate() {
            let ta = if a.d[i] == 0.0 { 0.0 } else { a.d[i] * sa };
            let tb = if b.d[i] == 0.0 { 0.0 } else { b.d[i] * sb };
            *di = ta + tb;
        }
        Self { v: value, d }
    }
}

impl<const K: usize> Add for Dual<K> {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        Self::chain2(self.v + o.v, self, 1.0, o, 1.0)
    }
}

impl<const K: usize> Sub for Dual<K> {
    type Output = Self;
    fn sub(self, o: Self) -> Self {
        Self::chain2(self.v - o.v, self, 1.0, o, -1.0)
    }
}

impl<const K: usize> Mul for Dual<K> {
    type Output = Self;
    fn mul(self, o: Self) -> Self {
        Self::chain2(self.v * o.v, self, o.v, o, self.v)
    }
}

impl<const K: usize> Div for Dual<K> {
    type Output = Self;
    fn div(self, o: Self) -> Self {
        let q = self.v / o.v;
        Self::chain2(q, self, 1.0 / o.v, o, -q / o.v)
    }
}

impl<const K: usize> Neg for Dual<K> {
    type Output = Self;
    fn neg(self) -> Self {
        self.chain(-self.v, -1.0)
    }
}

impl<const K: usize> Real for Dual<K> {
    fn from_f64(v: f64) -> Self {
        Self::constant(v)
    }
    fn value(self) -> f64 {
        self.v
    }
    fn sqrt(self) -> Self {
        let s = self.v.sqrt();
        self.chain(s, 0.5 / s)
    }
    fn exp(self) -> Self {
        let e = self.v.exp();
        self.chain(e, e)
    }
    fn ln(self) -> Self {
        self.chain(self.v.ln(), 1.0 / self.v)
    }
    fn sin(self) -> Self {
        self.chain(self.v.sin(), self.v.cos())
    }
    fn cos(self) -> Self {
        self.chain(self.v.cos(), -self.v.sin())
    }
    fn tan(self) -> Self {
        let t = self.v.tan();
        self.chain(t, 1.0 + t * t)
    }
    fn tanh(self) -> Self {
        let t = self.v.tanh();
        self.chain(t, 1.0 - t * t)
    }
    fn atan(self) -> Self {
        self.chain(self.v.atan(), 1.0 / (1.0 + self.v * self.v))
    }
    /// `∂atan2(y, x) = (x dy − y dx) / (x² + y²)`; at `(0, 0)` (value 0 or ±π by `f64::atan2`)
    /// the derivative is taken as 0.
    fn atan2(self, x: Self) -> Self {
        let r2 = x.v * x.v + self.v * self.v;
        let value = self.v.atan2(x.v);
        if r2 == 0.0 {
            return Self::constant(value);
        }
        Self::chain2(value, self, x.v / r2, x, -self.v / r2)
    }
    /// `∂|a| = sign(a) da`, 0 at `a = 0` (the interpreter's convention).
    fn abs(self) -> Self {
        let s = if self.v > 0.0 {
            1.0
        } else if self.v < 0.0 {
            -1.0
        } else if self.v == 0.0 {
            0.0
        } else {
            f64::NAN
        };
        self.chain(self.v.abs(), s)
    }
    /// `∂hypot(a, b) = (a da + b db) / hypot`; 0 at the origin.
    fn hypot(self, o: Self) -> Self {
        let h = self.v.hypot(o.v);
        if h == 0.0 {
            return Self::constant(0.0);
        }
        Self::chain2(h, self, self.v / h, o, o.v / h)
    }
    /// `∂aⁿ = n aⁿ⁻¹ da` (`powi(a, 0)` is the constant 1).
    fn powi(self, n: i32) -> Self {
        if n == 0 {
            return Self::constant(1.0);
        }
        self.chain(self.v.powi(n), f64::from(n) * self.v.powi(n - 1))
    }
}

/// `∂f/∂z` (`n_out × z.len()`) of `f` at `z` by forward-mode duals, `DUAL_WIDTH` columns a pass.
pub fn dual_jacobian(
    z: &[f64],
    n_out: usize,
    f: impl Fn(&[Dual<DUAL_WIDTH>]) -> Vec<Dual<DUAL_WIDTH>>,
) -> DMatrix<f64> {
    let mut jac = DMatrix::zeros(n_out, z.len());
    for start in (0..z.len()).step_by(DUAL_WIDTH) {
        let seeded: Vec<Dual<DUAL_WIDTH>> = z
            .iter()
            .enumerate()
            .map(|(i, &v)| match i.checked_sub(start) {
                Some(dir) if dir < DUAL_WIDTH => Dual::seed(v, dir),
                _ => Dual::constant(v),
            })
            .collect();
        let out = f(&seeded);
        for (r, o) in out.iter().enumerate().take(n_out) {
            for dir in 0..DUAL_WIDTH.min(z.len() - start) {
                jac[(r, start + dir)] = o.d[dir];
            }
        }
    }
    jac
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fd::central_jacobian;

    type D = Dual<2>;

    #[test]
    fn elementary_derivatives_at_a_smooth_point() {
        let a = 0.7;
        let x = D::seed(a, 0);
        let cases: [(&str, D, f64); 10] = [
            ("sqrt", x.sqrt(), 0.5 / a.sqrt()),
            ("exp", x.exp(), a.exp()),
            ("ln", x.ln(), 1.0 / a),
            ("sin", x.sin(), a.cos()),
            ("cos", x.cos(), -a.sin()),
            ("tan", x.tan(), 1.0 / (a.cos() * a.cos())),
            ("tanh", x.tanh(), 1.0 - a.tanh() * a.tanh()),
            ("atan", x.atan(), 1.0 / (1.0 + a * a)),
            ("powi", x.powi(3), 3.0 * a * a),
            ("abs", (-x).abs(), 1.0),
        ];
        for (name, d, want) in cases {
            assert!(
                (d.d[0] - want).abs() < 1e-14,
                "{name}: {} vs {want}",
                d.d[0]
            );
            assert_eq!(d.d[1], 0.0, "{name}: an unseeded direction stays 0");
        }
        let (y, z) = (D::seed(0.3, 0), D::seed(-0.4, 1));
        let h = y.hypot(z);
        assert!((h.v - 0.5).abs() < 1e-15);
        assert!((h.d[0] - 0.6).abs() < 1e-15 && (h.d[1] + 0.8).abs() < 1e-15);
        let t = y.atan2(z);
        assert!((t.d[0] - (-0.4 / 0.25)).abs() < 1e-14 && (t.d[1] - (-0.3 / 0.25)).abs() < 1e-14);
        let q = y / z;
        assert!((q.d[0] - 1.0 / -0.4).abs() < 1e-15 && (q.d[1] - -0.3 / 0.16).abs() < 1e-14);
    }

    #[test]
    fn singular_points_follow_the_documented_rules() {
        let zero = D::seed(0.0, 0);
        let other = D::seed(0.0, 1);
        // sqrt at 0: the moving direction gets +∞, the other stays 0; sqrt of a square is 0.
        assert_eq!(zero.sqrt().d, [f64::INFINITY, 0.0]);
        assert_eq!(D::constant(0.0).sqrt().d, [0.0, 0.0]);
        assert_eq!((zero * zero + other * other).sqrt().d, [0.0, 0.0]);
        // atan2(0, 0): the value of f64::atan2, derivative 0.
        let a = zero.atan2(other);
        assert_eq!((a.v, a.d), (0.0, [0.0, 0.0]));
        let a = zero.atan2(-D::seed(0.0, 1));
        assert_eq!((a.v, a.d), (0.0f64.atan2(-0.0), [0.0, 0.0]));
        // abs at 0: derivative 0, so |u|·u at u = 0 has derivative 0, not NaN.
        assert_eq!(zero.abs().d, [0.0, 0.0]);
        assert_eq!((zero.abs() * zero).d, [0.0, 0.0]);
        // hypot(0, 0): value and derivative 0.
        let h = zero.hypot(other);
        assert_eq!((h.v, h.d), (0.0, [0.0, 0.0]));
        // powi(a, 0) is the constant 1.
        assert_eq!(zero.powi(0), D::constant(1.0));
        // min/max take the selected argument's derivative (ties: the first).
        let a = D::seed(1.0, 0);
        let b = D::seed(1.0, 1);
        assert_eq!(a.min(b).d, [1.0, 0.0]);
        assert_eq!(a.max(b).d, [1.0, 0.0]);
        // A NaN in an unselected branch does not leak.
        let nan = D {
            v: 5.0,
            d: [f64::NAN, f64::NAN],
        };
        assert_eq!(a.min(nan).d, [1.0, 0.0]);
    }

    #[test]
    fn chunked_jacobian_matches_central_differences() {
        // 11 inputs: two passes of 8; f_i = z_i · z_{(i+1) % 11} + sin(z_i).
        let z: Vec<f64> = (0..11).map(|i| 0.1 * i as f64 - 0.4).collect();
        let jac = dual_jacobian(&z, 11, |zd| {
            (0..11)
                .map(|i| zd[i] * zd[(i + 1) % 11] + zd[i].sin())
                .collect()
        });
        let fd = central_jacobian(&z, 1e-6, |zz| {
            (0..11)
                .map(|i| zz[i] * zz[(i + 1) % 11] + zz[i].sin())
                .collect()
        });
        assert!((&jac - &fd).amax() < 1e-8);
    }
}
