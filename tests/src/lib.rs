//! Cross-crate integration, differential and paper-reproduction tests of tsov: the tests live
//! in `tests/`; the oracle pieces they share (dual numbers, finite differences, the KKT
//! checker) are part of `tsov-reference`.
#![forbid(unsafe_code)]
