//! Solver settings, statuses and per-solve information.

use core::fmt;

/// SQP settings: one flat struct of documented fields. Limits read `max_*`, tolerances
/// `tol_*` (`tol_<subsystem>_*` for a subsystem's), and the other parameters of a subsystem
/// carry its prefix: `ls_*` the line search, `reg_*` the Levenberg regularisation, `newton_*`
/// the Newton fallback (its Hessian, warm start and reuse of the second-order correction).
#[derive(Clone, Copy, Debug)]
pub struct Settings {
    /// Maximum SQP iterations per OCP solve (each: linearise, QP, line search).
    pub max_iter: usize,
    /// Maximum active-set changes per QP.
    pub max_iter_qp: usize,
    /// Maximum backtracking steps per line search.
    pub max_iter_ls: usize,
    /// Converged when the QP step satisfies `‖dw‖∞ ≤ tol_step` (and `tol_ineq` holds). The QP
    /// is solved exactly, so a small step means a fixed point of the SQP map, i.e. a KKT point.
    pub tol_step: f64,
    /// Also converged when the Lagrangian gradient `‖∇_w L‖∞ ≤ tol_stat` (absolute, with the QP
    /// multipliers) and `tol_ineq` holds.
    pub tol_stat: f64,
    /// Also converged when a step of `‖dw‖∞ ≤ tol_floor_step` predicts a merit decrease below
    /// the merit's rounding (`1e-13 (1 + |J|)`): the rounding floor, where further iterations
    /// only measure noise.
    pub tol_floor_step: f64,
    /// Largest hard-constraint violation accepted at convergence.
    pub tol_ineq: f64,
    /// QP feasibility tolerance (relative to `1 + |bound|`).
    pub tol_qp: f64,
    /// Armijo sufficient-decrease fraction of the predicted merit decrease, in `(0, 0.5)`.
    pub ls_armijo: f64,
    /// Backtracking factor, in `(0, 1)`.
    pub ls_backtrack: f64,
    /// Smallest line-search step length before giving up with `MinStep`.
    pub tol_min_step: f64,
    /// Initial and smallest Levenberg regularisation `μ` added to the Gauss–Newton Hessian.
    pub reg_min: f64,
    /// Largest Levenberg regularisation.
    pub reg_max: f64,
    /// The Newton fallback: when Gauss–Newton stops contracting (a step `> 0.3×` the previous
    /// one while below `tol_newton_switch`), switch to the Lagrangian Hessian `H_GN + S` for
    /// the rest of the solve, with the second-order correction `S` from `newton_exact`'s
    /// method (each time it is recomputed, see `newton_reuse`).
    pub newton_enable: bool,
    /// Step norm `‖dw‖∞` below which the Newton fallback may engage.
    pub tol_newton_switch: f64,
    /// The Newton fallback also engages after this many Gauss–Newton iterations of one solve,
    /// whatever the step (`usize::MAX`, the default: never). On a large-residual problem far from a
    /// minimum, Gauss–Newton with its line search and Levenberg term can crawl for the whole
    /// iteration budget without a step below `tol_newton_switch`; the reference solver has
    /// the same rule (after its own count).
    pub max_iter_gauss_newton: usize,
    /// A Gauss–Newton step `‖dw‖∞ <` this switches to the Newton fallback at once, without
    /// the contraction test (`0`: never).
    pub tol_newton_local: f64,
    /// The Newton fallback's correction `S`: exact, by a second-order adjoint of the RK4
    /// scheme (generated second-derivative kernels, no extra linearisation), instead of from
    /// forward differences of the exact gradient (one linearisation per free coordinate).
    /// Models with more than 16 substeps per interval use the difference Hessian either way.
    pub newton_exact: bool,
    /// Start warm-started solves (a shifted previous solution) in Newton mode at the first
    /// iteration instead of waiting for Gauss–Newton to stop contracting.
    pub newton_warm_start: bool,
    /// With `newton_warm_start`, the first iteration reuses the stored (shifted) correction
    /// when there is one for this mode and parameters, instead of a fresh one.
    pub newton_warm_reuse: bool,
    /// Reuse the Newton fallback's correction `S` with the fresh Gauss–Newton part at later
    /// iterations and, shifted with the controls, at later control steps of the same mode and
    /// parameters, recomputing it unless the last step was clean (QP solved as built, no
    /// regularisation), below `tol_newton_reuse`, and (when already reused) contracted by
    /// `newton_reuse_ratio`; a reused correction whose QP or line search fails is recomputed
    /// at the same point. Off: a fresh correction at every Newton iteration. Only the Hessian
    /// (the step) changes, not the gradient or the stopping tests, so a converged point is a
    /// KKT point by the same test.
    pub newton_reuse: bool,
    /// A correction is reused only after a step `‖dw‖∞ ≤ tol_newton_reuse` (the local regime,
    /// where the iterates no longer choose between stationary points).
    pub tol_newton_reuse: f64,
    /// Largest contraction `‖dw_k‖ / ‖dw_{k−1}‖` accepted from a reused correction before it
    /// is recomputed, in `(0, 1)`.
    pub newton_reuse_ratio: f64,
    /// Wall-clock budget per OCP solve in seconds (`f64::INFINITY`: none). Needs `clock`.
    pub max_time: f64,
    /// A monotonic clock in seconds. `None` in `no_std` builds unless the embedder supplies
    /// one; with feature `std` the default is an `Instant`-based clock.
    pub clock: Option<fn() -> f64>,
    /// Start each control step from the previous solution shifted by one move (otherwise from
    /// the cold-start guess, every move at the input nearest zero).
    pub warm_start: bool,
    /// Real-time iteration (RTI): one SQP iteration per solve — linearise at the (shifted)
    /// warm start, solve one QP, take its full step (it is within the input bounds) without a
    /// line search. The status is `Solved` only when that step already met the tolerances,
    /// `MaxIterations` otherwise; the reported cost is the one at the linearisation point.
    pub rti: bool,
    /// Second-order termination: at a KKT point, test the exact Lagrangian Hessian on the
    /// free coordinates for positive definiteness before reporting `Solved`; otherwise
    /// `Saddle` or `FirstOrderOnly` (and, with `max_escapes > 0`, leave a saddle along its
    /// direction of negative curvature). Also: an indefinite fresh Newton Hessian is replaced
    /// by its eigenvalue-modified version before any Levenberg shift, so the iterations after
    /// an escape keep Newton's pace. Off: every KKT point is `Solved`.
    pub second_order: bool,
    /// The reduced Hessian counts as positive definite when `∇²L_F − τ I` has a Cholesky
    /// factor, `τ = tol_curvature · max(1, max |∇²L_F|)`; an eigenvalue below `−τ` is negative
    /// curvature, one in `[−τ, τ]` leaves the test undecided.
    pub tol_curvature: f64,
    /// Negative-curvature escapes per OCP solve (`0`: report saddles without leaving them).
    pub max_escapes: usize,
    /// First trial length of an escape, as a fraction of the widest finite input range
    /// (`1` input unit when no range is finite), along the direction's largest entry.
    pub escape_radius: f64,
    /// Cold-start multistart: when the controller has no previous plan (first step, after
    /// `reset`), solve from up to this many initial plans and keep the best (`1`: the
    /// neutral plan, or the embedder's plan when one is set, only). An RTI step (`rti`) and
    /// the first preparation after a reset (any policy) rank the same plans by one simulation
    /// each instead of a solve each, and start from the best.
    pub max_cold_starts: usize,
    /// Include the input-bound corners among the cold-start plans: for each input, every
    /// move at its upper bound, then every move at its lower bound (the other inputs
    /// neutral), after the embedder's plan, the spec's guess and the neutral plan.
    pub cold_start_corners: bool,
    /// Solve from every cold-start plan even when the first one ends `Solved` (off: a
    /// certified minimum from the first plan ends the multistart; the other plans run only
    /// after a saddle, an undecided second-order test, a limit or a failure).
    pub cold_start_all: bool,
    /// What one control period runs: a converged solve, or the real-time policy (a bounded
    /// preparation and a one-QP feedback). See [`Policy`].
    pub policy: Policy,
    /// Time each phase of the solve (linearisation, Hessian, QP, line search) with `clock`
    /// into [`SolveInfo::phases`]; off, the phases cost no clock reads.
    pub phase_times: bool,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            // Far above what a converging solve needs: it only stops one that does not.
            max_iter: 100,
            // Far above the active-set changes of a QP of a few tens of variables: it only
            // stops a cycling QP.
            max_iter_qp: 500,
            // 0.5^40 < `tol_min_step`, so the step-length test ends a search first.
            max_iter_ls: 40,
            // 1e-10 on inputs of magnitude ≤ 0.5: far enough below the 1e-5 control agreement
            // with the reference that the linear Gauss–Newton tail cannot matter.
            tol_step: 1e-10,
            // The gradient counterpart of `tol_step`, an order looser for the rounding of a
            // gradient that sums hundreds of terms.
            tol_stat: 1e-9,
            // 1e-6 on the step: at the rounding floor the control error is bounded by the step,
            // below the 1e-5 control agreement with the reference.
            tol_floor_step: 1e-6,
            // Far below any physical tolerance on a constraint, above the QP's rounding.
            tol_ineq: 1e-8,
            // Near the rounding of a QP row, so that the SQP sees exact QP solutions.
            tol_qp: 1e-12,
            // The customary sufficient decrease: a good model's full step is accepted.
            ls_armijo: 1e-4,
            // Halving: the customary backtracking factor.
            ls_backtrack: 0.5,
            // A shorter step moves the controls by less than `tol_step`'s order.
            tol_min_step: 1e-10,
            // Small enough not to shrink a converging step, positive to keep a singular
            // Gauss–Newton Hessian definite.
            reg_min: 1e-10,
            // Far above the Hessian's scale, where the step is a short gradient step.
            reg_max: 1e8,
            // Large-residual problems otherwise crawl at Gauss–Newton's linear rate.
            newton_enable: true,
            // The Lagrangian Hessian is only trusted near a solution, and a step of 1e-2 on
            // inputs of magnitude ≤ 0.5 is near.
            tol_newton_switch: 1e-2,
            // Off: the step test alone switches the fish's solves; a count changes some of
            // their closed-loop steps. Large-residual models far from their minimum (the
            // unicycle example) set a count.
            max_iter_gauss_newton: usize::MAX,
            // Off: switching on the step size alone moves some closed-loop steps to another
            // local minimum, for a saving of a few percent.
            tol_newton_local: 0.0,
            // A few linearisations' worth per correction, against one linearisation per free
            // coordinate for the difference Hessian, and exact.
            newton_exact: true,
            // Off: Newton steps before Gauss–Newton has settled can steer a warm solve to
            // another local minimum.
            newton_warm_start: false,
            // The shifted correction of the previous step serves once the reuse rules confirm
            // it, at no cost.
            newton_warm_reuse: true,
            // A fresh correction costs at least a few linearisations, a reused one none.
            newton_reuse: true,
            // The first Newton steps of a solve are of this order, so the correction is reused
            // from there on; a looser bound would let a stale correction choose between
            // nearby stationary points.
            tol_newton_reuse: 1e-3,
            // A step that contracts by 0.25 still gains a digit every 1.7 iterations at one
            // linearisation each, cheaper than a fresh correction.
            newton_reuse_ratio: 0.25,
            // No budget unless the embedder asks for one: solves stay deterministic.
            max_time: f64::INFINITY,
            clock: default_clock(),
            // The shifted previous solution is near the next one.
            warm_start: true,
            // Off: the converged mode iterates to `tol_step`.
            rti: false,
            // A KKT point of a symmetric OCP is often a saddle; the test costs one exact
            // Hessian per solve.
            second_order: true,
            // Far below the curvature of any weighted input, above the Hessian's rounding.
            tol_curvature: 1e-8,
            // A saddle is left in one or two escapes; more only cost time on a flat merit.
            max_escapes: 4,
            // A quarter of the input range: far enough to leave a symmetric saddle's basin,
            // shortened by the backtracking when the merit rises.
            escape_radius: 0.25,
            // The neutral plan, the embedder's and the spec's, and both corners of up to six
            // inputs; a cold start happens once per reset.
            max_cold_starts: 16,
            cold_start_corners: true,
            // Off: the extra plans cost a full solve each, and pay only where the first plan
            // did not reach a certified minimum.
            cold_start_all: false,
            // A converged solve per period: the closed loop of the paper reproduction.
            policy: Policy::Converged,
            // Off: no clock reads beyond the solve's own two.
            phase_times: false,
        }
    }
}

/// What a control period runs ([`Settings::policy`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Policy {
    /// `step` solves the OCP to the tolerances (`max_iter` iterations at most);
    /// `prepare` does the same at the predicted state.
    #[default]
    Converged,
    /// The real-time policy: `prepare` runs at most `iterations` line-searched SQP iterations
    /// (stopped early by `max_time`) at the predicted state, warm-started from the shifted
    /// plan, and linearises with the sensitivities to the initial state; `feedback` corrects
    /// that QP for the measured state and solves it once (a full step, no line search).
    /// `step` is `prepare` at the measured state followed by `feedback`. With `iterations
    /// = 0` it is the real-time iteration (RTI). Worst case per period, in linearisations
    /// `L`, merit evaluations `E`, QP solves `Q`: preparation `≤ (iterations + 1)·L +
    /// iterations·(max_iter_ls·E + 12·Q + newton)` (`newton`: a fresh second-order
    /// correction), feedback `≤ 12·Q` plus the correction's `NW·NX` products; a finite
    /// `max_time` ends the preparation after the iteration that crosses it.
    RealTime {
        /// Line-searched SQP iterations per preparation.
        iterations: usize,
    },
}

impl Policy {
    /// `converged`, `rti` (real time, 0 iterations) or `realtime:<n>` (`realtime` alone: 2).
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "converged" => Some(Self::Converged),
            "rti" => Some(Self::RealTime { iterations: 0 }),
            "realtime" => Some(Self::RealTime { iterations: 2 }),
            _ => name
                .strip_prefix("realtime:")
                .and_then(|n| n.parse().ok())
                .map(|iterations| Self::RealTime { iterations }),
        }
    }
}

/// Named tolerance sets ([`Settings::with_preset`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Preset {
    /// `tol_step = 1e-10`, `tol_stat = 1e-9`, `tol_ineq = 1e-8`: the defaults, where the
    /// controls agree with the reference solver to 1e-5.
    Exact,
    /// `tol_step = tol_stat = tol_ineq = 1e-6`: the KKT tolerance acados uses by default.
    Control,
}

impl Preset {
    /// `exact` or `control`.
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "exact" => Some(Self::Exact),
            "control" => Some(Self::Control),
            _ => None,
        }
    }
}

impl Settings {
    /// These settings with the tolerances of `preset`.
    pub fn with_preset(mut self, preset: Preset) -> Self {
        let (step, stat, ineq) = match preset {
            Preset::Exact => (1e-10, 1e-9, 1e-8),
            Preset::Control => (1e-6, 1e-6, 1e-6),
        };
        self.tol_step = step;
        self.tol_stat = stat;
        self.tol_ineq = ineq;
        self
    }

    /// These settings with `policy`.
    pub fn with_policy(mut self, policy: Policy) -> Self {
        self.policy = policy;
        self
    }
}

#[cfg(feature = "std")]
fn default_clock() -> Option<fn() -> f64> {
    Some(std_clock)
}

#[cfg(not(feature = "std"))]
fn default_clock() -> Option<fn() -> f64> {
    None
}

/// Seconds since the first call, from `std::time::Instant`.
#[cfg(feature = "std")]
pub fn std_clock() -> f64 {
    use std::sync::OnceLock;
    use std::time::Instant;
    static START: OnceLock<Instant> = OnceLock::new();
    START.get_or_init(Instant::now).elapsed().as_secs_f64()
}

/// A setting outside its valid range.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SettingsError {
    /// An iteration limit is zero.
    ZeroIterationLimit(&'static str),
    /// A tolerance is not a finite positive number.
    BadTolerance(&'static str),
    /// A line-search parameter is outside its open interval.
    BadLineSearch(&'static str),
    /// The regularisation bounds are not `0 < reg_min ≤ reg_max < inf`.
    BadRegularisation,
    /// `max_time` is NaN or not positive.
    BadTimeBudget,
    /// A finite `max_time` was given without a `clock`.
    TimeBudgetWithoutClock,
    /// A convergence tolerance is so loose that `Solved` would not mean converged (above
    /// [`Settings::MAX_TOLERANCE`], or, for the step tolerances, above
    /// [`Settings::MAX_STEP_FRACTION`] of the narrowest input range).
    LooseTolerance(&'static str),
}

impl fmt::Display for SettingsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::ZeroIterationLimit(name) => write!(f, "setting `{name}` must be at least 1"),
            Self::BadTolerance(name) => write!(f, "setting `{name}` must be finite and positive"),
            Self::BadLineSearch(name) => write!(f, "line-search setting `{name}` out of range"),
            Self::BadRegularisation => write!(f, "need 0 < reg_min <= reg_max < inf"),
            Self::BadTimeBudget => write!(f, "max_time must be positive (inf for none)"),
            Self::TimeBudgetWithoutClock => write!(f, "a finite max_time needs a clock"),
            Self::LooseTolerance(name) => write!(
                f,
                "setting `{name}` is too loose for `Solved` to mean converged (at most {} \
                 absolute, and for the step tolerances at most {} of the narrowest input range)",
                Settings::MAX_TOLERANCE,
                Settings::MAX_STEP_FRACTION
            ),
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for SettingsError {}

fn positive(v: f64) -> bool {
    v.is_finite() && v > 0.0
}

impl Settings {
    /// Largest `tol_step`, `tol_stat`, `tol_floor_step` and `tol_ineq`: a looser test accepts
    /// points that are not stationary for any problem of unit scale.
    pub const MAX_TOLERANCE: f64 = 1e-2;
    /// Largest `tol_step` and `tol_floor_step` as a fraction of the narrowest finite input
    /// range (checked by [`Settings::validate_for_inputs`]): a step test at the scale of the
    /// inputs' range accepts any iterate.
    pub const MAX_STEP_FRACTION: f64 = 1e-2;
    /// Largest `tol_qp` (relative QP feasibility).
    pub const MAX_QP_TOLERANCE: f64 = 1e-6;

    /// Checks every field against the model's input bounds `lo..=hi` too: the step
    /// tolerances must be at most [`Settings::MAX_STEP_FRACTION`] of the narrowest finite
    /// input range. A controller only ever holds settings that passed this.
    pub fn validate_for_inputs(&self, lo: &[f64], hi: &[f64]) -> Result<(), SettingsError> {
        self.validate()?;
        let narrowest = lo
            .iter()
            .zip(hi)
            .map(|(l, h)| h - l)
            .filter(|w| w.is_finite() && *w > 0.0)
            .fold(f64::INFINITY, f64::min);
        let limit = Self::MAX_STEP_FRACTION * narrowest;
        for (v, name) in [
            (self.tol_step, "tol_step"),
            (self.tol_floor_step, "tol_floor_step"),
        ] {
            if v > limit {
                return Err(SettingsError::LooseTolerance(name));
            }
        }
        Ok(())
    }

    /// Checks every field; see also [`Settings::validate_for_inputs`].
    pub fn validate(&self) -> Result<(), SettingsError> {
        for (v, name) in [
            (self.max_iter, "max_iter"),
            (self.max_iter_qp, "max_iter_qp"),
            (self.max_iter_ls, "max_iter_ls"),
            (self.max_iter_gauss_newton, "max_iter_gauss_newton"),
            (self.max_cold_starts, "max_cold_starts"),
        ] {
            if v == 0 {
                return Err(SettingsError::ZeroIterationLimit(name));
            }
        }
        for (v, name) in [
            (self.tol_step, "tol_step"),
            (self.tol_stat, "tol_stat"),
            (self.tol_ineq, "tol_ineq"),
            (self.tol_floor_step, "tol_floor_step"),
            (self.tol_qp, "tol_qp"),
            (self.tol_min_step, "tol_min_step"),
            (self.tol_newton_switch, "tol_newton_switch"),
            (self.tol_newton_reuse, "tol_newton_reuse"),
            (self.tol_curvature, "tol_curvature"),
            (self.escape_radius, "escape_radius"),
        ] {
            if !positive(v) {
                return Err(SettingsError::BadTolerance(name));
            }
        }
        for (v, name) in [
            (self.tol_step, "tol_step"),
            (self.tol_stat, "tol_stat"),
            (self.tol_ineq, "tol_ineq"),
            (self.tol_floor_step, "tol_floor_step"),
        ] {
            if v > Self::MAX_TOLERANCE {
                return Err(SettingsError::LooseTolerance(name));
            }
        }
        if self.tol_qp > Self::MAX_QP_TOLERANCE {
            return Err(SettingsError::LooseTolerance("tol_qp"));
        }
        // The line search's step lengths are at most 1: a smaller-step limit of 1 or more
        // would end every solve with `MinStep`.
        if self.tol_min_step >= 1.0 {
            return Err(SettingsError::BadLineSearch("tol_min_step"));
        }
        if !(self.tol_newton_local.is_finite() && self.tol_newton_local >= 0.0) {
            return Err(SettingsError::BadTolerance("tol_newton_local"));
        }
        if !(self.ls_armijo > 0.0 && self.ls_armijo < 0.5) {
            return Err(SettingsError::BadLineSearch("ls_armijo"));
        }
        if !(self.ls_backtrack > 0.0 && self.ls_backtrack < 1.0) {
            return Err(SettingsError::BadLineSearch("ls_backtrack"));
        }
        if !(self.newton_reuse_ratio > 0.0 && self.newton_reuse_ratio < 1.0) {
            return Err(SettingsError::BadTolerance("newton_reuse_ratio"));
        }
        if !(positive(self.reg_min) && positive(self.reg_max) && self.reg_min <= self.reg_max) {
            return Err(SettingsError::BadRegularisation);
        }
        if self.max_time.is_nan() || self.max_time <= 0.0 {
            return Err(SettingsError::BadTimeBudget);
        }
        if self.max_time.is_finite() && self.clock.is_none() {
            return Err(SettingsError::TimeBudgetWithoutClock);
        }
        Ok(())
    }
}

/// Outcome of one OCP solve. Every status still leaves a usable, in-bounds iterate.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SqpStatus {
    /// No solve has run yet.
    #[default]
    Unsolved,
    /// Converged to a strict local minimum: step and constraint-violation tolerances met, and
    /// (with `Settings::second_order`) the exact Lagrangian Hessian positive definite on the
    /// free coordinates.
    Solved,
    /// A KKT point with negative curvature on the free coordinates (no active rows) that the
    /// escape could not leave (no descent along the direction, or `max_escapes` spent): a
    /// saddle, not a minimum. The iterate is the saddle point, in bounds.
    Saddle,
    /// A KKT point whose second-order status is undecided: the reduced Hessian is singular to
    /// `tol_curvature`, the exact Hessian is unavailable, or negative curvature under active
    /// rows gave no descent. First-order conditions hold; a minimum is not certified.
    FirstOrderOnly,
    /// `max_iter` SQP iterations without convergence; the iterate decreased the merit.
    MaxIterations,
    /// The line search found no acceptable step above `tol_min_step`.
    MinStep,
    /// The QP subproblem failed (infeasible hard constraints or no convergence).
    QpFailure,
    /// The time budget `max_time` ran out.
    TimeBudget,
    /// The clock of a finite time budget returned a non-finite time or ran backwards: the
    /// budget is treated as exhausted (the iterate is the last accepted one).
    ClockFault,
    /// The state, parameters or weights given to the solve are not finite.
    NonFiniteInput,
    /// The inputs were finite but the model produced a non-finite value (an overflow in the
    /// dynamics, outputs or their derivatives at this state and these parameters).
    ModelNonFinite,
}

impl SqpStatus {
    /// `true` when the solve converged to the tolerances.
    pub fn is_converged(self) -> bool {
        self == Self::Solved
    }

    /// `true` when the first-order (KKT) conditions hold: `Solved`, `Saddle` or
    /// `FirstOrderOnly`.
    pub fn is_stationary(self) -> bool {
        matches!(self, Self::Solved | Self::Saddle | Self::FirstOrderOnly)
    }

    /// `true` when the solve stopped early on a limit (iterations, step length, time) with a
    /// merit-decreasing iterate.
    pub fn is_inexact(self) -> bool {
        matches!(
            self,
            Self::MaxIterations | Self::MinStep | Self::TimeBudget | Self::ClockFault
        )
    }

    /// `true` when the solve failed (QP failure, non-finite values); the iterate is the warm
    /// start or the last accepted one.
    pub fn is_failed(self) -> bool {
        matches!(
            self,
            Self::QpFailure | Self::NonFiniteInput | Self::ModelNonFinite
        )
    }

    /// Short lowercase name (`solved`, `max_iterations`, ...) for reports and JSON.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Unsolved => "unsolved",
            Self::Solved => "solved",
            Self::Saddle => "saddle",
            Self::FirstOrderOnly => "first_order_only",
            Self::MaxIterations => "max_iterations",
            Self::MinStep => "min_step",
            Self::QpFailure => "qp_failure",
            Self::TimeBudget => "time_budget",
            Self::ClockFault => "clock_fault",
            Self::NonFiniteInput => "non_finite_input",
            Self::ModelNonFinite => "model_non_finite",
        }
    }
}

impl fmt::Display for SqpStatus {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// The cost `J(w)` split into its terms (no factor ½; the initial state `x_0` is not costed).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CostParts {
    /// `Σ_{k=1..N} Σ_i q_i y_i(x_k)²`.
    pub outputs: f64,
    /// `Σ_{k=0..N-1} Σ_j r_j u_{k,j}²`.
    pub inputs: f64,
    /// `Σ_{k=1..N} Σ_soft (l1 s + l2 s²)`, `s` the violation of `lo ≤ h(x_k) ≤ hi`.
    pub soft: f64,
    /// `Σ_i qT_i y_i(x_N)²`.
    pub terminal: f64,
    /// The sum of the four terms.
    pub total: f64,
}

/// Information about one OCP solve.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SolveInfo {
    /// Outcome.
    pub status: SqpStatus,
    /// SQP iterations (QPs solved and steps taken).
    pub iterations: usize,
    /// Total QP active-set changes.
    pub qp_iterations: usize,
    /// Linearisations (forward simulations with sensitivities) the solve ran, including the
    /// line search's fused trial and any second-order correction: the solve's main cost.
    pub linearizations: usize,
    /// `‖∇_w L‖∞` at the returned iterate with the last QP's multipliers.
    pub res_stat: f64,
    /// Largest hard-constraint violation at the returned iterate.
    pub res_ineq: f64,
    /// `‖dw‖∞` of the last QP step.
    pub step_norm: f64,
    /// Cost at the returned iterate.
    pub cost: CostParts,
    /// Status of the last QP subproblem.
    pub qp_status: crate::qp::QpStatus,
    /// Mode whose weights were used.
    pub mode: usize,
    /// Negative-curvature escapes taken (see `Settings::max_escapes`).
    pub escapes: usize,
    /// Initial plans solved from at a cold start (the multistart of
    /// `Settings::max_cold_starts`); `0` for a warm solve.
    pub starts: usize,
    /// Wall-clock seconds, when a clock is configured.
    pub solve_time: Option<f64>,
    /// Seconds per phase (with `Settings::phase_times` and a clock; zero otherwise).
    pub phases: PhaseTimes,
}

/// Seconds spent in each phase of one solve: the counterparts of acados' `time_lin`,
/// `time_reg` (here: the Hessian, Gauss–Newton with the Newton correction), `time_qp`
/// (building and solving the QPs) and `time_glob`. The line search's time excludes the
/// linearisation of its full-step trial, which counts under `linearize`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PhaseTimes {
    /// Forward simulations with sensitivities and the condensed Gauss–Newton data.
    pub linearize: f64,
    /// The Newton phase's second-order correction (fresh or reused).
    pub hessian: f64,
    /// Building and solving the QPs, with their regularised retries.
    pub qp: f64,
    /// The line search's merit evaluations.
    pub line_search: f64,
}

impl PhaseTimes {
    /// The sum of the phases.
    pub fn total(&self) -> f64 {
        self.linearize + self.hessian + self.qp + self.line_search
    }
}
