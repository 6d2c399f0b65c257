//! What the controller reports on misuse: a non-finite state, an unknown parameter, mode or
//! controller, invalid settings, a slice of the wrong length. Solver outcomes are not errors
//! but statuses ([`SqpStatus`](crate::SqpStatus)).

use core::fmt;

use crate::settings::SettingsError;

/// A slice handed to a [`DynController`](super::DynController) method whose length is not the
/// controller's dimension; nothing was changed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LengthError {
    /// The argument (`"x"`, `"u"`, `"w"`, `"x0"`, `"g"`).
    pub what: &'static str,
    /// The length the controller's dimensions require.
    pub expected: usize,
    /// The length given.
    pub found: usize,
}

impl LengthError {
    /// `s` as an array of `K` entries, or the error naming `what`.
    pub(super) fn array<'s, const K: usize>(
        what: &'static str,
        s: &'s [f64],
    ) -> Result<&'s [f64; K], Self> {
        s.try_into().map_err(|_| Self {
            what,
            expected: K,
            found: s.len(),
        })
    }

    /// `s` as a mutable array of `K` entries, or the error naming `what`.
    pub(super) fn array_mut<'s, const K: usize>(
        what: &'static str,
        s: &'s mut [f64],
    ) -> Result<&'s mut [f64; K], Self> {
        let found = s.len();
        s.try_into().map_err(|_| Self {
            what,
            expected: K,
            found,
        })
    }
}

impl fmt::Display for LengthError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "`{}` has {} entries, the controller needs {}",
            self.what, self.found, self.expected
        )
    }
}

/// Misuse of [`Controller::step`](super::Controller::step).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StepError {
    /// The measured state contains NaN or ±inf; nothing was changed.
    NonFiniteState,
    /// A slice argument of [`DynController::step`](super::DynController::step) has the wrong
    /// length; nothing was changed.
    Length(LengthError),
}

impl fmt::Display for StepError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NonFiniteState => f.write_str("the measured state is not finite"),
            Self::Length(e) => e.fmt(f),
        }
    }
}

impl From<LengthError> for StepError {
    fn from(e: LengthError) -> Self {
        Self::Length(e)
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
impl std::error::Error for LengthError {}
#[cfg(feature = "std")]
impl std::error::Error for StepError {}
#[cfg(feature = "std")]
impl std::error::Error for ParamError {}
#[cfg(feature = "std")]
impl std::error::Error for ConfigError {}
