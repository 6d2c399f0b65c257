//! The water-current estimator of the default configuration (offset-free MPC).
//!
//! After each control step it remembers the model's prediction of the position one period
//! ahead; at the next step the prediction error of the position, divided by the period, is a
//! measurement of the unmodelled world-frame drift, and the estimate moves toward it by
//! [`CURRENT_GAIN`], clamped to [`CURRENT_MAX`]. The closed loop writes the estimate to the
//! spec's `c_X`, `c_Y` parameters, which the default spec adds to its kinematics; specs without
//! them (the paper spec) get no estimator.

/// Gain of the current estimator (per control period).
pub const CURRENT_GAIN: f64 = 0.5;
/// Largest current the estimator reports (m/s).
pub const CURRENT_MAX: f64 = 0.1;

/// The estimator's state: the estimate and the last prediction of the position.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CurrentEstimator {
    estimate: [f64; 2],
    predicted: Option<[f64; 2]>,
}

impl CurrentEstimator {
    /// The current estimate `[c_X, c_Y]` (m/s); zero until the first update.
    pub fn estimate(&self) -> [f64; 2] {
        self.estimate
    }

    /// Updates the estimate from the measured state `x` (`[X, Y, …]`) and returns it, or
    /// `None` (estimate unchanged) without a prediction from the previous step or with a
    /// non-finite position.
    pub fn measure(&mut self, x: &[f64; 6]) -> Option<[f64; 2]> {
        let p = self.predicted?;
        if !(x[0].is_finite() && x[1].is_finite()) {
            return None;
        }
        // One control period is the model's dt (1 s): the error is a velocity.
        for (i, c) in self.estimate.iter_mut().enumerate() {
            *c = (*c + CURRENT_GAIN * (x[i] - p[i])).clamp(-CURRENT_MAX, CURRENT_MAX);
        }
        Some(self.estimate)
    }

    /// Remembers the position of the model's predicted state one period ahead (`None`: the
    /// last solve predicted nothing, and the next measurement is skipped).
    pub fn predict(&mut self, next: Option<[f64; 6]>) {
        self.predicted = next.map(|s| [s[0], s[1]]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_estimate_follows_the_prediction_error_and_is_clamped() {
        let mut e = CurrentEstimator::default();
        assert_eq!(e.measure(&[1.0; 6]), None, "no prediction yet");
        e.predict(Some([0.0, 0.0, 0.0, 0.0, 0.0, 0.0]));
        // Position 0.02 m ahead in X, 0.4 m behind in Y of the prediction.
        let c = e.measure(&[0.02, -0.4, 0.0, 0.0, 0.0, 0.0]);
        assert_eq!(c, Some([CURRENT_GAIN * 0.02, -CURRENT_MAX]));
        assert_eq!(e.estimate(), c.unwrap());
        e.predict(None);
        assert_eq!(
            e.measure(&[0.0; 6]),
            None,
            "the last solve predicted nothing"
        );
        e.predict(Some([0.0; 6]));
        assert_eq!(e.measure(&[f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0]), None);
    }
}
