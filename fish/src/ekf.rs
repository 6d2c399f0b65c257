//! The generated extended Kalman filter in the closed loop (`--estimator ekf`).
//!
//! [`EkfNmpc`] puts the estimator of the fish's estimation spec
//! (`fish/specs/robotic_fish_ekf.nmpc`: the averaged model with the water current as two
//! random-walk states, measuring X, Y and psi) in front of a default-configuration
//! controller. Every control period it
//! 1. predicts the estimate over the last period with the input applied (clamped to the input
//!    box as the loop applies it),
//! 2. updates it with the measured position and heading only (the velocities of the measured
//!    state are ignored: the sensors do not measure them); a measurement the chi-square gate
//!    refuses leaves the prediction in place,
//! 3. gives the controller the estimate of (X, Y, psi, u, v, omega) as its state and the
//!    estimate of the current as its parameters `c_X`, `c_Y` (offset-free control), in place
//!    of the default configuration's prediction-error current estimator.
//!
//! The filter's measurement noise is the loop's noise level (floored at [`SIGMA_FLOOR`], so
//! that a noise-free loop still gets a well-conditioned filter); the process noise is the
//! spec's.

use tsov_generated::robotic_fish_ekf::{self as est, Estimator};
use tsov_runtime::Model;

use crate::closed_loop::{ControlDecision, FeedbackController};
use crate::experiments::ControllerFactory;
use crate::fish::clamp_input;
use crate::nmpc::{Config, GeneratedNmpc, NmpcError};

/// Smallest measurement-noise standard deviation the filter assumes (m, rad).
pub const SIGMA_FLOOR: f64 = 1e-3;

/// The initial standard deviations of the unmeasured states: u, v (m/s), omega (rad/s), and
/// the current c_X, c_Y (m/s). The fish starts at rest in still water or in a current of a
/// few cm/s.
pub const INITIAL_STD: [f64; 5] = [0.05, 0.05, 0.1, 0.05, 0.05];

/// A controller fed by the generated EKF (module docs).
pub struct EkfNmpc {
    name: String,
    inner: GeneratedNmpc,
    ekf: Estimator,
    params: [f64; est::NP],
    sigma: f64,
    last_u: Option<[f64; 2]>,
    refused: usize,
}

impl EkfNmpc {
    /// The EKF in front of `inner` (its own current estimator is switched off), with the
    /// estimation spec's params `params` (its noise levels), for measurements of noise level
    /// `sigma` (m on X, Y; rad on psi), which overrides the params' measurement noise.
    pub fn new(inner: GeneratedNmpc, sigma: f64, params: &[f64; est::NP]) -> Self {
        let name = format!("{}+ekf", FeedbackController::name(&inner));
        let mut e = EkfNmpc {
            name,
            inner: inner.without_current_estimator(),
            ekf: Estimator::new(),
            params: *params,
            sigma: if sigma.is_finite() {
                sigma.max(SIGMA_FLOOR)
            } else {
                SIGMA_FLOOR
            },
            last_u: None,
            refused: 0,
        };
        e.reset_filter();
        e
    }

    fn reset_filter(&mut self) {
        self.ekf = Estimator::new();
        let mut p = self.params;
        p[est::param::SIGMA_POS] = self.sigma;
        p[est::param::SIGMA_PSI] = self.sigma;
        // Checked by the factory (and the floor keeps the sigmas positive): not refused.
        let _ = self.ekf.set_params(&p);
        self.last_u = None;
        self.refused = 0;
    }

    /// The estimate `[X, Y, psi, u, v, omega, c_X, c_Y]`.
    pub fn estimate(&self) -> &[f64; est::NX] {
        self.ekf.state()
    }

    /// Measurements the gate refused since the last reset.
    pub fn refused(&self) -> usize {
        self.refused
    }

    /// One estimator period: predict with the last input, then update with the measured
    /// pose (or initialise from it at the first call).
    fn estimate_from(&mut self, measured: &[f64; 6]) {
        let z = [measured[0], measured[1], measured[2]];
        match self.last_u {
            None => {
                if z.iter().all(|v| v.is_finite()) {
                    let x0 = [z[0], z[1], z[2], 0.0, 0.0, 0.0, 0.0, 0.0];
                    let s = self.sigma;
                    let [su, sv, sw, scx, scy] = INITIAL_STD;
                    let _ = self
                        .ekf
                        .set_state_diag(&x0, &[s, s, s, su, sv, sw, scx, scy]);
                }
            }
            Some(u) => {
                if self.ekf.predict(&u).is_err() {
                    // The model blew up from the estimate: start again from the measurement.
                    self.last_u = None;
                    return self.estimate_from(measured);
                }
                if self.ekf.update(&z).is_err() {
                    self.refused += 1;
                }
            }
        }
    }
}

impl FeedbackController for EkfNmpc {
    fn name(&self) -> &str {
        &self.name
    }

    fn reset(&mut self) {
        self.inner.reset();
        self.reset_filter();
    }

    fn set_target(&mut self, x: f64, y: f64) {
        self.inner.set_target(x, y);
    }

    fn control(&mut self, t: f64, measured: &[f64; 6]) -> ControlDecision {
        self.estimate_from(measured);
        let xh = *self.ekf.state();
        self.inner.set_current([xh[6], xh[7]]);
        let x = [xh[0], xh[1], xh[2], xh[3], xh[4], xh[5]];
        let d = self.inner.control(t, &x);
        self.last_u = Some(clamp_input(d.u));
        d
    }
}

/// Which estimator the closed loop puts in front of the controller.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum EstimatorKind {
    /// The controller sees the measured state (and, in the default configuration, its own
    /// prediction-error current estimator runs).
    #[default]
    None,
    /// The generated EKF of the estimation spec ([`EkfNmpc`]).
    Ekf,
}

impl EstimatorKind {
    /// `none` or `ekf`.
    pub fn parse(s: &str) -> Result<Self, NmpcError> {
        match s {
            "none" => Ok(EstimatorKind::None),
            "ekf" => Ok(EstimatorKind::Ekf),
            _ => Err(NmpcError(format!(
                "unknown estimator `{s}`; expected `ekf` or `none`"
            ))),
        }
    }
}

/// A factory of controller `name` of `config` (parameters overridden as in
/// [`crate::nmpc::factory_with_params`]) behind the estimator `kind`, for measurements of
/// noise level `sigma`. The EKF needs a generated NMPC controller of the averaged model
/// (not the HOV-PID, not the beat configuration).
pub fn factory_with_estimator(
    name: &str,
    config: Config,
    params: &[(String, f64)],
    kind: EstimatorKind,
    sigma: f64,
) -> Result<ControllerFactory, NmpcError> {
    if kind == EstimatorKind::None {
        return crate::nmpc::factory_with_params(name, config, params);
    }
    if name == "hov-pid" || config == Config::Beat {
        return Err(NmpcError(
            "--estimator ekf: the EKF feeds a generated NMPC controller of the averaged model \
             (`--config default` or `paper`, not `hov-pid`)"
                .into(),
        ));
    }
    // The estimation spec's own params (its noise levels) go to the filter, the rest to the
    // controller.
    let names = <est::Model as Model<
        { est::NX },
        { est::NU },
        { est::NP },
        { est::NY },
        { est::NH },
    >>::PARAM_NAMES;
    let (filter, controller): (Vec<_>, Vec<_>) = params
        .iter()
        .cloned()
        .partition(|(n, _)| names.contains(&n.as_str()) && !n.ends_with("_T"));
    let mut filter_params = *Estimator::new().params();
    for (n, v) in &filter {
        if let Some(i) = names.iter().position(|m| m == n) {
            filter_params[i] = *v;
        }
    }
    let mut probe = Estimator::new();
    probe
        .set_params(&filter_params)
        .map_err(|e| NmpcError(format!("--param of the estimator: {e}")))?;
    GeneratedNmpc::with_params(name, config, &controller)?;
    let owned = name.to_owned();
    Ok(ControllerFactory::new(format!("{name}+ekf"), move || {
        match GeneratedNmpc::with_params(&owned, config, &controller) {
            Ok(c) => Box::new(EkfNmpc::new(c, sigma, &filter_params))
                as Box<dyn FeedbackController + Send>,
            // Unreachable: validated above; fall back to the baseline rather than panic.
            Err(_) => Box::new(crate::PidController::new()),
        }
    }))
}
