//! Plant-side faults of a closed-loop run, independent of the controller's spec: what the real
//! fish and its sensors do that the controller's model does not know about.
//!
//! - **Parameter mismatch**: the plant's Table 1 values differ from the spec's: absolute
//!   overrides ([`Faults::plant_params`], `--plant-param K_x=2.4`) and then a relative
//!   perturbation of every value ([`Faults::mismatch`], `--plant-mismatch 0.2` for ±20 %),
//!   each value scaled by its own `1 + δ`, `δ` uniform in `[−mismatch, mismatch]`, drawn from
//!   the run's seed.
//! - **Measurement noise** ([`Faults::noise_sigma`]): Gaussian, standard deviation `σ` on `X`,
//!   `Y` (m) and `ψ` (rad), `σ / 10` on `u`, `v`, `ω`.
//! - **Measurement delay** ([`Faults::delay_s`]): the controller sees the state of `delay_s`
//!   seconds ago (the plant is sampled every [`FINE_SAMPLE_S`]; the delay is rounded up to
//!   that grid; before the first delayed sample exists the sensor reports the start state).
//! - **Actuator saturation** ([`Faults::actuator_limit`]): the plant's actuator delivers at
//!   most this fraction of the spec's input bounds (`u1 ≤ f·0.5`, `|u2| ≤ f·0.2`).
//! - **Dropped measurements** ([`Faults::drop_rate`]): each measurement after the first is
//!   lost with this probability, and the embedder passes the last one again.
//!
//! The order along the sensor path is: true state → delay → noise → drop. Every random draw
//! comes from the run's seed, one independent ChaCha8 stream per fault, so a
//! run is reproducible from its seed alone.

use std::collections::VecDeque;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::closed_loop::FINE_SAMPLE_S;
use crate::fish::{U1_MAX, U2_MAX};
use crate::params::{ParamError, PlantParams};

/// ChaCha8 stream of the measurement noise (stream 0, so a noisy run draws what it always drew).
const NOISE_STREAM: u64 = 0;
/// ChaCha8 stream of the dropped measurements.
const DROP_STREAM: u64 = 1;
/// ChaCha8 stream of the parameter mismatch.
const MISMATCH_STREAM: u64 = 2;

/// Largest relative parameter mismatch.
pub const MAX_MISMATCH: f64 = 0.9;
/// Largest measurement-noise standard deviation (m).
pub const MAX_NOISE: f64 = 10.0;
/// Largest measurement delay (s).
pub const MAX_DELAY_S: f64 = 60.0;

/// The plant-side faults of a run (module docs); [`Faults::default`] is none.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Faults {
    /// Absolute plant-parameter values `(name, value)` ([`crate::params::PARAM_NAMES`]),
    /// applied before [`Faults::mismatch`].
    pub plant_params: Vec<(String, f64)>,
    /// Relative mismatch of every plant parameter, in `[0, 0.9]` (0.2: ±20 %).
    pub mismatch: f64,
    /// Measurement-noise standard deviation on the position (m) and heading (rad), in
    /// `[0, 10]`; the velocities get a tenth.
    pub noise_sigma: f64,
    /// Measurement delay (s), in `[0, 60]`.
    pub delay_s: f64,
    /// Fraction of the spec's input bounds the actuator delivers, in `(0, 1]` (1: no
    /// saturation).
    pub actuator_limit: f64,
    /// Probability that a measurement is lost (the last one is passed again), in `[0, 1)`.
    pub drop_rate: f64,
}

impl Default for Faults {
    fn default() -> Self {
        Faults {
            plant_params: Vec::new(),
            mismatch: 0.0,
            noise_sigma: 0.0,
            delay_s: 0.0,
            actuator_limit: 1.0,
            drop_rate: 0.0,
        }
    }
}

impl Faults {
    /// Only measurement noise of standard deviation `sigma`.
    pub fn noise(sigma: f64) -> Self {
        Faults {
            noise_sigma: sigma,
            ..Faults::default()
        }
    }

    /// Whether this is no fault at all.
    pub fn is_none(&self) -> bool {
        *self == Faults::default()
    }

    /// Whether the plant's parameters differ from Table 1.
    pub fn changes_plant(&self) -> bool {
        !self.plant_params.is_empty() || self.mismatch > 0.0
    }

    /// Checks every field against its range, and the parameter names and values.
    pub fn validate(&self) -> Result<(), ParamError> {
        let check = |ok: bool, what: &str| {
            if ok {
                Ok(())
            } else {
                Err(ParamError(what.to_owned()))
            }
        };
        check(
            (0.0..=MAX_MISMATCH).contains(&self.mismatch),
            "plant mismatch must be in [0, 0.9]",
        )?;
        check(
            (0.0..=MAX_NOISE).contains(&self.noise_sigma),
            "measurement noise must be in [0, 10] m",
        )?;
        check(
            (0.0..=MAX_DELAY_S).contains(&self.delay_s),
            "measurement delay must be in [0, 60] s",
        )?;
        check(
            self.actuator_limit > 0.0 && self.actuator_limit <= 1.0,
            "actuator limit must be in (0, 1]",
        )?;
        check(
            (0.0..1.0).contains(&self.drop_rate),
            "drop rate must be in [0, 1)",
        )?;
        let mut p = PlantParams::TABLE1;
        for (name, value) in &self.plant_params {
            p.set(name, *value)?;
        }
        Ok(())
    }

    /// The plant's parameters for a run with `seed`: Table 1 with the overrides, then the
    /// relative mismatch drawn from the seed's mismatch stream.
    pub fn plant_params(&self, seed: u64) -> Result<PlantParams, ParamError> {
        let mut p = PlantParams::TABLE1;
        for (name, value) in &self.plant_params {
            p.set(name, *value)?;
        }
        if self.mismatch > 0.0 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            rng.set_stream(MISMATCH_STREAM);
            p = p.perturbed(self.mismatch, &mut rng);
        }
        Ok(p)
    }

    /// The input the plant's actuator delivers for the (already clamped) input `u`.
    pub fn saturate(&self, u: [f64; 2]) -> [f64; 2] {
        if self.actuator_limit >= 1.0 {
            return u;
        }
        let (u1_max, u2_max) = (self.actuator_limit * U1_MAX, self.actuator_limit * U2_MAX);
        [u[0].min(u1_max), u[1].clamp(-u2_max, u2_max)]
    }
}

/// The sensor path of a run: delay, noise and drops of [`Faults`], from one seed.
pub(crate) struct Sensor {
    noise_sigma: f64,
    delay_s: f64,
    drop_rate: f64,
    noise_rng: ChaCha8Rng,
    drop_rng: ChaCha8Rng,
    /// Plant samples `(t, state)` still needed for the delay, oldest first.
    history: VecDeque<(f64, [f64; 6])>,
    /// The last measurement the controller was given.
    last: Option<[f64; 6]>,
    /// Measurements lost so far.
    pub(crate) dropped: usize,
}

impl Sensor {
    pub(crate) fn new(faults: &Faults, seed: u64) -> Self {
        let mut noise_rng = ChaCha8Rng::seed_from_u64(seed);
        noise_rng.set_stream(NOISE_STREAM);
        let mut drop_rng = ChaCha8Rng::seed_from_u64(seed);
        drop_rng.set_stream(DROP_STREAM);
        Sensor {
            noise_sigma: faults.noise_sigma,
            delay_s: faults.delay_s,
            drop_rate: faults.drop_rate,
            noise_rng,
            drop_rng,
            history: VecDeque::new(),
            last: None,
            dropped: 0,
        }
    }

    /// Records the plant's state at time `t` (every fine sample and the start).
    pub(crate) fn record(&mut self, t: f64, state: [f64; 6]) {
        if self.delay_s <= 0.0 {
            return;
        }
        self.history.push_back((t, state));
        // Keep one sample at or before the oldest time a later measurement can ask for.
        let horizon = t - self.delay_s;
        while self.history.len() > 1 && self.history.get(1).is_some_and(|s| s.0 <= horizon) {
            self.history.pop_front();
        }
    }

    /// The measurement at control instant `t`, with the plant's true state `state`.
    pub(crate) fn measure(&mut self, t: f64, state: [f64; 6]) -> [f64; 6] {
        if let Some(last) = self.last
            && self.drop_rate > 0.0
            && self.drop_rng.random::<f64>() < self.drop_rate
        {
            self.dropped += 1;
            return last;
        }
        let seen = if self.delay_s > 0.0 {
            // The newest sample at least `delay_s` old (to the sample grid's rounding).
            let wanted = t - self.delay_s + 1e-9 * FINE_SAMPLE_S;
            self.history
                .iter()
                .rev()
                .find(|s| s.0 <= wanted)
                .or(self.history.front())
                .map_or(state, |s| s.1)
        } else {
            state
        };
        let measured = self.add_noise(seen);
        self.last = Some(measured);
        measured
    }

    /// A standard normal sample (Box–Muller).
    fn gaussian(&mut self) -> f64 {
        let u1: f64 = 1.0 - self.noise_rng.random::<f64>(); // (0, 1]
        let u2: f64 = self.noise_rng.random::<f64>();
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }

    fn add_noise(&mut self, x: [f64; 6]) -> [f64; 6] {
        if self.noise_sigma <= 0.0 {
            return x;
        }
        let s = self.noise_sigma;
        let scale = [s, s, s, 0.1 * s, 0.1 * s, 0.1 * s];
        std::array::from_fn(|i| x[i] + scale[i] * self.gaussian())
    }
}

/// A well-mixed 64-bit seed of case `index` of a sweep with seed `seed` (SplitMix64 of both):
/// a case's random draws depend on the sweep's seed and the case's index only, never on how
/// many cases run or how they are sharded.
pub fn case_seed(seed: u64, index: u64) -> u64 {
    fn mix(mut z: u64) -> u64 {
        z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    mix(seed ^ mix(index))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_is_no_fault_and_valid() {
        let f = Faults::default();
        assert!(f.is_none());
        f.validate().unwrap();
        assert_eq!(f.plant_params(3).unwrap(), PlantParams::TABLE1);
        assert_eq!(f.saturate([0.5, -0.2]), [0.5, -0.2]);
    }

    #[test]
    fn ranges_are_checked() {
        for f in [
            Faults {
                mismatch: 1.0,
                ..Faults::default()
            },
            Faults {
                noise_sigma: f64::NAN,
                ..Faults::default()
            },
            Faults {
                delay_s: f64::INFINITY,
                ..Faults::default()
            },
            Faults {
                actuator_limit: 0.0,
                ..Faults::default()
            },
            Faults {
                drop_rate: 1.0,
                ..Faults::default()
            },
            Faults {
                plant_params: vec![("K_x".into(), -2.0)],
                ..Faults::default()
            },
        ] {
            assert!(f.validate().is_err(), "{f:?}");
        }
    }

    #[test]
    fn saturation_scales_the_bounds() {
        let f = Faults {
            actuator_limit: 0.5,
            ..Faults::default()
        };
        assert_eq!(f.saturate([0.5, -0.2]), [0.25, -0.1]);
        assert_eq!(f.saturate([0.1, 0.05]), [0.1, 0.05]);
    }

    #[test]
    fn delay_reports_the_old_state_and_drops_repeat_the_last() {
        let faults = Faults {
            delay_s: 1.0,
            ..Faults::default()
        };
        let mut s = Sensor::new(&faults, 1);
        let state = |t: f64| [t, 0.0, 0.0, 0.0, 0.0, 0.0];
        s.record(0.0, state(0.0));
        assert_eq!(
            s.measure(0.0, state(0.0))[0],
            0.0,
            "start state before any delay"
        );
        for k in 1..=30 {
            let t = f64::from(k) * FINE_SAMPLE_S;
            s.record(t, state(t));
        }
        let m = s.measure(3.0, state(3.0));
        assert!((m[0] - 2.0).abs() < 1e-9, "{m:?}");
        assert!(s.history.len() <= 12, "pruned: {}", s.history.len());

        let faults = Faults {
            drop_rate: 0.5,
            noise_sigma: 0.1,
            ..Faults::default()
        };
        let seed = 7;
        let mut s = Sensor::new(&faults, seed);
        let first = s.measure(0.0, state(0.0));
        let mut repeats = 0;
        let mut prev = first;
        for k in 1..200 {
            let m = s.measure(f64::from(k), state(f64::from(k)));
            if m == prev {
                repeats += 1;
            }
            prev = m;
        }
        assert_eq!(repeats, s.dropped, "seed {seed}");
        assert!(
            (70..130).contains(&repeats),
            "seed {seed}: {repeats} of 199 dropped"
        );
    }

    #[test]
    fn case_seeds_depend_on_seed_and_index_only() {
        assert_eq!(case_seed(1, 5), case_seed(1, 5));
        assert_ne!(case_seed(1, 5), case_seed(1, 6));
        assert_ne!(case_seed(1, 5), case_seed(2, 4));
    }
}
