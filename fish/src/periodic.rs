//! The periodic tail-beat plant: model (3) driven by `α(t) = α0 + αA sin(ωα t)`.
//!
//! # From the controller's `(u1, u2)` to a tail beat
//!
//! The averaged model (4) is written in `u1 = αA²ωα²(1 − α0²/2 − αA²/8)` and
//! `u2 = ωα²αA²α0`. [`TailBeatMap`] inverts these with this rule:
//!
//! - the beat frequency is fixed, `ωα = 2π rad/s` (1 Hz, one beat per 1 s control period, so
//!   each held input acts over whole beats);
//! - the phase: the plant uses `α(t) = α0 + αA sin(ωα t + π/2)`, i.e. eq. (2) with its time
//!   origin a quarter beat earlier, so that `α̇ = 0` at every control instant. The body
//!   then starts, and every change of `(α0, αA)` happens, with the tail momentarily at rest.
//!   With `sin(ωα t)` from `t = 0` the tail would start at full speed and (3) — which has no
//!   `α̇` term — would leave the body with a mean sway velocity and yaw rate as large as
//!   their oscillation amplitudes (≈ 0.5 rad/s of yaw rate at full thrust), a start-up
//!   artefact rather than swimming. The price of the quarter-beat phase is a one-off shift of
//!   the mean heading by ≈ 0.76 ΔαA rad whenever the amplitude changes by ΔαA (≈ 0.09 rad
//!   when full thrust starts from rest), a rotation rather than a drift;
//! - with `P = αA²ωα²` the two equations give `α0 = u2 / P` and
//!   `g(P) = P − u2² / (2P) − P² / (8ωα²) − u1 = 0`. `g` is increasing on `(0, 4ωα²)` and
//!   changes sign there for every `u1 >= 0`, so the root is unique; it is found by bisection
//!   to machine precision (60 halvings); `u1 = u2 = 0` gives no beat (`αA = 0`);
//! - actuator limits: `|α0| <= √2 rad` and `αA <= 0.5 rad`. For `u1 >= 0` the inversion gives
//!   `α0² = 2(1 − αA²/8) − 2u1/P < 2`, so the bias limit never binds and every input of the
//!   paper's box is realised exactly, including the twist-braking inputs `u1 = 0, u2 ≠ 0` the
//!   paper's simulations use (`α0 → √2 rad` with a small amplitude: `(0, ±0.2)` needs
//!   `α0 = ±1.414 rad, αA = 0.060 rad`). The tail stays short of perpendicular over the whole
//!   box (`|α0| + αA <= 1.48 rad < π/2`, tested). The corner `u1 = 0.5, |u2| = 0.2` needs
//!   `α0 = 0.37 rad, αA = 0.117 rad`. If `αA` would exceed 0.5 rad it is clamped (this needs
//!   `u1` far above 0.5 and never happens with the paper's input box); a bias limit below √2
//!   (a field of [`TailBeatMap`]) gives steering priority: `α0` at the limit and
//!   `P = |u2| / α0max`, so `u2` is kept and the thrust is the least the tail can give with
//!   that side force. With a limit of 1.0 rad, for example, steering without thrust is not
//!   reachable, every `|u2|` brings a thrust of at least `≈ 0.5 |u2|`, and the fish cannot
//!   twist-brake; docs/faithful-limits.md 4.3 compares the closed loops under both limits.
//!
//! # Scaling of the tail forces
//!
//! Model (3) has no `K_force`/`K_moment`, while (4) has: (4) is the *scaled* average of (3)
//! (paper Sect. 2, ref. 29). Averaging (3) over one beat with the expansion the paper uses
//! gives the tail's mean surge force `K_t u1 / 2`, sway force `K_t u2 / 2` and yaw moment
//! `K_t r_bt u2 / 2`, while (4a)–(4c) have `K_force K_t u1 / 2`, `K_force K_t u2 / 2` and
//! `−K_moment K_t r_bt u2 / 2`. The paper does not say which part of (3) the scaling
//! belongs to; [`TailScaling`] has the two readings.
//!
//! **[`TailScaling::MeanOnly`], the default (`--plant periodic`).** The tail terms of (3) as
//! written, plus `K − 1` times their beat mean (`K_t u1/2`, `K_t u2/2`, `K_t r_bt u2/2`), so
//! the fish still beats its tail with the oscillation of (3) and the beat means are (4)'s.
//! This is the reading under which (4) *is* the plant's average, which is what the paper
//! states and what the scaled averaging of its ref. 29 is for (the scaling makes the averaged
//! model reproduce the periodic fish's mean motion): the steady beat means follow (4) (cruise
//! within 1 %, full-thrust turn within 10 %: pinned by the tests below;
//! `examples/identify_periodic` prints the numbers).
//!
//! **[`TailScaling::Whole`] (`--plant periodic-whole`).** The tail *force* terms of (3) times `K_force = 40` and the whole tail *moment*
//! term (the `r_bt` part and the `2L/3` part, whose mean is zero) times `−K_moment = 10`.
//! The beat-averaged forces still match (4) to second order in the tail angles, but the
//! within-beat oscillation is 40 and 10 times that of (3), and what averaging neglects
//! becomes large (measured in the tests and by [`crate::open_loop::compare_open_loop`]): the
//! sway force and yaw moment of the tail oscillate in opposite directions, so `vω` has a
//! negative mean that eats about 70 % of the mean thrust at `u1 = 0.5` (cruise 0.09 m/s
//! instead of 0.16 m/s); and the yaw rate oscillates by ≈ ±0.5 rad/s within a beat, so the
//! quadratic yaw damping acts on the mean yaw rate as a strong linear damping and steady
//! turns are ≈ 6 times slower than in (4). Averaging this plant does not give (4), so it is
//! kept as a stress test, not as the plant (4) describes; docs/faithful-limits.md 4.3 has
//! the closed loops on both.
//!
//! Integration: classical RK4 with the explicit time dependence of `α̈`, step
//! `h = T_beat / 200 = 0.005 s` ([`PeriodicPlant::STEPS_PER_BEAT`]), a small fraction of the
//! beat so that the within-beat oscillation of the tail terms is resolved.

use std::f64::consts::PI;

use crate::fish::clamp_input;
use crate::params::PlantParams;
use crate::plant::{Plant, WaterCurrent, body_dynamics, kinematics, rk4_step, step_count};

/// One tail beat `α(t) = α0 + αA sin(ωα t + φ0)`, eq. (2) with the phase `φ0` of
/// [`TailBeatMap::phase`].
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct TailBeat {
    /// Bias `α0` (rad).
    pub alpha0: f64,
    /// Amplitude `αA >= 0` (rad).
    pub amplitude: f64,
    /// Angular frequency `ωα` (rad/s).
    pub omega: f64,
    /// Phase `φ0` at `t = 0` (rad).
    pub phase: f64,
}

impl TailBeat {
    /// The averaged inputs this beat realises by the paper's formulas below (4):
    /// `[αA²ωα²(1 − α0²/2 − αA²/8), ωα²αA²α0]`.
    pub fn averaged_inputs(&self) -> [f64; 2] {
        let p = self.amplitude * self.amplitude * self.omega * self.omega;
        let a0 = self.alpha0;
        [
            p * (1.0 - 0.5 * a0 * a0 - self.amplitude * self.amplitude / 8.0),
            p * a0,
        ]
    }

    /// The tail angle and its second derivative at time `t`: `(α, α̈)`.
    pub fn angle_and_acceleration(&self, t: f64) -> (f64, f64) {
        let s = (self.omega * t + self.phase).sin();
        (
            self.alpha0 + self.amplitude * s,
            -self.amplitude * self.omega * self.omega * s,
        )
    }
}

/// The rule that maps `(u1, u2)` to a [`TailBeat`]; see the module docs.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct TailBeatMap {
    /// Fixed beat frequency `ωα` (rad/s).
    pub omega: f64,
    /// Actuator limit on the bias `|α0|` (rad).
    pub alpha0_max: f64,
    /// Actuator limit on the amplitude `αA` (rad).
    pub amplitude_max: f64,
    /// Phase `φ0` of the beat at `t = 0` (rad); see the module docs.
    pub phase: f64,
}

impl Default for TailBeatMap {
    fn default() -> Self {
        TailBeatMap {
            omega: 2.0 * PI,
            alpha0_max: std::f64::consts::SQRT_2,
            amplitude_max: 0.5,
            phase: 0.5 * PI,
        }
    }
}

impl TailBeatMap {
    /// The beat for the input `u` (first clamped to the paper's input box).
    pub fn beat(&self, u: [f64; 2]) -> TailBeat {
        let [u1, u2] = clamp_input(u);
        let w2 = self.omega * self.omega;
        if u1 == 0.0 && u2 == 0.0 {
            return TailBeat {
                alpha0: 0.0,
                amplitude: 0.0,
                omega: self.omega,
                phase: self.phase,
            };
        }
        let g = |p: f64| p - u2 * u2 / (2.0 * p) - p * p / (8.0 * w2) - u1;
        // g(0+) = −u1 − ∞·u2² < 0 (or −u1 <= 0), g(4ω²) = 2ω² − u2²/(8ω²) − u1 > 0.
        let (mut lo, mut hi) = (0.0_f64, 4.0 * w2);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            let gm = if mid > 0.0 { g(mid) } else { f64::NEG_INFINITY };
            if gm < 0.0 { lo = mid } else { hi = mid }
        }
        let mut p = 0.5 * (lo + hi);
        let mut alpha0 = u2 / p;
        if alpha0.abs() > self.alpha0_max {
            // Steering priority: keep u2, accept the least thrust that comes with it.
            alpha0 = self.alpha0_max.copysign(u2);
            p = u2.abs() / self.alpha0_max;
        }
        let mut amplitude = p.sqrt() / self.omega;
        if amplitude > self.amplitude_max {
            amplitude = self.amplitude_max;
        }
        TailBeat {
            alpha0,
            amplitude,
            omega: self.omega,
            phase: self.phase,
        }
    }
}

/// How [`PeriodicPlant`] scales the tail forces of (3) so that their beat means are those of
/// (4) (module docs, "Scaling of the tail forces"). Model (3) has no `K_force`/`K_moment`;
/// (4) is its *scaled* average, and the paper does not say which part of (3) the scaling
/// belongs to.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum TailScaling {
    /// The whole tail terms of (3) times `K_force` (forces) and `−K_moment` (moment): the
    /// within-beat oscillation is scaled with the mean (`--plant periodic-whole`, a stress
    /// test whose beat average is not (4); module docs).
    Whole,
    /// The tail terms of (3) as they are, plus `(K − 1)` times their beat mean to second
    /// order (`K_t u1/2`, `K_t u2/2`, `K_t r_bt u2/2` with the beat's `u1`, `u2`): the
    /// oscillation is that of (3), the mean that of (4) (`--plant periodic`).
    #[default]
    MeanOnly,
}

/// The periodic model (3), with the tail forces scaled to match (4) (module docs), driven by
/// the beat [`TailBeatMap::beat`] of the held input, integrated with RK4 at
/// [`PeriodicPlant::STEPS_PER_BEAT`] steps per beat.
#[derive(Clone, Debug)]
pub struct PeriodicPlant {
    x: [f64; 6],
    t: f64,
    map: TailBeatMap,
    beat: TailBeat,
    current: WaterCurrent,
    scaling: TailScaling,
    params: PlantParams,
}

impl PeriodicPlant {
    /// RK4 steps per beat period (200, i.e. `h = 0.005 s` at 1 Hz).
    pub const STEPS_PER_BEAT: f64 = 200.0;

    /// A plant at rest at the origin with the default [`TailBeatMap`] and
    /// [`TailScaling::MeanOnly`], no current.
    pub fn new() -> Self {
        PeriodicPlant {
            x: [0.0; 6],
            t: 0.0,
            map: TailBeatMap::default(),
            beat: TailBeat {
                omega: TailBeatMap::default().omega,
                ..TailBeat::default()
            },
            current: WaterCurrent::default(),
            scaling: TailScaling::MeanOnly,
            params: PlantParams::TABLE1,
        }
    }

    /// The same plant with other physical parameters (Table 1 by default).
    pub fn with_params(mut self, params: PlantParams) -> Self {
        self.params = params;
        self
    }

    /// The same plant with another [`TailScaling`].
    pub fn with_scaling(mut self, scaling: TailScaling) -> Self {
        self.scaling = scaling;
        self
    }

    /// The tail-force scaling.
    pub fn scaling(&self) -> TailScaling {
        self.scaling
    }

    /// The same plant with a constant water current.
    pub fn with_current(mut self, current: WaterCurrent) -> Self {
        self.current = current;
        self
    }

    /// The same plant with another input-to-beat rule.
    pub fn with_map(mut self, map: TailBeatMap) -> Self {
        self.map = map;
        self
    }

    /// The input-to-beat rule.
    pub fn map(&self) -> &TailBeatMap {
        &self.map
    }

    /// The beat applied during the last `advance`.
    pub fn beat(&self) -> TailBeat {
        self.beat
    }

    /// The integration step (s).
    pub fn step(&self) -> f64 {
        2.0 * PI / self.map.omega / Self::STEPS_PER_BEAT
    }

    /// The right-hand side of (1) + scaled (3) at time `t` for the beat `beat`, with the
    /// default [`TailScaling::MeanOnly`].
    pub fn rhs(t: f64, x: &[f64; 6], beat: &TailBeat, current: WaterCurrent) -> [f64; 6] {
        Self::rhs_scaled(t, x, beat, current, TailScaling::MeanOnly)
    }

    /// The right-hand side of (1) + (3) with Table 1 and the tail forces scaled by
    /// `scaling`.
    pub fn rhs_scaled(
        t: f64,
        x: &[f64; 6],
        beat: &TailBeat,
        current: WaterCurrent,
        scaling: TailScaling,
    ) -> [f64; 6] {
        Self::rhs_with(&PlantParams::TABLE1, t, x, beat, current, scaling)
    }

    /// The right-hand side of (1) + (3) with the parameters `p` and the tail forces scaled
    /// by `scaling`.
    pub fn rhs_with(
        p: &PlantParams,
        t: f64,
        x: &[f64; 6],
        beat: &TailBeat,
        current: WaterCurrent,
        scaling: TailScaling,
    ) -> [f64; 6] {
        let [xd, yd, psid] = kinematics(x, current);
        let [ud, vd, wd] = body_dynamics(x, p);
        let (alpha, alpha_dd) = beat.angle_and_acceleration(t);
        let (sa, ca) = alpha.sin_cos();
        let (m_x, m_y, lambda_z) = (p.m_x(), p.m_y(), p.lambda_z());
        let moment_scale = -p.k_moment;
        // The unscaled tail terms of (3).
        let fu = -p.k_t / m_x * alpha_dd * sa;
        let fv = p.k_t / m_y * alpha_dd * ca;
        let fw =
            -p.k_t / lambda_z * (-p.r_bt * alpha_dd * ca + 2.0 / 3.0 * p.tail_length * alpha_dd);
        let [tu, tv, tw] = match scaling {
            TailScaling::Whole => [p.k_force * fu, p.k_force * fv, moment_scale * fw],
            TailScaling::MeanOnly => {
                let [u1, u2] = beat.averaged_inputs();
                [
                    fu + (p.k_force - 1.0) * p.k_t * u1 / (2.0 * m_x),
                    fv + (p.k_force - 1.0) * p.k_t * u2 / (2.0 * m_y),
                    fw + (moment_scale - 1.0) * p.k_t * p.r_bt * u2 / (2.0 * lambda_z),
                ]
            }
        };
        [xd, yd, psid, ud + tu, vd + tv, wd + tw]
    }
}

impl Default for PeriodicPlant {
    fn default() -> Self {
        Self::new()
    }
}

impl Plant for PeriodicPlant {
    fn name(&self) -> &str {
        match self.scaling {
            TailScaling::MeanOnly => "periodic",
            TailScaling::Whole => "periodic-whole",
        }
    }

    fn state(&self) -> [f64; 6] {
        self.x
    }

    fn time(&self) -> f64 {
        self.t
    }

    fn reset(&mut self, state: [f64; 6]) {
        self.x = state;
        self.t = 0.0;
        self.beat = TailBeat {
            omega: self.map.omega,
            ..TailBeat::default()
        };
    }

    fn advance(&mut self, u: [f64; 2], duration: f64) {
        self.beat = self.map.beat(u);
        let n = step_count(duration, self.step());
        if n == 0 {
            return;
        }
        let h = duration / n as f64;
        let (beat, current, scaling, params) = (self.beat, self.current, self.scaling, self.params);
        for _ in 0..n {
            self.x = rk4_step(
                |t, x| Self::rhs_with(&params, t, x, &beat, current, scaling),
                self.t,
                &self.x,
                h,
            );
            self.t += h;
        }
    }

    fn ground_velocity(&self) -> [f64; 2] {
        let [xd, yd, _] = kinematics(&self.x, self.current);
        [xd, yd]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fish::{K_FORCE, K_T, M_X};

    #[test]
    fn map_inverts_the_paper_formulas_where_reachable() {
        let map = TailBeatMap::default();
        for &u in &[
            [0.5, 0.2],
            [0.5, -0.2],
            [0.3, 0.05],
            [0.1, 0.0],
            [0.5, 0.0],
            [0.2, -0.1],
            [1e-4, 0.0],
        ] {
            let b = map.beat(u);
            let back = b.averaged_inputs();
            assert!(
                (back[0] - u[0]).abs() < 1e-12 && (back[1] - u[1]).abs() < 1e-12,
                "u {u:?} → {b:?} → {back:?}"
            );
            assert!(b.alpha0.abs() <= map.alpha0_max && b.amplitude <= map.amplitude_max);
        }
        let corner = map.beat([0.5, 0.2]);
        assert!(corner.alpha0 < 0.4 && corner.amplitude < 0.12, "{corner:?}");
    }

    #[test]
    fn map_realises_the_whole_input_box_with_the_tail_short_of_perpendicular() {
        let map = TailBeatMap::default();
        assert_eq!(map.beat([0.0, 0.0]).amplitude, 0.0);
        let mut widest: f64 = 0.0;
        for i in 0..=50 {
            for j in -40..=40 {
                let u = [0.5 * f64::from(i) / 50.0, 0.2 * f64::from(j) / 40.0];
                if u == [0.0, 0.0] {
                    continue;
                }
                let b = map.beat(u);
                let back = b.averaged_inputs();
                assert!(
                    (back[0] - u[0]).abs() < 1e-12 && (back[1] - u[1]).abs() < 1e-12,
                    "u {u:?} → {b:?} → {back:?}"
                );
                widest = widest.max(b.alpha0.abs() + b.amplitude);
            }
        }
        assert!(widest < 1.48, "widest tail angle {widest} rad");
        // Twist-braking: full steering without thrust.
        let b = map.beat([0.0, 0.2]);
        assert!(
            (b.alpha0 - 1.414).abs() < 1e-3 && (b.amplitude - 0.060).abs() < 1e-3,
            "{b:?}"
        );
    }

    #[test]
    fn map_with_a_bias_limit_gives_steering_priority() {
        let map = TailBeatMap {
            alpha0_max: 1.0,
            ..TailBeatMap::default()
        };
        // Steering without thrust is not reachable: u2 is kept, thrust is the least possible.
        let b = map.beat([0.0, 0.2]);
        let back = b.averaged_inputs();
        assert_eq!(b.alpha0, 1.0);
        assert!((back[1] - 0.2).abs() < 1e-12, "{back:?}");
        assert!(
            back[0] > 0.09 && back[0] < 0.11,
            "least thrust with |u2| = 0.2: {}",
            back[0]
        );
    }

    #[test]
    fn rest_stays_at_rest_without_beat() {
        for scaling in [TailScaling::MeanOnly, TailScaling::Whole] {
            let mut p = PeriodicPlant::new().with_scaling(scaling);
            p.advance([0.0, 0.0], 10.0);
            assert_eq!(p.state(), [0.0; 6], "{scaling:?}");
            assert!((p.time() - 10.0).abs() < 1e-9);
        }
    }

    #[test]
    fn beat_averaged_tail_forces_match_the_averaged_model() {
        // At the zero state the right-hand side is the tail term alone; its mean over one beat
        // must be (4)'s input term, up to the Taylor error of the paper's u1/u2 formulas
        // (sin α0 vs α0: 2.3 % at the corner α0 = 0.37 rad).
        let map = TailBeatMap::default();
        for &u in &[[0.5, 0.0], [0.3, 0.05], [0.5, -0.2], [0.1, 0.02]] {
            let beat = map.beat(u);
            let n = 2000;
            // [surge whole, surge mean-only, sway whole, sway mean-only, yaw whole, yaw mean-only]
            let mut mean = [0.0; 6];
            for k in 0..n {
                let t = (f64::from(k) + 0.5) / f64::from(n) * 2.0 * PI / beat.omega;
                for (j, scaling) in [TailScaling::Whole, TailScaling::MeanOnly]
                    .into_iter()
                    .enumerate()
                {
                    let f = PeriodicPlant::rhs_scaled(
                        t,
                        &[0.0; 6],
                        &beat,
                        WaterCurrent::default(),
                        scaling,
                    );
                    for i in 0..3 {
                        mean[2 * i + j] += f[3 + i] / f64::from(n);
                    }
                }
            }
            let avg = crate::plant::AveragedPlant::rhs(&[0.0; 6], u, WaterCurrent::default());
            for i in 0..3 {
                let tol = 0.03 * avg[3 + i].abs() + 1e-9;
                for (j, name) in ["whole", "mean-only"].iter().enumerate() {
                    assert!(
                        (mean[2 * i + j] - avg[3 + i]).abs() <= tol,
                        "u {u:?}, component {}, {name}: beat mean {} vs (4) {}",
                        3 + i,
                        mean[2 * i + j],
                        avg[3 + i]
                    );
                }
            }
        }
    }

    #[test]
    fn mean_only_scaling_moves_like_the_averaged_model() {
        // With only the beat means scaled, the oscillation is that of (3) (40 and 10 times
        // smaller than with `Whole`), and the steady beat means follow (4): cruise within 1 %,
        // the full-thrust turn within 10 % (the within-beat effects averaging neglects), where
        // `Whole` is several times slower (`examples/identify_periodic` prints the numbers).
        let steady = |p: &mut dyn Plant, u: [f64; 2]| {
            p.reset([0.0; 6]);
            p.advance(u, 60.0);
            let s0 = p.state();
            let mut um = 0.0;
            for _ in 0..400 {
                p.advance(u, 0.05);
                um += p.state()[3] / 400.0;
            }
            ((p.state()[2] - s0[2]) / 20.0, um)
        };
        let mean_only = || PeriodicPlant::new().with_scaling(TailScaling::MeanOnly);
        let (_, cruise) = steady(&mut mean_only(), [0.5, 0.0]);
        let (_, cruise_avg) = steady(&mut crate::plant::AveragedPlant::new(), [0.5, 0.0]);
        assert!(
            (cruise - cruise_avg).abs() < 0.01 * cruise_avg,
            "{cruise} vs {cruise_avg}"
        );
        let (turn, _) = steady(&mut mean_only(), [0.5, 0.2]);
        let (turn_avg, _) = steady(&mut crate::plant::AveragedPlant::new(), [0.5, 0.2]);
        assert!(
            turn < 0.0 && (turn - turn_avg).abs() < 0.1 * turn_avg.abs(),
            "{turn} vs {turn_avg}"
        );
        let (turn_whole, _) = steady(
            &mut PeriodicPlant::new().with_scaling(TailScaling::Whole),
            [0.5, 0.2],
        );
        assert!(turn_whole.abs() < 0.2 * turn_avg.abs(), "{turn_whole}");
    }

    #[test]
    fn cruise_is_slowed_by_the_mean_of_v_omega() {
        // Straight cruise (α0 = 0): the tail's sway force and yaw moment oscillate in
        // opposite directions, so v·ω has a negative mean that (4a) neglects. In the
        // periodic steady state the mean of u̇ is zero: thrust + mean(vω) = drag. This is the
        // whole-scaled plant: its oscillation is 40 times that of (3).
        let mut p = PeriodicPlant::new().with_scaling(TailScaling::Whole);
        p.advance([0.5, 0.0], 60.0);
        let (mut u_mean, mut vw, mut drag) = (0.0, 0.0, 0.0);
        let n = 400;
        for _ in 0..n {
            p.advance([0.5, 0.0], 0.005);
            let s = p.state();
            u_mean += s[3] / f64::from(n);
            vw += s[4] * s[5] / f64::from(n);
            drag += crate::fish::K_X / M_X * s[3].abs() * s[3] / f64::from(n);
        }
        let averaged = (K_FORCE * K_T * 0.5 / (2.0 * crate::fish::K_X)).sqrt();
        let thrust = K_FORCE * K_T / (2.0 * M_X) * 0.5;
        println!(
            "cruise u1 = 0.5: periodic mean u {u_mean:.4} m/s, averaged {averaged:.4} m/s; thrust {thrust:.5}, mean vω {vw:.5}, drag {drag:.5}"
        );
        assert!(
            vw < -0.3 * thrust,
            "mean vω = {vw} should take a large share of the thrust {thrust}"
        );
        assert!(
            (thrust + vw - drag).abs() < 0.05 * thrust,
            "steady balance: {thrust} + {vw} vs {drag}"
        );
        assert!(
            u_mean > 0.3 * averaged && u_mean < averaged,
            "{u_mean} vs {averaged}"
        );
    }

    #[test]
    fn steady_turn_has_the_averaged_sign_and_is_symmetric() {
        // u2 > 0 turns clockwise in (4c); the whole-scaled plant must agree in sign and be mirror
        // symmetric once the start-up transient (a one-off heading offset) is over. It turns
        // several times slower: the yaw damping K_τ|ω|ω acts on the within-beat yaw
        // oscillation and so damps the mean yaw rate linearly and strongly.
        let rate = |u: [f64; 2]| {
            let mut p = PeriodicPlant::new().with_scaling(TailScaling::Whole);
            p.advance(u, 5.0);
            let psi0 = p.state()[2];
            p.advance(u, 25.0);
            (p.state()[2] - psi0) / 25.0
        };
        let mut a = crate::plant::AveragedPlant::new();
        a.advance([0.5, 0.2], 30.0);
        let averaged_rate = a.state()[5];
        let (cw, ccw) = (rate([0.5, 0.2]), rate([0.5, -0.2]));
        println!(
            "steady turn at u = (0.5, ±0.2): periodic {cw:.4} / {ccw:.4} rad/s, averaged {averaged_rate:.4} rad/s"
        );
        assert!(cw < 0.0 && ccw > 0.0, "{cw} {ccw}");
        assert!(
            (cw + ccw).abs() < 0.05 * ccw,
            "mirror symmetric: {cw} vs {ccw}"
        );
        assert!(
            cw.abs() < averaged_rate.abs(),
            "{cw} vs averaged {averaged_rate}"
        );
    }
}
