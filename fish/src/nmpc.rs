//! The NMPC controllers as [`FeedbackController`]s: the generated fast controllers
//! (`tsov_generated::robotic_fish`) and, for differential closed loops, the reference solver
//! driven by the spec interpreter.
//!
//! A *configuration* names a problem formulation: `paper` is the paper-faithful problem (the
//! spec `fish/specs/robotic_fish.nmpc`, kept as the paper states it for comparison); `default`
//! is what a user gets without asking: the TSOV controller of
//! `fish/specs/robotic_fish_default.nmpc` (docs/faithful-limits.md), with the paper's
//! baselines (`hov`, `vov`, `pe`, `pcpe`) unchanged from the paper spec, since the default
//! spec redefines only TSOV.

use std::fmt;
use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::Serialize;
use tsov_generated::robotic_fish as fish;
use tsov_generated::robotic_fish_beat as fish_beat;
use tsov_generated::robotic_fish_default as fish_default;
use tsov_reference::{ReferenceSettings, ReferenceStatus};
use tsov_runtime::{DynController, StepError, StepInfo};

use crate::closed_loop::{ControlDecision, FeedbackController};
use crate::estimator::CurrentEstimator;
use crate::experiments::ControllerFactory;
use tsov_reference::spec_ocp::SpecOcp;

/// The generated paper-faithful fish controller.
pub type FishController = fish::Controller;

/// The generated default-configuration fish controller (`robotic_fish_default.nmpc`).
pub type DefaultFishController = fish_default::Controller;

/// The generated beat-configuration fish controller (`robotic_fish_beat.nmpc`: the default
/// cost on the periodic tail-beat model, state of 7 with the beat phase last).
pub type BeatFishController = fish_beat::Controller;

/// Controllers of the default and beat specs (the others come from the paper spec).
pub const DEFAULT_SPEC_CONTROLLERS: [&str; 2] = ["tsov", "tsov_pose"];

/// The beat phase `theta` of a spec whose state is the fish's six followed by the tail-beat
/// phase (`robotic_fish_beat.nmpc`) at plant time `t`: the periodic plant's beat runs as
/// `alpha0 + alphaA sin(omega t + phase)` ([`crate::periodic::TailBeatMap`]), so this is
/// `omega t + phase`, reduced to `[0, 2 pi)` (the model uses `sin(theta)` only).
pub fn beat_phase(t: f64) -> f64 {
    let map = crate::periodic::TailBeatMap::default();
    (map.omega * t + map.phase).rem_euclid(2.0 * std::f64::consts::PI)
}

/// The paper's averaged inputs `(u1, u2)` of the beat spec's inputs `(s, b)`
/// (`robotic_fish_beat.nmpc`: `s = alpha_A omega_a`, `alpha_0 = b g(s)`), by the paper's
/// definitions below (4): `u1 = s^2 (1 - alpha_0^2/2 - s^2/(8 omega_a^2))`,
/// `u2 = s^2 alpha_0`. The periodic plant inverts them back to the same beat
/// ([`crate::periodic::TailBeatMap::beat`]).
pub fn beat_inputs(w: [f64; 2]) -> [f64; 2] {
    let [s, b] = w;
    let omega = crate::periodic::TailBeatMap::default().omega;
    let s2 = s * s;
    let g = 1.0
        / ((1.0_f64 / 1.41).powi(8) + (5.0 * s2).powi(8))
            .sqrt()
            .sqrt()
            .sqrt();
    let alpha0 = b * g;
    [
        s2 * (1.0 - 0.5 * alpha0 * alpha0 - s2 / (8.0 * omega * omega)),
        s2 * alpha0,
    ]
}

/// The multi-start seeds of the beat controller, `(s, b)` held over every move: thrust
/// straight, and the twist-braking beats to either side.
const BEAT_SEEDS: [[f64; 2]; 3] = [[0.5, 0.0], [0.3, 1.0], [0.3, -1.0]];

/// Below this beat `s` on the first move the warm-started solution is near "no beat", where
/// the cost is flat to first order in `s`, and the seeds are tried.
const BEAT_STUCK: f64 = 0.05;

/// Whether the spec's state is the fish's six followed by the tail-beat phase `theta`.
fn has_beat_phase(names: &[&str]) -> bool {
    names.len() == 7 && names.last() == Some(&"theta")
}

/// Whether the spec's inputs are the beat `(s, b)` instead of the paper's `(u1, u2)`.
fn has_beat_inputs(names: &[&str]) -> bool {
    names == ["s", "b"]
}

/// One control period of a generated fish controller in the closed loop from the measured
/// state `x` at plant time `t` (s), whatever its spec's other dimensions: the state is the
/// fish's six `[X, Y, psi, u, v, omega]`, for the beat spec (`robotic_fish_beat.nmpc`)
/// followed by the beat phase, which is the plant's clock ([`beat_phase`]); inputs are the
/// paper's `(u1, u2)` or, for the beat spec, the beat `(s, b)`, returned to the plant as the
/// paper's `(u1, u2)` of that beat ([`beat_inputs`]).
pub fn fish_step(
    ctl: &mut Box<dyn DynController>,
    t: f64,
    x: &[f64; 6],
) -> Result<([f64; 2], StepInfo), StepError> {
    let mut xs = vec![0.0; ctl.nx()];
    for (d, v) in xs.iter_mut().zip(x) {
        *d = *v;
    }
    if has_beat_phase(ctl.state_names())
        && let Some(theta) = xs.last_mut()
    {
        *theta = beat_phase(t);
    }
    let mut u = [0.0; 2];
    if !has_beat_inputs(ctl.input_names()) {
        let step = ctl.step(&xs, &mut u)?;
        return Ok((u, step));
    }
    // Multi-start: the warm start, and constant beats that thrust or twist-brake; the
    // lowest predicted cost wins (at "no beat" every action is second order in s).
    let before = ctl.boxed_clone();
    let mut step = ctl.step(&xs, &mut u)?;
    if u[0] < BEAT_STUCK {
        for seed in BEAT_SEEDS {
            let mut c = before.boxed_clone();
            let w: Vec<f64> = (0..c.nw()).map(|i| seed[i % 2]).collect();
            let mut uc = [0.0; 2];
            if c.set_controls(&w).is_ok()
                && let Ok(s) = c.step(&xs, &mut uc)
                && s.cost < step.cost
            {
                step = s;
                u = uc;
                *ctl = c;
            }
        }
    }
    // The spec's inputs are the beat; the plant takes the paper's (u1, u2).
    Ok((beat_inputs(u), step))
}

/// The predicted fish state (the first six states) one control period after the last
/// solve's initial state.
fn predicted_next(ctl: &dyn DynController) -> Option<[f64; 6]> {
    ctl.state_at(1)
        .and_then(|s| s.get(..6))
        .and_then(|s| <[f64; 6]>::try_from(s).ok())
}

/// Names of the NMPC controllers of the paper (Sect. 4.1), as declared in the fish spec.
pub const NMPC_CONTROLLERS: [&str; 5] = ["tsov", "hov", "vov", "pe", "pcpe"];

/// Every controller of the paper's comparison, the HOV-PID last.
pub const ALL_CONTROLLERS: [&str; 6] = ["tsov", "hov", "vov", "pe", "pcpe", "hov-pid"];

/// A problem formulation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Config {
    /// The paper-faithful problem (`robotic_fish.nmpc`), kept as the paper states it for
    /// comparison.
    Paper,
    /// The configuration a user gets without asking.
    #[default]
    Default,
    /// The default configuration's TSOV on a prediction model that beats its tail
    /// (`robotic_fish_beat.nmpc`), for the whole-scaled periodic plant
    /// ([`crate::periodic::TailScaling::Whole`], `--plant periodic-whole`).
    Beat,
}

impl Config {
    /// `paper`, `default` or `beat`.
    pub fn name(self) -> &'static str {
        match self {
            Config::Paper => "paper",
            Config::Default => "default",
            Config::Beat => "beat",
        }
    }

    /// Parses `paper`, `default` or `beat`.
    pub fn parse(s: &str) -> Result<Self, NmpcError> {
        match s {
            "paper" => Ok(Config::Paper),
            "default" => Ok(Config::Default),
            "beat" => Ok(Config::Beat),
            other => Err(NmpcError(format!(
                "unknown configuration `{other}` (expected `paper`, `default` or `beat`)"
            ))),
        }
    }

    /// The spec file of this configuration, relative to the workspace root.
    pub fn spec_path(self) -> &'static str {
        match self {
            Config::Paper => fish::SPEC_PATH,
            Config::Default => fish_default::SPEC_PATH,
            Config::Beat => fish_beat::SPEC_PATH,
        }
    }

    /// The spec file that defines controller `name` in this configuration: the default and
    /// beat specs define only [`DEFAULT_SPEC_CONTROLLERS`]; the paper's baselines stay in the
    /// paper spec.
    pub fn spec_path_for(self, name: &str) -> &'static str {
        match self {
            Config::Default if DEFAULT_SPEC_CONTROLLERS.contains(&name) => fish_default::SPEC_PATH,
            Config::Beat if DEFAULT_SPEC_CONTROLLERS.contains(&name) => fish_beat::SPEC_PATH,
            _ => fish::SPEC_PATH,
        }
    }
}

/// Every fish spec compiled into this build, `(path, sha256 of its text)`, for manifests.
pub fn spec_hashes() -> [(&'static str, &'static str); 3] {
    [
        (fish::SPEC_PATH, fish::SPEC_SHA256),
        (fish_default::SPEC_PATH, fish_default::SPEC_SHA256),
        (fish_beat::SPEC_PATH, fish_beat::SPEC_SHA256),
    ]
}

/// The workspace root (where `model-spec/` lives), for loading specs at run time.
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("."))
}

/// A misuse of the NMPC adapters: unknown controller, mode or parameter.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct NmpcError(pub String);

impl fmt::Display for NmpcError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for NmpcError {}

fn unknown_controller(name: &str) -> NmpcError {
    NmpcError(format!(
        "unknown controller `{name}` (expected one of {})",
        NMPC_CONTROLLERS.join(", ")
    ))
}

/// Builds the generated paper-spec controller `name` (`tsov`, `hov`, `vov`, `pe`, `pcpe`).
/// `config` is accepted for symmetry: the paper spec is the same in both configurations (the
/// default configuration's TSOV is [`build_default`]).
pub fn build_generated(name: &str, config: Config) -> Result<FishController, NmpcError> {
    let _ = config;
    FishController::new()
        .named(name)
        .map_err(|_| unknown_controller(name))
}

/// Solver settings of the default configuration: the runtime's defaults with the step and
/// stationarity tolerances at `TOL` (env `TSOV_DEFAULT_TOL` for experiments) instead of
/// 1e-10 / 1e-9, which the paper configuration keeps for its differential tests against the
/// reference solver. Inputs live in [0, 0.5] × [−0.2, 0.2], so 1e-6 on a move is far below
/// anything the fish feels; the loose tolerance removes the slow Gauss–Newton tail
/// (docs/faithful-limits.md, "solver effort").
pub fn default_settings() -> tsov_runtime::Settings {
    let tol = std::env::var("TSOV_DEFAULT_TOL")
        .ok()
        .and_then(|s| s.parse::<f64>().ok())
        .filter(|v| v.is_finite() && *v > 0.0)
        .unwrap_or(DEFAULT_TOL);
    tsov_runtime::Settings {
        tol_step: tol,
        tol_stat: tol,
        ..tsov_runtime::Settings::default()
    }
}

/// The step/stationarity tolerance of [`default_settings`].
pub const DEFAULT_TOL: f64 = 1e-6;

/// Builds controller `name` of the default spec (`robotic_fish_default.nmpc`) with
/// [`default_settings`].
pub fn build_default(name: &str) -> Result<DefaultFishController, NmpcError> {
    DefaultFishController::new()
        .named(name)
        .map_err(|_| unknown_controller(name))?
        .with_settings(default_settings())
        .map_err(|e| NmpcError(e.to_string()))
}

/// Builds controller `name` of the beat spec (`robotic_fish_beat.nmpc`) with
/// [`default_settings`].
pub fn build_beat(name: &str) -> Result<BeatFishController, NmpcError> {
    BeatFishController::new()
        .named(name)
        .map_err(|_| unknown_controller(name))?
        .with_settings(default_settings())
        .map_err(|e| NmpcError(e.to_string()))
}

/// Builds controller `name` of `config` behind the object-safe [`DynController`].
pub fn build_dyn(name: &str, config: Config) -> Result<Box<dyn DynController>, NmpcError> {
    let path = config.spec_path_for(name);
    if path == fish_default::SPEC_PATH {
        Ok(Box::new(build_default(name)?))
    } else if path == fish_beat::SPEC_PATH {
        // The beat controller's workspace is large (16 substeps per interval): box it.
        Ok(Box::new(build_beat(name)?))
    } else {
        Ok(Box::new(build_generated(name, config)?))
    }
}

/// The fish specs' parameters that only have a meaning when positive: a time constant, a
/// speed, radii, the stage-switch threshold.
const POSITIVE_PARAMS: [&str; 5] = ["tau", "V_cap", "r_h", "r_p", "eta"];

/// Checks an override of a fish spec's parameter against what the parameter means: the
/// time constant `tau`, the speed `V_cap`, the radii `r_h`, `r_p` and the threshold `eta`
/// must be positive, and the cost weights (`q*`, `r_u*`, `r_s`, `r_b`)
/// non-negative — a negative weight rewards the error it weighs, and `tau = -8` turns the
/// approach speed around while every solve still ends `Solved`.
pub fn check_param(name: &str, value: f64) -> Result<(), NmpcError> {
    let weight = name.starts_with('q') || name.starts_with("r_u") || name == "r_s" || name == "r_b";
    if POSITIVE_PARAMS.contains(&name) && (value.is_nan() || value <= 0.0) {
        return Err(NmpcError(format!(
            "parameter `{name}` = {value}: must be positive"
        )));
    }
    if weight && (value.is_nan() || value < 0.0) {
        return Err(NmpcError(format!(
            "parameter `{name}` = {value}: a cost weight must be non-negative"
        )));
    }
    Ok(())
}

/// A generated NMPC controller in the closed loop.
pub struct GeneratedNmpc {
    name: String,
    inner: Box<dyn DynController>,
    /// `Some` when the spec has the current parameters `c_X`, `c_Y`.
    estimator: Option<CurrentEstimator>,
}

impl GeneratedNmpc {
    /// Controller `name` of `config`, targeting the spec's default target until told otherwise.
    pub fn new(name: &str, config: Config) -> Result<Self, NmpcError> {
        let mut inner = build_dyn(name, config)?;
        let has_current =
            inner.set_param_named("c_X", 0.0).is_ok() && inner.set_param_named("c_Y", 0.0).is_ok();
        Ok(Self {
            name: name.to_owned(),
            inner,
            estimator: has_current.then(CurrentEstimator::default),
        })
    }

    /// The current estimate `[c_X, c_Y]` (m/s), if this controller estimates one.
    pub fn current_estimate(&self) -> Option<[f64; 2]> {
        self.estimator.map(|e| e.estimate())
    }

    /// The same controller without the prediction-error water-current estimator: its
    /// model's current stays zero, or is left to the caller ([`GeneratedNmpc::set_current`]).
    pub fn without_current_estimator(mut self) -> Self {
        self.estimator = None;
        self
    }

    /// Controller `name` of `config` with parameters overridden (`(name, value)` pairs, e.g.
    /// a tuned `tau`); an unknown parameter name is an error.
    pub fn with_params(
        name: &str,
        config: Config,
        params: &[(String, f64)],
    ) -> Result<Self, NmpcError> {
        let mut c = Self::new(name, config)?;
        for (p, v) in params {
            check_param(p, *v)?;
            c.inner
                .set_param_named(p, *v)
                .map_err(|e| NmpcError(format!("parameter `{}`: {e}", crate::short(p))))?;
        }
        Ok(c)
    }

    /// The wrapped controller.
    pub fn inner(&self) -> &dyn DynController {
        self.inner.as_ref()
    }

    /// Sets the spec's current parameters `c_X`, `c_Y` (m/s); `false` when the spec has
    /// none.
    pub fn set_current(&mut self, c: [f64; 2]) -> bool {
        self.inner.set_param_named("c_X", c[0]).is_ok()
            && self.inner.set_param_named("c_Y", c[1]).is_ok()
    }
}

impl FeedbackController for GeneratedNmpc {
    fn name(&self) -> &str {
        &self.name
    }

    fn reset(&mut self) {
        self.inner.reset();
        if let Some(e) = &mut self.estimator {
            *e = CurrentEstimator::default();
            let _ = self.inner.set_param_named("c_X", 0.0);
            let _ = self.inner.set_param_named("c_Y", 0.0);
        }
    }

    fn set_target(&mut self, x: f64, y: f64) {
        // The fish spec declares its target; a non-finite target is the caller's bug and
        // leaves the previous one in place.
        let _ = self.inner.set_target(x, y);
    }

    fn control(&mut self, t: f64, x: &[f64; 6]) -> ControlDecision {
        let start = Instant::now();
        if let Some(c) = self.estimator.as_mut().and_then(|e| e.measure(x)) {
            let _ = self.inner.set_param_named("c_X", c[0]);
            let _ = self.inner.set_param_named("c_Y", c[1]);
        }
        let result = fish_step(&mut self.inner, t, x);
        if let Some(e) = &mut self.estimator {
            e.predict(predicted_next(self.inner.as_ref()));
        }
        let solve_us = start.elapsed().as_secs_f64() * 1e6;
        match result {
            Ok((u, step)) => ControlDecision {
                u,
                status: format!("{:?}", step.status),
                converged: step.status.is_converged(),
                mode: self.inner.mode_name().to_owned(),
                solve_us,
                iterations: u32::try_from(step.iterations).unwrap_or(u32::MAX),
            },
            // Non-finite measurement: hold a safe input (no thrust, no steering) and say so.
            Err(e) => ControlDecision {
                u: [0.0, 0.0],
                status: format!("{e}"),
                converged: false,
                mode: self.inner.mode_name().to_owned(),
                solve_us,
                iterations: 0,
            },
        }
    }
}

/// A factory of generated NMPC controllers (`tsov`, ...) or the HOV-PID (`hov-pid`).
pub fn factory(name: &str, config: Config) -> Result<ControllerFactory, NmpcError> {
    factory_with_params(name, config, &[])
}

/// As [`factory`], with parameters of the controller's spec overridden by name (for tuning
/// experiments: `tau`, weights, ...). The HOV-PID takes no parameters.
pub fn factory_with_params(
    name: &str,
    config: Config,
    params: &[(String, f64)],
) -> Result<ControllerFactory, NmpcError> {
    if name == "hov-pid" {
        if !params.is_empty() {
            return Err(NmpcError("the HOV-PID takes no spec parameters".into()));
        }
        return Ok(ControllerFactory::pid());
    }
    // Validate once, so the factory closure cannot fail later.
    GeneratedNmpc::with_params(name, config, params)?;
    let owned = name.to_owned();
    let params = params.to_vec();
    Ok(ControllerFactory::new(name, move || {
        match GeneratedNmpc::with_params(&owned, config, &params) {
            Ok(c) => Box::new(c) as Box<dyn FeedbackController + Send>,
            // Unreachable: validated above; fall back to the baseline rather than panic.
            Err(_) => Box::new(crate::PidController::new()),
        }
    }))
}

/// As [`factory_with_params`], with the controllers' [`tsov_runtime::Policy`] set (a
/// generated controller only): `Policy::RealTime` flies the real-time policy through `step`
/// (its preparation at the measured state, then the feedback).
pub fn factory_with_policy(
    name: &str,
    config: Config,
    params: &[(String, f64)],
    policy: tsov_runtime::Policy,
) -> Result<ControllerFactory, NmpcError> {
    if policy == tsov_runtime::Policy::Converged {
        return factory_with_params(name, config, params);
    }
    if name == "hov-pid" {
        return Err(NmpcError("the HOV-PID has no solver policy".into()));
    }
    let make = move |c: &mut GeneratedNmpc| {
        let s = c.inner.settings().with_policy(policy);
        c.inner
            .set_settings(s)
            .map_err(|e| NmpcError(format!("policy: {e}")))
    };
    // Validate once, so the factory closure cannot fail later.
    make(&mut GeneratedNmpc::with_params(name, config, params)?)?;
    let owned = name.to_owned();
    let params = params.to_vec();
    Ok(ControllerFactory::new(name, move || {
        match GeneratedNmpc::with_params(&owned, config, &params) {
            Ok(mut c) => {
                let _ = make(&mut c);
                Box::new(c) as Box<dyn FeedbackController + Send>
            }
            // Unreachable: validated above; fall back to the baseline rather than panic.
            Err(_) => Box::new(crate::PidController::new()),
        }
    }))
}

/// The six controllers of the paper's comparison, in [`ALL_CONTROLLERS`] order.
pub fn paper_factories(config: Config) -> Vec<ControllerFactory> {
    ALL_CONTROLLERS
        .iter()
        .filter_map(|n| factory(n, config).ok())
        .collect()
}

/// The reference solver in the closed loop: the spec interpreter with dual-number Jacobians,
/// clarabel QPs, and the supervisor evaluated by the interpreter. Slow and plain: it exists to
/// check the generated controller's closed loop.
pub struct ReferenceNmpc {
    name: String,
    ocp: SpecOcp,
    controller: usize,
    mode: usize,
    params: Vec<f64>,
    w: Vec<f64>,
    settings: ReferenceSettings,
    /// Status of the last solve.
    pub last_status: Option<ReferenceStatus>,
}

impl ReferenceNmpc {
    /// Controller `name` of the spec of `config`, loaded from the workspace.
    pub fn new(name: &str, config: Config) -> Result<Self, NmpcError> {
        let path = workspace_root().join(config.spec_path_for(name));
        let ocp = SpecOcp::load(&path).map_err(|e| NmpcError(e.to_string()))?;
        Self::from_ocp(name, ocp)
    }

    /// Controller `name` of an already loaded spec.
    pub fn from_ocp(name: &str, ocp: SpecOcp) -> Result<Self, NmpcError> {
        let spec = ocp.spec();
        let controller = spec
            .controllers
            .iter()
            .position(|c| c.name == name)
            .ok_or_else(|| NmpcError(format!("unknown controller `{name}`")))?;
        let mode = spec.controllers[controller].initial;
        let params = ocp.default_params();
        let nw = spec.inputs.len() * spec.horizon.tc;
        let w = initial_guess(&ocp, nw);
        Ok(Self {
            name: name.to_owned(),
            ocp,
            controller,
            mode,
            params,
            w,
            settings: ReferenceSettings::default(),
            last_status: None,
        })
    }

    /// The current mode index.
    pub fn mode(&self) -> usize {
        self.mode
    }

    /// The current free moves.
    pub fn controls(&self) -> &[f64] {
        &self.w
    }
}

/// Every move at the input nearest zero within its bounds (the generated controller's cold
/// start too, so both start from the same point).
fn initial_guess(ocp: &SpecOcp, nw: usize) -> Vec<f64> {
    let spec = ocp.spec();
    let nu = spec.inputs.len();
    (0..nw)
        .map(|i| {
            let inp = &spec.inputs[i % nu];
            0.0f64.clamp(inp.lo, inp.hi)
        })
        .collect()
}

impl FeedbackController for ReferenceNmpc {
    fn name(&self) -> &str {
        &self.name
    }

    fn reset(&mut self) {
        self.mode = self.ocp.spec().controllers[self.controller].initial;
        self.w = initial_guess(&self.ocp, self.w.len());
        self.last_status = None;
    }

    fn set_target(&mut self, x: f64, y: f64) {
        if let Some((ix, iy)) = self.ocp.spec().target {
            self.params[ix] = x;
            self.params[iy] = y;
        }
    }

    fn control(&mut self, _t: f64, x: &[f64; 6]) -> ControlDecision {
        let start = Instant::now();
        self.mode = self
            .ocp
            .evaluator()
            .next_mode(self.controller, self.mode, x, &self.params);
        let sol = tsov_reference::solve(
            &self.ocp,
            x,
            &self.params,
            self.mode,
            &self.w,
            &self.settings,
        );
        let nu = self.ocp.spec().inputs.len();
        let u = [sol.w[0], sol.w[1.min(nu - 1)]];
        // Warm start: shift by one move, repeat the last.
        let mut w = sol.w.clone();
        if w.len() > nu {
            w.rotate_left(nu);
            let n = w.len();
            let last: Vec<f64> = w[n - 2 * nu..n - nu].to_vec();
            w[n - nu..].copy_from_slice(&last);
        }
        self.w = w;
        self.last_status = Some(sol.status);
        ControlDecision {
            u,
            status: format!("{:?}", sol.status),
            converged: sol.status == ReferenceStatus::Solved,
            mode: self.ocp.spec().modes[self.mode].name.clone(),
            solve_us: start.elapsed().as_secs_f64() * 1e6,
            iterations: u32::try_from(sol.iterations).unwrap_or(u32::MAX),
        }
    }
}
