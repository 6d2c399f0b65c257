#![doc = include_str!("../README.md")]
#![no_std]
#![forbid(unsafe_code)]

include!("{{ i.model }}.rs");

/// Every item of the generated module, at the crate root.
pub use {{ i.model }}::*;
