//! Compiles tsov model specs (`.nmpc`) into Rust controllers from a build script, the way
//! `prost-build` compiles `.proto` files.
//!
//! A crate that embeds a controller declares the spec in its build script and includes the
//! generated module:
//!
//! ```toml
//! # Cargo.toml
//! [dependencies]
//! tsov-runtime = "0.1"
//! libm = "0.2"
//!
//! [build-dependencies]
//! tsov-build = "0.1"
//! ```
//!
//! ```no_run
//! // build.rs
//! fn main() {
//!     tsov_build::compile("model/unicycle.nmpc");
//! }
//! ```
//!
//! ```ignore
//! // src/main.rs (or lib.rs): defines `pub mod unicycle { ... }`
//! include!(concat!(env!("OUT_DIR"), "/unicycle.rs"));
//!
//! fn main() {
//!     let mut controller = unicycle::Controller::new();
//!     let step = controller.step(&[0.0, 0.0, 0.0]).expect("a finite state");
//!     println!("first move: {:?}", step.u);
//! }
//! ```
//!
//! The module is named after the spec's `model` item and is the same one `tsov gen` prints:
//! the spec's dimensions and constants, index modules (`state`, `input`, `param`, ...), a
//! zero-sized `Model` implementing `tsov_runtime::Model`, and the `Controller` alias. It
//! needs `tsov-runtime` and `libm` and nothing else, so it builds for `no_std` targets.
//! [`include_model!`] is a shorthand for the `include!` line on targets where `tsov-build`
//! itself builds (it is a host crate: a `no_std` firmware uses `include!`).
//!
//! [`Builder`] sets the options: several specs, the size of the generated code (the optional
//! kernels of [`Options`]), another output directory, or another base for the spec path the
//! generated code names.
//!
//! ```no_run
//! // build.rs of a flash-constrained firmware
//! fn main() {
//!     tsov_build::Builder::new()
//!         .spec("model/unicycle.nmpc")
//!         .compact_rk4(true)
//!         .row_hessians(false)
//!         .compile();
//! }
//! ```
//!
//! What a build does, per spec: it prints `cargo:rerun-if-changed=<spec>` (so cargo reruns
//! the build script when the spec changes), parses and validates the spec, generates the
//! module and writes `<model>.rs` into `OUT_DIR` only when its text changed (so dependants
//! are not rebuilt needlessly). A spec error prints the front end's `file:line:col: error:
//! ...` message, which cargo shows, and [`compile`] exits with status 1: no panic, no
//! backtrace. [`Builder::try_compile`] returns the [`Error`] instead, for tests and tools.
//!
//! Paths: a relative spec path is relative to the crate being built (`CARGO_MANIFEST_DIR`,
//! the build script's working directory), and messages, the generated header and the
//! module's `SPEC_PATH` name the spec as written there.
//!
//! [`Builder::c_api`] also emits each model's C front: an `extern "C"` layer to include next
//! to the module in a `staticlib` crate ([`include_c_api!`]) and the C headers, so that C
//! programs and firmware link the controller (caller-owned memory, status codes, no heap).
//!
//! [`standalone`] writes a whole crate around one generated module instead (what
//! `tsov gen --crate` does), for projects that do not want a build-time dependency on the
//! compiler.
#![forbid(unsafe_code)]
// The examples are whole build scripts, `fn main` included.
#![allow(clippy::needless_doctest_main)]

mod builder;
mod c_api;
mod error;
mod paths;
pub mod standalone;

pub use builder::{Builder, Compiled};
pub use c_api::CFiles;
pub use error::Error;
pub use tsov_codegen::{Options, write_if_changed};

/// Compiles the spec at `spec` (relative to the crate's manifest directory) into
/// `OUT_DIR/<model>.rs`: the one-line form of `Builder::new().spec(spec).compile()`, with
/// every optional kernel.
///
/// Meant for build scripts: on an error it prints the message to stderr and exits with
/// status 1 (see [`Builder::compile`]).
///
/// ```no_run
/// // build.rs
/// fn main() {
///     tsov_build::compile("model/unicycle.nmpc");
/// }
/// ```
pub fn compile(spec: impl AsRef<std::path::Path>) -> Compiled {
    let mut compiled = Builder::new().spec(spec).compile();
    // One spec in, one module out: `try_compile` fails rather than return fewer.
    compiled.swap_remove(0)
}

/// Includes the module a build script generated for the model `name` from `OUT_DIR`:
/// `include_model!(unicycle)` is `include!(concat!(env!("OUT_DIR"), "/unicycle.rs"))`, and
/// defines `mod unicycle`.
///
/// The crate using it needs `tsov-build` as a normal dependency too, so this form suits host
/// crates; a `no_std` firmware writes the `include!` line itself.
///
/// ```ignore
/// tsov_build::include_model!(unicycle);
///
/// let controller = unicycle::Controller::new();
/// ```
#[macro_export]
macro_rules! include_model {
    ($name:ident) => {
        include!(concat!(env!("OUT_DIR"), "/", stringify!($name), ".rs"));
    };
}

/// Includes the C ABI layer a build script generated for the model `name` with
/// [`Builder::c_api`]: `include_c_api!(unicycle)` is
/// `include!(concat!(env!("OUT_DIR"), "/unicycle_capi.rs"))`, and defines
/// `mod unicycle_capi`, whose `#[no_mangle] extern "C"` functions `tsov_unicycle.h` declares.
/// It refers to the module as `super::unicycle`: include both at the same level.
///
/// ```ignore
/// // src/lib.rs of a crate with crate-type = ["staticlib"]
/// tsov_build::include_model!(unicycle);
/// tsov_build::include_c_api!(unicycle);
/// ```
#[macro_export]
macro_rules! include_c_api {
    ($name:ident) => {
        include!(concat!(env!("OUT_DIR"), "/", stringify!($name), "_capi.rs"));
    };
}
