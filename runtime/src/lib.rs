//! tsov runtime.
#![no_std]
pub mod model;
