//! The tsov model-spec language.
pub mod spec;
