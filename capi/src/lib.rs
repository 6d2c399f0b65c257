//! The C front of tsov: for one model spec, a C ABI layer (Rust source that wraps the
//! generated controller in `extern "C"` functions) and the C header that declares it.
//!
//! ```text
//! ModelSpec ──▶ tsov-codegen ──▶ <model>.rs         the controller (pub mod <model>)
//!           ──▶ tsov-capi    ──▶ <model>_capi.rs    pub mod <model>_capi: #[no_mangle] extern "C" fns
//!                            ──▶ tsov_<model>.h     the model's C API (includes tsov.h)
//!                            ──▶ tsov.h             the types every model shares
//! ```
//!
//! A crate with `crate-type = ["staticlib"]` includes the module and the layer side by side
//! (`include!` both at the crate root, or let the build API do it) and builds a library that
//! C links against, for the host or a bare-metal target such as `thumbv7em-none-eabihf`.
//!
//! Design:
//! - **The embedder owns the memory.** `tsov_<model>_size()` and `_align()` say how much;
//!   `_init(mem, len, &ctl)` builds the controller in it. Neither side allocates. The first
//!   8 bytes hold an initialisation mark derived from the spec's hash, so a handle that was
//!   never initialised, or belongs to another model, is `TSOV_ERR_NOT_INITIALIZED` rather
//!   than undefined behaviour.
//! - **Every failure is a code.** Each function returns a `tsov_status` (`int32_t`), and
//!   checks NULL and misaligned pointers, short buffers, outputs overlapping the
//!   controller, non-finite states and values, and every setting before it changes
//!   anything. The statuses, solve statuses and settings fields come from one table
//!   ([`tables`]) that renders both the header and the layer.
//! - **Nothing panics.** `catch_unwind` does not exist in `no_std` with `panic = "abort"`,
//!   so the layer is written so that no panic can start in it (no indexing, no `unwrap`,
//!   no overflowing arithmetic, only exhaustive matches), and the runtime below it returns a
//!   status for every input by its own invariant. A library built with `panic = "abort"`
//!   could at worst abort; it never unwinds into C.
//! - **`unsafe` lives in the layer only**, each block with a `// SAFETY:` comment (the
//!   module turns on `clippy::undocumented_unsafe_blocks`); the runtime keeps
//!   `forbid(unsafe_code)`.
//! - **The header and the layer are askama templates**, not cbindgen output: the header
//!   carries what only the spec knows (dimensions as `#define`s, every name as an enum
//!   constant and a string, the bounds and default parameters, documentation of each
//!   function), the per-model function names are generated anyway, and a generator that
//!   renders both sides from the same tables cannot let them drift. cbindgen would need the
//!   generated crate parsed after generation and could not produce the name tables. Rust
//!   source is emitted through a template rather than `quote` because the `// SAFETY:`
//!   comments are part of the product, and `quote` drops comments; the rendered layer is
//!   checked to parse with `syn` before it is returned.
//! - **Two sides, one spec.** The layer asserts at compile time that the module it wraps has
//!   its dimensions and spec hash; the header's inline `_check_header()` compares the
//!   header's hash, ABI version and struct sizes with the linked library's at run time.
#![forbid(unsafe_code)]

mod names;
mod render;
pub mod tables;

use std::fmt;

use tsov_model_spec::spec::ModelSpec;

/// The version of the C ABI (`TSOV_ABI_VERSION`): changes whenever a struct, an enum value
/// or a function signature of the generated API changes incompatibly.
pub const ABI_VERSION: u32 = 1;

/// The file name of the header every model shares.
pub const COMMON_HEADER: &str = "tsov.h";

/// What to generate.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Options {
    /// The Rust path of the generated model module, as the layer will see it (default
    /// `super::<model>`: the module and the layer included side by side).
    pub model_path: Option<String>,
    /// A memory budget in bytes: the layer's build fails when the controller needs more, and
    /// the header defines `TSOV_<MODEL>_MAX_SIZE` for static buffers.
    pub max_size: Option<usize>,
}

/// The generated C front of one model.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CApi {
    /// The model's name.
    pub model: String,
    /// The layer: Rust source of `pub mod <model>_capi { ... }`, fit for `include!`.
    pub layer: String,
    /// The layer's file name, `<model>_capi.rs`.
    pub layer_name: String,
    /// The model's header text.
    pub header: String,
    /// The model's header file name, `tsov_<model>.h`.
    pub header_name: String,
    /// The text of [`COMMON_HEADER`] (the same for every model).
    pub common_header: String,
}

/// Why the C front could not be generated.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum CApiError {
    /// A name of the spec cannot be a C identifier.
    Name(String),
    /// A number of the spec cannot be written in C (NaN).
    Value(String),
    /// A template failed to render, or the layer did not parse (a generator bug).
    Template(String),
}

impl fmt::Display for CApiError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CApiError::Name(m) | CApiError::Value(m) => write!(f, "error: {m}"),
            CApiError::Template(m) => write!(f, "error: C API template: {m}"),
        }
    }
}

impl std::error::Error for CApiError {}

/// Generates the C front of `spec`. `spec_name` names the spec in the files' first lines
/// (as the generated module does) and `spec_sha256` is the hex SHA-256 of its source (the
/// module's `SPEC_SHA256`, which the layer checks at compile time).
pub fn generate(
    spec: &ModelSpec,
    spec_name: &str,
    spec_sha256: &str,
    options: &Options,
) -> Result<CApi, CApiError> {
    render::render(spec, spec_name, spec_sha256, options)
}

/// The text of [`COMMON_HEADER`].
pub fn common_header() -> Result<String, CApiError> {
    render::common_header()
}
