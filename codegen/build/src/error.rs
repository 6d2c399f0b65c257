//! [`Error`]: what can stop a build, each with the message a build script prints.

use std::fmt;

use tsov_codegen::CodegenError;
use tsov_model_spec::SpecError;

/// Why compiling a spec failed. `Display` gives the message [`crate::Builder::compile`]
/// prints: `file:line:col: error: ...` for a spec error, `file: error: ...` otherwise.
#[derive(Debug)]
pub enum Error {
    /// No output directory: `OUT_DIR` is not set (not a build script) and
    /// [`crate::Builder::out_dir`] was not called.
    NoOutDir,
    /// The spec file could not be read.
    Read {
        /// The spec, as named in messages.
        spec: String,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The spec does not parse or validate.
    Spec(SpecError),
    /// Two specs of one build define the same model (they would write the same file).
    DuplicateModel {
        /// The second spec.
        spec: String,
        /// The model both define.
        model: String,
        /// The first spec.
        other: String,
    },
    /// The compiler failed on a valid spec (a name clash in the generated code, or a bug).
    Codegen {
        /// The spec.
        spec: String,
        /// What the compiler reported.
        source: CodegenError,
    },
    /// The C front could not be generated (a spec name that is not a C identifier).
    CApi {
        /// The spec.
        spec: String,
        /// What the C generator reported.
        source: tsov_capi::CApiError,
    },
    /// Writing a generated file failed.
    Write(CodegenError),
    /// A standalone crate's package name is not one cargo accepts.
    InvalidName(String),
    /// A standalone crate's directory exists and is not empty, and
    /// [`crate::standalone::Crate::force`] was not set.
    NotEmpty(std::path::PathBuf),
    /// Writing a standalone crate failed ([`crate::standalone`]).
    Crate(String),
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::NoOutDir => write!(
                f,
                "error: OUT_DIR is not set (tsov_build::compile runs in a build script; \
                 elsewhere give Builder::out_dir)"
            ),
            Error::Read { spec, source } => {
                write!(f, "{spec}: error: cannot read the spec: {source}")
            }
            Error::Spec(e) => write!(f, "{e}"),
            Error::DuplicateModel { spec, model, other } => {
                write!(
                    f,
                    "{spec}: error: model `{model}` is also defined by {other}"
                )
            }
            Error::Codegen { spec, source } => write!(f, "{spec}: {source}"),
            Error::CApi { spec, source } => write!(f, "{spec}: {source}"),
            Error::Write(e) => write!(f, "{e}"),
            Error::NotEmpty(dir) => write!(f, "{}: error: exists and is not empty", dir.display()),
            Error::InvalidName(name) => write!(
                f,
                "error: `{name}` is not a valid package name (ASCII letters, digits, `-` and \
                 `_`, starting with a letter)"
            ),
            Error::Crate(m) => write!(f, "error: {m}"),
        }
    }
}

impl std::error::Error for Error {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Error::Read { source, .. } => Some(source),
            Error::Spec(e) => Some(e),
            Error::Codegen { source, .. } | Error::Write(source) => Some(source),
            Error::CApi { source, .. } => Some(source),
            Error::NoOutDir
            | Error::DuplicateModel { .. }
            | Error::InvalidName(_)
            | Error::NotEmpty(_)
            | Error::Crate(_) => None,
        }
    }
}
