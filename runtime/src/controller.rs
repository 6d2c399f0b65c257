//! The embedding API: a Gauss–Newton SQP controller over a generated [`Model`], with the TSOV
//! mode supervisor.
//!
//! **Condensing.** With move blocking the OCP has only `NW = NU·TC` free inputs (10 for the
//! fish) against `N·NX = 90` states, so the states are eliminated: the forward sensitivities
//! `S_k = ∂x_k/∂w` are accumulated as `S_{k+1} = A_k S_k + B_k E_k` (`E_k` selects move
//! `min(k, TC−1)`), and the QP is dense in `w` plus one slack per soft constraint. Multiple
//! shooting would give a 100-variable sparse QP with 90 equality rows for the same problem and
//! buy robustness only on unstable dynamics over long horizons, which the fish is not (its
//! modes are damped).
//!
//! **Globalisation.** Backtracking Armijo line search on the exact merit `J(w)` (the true soft
//! penalty, plus an exact `ν·violation` penalty for hard constraints), with the QP model's
//! predicted decrease; Levenberg regularisation `μ I` on the Gauss–Newton Hessian, decreased
//! after full steps and increased after backtracking or QP trouble. `μ` regularises the *step*
//! only, so it does not move the converged point.
#![allow(clippy::indexing_slicing)]
// Matrix code reads best with explicit row/column counters.
#![allow(clippy::needless_range_loop)]
// Every index below is a loop counter over a const-length array or a move index
// `m < TC` into `w` with `NW = NU·TC` asserted at compile time in `Controller::new`.

use core::fmt;

use crate::hessian;

use crate::integrator::{Rk4, Sensitivities};
use crate::linalg::norm_inf;
use crate::model::{InputConstraintInfo, Model};
use crate::qp::{DenseQp, QpSettings, QpStatus};
use crate::settings::{CostParts, Settings, SettingsError, SolveInfo, SqpStatus};

/// Per-iteration analysis output (feature `trace`); compiles to nothing otherwise, so the
/// release hot path is unchanged.
#[cfg(feature = "trace")]
macro_rules! trace {
    ($($t:tt)*) => { std::eprintln!($($t)*) };
}
#[cfg(not(feature = "trace"))]
macro_rules! trace {
    ($($t:tt)*) => {};
}

/// The input applied for one control period, with what the solver did to get it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Step<const NU: usize> {
    /// Input to apply; always within `M::U_LO ..= M::U_HI` and satisfying every row of
    /// `M::INPUT_CONSTRAINTS` exactly (as evaluated in floating point).
    pub u: [f64; NU],
    /// SQP outcome of this step.
    pub status: SqpStatus,
    /// SQP iterations.
    pub iterations: usize,
    /// QP active-set changes, summed over the SQP iterations.
    pub qp_iterations: usize,
    /// Predicted cost `J(w)` of the returned solution.
    pub cost: f64,
    /// Mode used for this step (after the supervisor ran).
    pub mode: usize,
    /// `true` when the supervisor switched mode at this step.
    pub mode_switched: bool,
    /// Wall-clock seconds of the solve, when a clock is configured.
    pub solve_time: Option<f64>,
}

/// Misuse of [`Controller::step`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StepError {
    /// The measured state contains NaN or ±inf; nothing was changed.
    NonFiniteState,
}

impl fmt::Display for StepError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NonFiniteState => f.write_str("the measured state is not finite"),
        }
    }
}

/// A rejected parameter update.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ParamError {
    /// No parameter with this index.
    UnknownIndex(usize),
    /// No parameter with this name.
    UnknownName,
    /// The value is NaN or ±inf.
    NonFinite,
    /// The spec declares no target parameters.
    NoTarget,
}

impl fmt::Display for ParamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::UnknownIndex(i) => write!(f, "no parameter with index {i}"),
            Self::UnknownName => f.write_str("no parameter with this name"),
            Self::NonFinite => f.write_str("parameter values must be finite"),
            Self::NoTarget => f.write_str("the spec declares no target parameters"),
        }
    }
}

/// A rejected controller configuration.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ConfigError {
    /// No controller with this index or name in `M::CONTROLLERS`.
    UnknownController,
    /// No mode with this index or name in `M::MODE_NAMES`.
    UnknownMode,
    /// Invalid settings.
    Settings(SettingsError),
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::UnknownController => f.write_str("unknown controller"),
            Self::UnknownMode => f.write_str("unknown mode"),
            Self::Settings(e) => write!(f, "invalid settings: {e}"),
        }
    }
}

impl From<SettingsError> for ConfigError {
    fn from(e: SettingsError) -> Self {
        Self::Settings(e)
    }
}

#[cfg(feature = "std")]
impl std::error::Error for StepError {}
#[cfg(feature = "std")]
impl std::error::Error for ParamError {}
#[cfg(feature = "std")]
impl std::error::Error for ConfigError {}

/// An NMPC controller for model `M`: Gauss–Newton SQP on the condensed, move-blocked OCP plus
/// the TSOV mode supervisor. `NW = NU * TC` (free moves), `NZ = NW + N * NH` (QP variables:
/// control steps and constraint slacks), `NG = N * NH + TC * NC` (QP rows: one elastic
/// two-sided row per path constraint and stage, then one plain row per input constraint and
/// free move, with `NC = M::INPUT_CONSTRAINTS.len()`), `NR = NZ (NZ + 1) / 2` (the QP's packed
/// triangular factor); stable Rust has no generic const expressions, hence the redundant
/// dimensions (checked at compile time).
///
/// All memory is inside the struct: construct once, then [`Controller::step`] neither
/// allocates nor panics.
#[derive(Clone, Debug)]
pub struct Controller<
    M,
    const NX: usize,
    const NU: usize,
    const NP: usize,
    const NY: usize,
    const NH: usize,
    const N: usize,
    const TC: usize,
    const NW: usize,
    const NZ: usize,
    const NG: usize,
    const NR: usize,
> where
    M: Model<NX, NU, NP, NY, NH>,
{
    model: M,
    settings: Settings,
    controller_index: usize,
    mode: usize,
    params: [f64; NP],
    /// Current solution / warm start (always within the input bounds).
    w: [f64; NW],
    /// `w` came from a solve (so the next step may shift it).
    has_solution: bool,
    x0: [f64; NX],
    xs: [[f64; NX]; N],
    hs: [[f64; NH]; N],
    rk4: Rk4<NX, NU>,
    sens: Sensitivities<NX, NU>,
    jy: [[f64; NX]; NY],
    jh: [[f64; NX]; NH],
    q: [f64; NY],
    r: [f64; NU],
    qt: [f64; NY],
    grad: [f64; NW],
    /// The QP workspace. Its data also holds the stored linearisation's Gauss–Newton (or
    /// difference) Hessian `data.h` and constraint rows `data.a[k·NH + i] = ∂h_i(x_{k+1})/∂w`,
    /// written by `linearize` and read by `build_qp`, so they are not stored twice.
    qp: DenseQp<NW, NZ, NG, NR>,
    reg: f64,
    hard_penalty: f64,
    cost: CostParts,
    info: SolveInfo,
    /// Linearisations run by the current `solve_ocp` (reported in `SolveInfo`).
    lin_count: usize,
    /// Second-order correction `S = ∇²L − H_GN` of the last difference Hessian, on the
    /// coordinates that were free then (zero elsewhere), in the coordinates of `w` (shifted with
    /// it). Reused with the fresh Gauss–Newton part while the iterates contract, so the
    /// linearisations of a difference Hessian (one per free coordinate) are paid rarely.
    soc: [[f64; NW]; NW],
    /// `soc` holds a correction for the current mode and parameters.
    soc_valid: bool,
    /// Mode `soc` was computed in.
    soc_mode: usize,
    /// Parameters `soc` was computed with.
    soc_params: [f64; NP],
}

/// Clamps every move of `w` into the input bounds; NaN becomes the bound-clamped zero.
fn clamp_moves<const NU: usize, const NW: usize>(
    w: &mut [f64; NW],
    lo: &[f64; NU],
    hi: &[f64; NU],
) {
    for (i, v) in w.iter_mut().enumerate() {
        let j = i % NU;
        *v = clamp_input(*v, lo[j], hi[j]);
    }
}

/// `v` clamped into `[lo, hi]`; NaN maps to the point of `[lo, hi]` nearest zero (the
/// documented safe input).
fn clamp_input(v: f64, lo: f64, hi: f64) -> f64 {
    let v = if v.is_nan() { 0.0 } else { v };
    // `max` then `min` (not `clamp`, which panics on lo > hi or NaN bounds).
    v.max(lo).min(hi)
}

/// Makes one move `u` satisfy the input box and every hard linear input constraint, moving it
/// as little as the constraints allow. The QP enforces the constraints only to its
/// feasibility tolerance and the line search clamps into the box, so a returned move could
/// otherwise violate a constraint by rounding. Each sweep projects onto every violated
/// half-space (aiming a few ulp inside, so that the re-evaluated row holds in floating point)
/// and clamps back into the box; a move that is still infeasible after the sweeps becomes the
/// safe input (the point of the box nearest zero, feasible by validation of the spec).
fn make_feasible<const NU: usize>(
    u: &mut [f64; NU],
    lo: &[f64; NU],
    hi: &[f64; NU],
    rows: &[InputConstraintInfo<NU>],
) {
    let clamp = |u: &mut [f64; NU]| {
        for ((v, &l), &h) in u.iter_mut().zip(lo).zip(hi) {
            *v = clamp_input(*v, l, h);
        }
    };
    clamp(u);
    if rows.is_empty() {
        return;
    }
    let value = |c: &InputConstraintInfo<NU>, u: &[f64; NU]| -> f64 {
        c.coeffs.iter().zip(u.iter()).map(|(a, v)| a * v).sum()
    };
    let holds = |u: &[f64; NU]| {
        rows.iter().all(|c| {
            let v = value(c, u);
            c.lo <= v && v <= c.hi
        })
    };
    for _ in 0..8 {
        if holds(u) {
            return;
        }
        for c in rows {
            let v = value(c, u);
            let norm2: f64 = c.coeffs.iter().map(|a| a * a).sum();
            if norm2.is_nan() || norm2 <= 0.0 {
                continue;
            }
            let scale: f64 = c
                .coeffs
                .iter()
                .zip(u.iter())
                .map(|(a, x)| (a * x).abs())
                .sum();
            let margin = 8.0 * f64::EPSILON * (scale + c.lo.abs().min(c.hi.abs()).min(1e300));
            let target = if v < c.lo {
                if c.lo + margin <= c.hi {
                    c.lo + margin
                } else {
                    c.lo
                }
            } else if v > c.hi {
                if c.hi - margin >= c.lo {
                    c.hi - margin
                } else {
                    c.hi
                }
            } else {
                continue;
            };
            let t = (target - v) / norm2;
            for (x, a) in u.iter_mut().zip(&c.coeffs) {
                *x += t * a;
            }
        }
        clamp(u);
    }
    if !holds(u) {
        *u = [0.0; NU];
        clamp(u);
    }
}

/// `sn_i[..W] = Σ_l a_il s_l[..W]` for every row `i`: the product `A S` on the first `W`
/// columns, each row summed in a local (registers) and stored once. Columns `W..` of `sn` are
/// left as they are: the caller keeps them zero (`W` is the live column count, which never
/// decreases, and both buffers start zero).
///
/// The column of `A` along an inert state `l` (`inert[l]`) is exactly `e_l`, so it is not
/// read: row `l` adds `s_l` (`1 · p` is `p`), the other rows nothing (the zero test would skip
/// them). The host passes [`Model::INERT_STATES`] (a constant, so the tests fold away); the
/// firmware (`compact-solver`) passes all `false`, which folds to the plain product over every
/// column (≈ 80 B less Cortex-M4F flash). The values are the same either way.
#[inline(always)]
fn condense<const W: usize, const NX: usize, const NW: usize>(
    a: &[[f64; NX]; NX],
    inert: &[bool; NX],
    s: &[[f64; NW]; NX],
    sn: &mut [[f64; NW]; NX],
) {
    for (i, (a_i, sn_i)) in a.iter().zip(sn.iter_mut()).enumerate() {
        let mut acc = [0.0; W];
        for (l, ((&al, s_l), &fixed)) in a_i.iter().zip(s).zip(inert).enumerate() {
            let Some(p) = s_l.first_chunk::<W>() else {
                continue;
            };
            if fixed {
                if l == i {
                    for c in 0..W {
                        acc[c] += p[c];
                    }
                }
                continue;
            }
            if al != 0.0 {
                for c in 0..W {
                    acc[c] += al * p[c];
                }
            }
        }
        if let Some(dst) = sn_i.first_chunk_mut::<W>() {
            *dst = acc;
        }
    }
}

/// One weighted output's residual row `J_i = jy_i S` on the first `W` columns (the live ones)
/// into `row`, `2 w_i J_i` into `scaled`, and the gradient term `grad += 2 w_i y_i J_i`
/// there. Columns `W..` of `row` and `scaled` stay as they are (zero: earlier stages have no
/// more live columns), and the gradient's would only add `gy · 0` (+0 to a sum from +0: no
/// change).
#[inline(always)]
fn weighted_row<const W: usize, const NX: usize, const NW: usize>(
    jy_i: &[f64; NX],
    s: &[[f64; NW]; NX],
    two_w: f64,
    gy: f64,
    grad: &mut [f64; NW],
    row: &mut [f64; NW],
    scaled: &mut [f64; NW],
) {
    let mut acc = [0.0; W];
    for (&d, s_l) in jy_i.iter().zip(s) {
        let Some(p) = s_l.first_chunk::<W>() else {
            continue;
        };
        if d != 0.0 {
            for c in 0..W {
                acc[c] += d * p[c];
            }
        }
    }
    if let (Some(g), Some(r), Some(sr)) = (
        grad.first_chunk_mut::<W>(),
        row.first_chunk_mut::<W>(),
        scaled.first_chunk_mut::<W>(),
    ) {
        for c in 0..W {
            g[c] += gy * acc[c];
        }
        *r = acc;
        for c in 0..W {
            sr[c] = two_w * acc[c];
        }
    }
}

/// `h += Σ_i scaled_i[a] rows_i[..W]` with `scaled_i = 2 w_i rows_i` (one row of the
/// Gauss–Newton Hessian, on its first `W` columns): the row is held in a local and every
/// weighted output adds to it in output order, two outputs per trip. `W` is a const so the
/// update is unrolled and vectorised.
///
/// No output is skipped where its `scaled_i[a]` is 0: its products are ±0, and an entry of `H`
/// (a sum from +0) is never -0, so adding them changes no value (finite rows); the zero test
/// cost more than the rare skip saved.
#[inline(always)]
fn rank_update<const W: usize, const NW: usize>(
    h: &mut [f64; W],
    rows: &[[f64; NW]],
    scaled: &[[f64; NW]],
    a: usize,
) {
    let mut acc = *h;
    let whole = rows.len() - rows.len() % 2;
    let (rows2, rows1) = rows.split_at(whole.min(rows.len()));
    let (scaled2, scaled1) = scaled.split_at(whole.min(scaled.len()));
    for (r, s) in rows2.chunks_exact(2).zip(scaled2.chunks_exact(2)) {
        let ([r0, r1], [s0, s1]) = (r, s) else {
            continue;
        };
        let (Some(&ra0), Some(&ra1), Some(p0), Some(p1)) = (
            s0.get(a),
            s1.get(a),
            r0.first_chunk::<W>(),
            r1.first_chunk::<W>(),
        ) else {
            continue;
        };
        for b in 0..W {
            acc[b] += ra0 * p0[b];
            acc[b] += ra1 * p1[b];
        }
    }
    for (r, s) in rows1.iter().zip(scaled1) {
        let (Some(&ra), Some(p)) = (s.get(a), r.first_chunk::<W>()) else {
            continue;
        };
        for b in 0..W {
            acc[b] += ra * p[b];
        }
    }
    *h = acc;
}

/// Violation of `lo ≤ h ≤ hi` (0 when satisfied).
fn violation(h: f64, lo: f64, hi: f64) -> f64 {
    if h < lo {
        lo - h
    } else if h > hi {
        h - hi
    } else {
        0.0
    }
}

impl<
    M,
    const NX: usize,
    const NU: usize,
    const NP: usize,
    const NY: usize,
    const NH: usize,
    const N: usize,
    const TC: usize,
    const NW: usize,
    const NZ: usize,
    const NG: usize,
    const NR: usize,
> Default for Controller<M, NX, NU, NP, NY, NH, N, TC, NW, NZ, NG, NR>
where
    M: Model<NX, NU, NP, NY, NH> + Default,
{
    fn default() -> Self {
        Self::new()
    }
}

impl<
    M,
    const NX: usize,
    const NU: usize,
    const NP: usize,
    const NY: usize,
    const NH: usize,
    const N: usize,
    const TC: usize,
    const NW: usize,
    const NZ: usize,
    const NG: usize,
    const NR: usize,
> Controller<M, NX, NU, NP, NY, NH, N, TC, NW, NZ, NG, NR>
where
    M: Model<NX, NU, NP, NY, NH> + Default,
{
    /// The spec's default controller (`M::CONTROLLERS[0]`) with default settings and
    /// `M::DEFAULT_PARAMS`. Inconsistent dimensions are a compile-time error.
    pub fn new() -> Self {
        Self::from_model(M::default())
    }
}

impl<
    M,
    const NX: usize,
    const NU: usize,
    const NP: usize,
    const NY: usize,
    const NH: usize,
    const N: usize,
    const TC: usize,
    const NW: usize,
    const NZ: usize,
    const NG: usize,
    const NR: usize,
> Controller<M, NX, NU, NP, NY, NH, N, TC, NW, NZ, NG, NR>
where
    M: Model<NX, NU, NP, NY, NH>,
{
    /// As [`Controller::new`] for an explicit model value.
    pub fn from_model(model: M) -> Self {
        const {
            assert!(N == M::N, "const N differs from Model::N");
            assert!(TC == M::TC, "const TC differs from Model::TC");
            assert!(NU >= 1, "need at least one input");
            assert!(TC >= 1 && TC <= N, "need 1 <= TC <= N");
            assert!(NW == NU * TC, "need NW = NU * TC");
            assert!(NZ == NW + N * NH, "need NZ = NW + N * NH");
            assert!(
                NG == N * NH + TC * M::INPUT_CONSTRAINTS.len(),
                "need NG = N * NH + TC * M::INPUT_CONSTRAINTS.len()"
            );
            assert!(NR == NZ * (NZ + 1) / 2, "need NR = NZ * (NZ + 1) / 2");
        }
        let (controller_index, mode) = match M::CONTROLLERS.first() {
            Some(c) => (0, c.initial_mode),
            None => (0, 0),
        };
        let mut ctl = Self {
            model,
            settings: Settings::default(),
            controller_index,
            mode,
            params: M::DEFAULT_PARAMS,
            w: [0.0; NW],
            has_solution: false,
            x0: [0.0; NX],
            xs: [[0.0; NX]; N],
            hs: [[0.0; NH]; N],
            rk4: Rk4::default(),
            sens: Sensitivities::default(),
            jy: [[0.0; NX]; NY],
            jh: [[0.0; NX]; NH],
            q: [0.0; NY],
            r: [0.0; NU],
            qt: [0.0; NY],
            grad: [0.0; NW],
            qp: DenseQp::new(),
            reg: 0.0,
            hard_penalty: 0.0,
            cost: CostParts::default(),
            info: SolveInfo::default(),
            lin_count: 0,
            soc: [[0.0; NW]; NW],
            soc_valid: false,
            soc_mode: 0,
            soc_params: [0.0; NP],
        };
        ctl.reset();
        ctl
    }

    /// Selects controller `index` of `M::CONTROLLERS` and resets to its initial mode.
    pub fn with_controller(mut self, index: usize) -> Result<Self, ConfigError> {
        let info = M::CONTROLLERS
            .get(index)
            .ok_or(ConfigError::UnknownController)?;
        self.controller_index = index;
        self.mode = info.initial_mode;
        self.reset();
        Ok(self)
    }

    /// Selects the controller named `name` (`tsov`, `hov`, ...).
    pub fn named(self, name: &str) -> Result<Self, ConfigError> {
        let index = M::CONTROLLERS
            .iter()
            .position(|c| c.name == name)
            .ok_or(ConfigError::UnknownController)?;
        self.with_controller(index)
    }

    /// Replaces the settings after validating them.
    pub fn with_settings(mut self, settings: Settings) -> Result<Self, ConfigError> {
        self.set_settings(settings)?;
        Ok(self)
    }

    /// Replaces the settings after validating them (unchanged on error).
    pub fn set_settings(&mut self, settings: Settings) -> Result<(), SettingsError> {
        settings.validate()?;
        self.settings = settings;
        Ok(())
    }

    /// The current settings.
    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    /// The model value.
    pub fn model(&self) -> &M {
        &self.model
    }

    /// Index of the selected controller in `M::CONTROLLERS`.
    pub fn controller_index(&self) -> usize {
        self.controller_index
    }

    /// Sets parameter `index` (finite values only).
    pub fn set_param(&mut self, index: usize, value: f64) -> Result<(), ParamError> {
        if !value.is_finite() {
            return Err(ParamError::NonFinite);
        }
        let slot = self
            .params
            .get_mut(index)
            .ok_or(ParamError::UnknownIndex(index))?;
        *slot = value;
        Ok(())
    }

    /// Sets the parameter named `name` (finite values only).
    pub fn set_param_named(&mut self, name: &str, value: f64) -> Result<(), ParamError> {
        let index = M::PARAM_NAMES
            .iter()
            .position(|&n| n == name)
            .ok_or(ParamError::UnknownName)?;
        self.set_param(index, value)
    }

    /// The current parameter vector.
    pub fn params(&self) -> &[f64; NP] {
        &self.params
    }

    /// Sets the target position `(x, y)` through `M::TARGET`.
    pub fn set_target(&mut self, x: f64, y: f64) -> Result<(), ParamError> {
        let (ix, iy) = M::TARGET.ok_or(ParamError::NoTarget)?;
        if !x.is_finite() || !y.is_finite() {
            return Err(ParamError::NonFinite);
        }
        self.set_param(ix, x)?;
        self.set_param(iy, y)
    }

    /// Forces the supervisor into `mode` (an index into `M::MODE_NAMES`).
    pub fn set_mode(&mut self, mode: usize) -> Result<(), ConfigError> {
        if mode >= M::MODE_NAMES.len() {
            return Err(ConfigError::UnknownMode);
        }
        self.mode = mode;
        Ok(())
    }

    /// Forces the supervisor into the mode named `name`.
    pub fn set_mode_named(&mut self, name: &str) -> Result<(), ConfigError> {
        let mode = M::MODE_NAMES
            .iter()
            .position(|&n| n == name)
            .ok_or(ConfigError::UnknownMode)?;
        self.set_mode(mode)
    }

    /// The current mode (index into `M::MODE_NAMES`).
    pub fn mode(&self) -> usize {
        self.mode
    }

    /// The current mode's name (`""` if the spec declares no modes).
    pub fn mode_name(&self) -> &'static str {
        M::MODE_NAMES.get(self.mode).copied().unwrap_or("")
    }

    /// Back to the controller's initial mode and the cold-start guess (every move at the
    /// input nearest zero); parameters and settings are kept.
    pub fn reset(&mut self) {
        if let Some(c) = M::CONTROLLERS.get(self.controller_index) {
            self.mode = c.initial_mode;
        }
        self.w = [0.0; NW];
        clamp_moves(&mut self.w, &M::U_LO, &M::U_HI);
        self.has_solution = false;
        self.qp.cold_start();
        self.info = SolveInfo::default();
        self.reg = self.settings.reg_min;
    }

    /// The current solution (or warm start): moves `[u_0, …, u_{TC−1}]`, `NU` entries each.
    pub fn controls(&self) -> &[f64; NW] {
        &self.w
    }

    /// Seeds the next solve with `w` (clamped into the input bounds; NaN entries become the
    /// safe input) and uses it unshifted at the next `step`.
    pub fn set_controls(&mut self, w: &[f64; NW]) {
        self.w = *w;
        clamp_moves(&mut self.w, &M::U_LO, &M::U_HI);
        self.has_solution = false;
        self.qp.cold_start();
    }

    /// Initial state `x_0` of the stored prediction.
    pub fn initial_state(&self) -> &[f64; NX] {
        &self.x0
    }

    /// Predicted states `x_1 … x_N` of the stored prediction.
    pub fn predicted_states(&self) -> &[[f64; NX]; N] {
        &self.xs
    }

    /// Predicted state `x_k`, `k = 0..=N` (`None` beyond `N`).
    pub fn state_at(&self, k: usize) -> Option<&[f64; NX]> {
        if k == 0 {
            Some(&self.x0)
        } else {
            self.xs.get(k - 1)
        }
    }

    /// Outputs `y(x_1) … y(x_N)` of the stored prediction, evaluated on demand with the
    /// current parameters (the linearisation computes only the outputs the cost weighs, so
    /// report-only outputs are not stored).
    pub fn predicted_outputs(&self) -> [[f64; NY]; N] {
        let mut ys = [[0.0; NY]; N];
        for (y, x) in ys.iter_mut().zip(&self.xs) {
            self.model.outputs(x, &self.params, y);
        }
        ys
    }

    /// Outputs `y(x_k)`, `k = 0..=N` (`None` beyond `N`), evaluated on demand with the
    /// current parameters.
    pub fn outputs_at(&self, k: usize) -> Option<[f64; NY]> {
        let x = self.state_at(k)?;
        let mut y = [0.0; NY];
        self.model.outputs(x, &self.params, &mut y);
        Some(y)
    }

    /// Constraint values `h(x_1) … h(x_N)` of the stored prediction.
    pub fn predicted_constraints(&self) -> &[[f64; NH]; N] {
        &self.hs
    }

    /// Information about the last solve.
    pub fn info(&self) -> &SolveInfo {
        &self.info
    }

    /// The last QP subproblem (its data, solution, multipliers and warm-start active set), for
    /// inspection and benchmarks. Its Hessian block `data.h` and rows `data.a` are the stored
    /// linearisation's (the controller keeps them only there), so after a solve that ended
    /// past a line-search step they belong to the new point, not to the QP that was solved.
    pub fn qp(&self) -> &DenseQp<NW, NZ, NG, NR> {
        &self.qp
    }

    /// The exact merit `J(w)` from `x0` in the current mode (least squares plus the soft
    /// penalties `l1 s + l2 s²`, hard violations excluded) and its gradient `∇_w J`, from the
    /// generated sensitivities. The soft penalty's `l1 s` term is not differentiable where a
    /// constraint is exactly active; there the one-sided derivative of the satisfied side is
    /// returned. The stored prediction and controls become `w` (as [`Controller::evaluate`]).
    /// This is the first-order oracle a first-order solver (OpEn's PANOC) needs.
    pub fn cost_and_gradient(&mut self, x0: &[f64; NX], w: &[f64; NW]) -> (f64, [f64; NW]) {
        let cost = self.evaluate(x0, w);
        let mut g = self.grad;
        for k in 0..N {
            for (i, c) in M::CONSTRAINTS.iter().enumerate() {
                let Some(p) = c.soft else { continue };
                let h = self.hs[k][i];
                // d(l1 v + l2 v²)/dh with v = lo − h below, v = h − hi above.
                let dh = if h < c.lo {
                    -(p.l1 + 2.0 * p.l2 * (c.lo - h))
                } else if h > c.hi {
                    p.l1 + 2.0 * p.l2 * (h - c.hi)
                } else {
                    0.0
                };
                if dh != 0.0 {
                    for a in 0..NW {
                        g[a] += dh * self.qp.data.a[k * NH + i][a];
                    }
                }
            }
        }
        (cost.total, g)
    }

    /// The exact merit `J(w)` from `x0` in the current mode (as in
    /// [`Controller::cost_and_gradient`]) from a forward simulation without sensitivities;
    /// only the stored initial state becomes `x0`.
    pub fn cost_only(&mut self, x0: &[f64; NX], w: &[f64; NW]) -> f64 {
        self.load_weights();
        self.x0 = *x0;
        let (cost, _) = self.merit_of(w);
        cost.total
    }

    /// Cost of the stored prediction.
    pub fn cost(&self) -> &CostParts {
        &self.cost
    }

    /// Shifts the solution by one move (`u_k ← u_{k+1}`, the last repeated): the warm start
    /// for the next control period.
    pub fn shift_warm_start(&mut self) {
        if TC > 1 {
            self.w.copy_within(NU.., 0);
            // The stored second-order correction moves with the controls: new move `m` was
            // old move `min(m + 1, TC − 1)`.
            let old = self.soc;
            for a in 0..NW {
                let oa = (a + NU).min(NW - NU + a % NU);
                for b in 0..NW {
                    let ob = (b + NU).min(NW - NU + b % NU);
                    self.soc[a][b] = old[oa][ob];
                }
            }
        }
    }

    /// One control period: the supervisor picks the mode from the measured state, the
    /// solution is shifted, the OCP solved, and the first move returned (always within the
    /// input bounds, whatever the status). A non-finite `x` returns an error and changes
    /// nothing.
    pub fn step(&mut self, x: &[f64; NX]) -> Result<Step<NU>, StepError> {
        if !x.iter().all(|v| v.is_finite()) {
            return Err(StepError::NonFiniteState);
        }
        let previous = self.mode;
        self.mode = self
            .model
            .next_mode(self.controller_index, self.mode, x, &self.params);
        if self.mode >= M::MODE_NAMES.len() && !M::MODE_NAMES.is_empty() {
            // A generated guard never does this; keep a mode whose weights exist.
            self.mode = previous;
        }
        if self.has_solution && self.settings.warm_start {
            self.shift_warm_start();
        } else if !self.settings.warm_start {
            self.w = [0.0; NW];
            clamp_moves(&mut self.w, &M::U_LO, &M::U_HI);
        }
        let info = self.solve_ocp(x);
        let mut u = [0.0; NU];
        u.copy_from_slice(&self.w[..NU]);
        make_feasible(&mut u, &M::U_LO, &M::U_HI, M::INPUT_CONSTRAINTS);
        Ok(Step {
            u,
            status: info.status,
            iterations: info.iterations,
            qp_iterations: info.qp_iterations,
            cost: info.cost.total,
            mode: self.mode,
            mode_switched: self.mode != previous,
            solve_time: info.solve_time,
        })
    }

    /// Cost parts of controls `w` from `x0` in the current mode, with no optimisation; the
    /// stored prediction (trajectory, outputs) and the solution become `w` as given.
    pub fn evaluate(&mut self, x0: &[f64; NX], w: &[f64; NW]) -> CostParts {
        self.load_weights();
        self.x0 = *x0;
        self.w = *w;
        self.has_solution = false;
        self.qp.cold_start();
        let (cost, _) = self.linearize();
        self.cost = cost;
        cost
    }

    /// Cost parts of the stored prediction's controls, recomputed from a forward simulation
    /// without sensitivities (used by the line search).
    fn merit_of(&mut self, w: &[f64; NW]) -> (CostParts, f64) {
        let mut x = self.x0;
        let mut cost = CostParts::default();
        let mut hard = 0.0;
        let mut y = [0.0; NY];
        let mut h = [0.0; NH];
        for k in 0..N {
            let m = k.min(TC - 1);
            let mut u = [0.0; NU];
            u.copy_from_slice(&w[m * NU..(m + 1) * NU]);
            for j in 0..NU {
                cost.inputs += self.r[j] * u[j] * u[j];
            }
            Rk4::integrate(&self.model, &mut x, &u, &self.params, M::DT, M::SUBSTEPS);
            self.model.outputs(&x, &self.params, &mut y);
            for i in 0..NY {
                cost.outputs += self.q[i] * y[i] * y[i];
                if k == N - 1 {
                    cost.terminal += self.qt[i] * y[i] * y[i];
                }
            }
            self.model.constraints(&x, &self.params, &mut h);
            for (c, &hi) in M::CONSTRAINTS.iter().zip(h.iter()) {
                let s = violation(hi, c.lo, c.hi);
                match c.soft {
                    Some(p) => cost.soft += p.l1 * s + p.l2 * s * s,
                    None => hard += s,
                }
            }
        }
        cost.total = cost.outputs + cost.inputs + cost.soft + cost.terminal;
        (cost, hard)
    }

    /// Simulates `self.w` from `self.x0` with sensitivities and builds the Gauss–Newton
    /// Hessian, the exact gradient of the smooth cost, and `∂h/∂w`. Returns the cost parts and
    /// the total hard-constraint violation.
    fn linearize(&mut self) -> (CostParts, f64) {
        let mut x = self.x0;
        // S and its successor, swapped each interval (instead of copying `S_{k+1}` into `S_k`).
        let mut s_bufs = ([[0.0; NW]; NX], [[0.0; NW]; NX]);
        let (mut s, mut sn) = (&mut s_bufs.0, &mut s_bufs.1);
        let mut cost = CostParts::default();
        let mut hard = 0.0;
        self.grad = [0.0; NW];
        self.qp.data.h = [[0.0; NW]; NW];
        // The weighted rows of one stage and their `2 w_i`, for one rank-`nr` update of H. Only
        // rows `..nr` written at that stage are read, so they are zeroed once, not per stage.
        let mut rows = [[0.0; NW]; NY];
        let mut scaled = [[0.0; NW]; NY];
        // The outputs with a stage or terminal weight (fixed over the linearisation): an
        // output with both weights 0 adds `0 · y²` = +0 to each sum (finite `y`), and a sum
        // that starts at +0 never becomes -0, so leaving it out changes no value.
        let mut live = [0usize; NY];
        let mut nlive = 0;
        for i in (0..NY).filter(|&i| self.q[i] != 0.0 || self.qt[i] != 0.0) {
            if let Some(slot) = live.get_mut(nlive) {
                *slot = i;
                nlive += 1;
            }
        }
        for k in 0..N {
            let m = k.min(TC - 1);
            let off = m * NU;
            let mut u = [0.0; NU];
            u.copy_from_slice(&self.w[off..off + NU]);
            for j in 0..NU {
                cost.inputs += self.r[j] * u[j] * u[j];
                self.grad[off + j] += 2.0 * self.r[j] * u[j];
                self.qp.data.h[off + j][off + j] += 2.0 * self.r[j];
            }
            self.rk4.integrate_with_sensitivities(
                &self.model,
                &mut x,
                &u,
                &self.params,
                M::DT,
                M::SUBSTEPS,
                &mut self.sens,
            );
            // S ← A S + B E_m. Columns beyond the moves used so far stay zero. The helpers
            // below run on the first `W = ncols` columns with `W` a const per arm (a runtime
            // bound of `ncols` cost more in loop control than it saved in multiplications;
            // a fixed trip count is unrolled and vectorised), so the intervals before the last
            // move (2, 4, … live columns) are not charged the full width. Any other `ncols`
            // takes the full width: the zero columns then add `a · 0`, which changes no value.
            // `B E_m` is added after `A S`, as before.
            let ncols = (m + 1) * NU;
            // With `compact-solver` (the firmware) one full-width instance of each helper: the
            // per-width instances cost ≈ 5 KB of soft-float code on a Cortex-M4F, and the
            // values are the same either way.
            #[cfg(feature = "compact-solver")]
            macro_rules! by_width {
                ($f:ident($($arg:expr),*)) => {
                    $f::<NW, NX, NW>($($arg),*)
                };
            }
            #[cfg(not(feature = "compact-solver"))]
            macro_rules! by_width {
                ($f:ident($($arg:expr),*)) => {
                    if ncols >= NW {
                        $f::<NW, NX, NW>($($arg),*)
                    } else {
                        match ncols {
                            2 => $f::<2, NX, NW>($($arg),*),
                            4 => $f::<4, NX, NW>($($arg),*),
                            6 => $f::<6, NX, NW>($($arg),*),
                            8 => $f::<8, NX, NW>($($arg),*),
                            10 => $f::<10, NX, NW>($($arg),*),
                            _ => $f::<NW, NX, NW>($($arg),*),
                        }
                    }
                };
            }
            #[cfg(not(feature = "compact-solver"))]
            let inert = &M::INERT_STATES;
            #[cfg(feature = "compact-solver")]
            let inert = &[false; NX];
            by_width!(condense(&self.sens.a, inert, s, sn));
            for i in 0..NX {
                for j in 0..NU {
                    sn[i][off + j] += self.sens.b[i][j];
                }
            }
            core::mem::swap(&mut s, &mut sn);
            self.xs[k] = x;

            // Outputs: residual rows J_i = ∂y_i/∂w = jy_i S. Only the outputs this mode
            // weighs are computed (the rows of the others, weight 0, are skipped below).
            let mut y = [0.0; NY];
            self.model
                .cost_outputs_jacobian(self.mode, &x, &self.params, &mut y, &mut self.jy);
            let mut nr = 0;
            for &i in live.iter().take(nlive) {
                let terminal = if k == N - 1 { self.qt[i] } else { 0.0 };
                // A terminal-only output before the last stage (see `live`).
                if self.q[i] == 0.0 && terminal == 0.0 {
                    continue;
                }
                cost.outputs += self.q[i] * y[i] * y[i];
                cost.terminal += terminal * y[i] * y[i];
                let weight = self.q[i] + terminal;
                if weight == 0.0 {
                    continue;
                }
                let two_w = 2.0 * weight;
                let gy = two_w * y[i];
                if let (Some(r), Some(sr)) = (rows.get_mut(nr), scaled.get_mut(nr)) {
                    by_width!(weighted_row(
                        &self.jy[i],
                        s,
                        two_w,
                        gy,
                        &mut self.grad,
                        r,
                        sr
                    ));
                    nr += 1;
                }
            }
            // H += Σ_i 2 w_i J_iᵀ J_i, one row of H at a time (loaded once, updated by every
            // weighted output in output order, so each entry sees the same additions in the
            // same order as output-by-output rank-one updates). Rows `a >= ncols` of J are
            // zero (moves not used yet). Row `a` needs only its lower triangle `b <= a`; it is
            // updated on the prefix `b < 2 (a/2 + 1)` (whole xmm pairs), a const width per row
            // so each update is unrolled and vectorised; the entries above the diagonal are
            // overwritten by the symmetrisation below.
            let (rows_k, scaled_k) = (
                rows.get(..nr).unwrap_or(&[]),
                scaled.get(..nr).unwrap_or(&[]),
            );
            let h = &mut self.qp.data.h;
            // The firmware (`compact-solver`): whole rows, one instance (see `by_width`).
            #[cfg(feature = "compact-solver")]
            for a in 0..ncols {
                if let Some(hrow) = h.get_mut(a) {
                    rank_update(hrow, rows_k, scaled_k, a);
                }
            }
            #[cfg(not(feature = "compact-solver"))]
            macro_rules! pair {
                ($p:literal) => {
                    for a in 2 * $p..2 * $p + 2 {
                        if a < ncols {
                            if let Some(hrow) = h.get_mut(a) {
                                match hrow.first_chunk_mut::<{ 2 * $p + 2 }>() {
                                    Some(prefix) => rank_update(prefix, rows_k, scaled_k, a),
                                    None => rank_update(hrow, rows_k, scaled_k, a),
                                }
                            }
                        }
                    }
                };
            }
            #[cfg(not(feature = "compact-solver"))]
            {
                pair!(0);
                pair!(1);
                pair!(2);
                pair!(3);
                pair!(4);
                pair!(5);
                pair!(6);
                pair!(7);
                for a in 16..ncols {
                    if let Some(hrow) = h.get_mut(a) {
                        rank_update(hrow, rows_k, scaled_k, a);
                    }
                }
            }

            // Constraints: value and ∂h/∂w.
            let mut h = [0.0; NH];
            self.model
                .constraints_jacobian(&x, &self.params, &mut h, &mut self.jh);
            self.hs[k] = h;
            for i in 0..NH {
                let mut row = [0.0; NW];
                for (l, &d) in self.jh[i].iter().enumerate() {
                    if d != 0.0 {
                        for c in 0..NW {
                            row[c] += d * s[l][c];
                        }
                    }
                }
                self.qp.data.a[k * NH + i] = row;
                if let Some(c) = M::CONSTRAINTS.get(i) {
                    let v = violation(h[i], c.lo, c.hi);
                    match c.soft {
                        Some(p) => cost.soft += p.l1 * v + p.l2 * v * v,
                        None => hard += v,
                    }
                }
            }
        }
        // Symmetrise (the lower triangle holds the accumulated values).
        for a in 0..NW {
            for b in 0..a {
                self.qp.data.h[b][a] = self.qp.data.h[a][b];
            }
        }
        cost.total = cost.outputs + cost.inputs + cost.soft + cost.terminal;
        (cost, hard)
    }

    /// Fills the QP in `z = [dw, s]` at the stored linearisation: the dense block is `dw`
    /// (Gauss–Newton Hessian, `μ` on the diagonal), each slack is a separable variable with
    /// its own curvature, and each constraint and stage is one row
    /// `lo − s ≤ h + ∇h·dw ≤ hi + s` (the slack relaxes both sides; a hard constraint's row
    /// has no slack, and its slack variable is fixed at 0).
    fn build_qp(&mut self) {
        let d = &mut self.qp.data;
        for a in 0..NW {
            d.d[a] = self.reg;
            d.g[a] = self.grad[a];
            let j = a % NU;
            d.lb[a] = M::U_LO[j] - self.w[a];
            d.ub[a] = M::U_HI[j] - self.w[a];
        }
        for k in 0..N {
            for (i, c) in M::CONSTRAINTS.iter().enumerate() {
                let sidx = NW + k * NH + i;
                let row = k * NH + i;
                let relax = match c.soft {
                    // The slack's own term l1 s + l2 s²; l2 = 0 gets a tiny curvature so H
                    // stays SPD (s is then still the exact violation: its objective increases).
                    Some(p) => {
                        d.d[sidx] = (2.0 * p.l2).max(1e-9);
                        d.g[sidx] = p.l1;
                        d.lb[sidx] = 0.0;
                        d.ub[sidx] = f64::INFINITY;
                        1.0
                    }
                    None => {
                        d.d[sidx] = 1.0;
                        d.g[sidx] = 0.0;
                        d.lb[sidx] = 0.0;
                        d.ub[sidx] = 0.0;
                        0.0
                    }
                };
                let h = self.hs[k][i];
                d.a_col[row] = sidx;
                d.a_val[row] = relax;
                d.al[row] = if c.lo == f64::NEG_INFINITY {
                    f64::NEG_INFINITY
                } else {
                    c.lo - h
                };
                d.au[row] = if c.hi == f64::INFINITY {
                    f64::INFINITY
                } else {
                    c.hi - h
                };
            }
        }
        // Hard linear input constraints, one plain row (no slack: `a_val = 0`) per free move
        // after the path rows: lo ≤ a·(w_m + dw_m) ≤ hi. Linear, so the QP enforces them
        // exactly at the step.
        let nc = M::INPUT_CONSTRAINTS.len();
        for m in 0..TC {
            for (c, ic) in M::INPUT_CONSTRAINTS.iter().enumerate() {
                let r = N * NH + m * nc + c;
                let (Some(row), Some(col), Some(val), Some(al), Some(au)) = (
                    d.a.get_mut(r),
                    d.a_col.get_mut(r),
                    d.a_val.get_mut(r),
                    d.al.get_mut(r),
                    d.au.get_mut(r),
                ) else {
                    continue;
                };
                *col = 0;
                *val = 0.0;
                *row = [0.0; NW];
                let mut value = 0.0;
                for (j, &a) in ic.coeffs.iter().enumerate() {
                    row[m * NU + j] = a;
                    value += a * self.w[m * NU + j];
                }
                *al = if ic.lo == f64::NEG_INFINITY {
                    f64::NEG_INFINITY
                } else {
                    ic.lo - value
                };
                *au = if ic.hi == f64::INFINITY {
                    f64::INFINITY
                } else {
                    ic.hi - value
                };
            }
        }
    }

    fn load_weights(&mut self) {
        self.model.weights(
            self.mode,
            &self.params,
            &mut self.q,
            &mut self.r,
            &mut self.qt,
        );
    }

    fn now(&self) -> Option<f64> {
        self.settings.clock.map(|c| c())
    }

    /// `∇_w L = ∇J − Σ λ_r ∇(h-row r)` at the stored linearisation for row multipliers `lam`
    /// (the box bounds are linear and carry no curvature).
    fn lagrangian_gradient(&self, lam: &[f64; NG]) -> [f64; NW] {
        let mut g = self.grad;
        for k in 0..N {
            for i in 0..NH {
                let l = lam[k * NH + i];
                if l != 0.0 {
                    for a in 0..NW {
                        g[a] -= l * self.qp.data.a[k * NH + i][a];
                    }
                }
            }
        }
        let nc = M::INPUT_CONSTRAINTS.len();
        for m in 0..TC {
            for (c, ic) in M::INPUT_CONSTRAINTS.iter().enumerate() {
                let l = lam.get(N * NH + m * nc + c).copied().unwrap_or(0.0);
                if l != 0.0 {
                    for (j, &a) in ic.coeffs.iter().enumerate() {
                        g[m * NU + j] -= l * a;
                    }
                }
            }
        }
        g
    }

    /// `∇_w L = ∇J − Σ λ_r ∇(row r)` at the stored prediction (set by
    /// [`Controller::evaluate`] or a solve) for QP row multipliers `lam`: the stationarity
    /// residual before the bound multipliers, for inspection and tests.
    pub fn lagrangian_gradient_at(&self, lam: &[f64; NG]) -> [f64; NW] {
        self.lagrangian_gradient(lam)
    }

    /// [`Controller::linearize`], counted for `SolveInfo::linearizations`.
    fn relinearize(&mut self) -> (CostParts, f64) {
        self.lin_count += 1;
        self.linearize()
    }

    /// Replaces the Gauss–Newton Hessian by the Lagrangian Hessian from forward differences of
    /// the exact (sensitivity-based) gradient, then restores the linearisation at `self.w`, and
    /// stores the second-order correction `S = ∇²L − H_GN` in `soc` for reuse. Used only when
    /// Gauss–Newton stops contracting (large residuals), where its linear rate would need
    /// hundreds of iterations to reach `tol_step`, and again only when a reused correction stops
    /// contracting.
    ///
    /// Forward differences (one linearisation per free coordinate) rather than central ones
    /// (two): the Hessian only shapes the step, and with the contraction check in `solve_ocp`
    /// an O(δ) error costs at most a refresh. On the 800-step closed loops of both
    /// configurations forward differences with `δ = 5e-7 (1 + |w_i|)` converged on as many
    /// steps as central ones (paper: 774 against 774; `δ = 2e-8` lost 13, rounding), at 35 %
    /// fewer linearisations. (Without reuse, forward differences had ended more steps in
    /// `MinStep`.)
    ///
    /// Coordinates held at a bound by the last QP (`lam_box ≠ 0`) are decoupled (see
    /// [`Controller::apply_soc`]), so their columns are not differenced at all: only entries
    /// with both coordinates free are ever used.
    fn difference_hessian(&mut self, lam: &[f64; NG], lam_box: &[f64; NZ]) {
        let w0 = self.w;
        let gn = self.qp.data.h;
        let g0 = self.lagrangian_gradient(lam);
        // The linearisation at `w0`, restored by copy afterwards (a few hundred numbers
        // instead of one more simulation with sensitivities).
        let saved = (self.grad, self.qp.data.a, self.xs, self.hs);
        let mut hn = [[0.0; NW]; NW];
        for i in 0..NW {
            if lam_box[i] != 0.0 {
                continue;
            }
            // Above √ε ≈ 1.5e-8, where the gradient's rounding (it sums hundreds of terms)
            // would dominate; measured, see above.
            let delta = 5e-7 * (1.0 + w0[i].abs());
            self.w[i] = w0[i] + delta;
            self.relinearize();
            let gp = self.lagrangian_gradient(lam);
            self.w[i] = w0[i];
            for a in 0..NW {
                hn[a][i] = (gp[a] - g0[a]) / delta;
            }
        }
        (self.grad, self.qp.data.a, self.xs, self.hs) = saved;
        self.qp.data.h = gn;
        for a in 0..NW {
            for b in 0..=a {
                let fixed = lam_box[a] != 0.0 || lam_box[b] != 0.0;
                let s = if fixed {
                    0.0
                } else {
                    0.5 * (hn[a][b] + hn[b][a]) - gn[a][b]
                };
                self.soc[a][b] = s;
                self.soc[b][a] = s;
            }
        }
        self.soc_valid = true;
        self.soc_mode = self.mode;
        self.soc_params = self.params;
        self.apply_soc(lam_box);
    }

    /// The Newton iteration's fresh Hessian: the exact one (`Settings::exact_hessian`, when
    /// the model's substeps fit [`hessian::MAX_SUBSTEPS`] and the result is finite), else the
    /// difference Hessian. Either way `soc` holds its second-order part afterwards.
    fn newton_hessian(&mut self, lam: &[f64; NG], lam_box: &[f64; NZ]) {
        if !(self.settings.exact_hessian && self.exact_hessian(lam, lam_box)) {
            self.difference_hessian(lam, lam_box);
        }
    }

    /// Replaces the Gauss–Newton Hessian by the exact Lagrangian Hessian at the stored
    /// linearisation (the second-order adjoint of [`hessian`], no extra linearisation) and
    /// stores its second-order part in `soc`, as [`Controller::difference_hessian`] does.
    /// `false` (nothing changed) when the exact Hessian is not available.
    fn exact_hessian(&mut self, lam: &[f64; NG], lam_box: &[f64; NZ]) -> bool {
        let mut s = [[0.0; NW]; NW];
        let pt = hessian::Point {
            mode: self.mode,
            p: &self.params,
            x0: &self.x0,
            xs: &self.xs,
            w: &self.w,
            q: &self.q,
            qt: &self.qt,
            lam: lam.as_slice(),
        };
        if !hessian::second_order_part::<NX, NU, NP, NY, NH, N, TC, NW, M>(&self.model, &pt, &mut s)
        {
            return false;
        }
        for a in 0..NW {
            for b in 0..NW {
                let fixed = lam_box[a] != 0.0 || lam_box[b] != 0.0;
                self.soc[a][b] = if fixed { 0.0 } else { s[a][b] };
            }
        }
        self.soc_valid = true;
        self.soc_mode = self.mode;
        self.soc_params = self.params;
        self.apply_soc(lam_box);
        true
    }

    /// The Lagrangian Hessian `∇²_w L` of controls `w` from `x0` in the current mode, for path-
    /// row multipliers `lam` (as the QP reports them, `Controller::qp().lam_rows`): exact (the
    /// second-order adjoint, `exact = true`; `None` when the model has more than
    /// [`hessian::MAX_SUBSTEPS`] substeps or the result is not finite) or from forward
    /// differences of the exact gradient (every coordinate free). For inspection and tests
    /// (it is what the Newton iterations use); the stored prediction and solution become `w`,
    /// as [`Controller::evaluate`].
    pub fn lagrangian_hessian(
        &mut self,
        x0: &[f64; NX],
        w: &[f64; NW],
        lam: &[f64; NG],
        exact: bool,
    ) -> Option<[[f64; NW]; NW]> {
        self.evaluate(x0, w);
        let free = [0.0; NZ];
        if exact {
            if !self.exact_hessian(lam, &free) {
                return None;
            }
        } else {
            self.difference_hessian(lam, &free);
        }
        let h = self.qp.data.h;
        // The stored linearisation back to Gauss–Newton, as after `evaluate`.
        self.linearize();
        self.soc_valid = false;
        Some(h)
    }

    /// `H ← H_GN + S` with the stored correction, the coordinates held at a bound by the last
    /// QP (`lam_box ≠ 0`) decoupled: their rows and columns replaced by the Gauss–Newton
    /// diagonal. Second-order conditions only make the Hessian positive on the free
    /// coordinates, and the QP needs it positive definite; while the active set holds this
    /// leaves the step unchanged.
    fn apply_soc(&mut self, lam_box: &[f64; NZ]) {
        for a in 0..NW {
            for b in 0..=a {
                let fixed = lam_box[a] != 0.0 || lam_box[b] != 0.0;
                let h = if a == b && fixed {
                    self.qp.data.h[a][a]
                } else if fixed {
                    0.0
                } else {
                    self.qp.data.h[a][b] + self.soc[a][b]
                };
                self.qp.data.h[a][b] = h;
                self.qp.data.h[b][a] = h;
            }
        }
    }

    /// Largest absolute diagonal entry of the Hessian (at least 1): the scale for relative
    /// regularisation.
    fn hessian_scale(&self) -> f64 {
        (0..NW)
            .map(|a| self.qp.data.h[a][a].abs())
            .fold(1.0, f64::max)
    }

    /// One OCP solve from `x0` in the current mode, starting from the current controls (no
    /// supervisor, no shift). The controls stay within the input bounds whatever happens.
    pub fn solve_ocp(&mut self, x0: &[f64; NX]) -> SolveInfo {
        let t0 = self.now();
        self.x0 = *x0;
        self.load_weights();
        clamp_moves(&mut self.w, &M::U_LO, &M::U_HI);
        let mut info = SolveInfo {
            mode: self.mode,
            res_stat: f64::NAN,
            step_norm: f64::NAN,
            ..SolveInfo::default()
        };
        let qp_settings = QpSettings {
            max_iter: self.settings.max_iter_qp,
            tol_feas: self.settings.tol_qp,
        };
        self.reg = self.settings.reg_min;
        self.hard_penalty = 1.0;
        self.lin_count = 0;
        // A stored second-order correction is reused only for the problem it was computed
        // for: same mode and parameters, and controls that came from a solve (shifted with
        // them by `shift_warm_start`).
        if !(self.settings.newton_fallback
            && self.settings.reuse_hessian
            && self.has_solution
            && self.soc_mode == self.mode
            && self.soc_params == self.params)
        {
            self.soc_valid = false;
        }
        // `newton`: second-order iterations (Gauss–Newton plus the correction `soc`);
        // `reuse_ok`: the last iteration was in the confirmed local regime, so the next one
        // may reuse `soc` instead of recomputing it by differences.
        // A warm solve may start in Newton mode (`Settings::newton_warm_start`): from the
        // stored, shifted correction when there is one for this problem (the reuse rules
        // below then refresh it), else from a fresh Hessian.
        let warm_newton = self.settings.newton_fallback
            && self.settings.newton_warm_start
            && self.has_solution
            && self.settings.warm_start;
        let mut newton = warm_newton;
        let mut reuse_ok = warm_newton && self.soc_valid && self.settings.warm_reuse;
        let mut prev_step = f64::INFINITY;
        let mut lam = [0.0; NG];

        let params_ok = self.params.iter().all(|v| v.is_finite());
        let weights_ok = self
            .q
            .iter()
            .chain(&self.r)
            .chain(&self.qt)
            .all(|v| v.is_finite());
        let (mut cost, mut hard) = self.relinearize();
        trace!("TRACE w0 {:?}", self.w);
        trace!(
            "TRACE start newton={} reuse_ok={} merit={:.12e} grad={:.3e}",
            newton,
            reuse_ok,
            cost.total + self.hard_penalty * hard,
            norm_inf(&self.grad)
        );
        info.status = SqpStatus::MaxIterations;
        if !params_ok
            || !weights_ok
            || !cost.total.is_finite()
            || !hard.is_finite()
            || !self.grad.iter().all(|v| v.is_finite())
        {
            info.status = SqpStatus::NonFiniteInput;
        } else {
            for iter in 0..self.settings.max_iter {
                // The Gauss–Newton Hessian of this linearisation, to fall back on.
                let gn_hess = self.qp.data.h;
                let mut reused = false;
                let mut fell_back = false;
                if newton {
                    let lam_box = self.qp.lam_box;
                    // Reused only in the local regime (the last step below `tol_reuse`): far
                    // out a fresh Hessian steers the iterates into the same basin as always.
                    if !(reuse_ok && self.soc_valid && self.settings.reuse_hessian) {
                        self.newton_hessian(&lam, &lam_box);
                    } else {
                        self.apply_soc(&lam_box);
                        reused = true;
                    }
                    // The line search globalises; μ only has to make H definite.
                    self.reg = self.settings.reg_min;
                }
                // QP, with growing regularisation if it fails (an indefinite difference
                // Hessian, or rounding in a badly scaled Gauss–Newton one).
                self.build_qp();
                let mut qp_status = self.qp.solve(&qp_settings);
                info.qp_iterations += self.qp.iterations;
                if reused && !qp_status.is_solved() && qp_status != QpStatus::Infeasible {
                    // The reused correction does not fit here (indefinite on the current free
                    // set): Gauss–Newton for this iteration, a fresh difference Hessian next.
                    self.qp.data.h = gn_hess;
                    reused = false;
                    fell_back = true;
                    // Warm from the last solved set (a `NotConvex` failure keeps it): only the
                    // Hessian changed, and any set is a valid warm start.
                    self.build_qp();
                    qp_status = self.qp.solve(&qp_settings);
                    info.qp_iterations += self.qp.iterations;
                }
                let mut retries = 0;
                // Whether the Hessian of this iteration was used as built (no fall-back, no
                // regularisation beyond `reg_min`): only then may its step confirm the local
                // regime.
                let clean = !fell_back && qp_status.is_solved();
                while !qp_status.is_solved() && qp_status != QpStatus::Infeasible && retries < 10 {
                    // Relative to the Hessian's scale: near the target the output Jacobians
                    // reach 1e6 and an absolute μ would be lost in rounding.
                    let scale = self.hessian_scale();
                    self.reg = (self.reg * 10.0)
                        .max(1e-10 * scale)
                        .min(self.settings.reg_max.max(1e-2 * scale));
                    if retries == 9 && newton {
                        // Give up on the difference Hessian for this iteration.
                        self.qp.data.h = gn_hess;
                    }
                    // Warm, as above.
                    self.build_qp();
                    qp_status = self.qp.solve(&qp_settings);
                    info.qp_iterations += self.qp.iterations;
                    retries += 1;
                }
                info.qp_status = qp_status;
                if !qp_status.is_solved() {
                    info.status = SqpStatus::QpFailure;
                    break;
                }
                info.iterations = iter + 1;
                lam = self.qp.lam_rows;
                let mut dw = [0.0; NW];
                dw.copy_from_slice(&self.qp.z[..NW]);
                let step_norm = norm_inf(&dw);
                // Stationarity at w with the QP's multipliers: ∇_w L − λ_box.
                let mut stat = self.lagrangian_gradient(&lam);
                for a in 0..NW {
                    stat[a] -= self.qp.lam_box[a];
                }
                info.res_stat = norm_inf(&stat);
                info.step_norm = step_norm;
                info.res_ineq = hard;
                if !(step_norm.is_finite() && info.res_stat.is_finite()) {
                    info.status = SqpStatus::NonFiniteInput;
                    break;
                }
                // A small step only certifies a fixed point when μ did not shrink it.
                let undamped = self.reg <= 1e-8 * self.hessian_scale();
                if ((undamped && step_norm <= self.settings.tol_step)
                    || info.res_stat <= self.settings.tol_stat)
                    && hard <= self.settings.tol_ineq
                {
                    trace!(
                        "TRACE end iter={} test={} step={:.3e} stat={:.3e} reg={:.1e} hess={} qpit={} act={}",
                        iter,
                        if info.res_stat <= self.settings.tol_stat {
                            "stat"
                        } else {
                            "step"
                        },
                        step_norm,
                        info.res_stat,
                        self.reg,
                        if !newton {
                            "gn"
                        } else if reused {
                            "reused"
                        } else if fell_back {
                            "fellback"
                        } else {
                            "fresh"
                        },
                        self.qp.iterations,
                        self.qp.active_count()
                    );
                    info.status = SqpStatus::Solved;
                    break;
                }
                // Exact penalty for hard constraints: above the largest hard multiplier.
                // (Only the path rows: the input rows are enforced exactly, not penalised.)
                for (r, l) in lam.iter().enumerate().take(N * NH) {
                    let i = r % NH.max(1);
                    if M::CONSTRAINTS.get(i).is_some_and(|c| c.soft.is_none()) {
                        self.hard_penalty = self.hard_penalty.max(2.0 * l.abs());
                    }
                }
                // Predicted change of the merit: the QP model (without the Levenberg term) at
                // dz minus its value at 0.
                let merit = cost.total + self.hard_penalty * hard;
                let model_dz = self.qp.objective - 0.5 * self.reg * crate::linalg::dot(&dw, &dw);
                let predicted = (model_dz - (cost.soft + self.hard_penalty * hard)).min(0.0);
                // Below this the merit's own rounding (a few ulp of |J| per stage) hides the
                // decrease, so a line search would only measure noise.
                let noise = 1e-13 * (1.0 + merit.abs());
                // The rounding floor: a tiny step whose predicted decrease is below the merit's
                // own rounding cannot be improved on by iterating. Large costs (PE/PCPE modes,
                // J ~ 1e4) reach it with ‖∇L‖∞ ~ 1e-6 > tol_stat and would otherwise end in
                // `MaxIterations`; the reference solver stops by the same rule.
                if !self.settings.rti
                    && step_norm <= self.settings.tol_floor_step
                    && -predicted <= noise
                    && hard <= self.settings.tol_ineq
                {
                    trace!(
                        "TRACE end iter={} test=floor step={:.3e} stat={:.3e} pred={:.3e} hess={}",
                        iter,
                        step_norm,
                        info.res_stat,
                        predicted,
                        if !newton {
                            "gn"
                        } else if reused {
                            "reused"
                        } else if fell_back {
                            "fellback"
                        } else {
                            "fresh"
                        }
                    );
                    info.status = SqpStatus::Solved;
                    break;
                }
                let w_old = self.w;
                if self.settings.rti {
                    // Real-time iteration: the full step, no line search; the stored
                    // prediction stays the one at the linearisation point.
                    for a in 0..NW {
                        self.w[a] = w_old[a] + dw[a];
                    }
                    clamp_moves(&mut self.w, &M::U_LO, &M::U_HI);
                    break;
                }
                let mut alpha = 1.0;
                let mut accepted = false;
                let mut w_trial = self.w;
                // The full step is tried with a linearisation (not a bare simulation): it is
                // accepted almost always, and then it is also the next iteration's
                // linearisation, so the forward simulation is not done twice.
                let mut linearized_trial: Option<(CostParts, f64)> = None;
                for ls in 0..self.settings.max_iter_ls {
                    for a in 0..NW {
                        w_trial[a] = w_old[a] + alpha * dw[a];
                    }
                    clamp_moves(&mut w_trial, &M::U_LO, &M::U_HI);
                    let (c_trial, h_trial) = if ls == 0 {
                        self.w = w_trial;
                        let r = self.relinearize();
                        self.w = w_old;
                        linearized_trial = Some(r);
                        r
                    } else {
                        linearized_trial = None;
                        self.merit_of(&w_trial)
                    };
                    let m_trial = c_trial.total + self.hard_penalty * h_trial;
                    let armijo = m_trial <= merit + self.settings.ls_armijo * alpha * predicted;
                    let in_noise = -predicted <= noise && m_trial <= merit + noise;
                    if armijo || in_noise {
                        accepted = true;
                        break;
                    }
                    alpha *= self.settings.ls_backtrack;
                    if alpha < self.settings.tol_min_step {
                        break;
                    }
                }
                if !accepted {
                    // The stored linearisation is the rejected trial's: restore `w`'s.
                    (cost, hard) = self.relinearize();
                    if reused {
                        // The reused correction misled the step: retry from the same point
                        // with a fresh difference Hessian instead of giving up.
                        reuse_ok = false;
                        continue;
                    }
                    info.status = SqpStatus::MinStep;
                    break;
                }
                trace!(
                    "TRACE it={} hess={} reg={:.1e} step={:.3e} stat={:.3e} merit={:.12e} pred={:.3e} alpha={:.3e} bt={} qpit={} act={} clean={}",
                    iter,
                    if !newton {
                        "gn"
                    } else if reused {
                        "reused"
                    } else if fell_back {
                        "fellback"
                    } else {
                        "fresh"
                    },
                    self.reg,
                    step_norm,
                    info.res_stat,
                    merit,
                    predicted,
                    alpha,
                    (libm::log(alpha) / libm::log(self.settings.ls_backtrack) + 0.5) as i32,
                    self.qp.iterations,
                    self.qp.active_count(),
                    clean
                );
                // Levenberg update: trust the model more after a full step.
                self.reg = if alpha == 1.0 {
                    (self.reg * 0.1).max(self.settings.reg_min)
                } else {
                    (self.reg * 10.0).min(self.settings.reg_max)
                };
                // Gauss–Newton contracts too slowly in the local regime: switch to the
                // difference Hessian for the rest of this solve.
                // (`tol_newton_local`: a step already that small switches without waiting
                // for the contraction test.)
                let stalled = iter >= 1 && step_norm > 0.3 * prev_step;
                if self.settings.newton_fallback
                    && !newton
                    && step_norm < self.settings.tol_newton_switch
                    && (stalled || step_norm < self.settings.tol_newton_local)
                {
                    newton = true;
                    self.reg = self.settings.reg_min;
                    // A correction carried over from the previous control step is tried when
                    // this Gauss–Newton step already was a clean one in the local regime.
                    reuse_ok = clean && step_norm <= self.settings.tol_reuse;
                } else if newton {
                    // The local regime: a step below `tol_reuse` whose Hessian was positive
                    // definite as built (a clean QP: no fall-back, no regularisation), and,
                    // when the correction was already reused, that still contracted by
                    // `newton_refresh`. Otherwise the next iteration pays for a fresh
                    // difference Hessian, as without reuse. Requiring a definite Hessian keeps
                    // the iterates near saddles and in indefinite regions on the path of fresh
                    // Hessians (measured: without it one closed-loop step of the default
                    // configuration converged to a different local minimum); once the
                    // Hessian is definite and the step small, Newton's local convergence
                    // tolerates the stale correction and ends at the same point.
                    let contracted = step_norm <= self.settings.newton_refresh * prev_step;
                    reuse_ok =
                        clean && step_norm <= self.settings.tol_reuse && (!reused || contracted);
                }
                prev_step = step_norm;
                self.w = w_trial;
                (cost, hard) = match linearized_trial {
                    Some(r) => r,
                    None => self.relinearize(),
                };
                // Issue 6, the confirming QP: the stationarity residual at the new point with
                // this iteration's multipliers, the certificate a KKT test without the next
                // QP would use (PERFORMANCE.md, "A cheaper converged step").
                #[cfg(feature = "trace")]
                {
                    let mut stat_old = self.lagrangian_gradient(&lam);
                    for a in 0..NW {
                        stat_old[a] -= self.qp.lam_box[a];
                    }
                    trace!(
                        "TRACE kkt stat_old={:.3e} hard={:.3e}",
                        norm_inf(&stat_old),
                        hard
                    );
                }
                // Stagnation: the accepted move is below the step tolerance although the full
                // step was not (μ or the line search shrank it). This happens where the problem
                // is nearly non-smooth (alpha_v near zero speed makes the Jacobians blow up to
                // 1e9): iterating further only measures rounding.
                if alpha * step_norm <= self.settings.tol_step {
                    info.status = SqpStatus::MinStep;
                    break;
                }
                if !cost.total.is_finite() {
                    info.status = SqpStatus::NonFiniteInput;
                    break;
                }
                if let (Some(start), Some(now)) = (t0, self.now())
                    && now - start > self.settings.max_time
                {
                    info.status = SqpStatus::TimeBudget;
                    break;
                }
            }
        }
        // Every stored move feasible, to rounding and beyond the QP's tolerance: the first is
        // returned, the others warm-start the next step.
        if !M::INPUT_CONSTRAINTS.is_empty() {
            for m in 0..TC {
                let mut u = [0.0; NU];
                u.copy_from_slice(&self.w[m * NU..(m + 1) * NU]);
                make_feasible(&mut u, &M::U_LO, &M::U_HI, M::INPUT_CONSTRAINTS);
                self.w[m * NU..(m + 1) * NU].copy_from_slice(&u);
            }
        }
        trace!(
            "TRACE done status={} iterations={} linearizations={}",
            info.status, info.iterations, self.lin_count
        );
        trace!("TRACE w1 {:?}", self.w);
        info.cost = cost;
        info.res_ineq = hard;
        info.linearizations = self.lin_count;
        self.cost = cost;
        self.has_solution = true;
        if let (Some(start), Some(now)) = (t0, self.now()) {
            info.solve_time = Some(now - start);
        }
        self.info = info;
        info
    }
}
