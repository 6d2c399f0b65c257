//! tsov runtime: the allocation-free, panic-free NMPC solver every generated controller runs on.
//!
//! The crate is `#![no_std]` so the same controller runs on a microcontroller and on the host;
//! every dimension is a const generic, so the whole solver workspace is plain fixed-size arrays
//! owned by [`Controller`] and nothing on the hot path allocates.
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
pub mod integrator;
pub mod linalg;
pub mod model;
pub mod qp;
#[cfg(feature = "reference")]
pub mod reference;
pub mod settings;

pub use controller::{ConfigError, Controller, ParamError, Step, StepError};
pub use model::{ConstraintInfo, ControllerInfo, Integrator, Model, SoftPenalty};
pub use settings::{CostParts, Settings, SettingsError, SolveInfo, SqpStatus};
