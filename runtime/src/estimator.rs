//! The extended Kalman filter every spec with a `measure` item gets: [`Estimator`].
//!
//! - **Predict** ([`Estimator::predict`]): the mean through the same RK4 with sensitivities
//!   as the controller's prediction ([`Model::rk4_sensitivities`], the spec's `dt` and
//!   substeps), `x⁺ = Φ(x, u)`, and `P⁺ = A P Aᵀ + Q dt` with `A = ∂Φ/∂x` and
//!   `Q = diag(σ_q²)` the spec's process-noise intensities (a random walk of variance
//!   `σ_q² dt` per state over one period).
//! - **Update** ([`Estimator::update`]): innovation `ν = z − h(x)` (angle measurements
//!   wrapped to `(−π, π]`), `S = H P Hᵀ + R`, `R = diag(σ_z²)`, gain `K = P Hᵀ S⁻¹` by a
//!   Cholesky factor of `S`, and the Joseph form
//!   `P⁺ = (I − K H) P (I − K H)ᵀ + K R Kᵀ`, which stays symmetric positive semi-definite
//!   under rounding where the short form `(I − K H) P` does not.
//! - **Gate**: a measurement with a non-finite entry, or whose normalised innovation squared
//!   `νᵀ S⁻¹ ν` exceeds the gate (by default the 99.9 % quantile of the chi-square
//!   distribution with `NM` degrees of freedom), is rejected with an [`EstimatorError`] and
//!   leaves the estimate unchanged.
//!
//! Everything is fixed-size arrays: no allocation, no panic.
// Every index is a loop counter bounded by the array's own const length (as in `linalg`).
#![allow(clippy::indexing_slicing)]
#![allow(clippy::needless_range_loop)]

use core::f64::consts::TAU;

use crate::linalg::{cholesky_in_place, solve_lower_in_place, solve_lower_transpose_in_place};
use crate::model::Model;

/// The measurement model of a spec: its `measure` items and noise levels. Generated for
/// every spec with a `measure` item, on the same type as its [`Model`].
pub trait Measurement<const NX: usize, const NP: usize, const NM: usize> {
    /// The measurement names, in spec order.
    const MEASUREMENT_NAMES: [&'static str; NM];
    /// Which measurements are angles (their innovations are wrapped to `(−π, π]`).
    const ANGLE: [bool; NM];
    /// `z = h(x, p)`.
    fn measure(&self, x: &[f64; NX], p: &[f64; NP], z: &mut [f64; NM]);
    /// `z = h(x, p)` and `jz = ∂h/∂x` (structural non-zeros only: the caller zeroes `jz`).
    fn measure_jacobian(
        &self,
        x: &[f64; NX],
        p: &[f64; NP],
        z: &mut [f64; NM],
        jz: &mut [[f64; NX]; NM],
    );
    /// The measurement-noise standard deviations `σ_z(p)`.
    fn measurement_noise(&self, p: &[f64; NP], sigma: &mut [f64; NM]);
    /// The process-noise intensities `σ_q(p)` per state (standard deviation per √s).
    fn process_noise(&self, p: &[f64; NP], sigma: &mut [f64; NX]);
}

/// Why the estimator refused a call. The estimate is unchanged after every error.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum EstimatorError {
    /// An argument has a non-finite entry (`index` into it).
    NonFinite {
        /// The index of the first non-finite entry.
        index: usize,
    },
    /// The measurement is an outlier: its normalised innovation squared exceeds the gate.
    Outlier {
        /// `νᵀ S⁻¹ ν`.
        nis: f64,
        /// The gate it exceeded.
        gate: f64,
    },
    /// The innovation covariance `H P Hᵀ + R` is not numerically positive definite (a zero
    /// measurement noise on a direction the covariance has collapsed in).
    SingularInnovation,
    /// The prediction left the finite numbers (the model blew up from this state).
    Diverged,
    /// A noise level, the period or the gate is negative or not finite, or a covariance
    /// given to [`Estimator::set_state`] is not symmetric positive semi-definite.
    BadSetting,
}

impl core::fmt::Display for EstimatorError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            EstimatorError::NonFinite { index } => write!(f, "entry {index} is not finite"),
            EstimatorError::Outlier { nis, gate } => write!(
                f,
                "measurement rejected: normalised innovation squared {nis} exceeds the gate {gate}"
            ),
            EstimatorError::SingularInnovation => {
                write!(f, "the innovation covariance is not positive definite")
            }
            EstimatorError::Diverged => write!(f, "the prediction is not finite"),
            EstimatorError::BadSetting => write!(
                f,
                "a noise level, period, gate or covariance is negative, not finite or not symmetric"
            ),
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for EstimatorError {}

/// What one accepted update saw.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Update<const NM: usize> {
    /// The innovation `ν = z − h(x⁻)` (angles wrapped).
    pub innovation: [f64; NM],
    /// The normalised innovation squared `νᵀ S⁻¹ ν`.
    pub nis: f64,
}

/// The 99.9 % quantiles of the chi-square distribution with 1 to 10 degrees of freedom.
const CHI2_999: [f64; 10] = [
    10.828, 13.816, 16.266, 18.467, 20.515, 22.458, 24.322, 26.124, 27.877, 29.588,
];

/// The default gate for `k` degrees of freedom: the 99.9 % chi-square quantile (tabulated
/// to 10, the Wilson–Hilferty approximation beyond).
pub fn default_gate(k: usize) -> f64 {
    match CHI2_999.get(k.wrapping_sub(1)) {
        Some(&g) => g,
        None => {
            let k = k.max(1) as f64;
            let a = 2.0 / (9.0 * k);
            let c = 1.0 - a + 3.090_232 * libm::sqrt(a);
            k * c * c * c
        }
    }
}

/// `v` wrapped to `(−π, π]` (to rounding).
pub fn wrap_angle(v: f64) -> f64 {
    let w = v - TAU * libm::round(v / TAU);
    if w <= -core::f64::consts::PI {
        w + TAU
    } else {
        w
    }
}

/// The extended Kalman filter of a spec: the state estimate `x`, its covariance `P`, the
/// params `p` it predicts with, the period and the gate.
#[derive(Clone, Debug)]
pub struct Estimator<
    M,
    const NX: usize,
    const NU: usize,
    const NP: usize,
    const NY: usize,
    const NH: usize,
    const NM: usize,
> {
    model: M,
    x: [f64; NX],
    cov: [[f64; NX]; NX],
    params: [f64; NP],
    dt: f64,
    substeps: usize,
    gate: f64,
}

impl<
    M: Model<NX, NU, NP, NY, NH> + Measurement<NX, NP, NM> + Default,
    const NX: usize,
    const NU: usize,
    const NP: usize,
    const NY: usize,
    const NH: usize,
    const NM: usize,
> Default for Estimator<M, NX, NU, NP, NY, NH, NM>
{
    fn default() -> Self {
        Self::new()
    }
}

impl<
    M: Model<NX, NU, NP, NY, NH> + Measurement<NX, NP, NM>,
    const NX: usize,
    const NU: usize,
    const NP: usize,
    const NY: usize,
    const NH: usize,
    const NM: usize,
> Estimator<M, NX, NU, NP, NY, NH, NM>
{
    /// The estimator of the default model: `x = 0`, `P = I`, the default params, the spec's
    /// `dt` and substeps, the default gate.
    pub fn new() -> Self
    where
        M: Default,
    {
        Self::with_model(M::default())
    }

    /// As [`Estimator::new`], for a given model value.
    pub fn with_model(model: M) -> Self {
        let mut cov = [[0.0; NX]; NX];
        for (i, row) in cov.iter_mut().enumerate() {
            row[i] = 1.0;
        }
        Estimator {
            model,
            x: [0.0; NX],
            cov,
            params: M::DEFAULT_PARAMS,
            dt: M::DT,
            substeps: M::SUBSTEPS,
            gate: default_gate(NM),
        }
    }

    /// Sets the estimate and its covariance (symmetric, finite, non-negative diagonal).
    pub fn set_state(
        &mut self,
        x: &[f64; NX],
        cov: &[[f64; NX]; NX],
    ) -> Result<(), EstimatorError> {
        first_non_finite(x)?;
        for i in 0..NX {
            for j in 0..NX {
                let (a, b) = (cov[i][j], cov[j][i]);
                if !a.is_finite() || (a - b).abs() > 1e-12 * (a.abs() + b.abs()) {
                    return Err(EstimatorError::BadSetting);
                }
            }
            if cov[i][i] < 0.0 {
                return Err(EstimatorError::BadSetting);
            }
        }
        self.x = *x;
        self.cov = *cov;
        Ok(())
    }

    /// Sets the estimate with a diagonal covariance of standard deviations `std`.
    pub fn set_state_diag(&mut self, x: &[f64; NX], std: &[f64; NX]) -> Result<(), EstimatorError> {
        first_non_finite(std)?;
        let mut cov = [[0.0; NX]; NX];
        for i in 0..NX {
            cov[i][i] = std[i] * std[i];
        }
        self.set_state(x, &cov)
    }

    /// Sets the params the model and the noise levels are evaluated at. Every noise level
    /// must come out finite and non-negative.
    pub fn set_params(&mut self, p: &[f64; NP]) -> Result<(), EstimatorError> {
        first_non_finite(p)?;
        let (mut sz, mut sq) = ([0.0; NM], [0.0; NX]);
        self.model.measurement_noise(p, &mut sz);
        self.model.process_noise(p, &mut sq);
        if sz.iter().chain(&sq).any(|s| !(s.is_finite() && *s >= 0.0)) {
            return Err(EstimatorError::BadSetting);
        }
        self.params = *p;
        Ok(())
    }

    /// Sets the prediction period (s) and its RK4 substeps (the spec's by default).
    pub fn set_period(&mut self, dt: f64, substeps: usize) -> Result<(), EstimatorError> {
        if !(dt.is_finite() && dt > 0.0) || substeps == 0 {
            return Err(EstimatorError::BadSetting);
        }
        self.dt = dt;
        self.substeps = substeps;
        Ok(())
    }

    /// Sets the chi-square gate on the normalised innovation squared (`f64::INFINITY`
    /// accepts every finite measurement).
    pub fn set_gate(&mut self, gate: f64) -> Result<(), EstimatorError> {
        if gate.is_nan() || gate <= 0.0 {
            return Err(EstimatorError::BadSetting);
        }
        self.gate = gate;
        Ok(())
    }

    /// The state estimate.
    pub fn state(&self) -> &[f64; NX] {
        &self.x
    }

    /// The covariance of the estimate.
    pub fn covariance(&self) -> &[[f64; NX]; NX] {
        &self.cov
    }

    /// The params.
    pub fn params(&self) -> &[f64; NP] {
        &self.params
    }

    /// The gate.
    pub fn gate(&self) -> f64 {
        self.gate
    }

    /// The time update over one period with the input `u` held.
    pub fn predict(&mut self, u: &[f64; NU]) -> Result<(), EstimatorError> {
        first_non_finite(u)?;
        let mut x = self.x;
        let mut a = [[0.0; NX]; NX];
        let mut b = [[0.0; NU]; NX];
        let n = self.substeps.max(1);
        let h = self.dt / n as f64;
        self.model
            .rk4_sensitivities(&mut x, u, &self.params, h, n, &mut a, &mut b);
        // A P.
        let mut ap = [[0.0; NX]; NX];
        for i in 0..NX {
            for j in 0..NX {
                let mut s = 0.0;
                for k in 0..NX {
                    s += a[i][k] * self.cov[k][j];
                }
                ap[i][j] = s;
            }
        }
        let mut sq = [0.0; NX];
        self.model.process_noise(&self.params, &mut sq);
        let mut cov = [[0.0; NX]; NX];
        for i in 0..NX {
            for j in i..NX {
                let mut s = 0.0;
                for k in 0..NX {
                    s += ap[i][k] * a[j][k];
                }
                if i == j {
                    s += sq[i] * sq[i] * self.dt;
                }
                cov[i][j] = s;
                cov[j][i] = s;
            }
        }
        if x.iter().any(|v| !v.is_finite()) || cov.iter().flatten().any(|v| !v.is_finite()) {
            return Err(EstimatorError::Diverged);
        }
        self.x = x;
        self.cov = cov;
        Ok(())
    }

    /// The measurement update with `z` (one entry per `measure` item, in spec order).
    /// Rejected, with the estimate unchanged, when `z` has a non-finite entry or fails the
    /// gate.
    pub fn update(&mut self, z: &[f64; NM]) -> Result<Update<NM>, EstimatorError> {
        first_non_finite(z)?;
        let mut zp = [0.0; NM];
        let mut hm = [[0.0; NX]; NM];
        self.model
            .measure_jacobian(&self.x, &self.params, &mut zp, &mut hm);
        let mut nu = [0.0; NM];
        for i in 0..NM {
            let d = z[i] - zp[i];
            nu[i] = if M::ANGLE[i] { wrap_angle(d) } else { d };
        }
        let mut sz = [0.0; NM];
        self.model.measurement_noise(&self.params, &mut sz);
        // P Hᵀ (NX × NM) and S = H P Hᵀ + R.
        let mut pht = [[0.0; NM]; NX];
        for i in 0..NX {
            for j in 0..NM {
                let mut s = 0.0;
                for k in 0..NX {
                    s += self.cov[i][k] * hm[j][k];
                }
                pht[i][j] = s;
            }
        }
        let mut l = [[0.0; NM]; NM];
        for i in 0..NM {
            for j in 0..=i {
                let mut s = 0.0;
                for k in 0..NX {
                    s += hm[i][k] * pht[k][j];
                }
                if i == j {
                    s += sz[i] * sz[i];
                }
                l[i][j] = s;
            }
        }
        if !cholesky_in_place(&mut l) {
            return Err(EstimatorError::SingularInnovation);
        }
        // NIS = |L⁻¹ ν|².
        let mut w = nu;
        solve_lower_in_place(&l, &mut w);
        let nis: f64 = w.iter().map(|v| v * v).sum();
        if !nis.is_finite() {
            return Err(EstimatorError::SingularInnovation);
        }
        if nis > self.gate {
            return Err(EstimatorError::Outlier {
                nis,
                gate: self.gate,
            });
        }
        // K = P Hᵀ S⁻¹, row by row: Kᵢ = S⁻¹ (P Hᵀ)ᵢ (S symmetric).
        let mut k = [[0.0; NM]; NX];
        for i in 0..NX {
            let mut r = pht[i];
            solve_lower_in_place(&l, &mut r);
            solve_lower_transpose_in_place(&l, &mut r);
            k[i] = r;
        }
        let mut x = self.x;
        for i in 0..NX {
            for j in 0..NM {
                x[i] += k[i][j] * nu[j];
            }
        }
        // Joseph form.
        let mut ikh = [[0.0; NX]; NX];
        for i in 0..NX {
            for j in 0..NX {
                let mut s = if i == j { 1.0 } else { 0.0 };
                for m in 0..NM {
                    s -= k[i][m] * hm[m][j];
                }
                ikh[i][j] = s;
            }
        }
        let mut t = [[0.0; NX]; NX];
        for i in 0..NX {
            for j in 0..NX {
                let mut s = 0.0;
                for m in 0..NX {
                    s += ikh[i][m] * self.cov[m][j];
                }
                t[i][j] = s;
            }
        }
        let mut cov = [[0.0; NX]; NX];
        for i in 0..NX {
            for j in i..NX {
                let mut s = 0.0;
                for m in 0..NX {
                    s += t[i][m] * ikh[j][m];
                }
                for m in 0..NM {
                    s += k[i][m] * sz[m] * sz[m] * k[j][m];
                }
                cov[i][j] = s;
                cov[j][i] = s;
            }
        }
        if x.iter().any(|v| !v.is_finite()) || cov.iter().flatten().any(|v| !v.is_finite()) {
            return Err(EstimatorError::Diverged);
        }
        self.x = x;
        self.cov = cov;
        Ok(Update {
            innovation: nu,
            nis,
        })
    }
}

/// `Err(NonFinite)` at the first non-finite entry.
fn first_non_finite<const N: usize>(v: &[f64; N]) -> Result<(), EstimatorError> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(EstimatorError::NonFinite { index }),
        None => Ok(()),
    }
}
