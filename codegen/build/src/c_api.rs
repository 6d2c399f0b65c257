//! The C front of a build (`Builder::c_api`): the ABI layer next to each module and the
//! headers a C compiler reads.

use std::path::{Path, PathBuf};

use tsov_codegen::ModelSpec;

use crate::error::Error;

/// Where the C front of a build goes, and its memory budget.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub(crate) struct CApiOptions {
    /// Emit the C front at all.
    pub enabled: bool,
    /// A directory that also receives the headers (relative to the manifest directory).
    pub header_dir: Option<PathBuf>,
    /// The memory budget of one controller in bytes (`TSOV_<MODEL>_MAX_SIZE`).
    pub max_size: Option<usize>,
}

/// The files of one model's C front.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CFiles {
    /// The ABI layer, `<out dir>/<model>_capi.rs`: include it next to the module
    /// ([`crate::include_c_api!`]).
    pub layer: PathBuf,
    /// The model's header, `<out dir>/include/tsov_<model>.h`.
    pub header: PathBuf,
    /// The header every model shares, `<out dir>/include/tsov.h`.
    pub common_header: PathBuf,
    /// The directory given to [`crate::Builder::c_header_dir`], which holds copies of both
    /// headers.
    pub header_dir: Option<PathBuf>,
}

/// Generates and writes the C front of `spec` (each file only when its text changed).
pub(crate) fn write(
    spec: &ModelSpec,
    spec_name: &str,
    source: &str,
    out_dir: &Path,
    base: &Path,
    options: &CApiOptions,
) -> Result<CFiles, Error> {
    let c = tsov_capi::generate(
        spec,
        spec_name,
        &tsov_codegen::sha256_hex(source),
        &tsov_capi::Options {
            model_path: None,
            max_size: options.max_size,
        },
    )
    .map_err(|source| Error::CApi {
        spec: spec_name.to_string(),
        source,
    })?;
    let layer = out_dir.join(&c.layer_name);
    tsov_codegen::write_if_changed(&layer, &c.layer).map_err(Error::Write)?;
    let include = out_dir.join("include");
    let header_dir = options.header_dir.as_ref().map(|d| base.join(d));
    for dir in std::iter::once(&include).chain(header_dir.as_ref()) {
        std::fs::create_dir_all(dir)
            .map_err(|e| Error::Crate(format!("{}: cannot create: {e}", dir.display())))?;
        let common = dir.join(tsov_capi::COMMON_HEADER);
        tsov_codegen::write_if_changed(&common, &c.common_header).map_err(Error::Write)?;
        let header = dir.join(&c.header_name);
        tsov_codegen::write_if_changed(&header, &c.header).map_err(Error::Write)?;
    }
    Ok(CFiles {
        layer,
        header: include.join(&c.header_name),
        common_header: include.join(tsov_capi::COMMON_HEADER),
        header_dir,
    })
}
