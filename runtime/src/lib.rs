//! tsov runtime: the allocation-free, panic-free NMPC solver every generated controller runs on.
//!
//! The crate is `#![no_std]` (feature `std` adds an `Instant` clock and `Error` impls) so the
//! same controller runs on a microcontroller and on the host; every dimension is a const
//! generic, so the whole solver workspace is plain fixed-size arrays owned by [`Controller`]
//! and nothing on the hot path allocates.
//!
//! One control step ([`Controller::step`]):
//! 1. the TSOV supervisor asks the model for the mode (`Model::next_mode`: the spec's guards
//!    and latching) and loads that mode's weights;
//! 2. the previous solution is shifted by one move (warm start);
//! 3. Gauss–Newton SQP on the condensed, move-blocked OCP ([`integrator`]: RK4 with exact
//!    forward sensitivities; condensing in `controller`; [`qp`]: a dense Goldfarb–Idnani
//!    QP with one slack per soft constraint), globalised by an Armijo line search on the exact
//!    merit, with Levenberg regularisation and, where Gauss–Newton stalls on large residuals,
//!    a Newton fallback;
//! 4. the first move, clamped into the input bounds (and made to satisfy the spec's hard
//!    linear input constraints) whatever the status, is returned.
//!
//! Outcomes are statuses ([`SqpStatus`]), never panics; `Result` is for misuse (a
//! non-finite state, bad settings or parameters).
//!
//! An embedder needs [`Controller`]'s own methods only. The analysis and test surface (the
//! stored prediction, one OCP solve without the supervisor, cost and derivative oracles) is
//! behind [`Controller::inspect`] and [`Controller::inspect_mut`]; [`DynController`] is the
//! object-safe front over controllers of any dimensions, for code that picks a spec at run
//! time.
#![cfg_attr(not(any(test, feature = "std")), no_std)]
#![forbid(unsafe_code)]
#![cfg_attr(
    not(test),
    deny(
        clippy::unwrap_used,
        clippy::expect_used,
        clippy::panic,
        clippy::indexing_slicing
    )
)]

#[cfg(feature = "std")]
extern crate std;

mod controller;
pub mod estimator;
mod hessian;
pub mod integrator;
pub mod linalg;
pub mod math;
pub mod model;
pub mod qp;
pub mod settings;

pub use controller::{
    ConfigError, Controller, DynController, FeedbackPrediction, Inspect, InspectMut, LengthError,
    ParamError, Step, StepError, StepInfo,
};
pub use estimator::{Estimator, EstimatorError, Measurement};
pub use model::{
    ConstraintInfo, ControllerInfo, InputConstraintInfo, Integrator, Model, SoftPenalty,
};
pub use settings::{
    CostParts, PhaseTimes, Policy, Preset, Settings, SettingsError, SolveInfo, SqpStatus,
};
