//! The reference extended Kalman filter of any spec with a `measure` item: the oracle the
//! generated `Estimator` is checked against.
//!
//! It shares no code with the runtime: the model comes from the interpreter
//! ([`Evaluator`]), the RK4 map is written here over [`Real`], its Jacobian `A = ∂Φ/∂x` and
//! the measurement Jacobian `H = ∂h/∂x` are dual numbers pushed through the interpreter, and
//! the linear algebra is nalgebra (an LU inverse of the innovation covariance, where the
//! runtime takes a Cholesky factor). The filter equations are the runtime's: `P⁺ = A P Aᵀ +
//! diag(σ_q²) dt`, innovation `ν = z − h(x)` wrapped to `(−π, π]` for angles,
//! `S = H P Hᵀ + R`, `K = P Hᵀ S⁻¹`, the Joseph form for `P`, and the same chi-square gate.

use std::f64::consts::{PI, TAU};

use nalgebra::{DMatrix, DVector};
use tsov_model_spec::ModelSpec;
use tsov_model_spec::eval::{Evaluator, Real};

use crate::dual::dual_jacobian;

/// Why the reference filter refused a call (the estimate is unchanged).
#[derive(Clone, Debug, PartialEq)]
pub enum ReferenceEkfError {
    /// The spec has no `measure` item.
    NoMeasurement,
    /// An argument has the wrong length.
    Length(&'static str),
    /// An argument has a non-finite entry.
    NonFinite,
    /// The normalised innovation squared exceeds the gate.
    Outlier(f64),
    /// The innovation covariance is singular.
    Singular,
}

/// The reference EKF: the estimate, its covariance, the params, the period and the gate.
#[derive(Clone, Debug)]
pub struct ReferenceEkf<'a> {
    eval: Evaluator<'a>,
    /// The state estimate.
    pub x: DVector<f64>,
    /// Its covariance.
    pub p: DMatrix<f64>,
    /// The params.
    pub params: Vec<f64>,
    /// The prediction period (s).
    pub dt: f64,
    /// RK4 substeps per period.
    pub substeps: usize,
    /// The gate on the normalised innovation squared.
    pub gate: f64,
}

/// `v` wrapped to `(−π, π]`.
pub fn wrap_angle(v: f64) -> f64 {
    let w = v - TAU * (v / TAU).round();
    if w <= -PI { w + TAU } else { w }
}

impl<'a> ReferenceEkf<'a> {
    /// The filter of `spec` at `x = 0`, `P = I`, the default params, the spec's period and
    /// substeps, and `gate`.
    pub fn new(spec: &'a ModelSpec, gate: f64) -> Result<Self, ReferenceEkfError> {
        if spec.estimation.is_none() {
            return Err(ReferenceEkfError::NoMeasurement);
        }
        let eval = Evaluator::new(spec);
        let nx = spec.states.len();
        Ok(ReferenceEkf {
            params: eval.default_params(),
            eval,
            x: DVector::zeros(nx),
            p: DMatrix::identity(nx, nx),
            dt: spec.horizon.dt,
            substeps: spec.horizon.substeps.max(1),
            gate,
        })
    }

    /// `Φ(x, u)`: `substeps` RK4 steps of `dt / substeps`, over any [`Real`].
    fn rk4<T: Real>(&self, x: &[T], u: &[T], p: &[T]) -> Vec<T> {
        let n = self.substeps;
        let h = self.dt / n as f64;
        let c = T::from_f64;
        let mut x = x.to_vec();
        for _ in 0..n {
            let at = |x: &[T], k: &[T], a: f64| -> Vec<T> {
                x.iter().zip(k).map(|(&xi, &ki)| xi + c(a) * ki).collect()
            };
            let k1 = self.eval.dynamics(&x, u, p);
            let k2 = self.eval.dynamics(&at(&x, &k1, 0.5 * h), u, p);
            let k3 = self.eval.dynamics(&at(&x, &k2, 0.5 * h), u, p);
            let k4 = self.eval.dynamics(&at(&x, &k3, h), u, p);
            for i in 0..x.len() {
                x[i] = x[i] + c(h / 6.0) * (k1[i] + c(2.0) * k2[i] + c(2.0) * k3[i] + k4[i]);
            }
        }
        x
    }

    /// The time update with `u` held over one period.
    pub fn predict(&mut self, u: &[f64]) -> Result<(), ReferenceEkfError> {
        let nx = self.x.len();
        if u.len() != self.eval.spec().inputs.len() {
            return Err(ReferenceEkfError::Length("u"));
        }
        if u.iter().any(|v| !v.is_finite()) {
            return Err(ReferenceEkfError::NonFinite);
        }
        let x: Vec<f64> = self.x.iter().copied().collect();
        let a = dual_jacobian(&x, nx, |xd| {
            let c = |v: &[f64]| v.iter().map(|&w| Real::from_f64(w)).collect::<Vec<_>>();
            self.rk4(xd, &c(u), &c(&self.params))
        });
        let xn = self.rk4(&x, u, &self.params);
        let q = self.eval.process_noise(&self.params);
        let mut p = &a * &self.p * a.transpose();
        for i in 0..nx {
            p[(i, i)] += q[i] * q[i] * self.dt;
        }
        self.x = DVector::from_vec(xn);
        self.p = (&p + p.transpose()) * 0.5;
        Ok(())
    }

    /// The measurement update with `z`; returns the normalised innovation squared.
    pub fn update(&mut self, z: &[f64]) -> Result<f64, ReferenceEkfError> {
        let spec = self.eval.spec();
        let Some(est) = spec.estimation.as_ref() else {
            return Err(ReferenceEkfError::NoMeasurement);
        };
        let nm = est.measurements.len();
        if z.len() != nm {
            return Err(ReferenceEkfError::Length("z"));
        }
        if z.iter().any(|v| !v.is_finite()) {
            return Err(ReferenceEkfError::NonFinite);
        }
        let x: Vec<f64> = self.x.iter().copied().collect();
        let h = dual_jacobian(&x, nm, |xd| {
            let p: Vec<_> = self.params.iter().map(|&w| Real::from_f64(w)).collect();
            self.eval.measurements(xd, &p)
        });
        let zp = self.eval.measurements(&x, &self.params);
        let nu = DVector::from_iterator(
            nm,
            (0..nm).map(|i| {
                let d = z[i] - zp[i];
                if est.measurements[i].angle {
                    wrap_angle(d)
                } else {
                    d
                }
            }),
        );
        let sz = self.eval.measurement_noise(&self.params);
        let r = DMatrix::from_diagonal(&DVector::from_iterator(nm, sz.iter().map(|s| s * s)));
        let s = &h * &self.p * h.transpose() + &r;
        let s_inv = s.try_inverse().ok_or(ReferenceEkfError::Singular)?;
        let nis = (nu.transpose() * &s_inv * &nu)[(0, 0)];
        if !nis.is_finite() {
            return Err(ReferenceEkfError::Singular);
        }
        if nis > self.gate {
            return Err(ReferenceEkfError::Outlier(nis));
        }
        let k = &self.p * h.transpose() * &s_inv;
        let nx = self.x.len();
        let ikh = DMatrix::identity(nx, nx) - &k * &h;
        let p = &ikh * &self.p * ikh.transpose() + &k * &r * k.transpose();
        self.x += &k * &nu;
        self.p = (&p + p.transpose()) * 0.5;
        Ok(nis)
    }
}
