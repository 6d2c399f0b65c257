//! Result directories written whole: a run's files go to a temporary directory next to the
//! destination and are renamed into place only when all of them are written, with a
//! `run.json` manifest.
//!
//! [`OutputDir::prepare`] checks the destination *before* any computation: it must be absent,
//! an empty directory, or — with `force` — a directory an earlier tsov run wrote (it holds a
//! `run.json` manifest), never any other non-empty directory. The temporary directory is
//! created in the destination's parent at once, so an unwritable place fails in
//! milliseconds, not after a 20-minute sweep. [`OutputDir::commit`] writes the manifest and
//! swaps the directories: a reader sees the old run or the new one, never a mix, and a failed
//! run leaves the old one untouched (the temporary directory is removed when the
//! [`OutputDir`] is dropped uncommitted).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

use serde::{Deserialize, Serialize};

use crate::SimError;

/// The manifest's file name.
pub const MANIFEST: &str = "run.json";

/// What `run.json` records about the run that wrote a directory.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// Always `tsov`: the mark of a directory tsov may replace.
    pub tool: String,
    /// The tsov version.
    pub version: String,
    /// The command line, program name first.
    pub command_line: Vec<String>,
    /// The spec files compiled into the binary, with the sha256 of each (as the generated
    /// code records it).
    pub specs: BTreeMap<String, String>,
    /// The run's seed, if it has one.
    pub seed: Option<u64>,
    /// When the run started (UTC, RFC 3339).
    pub started_utc: String,
    /// When the run finished writing (UTC, RFC 3339).
    pub finished_utc: String,
    /// Every file of the directory but the manifest, relative to it, sorted.
    pub files: Vec<String>,
}

impl Manifest {
    /// A manifest for this process's command line, started now; `finished_utc` and `files`
    /// are filled in by [`OutputDir::commit`].
    pub fn new(seed: Option<u64>) -> Self {
        let now = utc_now();
        Manifest {
            tool: "tsov".into(),
            version: env!("CARGO_PKG_VERSION").into(),
            command_line: std::env::args_os()
                .map(|a| a.to_string_lossy().into_owned())
                .collect(),
            specs: crate::nmpc::spec_hashes()
                .iter()
                .map(|(p, h)| ((*p).to_owned(), (*h).to_owned()))
                .collect(),
            seed,
            started_utc: now.clone(),
            finished_utc: now,
            files: Vec::new(),
        }
    }
}

/// A result directory being written: see the module docs.
#[derive(Debug)]
pub struct OutputDir {
    destination: PathBuf,
    temporary: PathBuf,
    force: bool,
    committed: bool,
}

fn error(path: &Path, message: impl Into<String>) -> SimError {
    SimError::io(path, std::io::Error::other(message.into()))
}

/// Whether `dir` holds a manifest written by tsov.
pub fn is_tsov_dir(dir: &Path) -> bool {
    std::fs::read_to_string(dir.join(MANIFEST))
        .ok()
        .and_then(|t| serde_json::from_str::<Manifest>(&t).ok())
        .is_some_and(|m| m.tool == "tsov")
}

impl OutputDir {
    /// Checks `destination` (module docs) and creates the temporary directory beside it.
    pub fn prepare(destination: &Path, force: bool) -> Result<Self, SimError> {
        let Some(name) = destination.file_name() else {
            return Err(error(
                destination,
                "the output must name a directory (not `.`, `..` or a root)",
            ));
        };
        match std::fs::symlink_metadata(destination) {
            Ok(m) if m.file_type().is_symlink() => {
                return Err(error(
                    destination,
                    "is a symbolic link; give the directory it points to",
                ));
            }
            Ok(m) if !m.is_dir() => {
                return Err(error(destination, "exists and is not a directory"));
            }
            Ok(_) => {
                let empty = std::fs::read_dir(destination)
                    .map_err(|e| SimError::io(destination, e))?
                    .next()
                    .is_none();
                if !empty && !force {
                    return Err(error(
                        destination,
                        "already holds files; refusing to overwrite them (pass --force to \
                         replace an earlier tsov run's output)",
                    ));
                }
                if !empty && !is_tsov_dir(destination) {
                    return Err(error(
                        destination,
                        format!(
                            "is not empty and holds no tsov {MANIFEST}: refusing to remove \
                             it, even with --force"
                        ),
                    ));
                }
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(SimError::io(destination, e)),
        }
        let parent = match destination.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        std::fs::create_dir_all(&parent).map_err(|e| SimError::io(&parent, e))?;
        let stamp = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos());
        let temporary = parent.join(format!(
            ".{}.tsov-tmp-{}-{stamp}",
            name.to_string_lossy(),
            std::process::id()
        ));
        std::fs::create_dir(&temporary).map_err(|e| SimError::io(&temporary, e))?;
        Ok(OutputDir {
            destination: destination.to_path_buf(),
            temporary,
            force,
            committed: false,
        })
    }

    /// Where the run writes its files until [`OutputDir::commit`].
    pub fn path(&self) -> &Path {
        &self.temporary
    }

    /// The destination.
    pub fn destination(&self) -> &Path {
        &self.destination
    }

    /// Writes `manifest` (finished now, with the directory's files) and moves the directory
    /// into place, replacing an earlier tsov run's output there.
    pub fn commit(mut self, mut manifest: Manifest) -> Result<PathBuf, SimError> {
        manifest.finished_utc = utc_now();
        manifest.files = list_files(&self.temporary)?;
        crate::write_json(&self.temporary.join(MANIFEST), &manifest)?;
        let dest = self.destination.clone();
        if dest.exists() {
            // Checked by `prepare`, and again here (another run may have written it since):
            // empty, or with `force` an earlier tsov run's. Move it aside, move the new one
            // in, then delete the old one.
            let empty = std::fs::read_dir(&dest)
                .map_err(|e| SimError::io(&dest, e))?
                .next()
                .is_none();
            let replaceable = empty || (self.force && is_tsov_dir(&dest));
            if !replaceable {
                return Err(error(
                    &dest,
                    "was written by another run meanwhile; this run's results are not kept",
                ));
            }
            let old = self.temporary.with_file_name(
                self.temporary
                    .file_name()
                    .map(|n| n.to_string_lossy().replace("tsov-tmp", "tsov-old"))
                    .unwrap_or_else(|| ".tsov-old".into()),
            );
            std::fs::rename(&dest, &old).map_err(|e| SimError::io(&dest, e))?;
            if let Err(e) = std::fs::rename(&self.temporary, &dest) {
                let _ = std::fs::rename(&old, &dest);
                return Err(SimError::io(&dest, e));
            }
            std::fs::remove_dir_all(&old).map_err(|e| SimError::io(&old, e))?;
        } else {
            std::fs::rename(&self.temporary, &dest).map_err(|e| SimError::io(&dest, e))?;
        }
        self.committed = true;
        Ok(dest)
    }
}

impl Drop for OutputDir {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_dir_all(&self.temporary);
        }
    }
}

/// The files under `dir`, relative to it, sorted (`/` separated).
fn list_files(dir: &Path) -> Result<Vec<String>, SimError> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).map_err(|e| SimError::io(&d, e))? {
            let entry = entry.map_err(|e| SimError::io(&d, e))?;
            let path = entry.path();
            if path.is_dir() {
                stack.push(path);
            } else if let Ok(rel) = path.strip_prefix(dir) {
                let rel: Vec<String> = rel
                    .components()
                    .map(|c| c.as_os_str().to_string_lossy().into_owned())
                    .collect();
                let rel = rel.join("/");
                if rel != MANIFEST {
                    out.push(rel);
                }
            }
        }
    }
    out.sort();
    Ok(out)
}

/// The current time in UTC as RFC 3339 (`2024-05-01T12:34:56Z`).
pub fn utc_now() -> String {
    let secs = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    rfc3339(secs)
}

/// `secs` seconds after 1970-01-01T00:00:00Z as RFC 3339 (civil-from-days, proleptic
/// Gregorian).
pub fn rfc3339(secs: u64) -> String {
    let days = (secs / 86_400) as i64;
    let rem = secs % 86_400;
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("tsov-output-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn dates() {
        assert_eq!(rfc3339(0), "1970-01-01T00:00:00Z");
        assert_eq!(rfc3339(951_782_400), "2000-02-29T00:00:00Z");
        assert_eq!(rfc3339(1_700_000_000), "2023-11-14T22:13:20Z");
    }

    #[test]
    fn writes_whole_refuses_foreign_and_replaces_with_force() {
        let root = scratch("whole");
        let dest = root.join("run");
        let out = OutputDir::prepare(&dest, false).unwrap();
        std::fs::write(out.path().join("a.txt"), "one").unwrap();
        assert!(!dest.exists(), "nothing in place before commit");
        out.commit(Manifest::new(Some(1))).unwrap();
        assert!(is_tsov_dir(&dest));
        let m: Manifest =
            serde_json::from_str(&std::fs::read_to_string(dest.join(MANIFEST)).unwrap()).unwrap();
        assert_eq!(m.files, vec!["a.txt".to_owned()]);
        assert_eq!(m.seed, Some(1));

        // A second run: refused without --force, replaces everything with it.
        let e = OutputDir::prepare(&dest, false).unwrap_err().to_string();
        assert!(e.contains("--force"), "{e}");
        let out = OutputDir::prepare(&dest, true).unwrap();
        std::fs::write(out.path().join("b.txt"), "two").unwrap();
        out.commit(Manifest::new(None)).unwrap();
        assert!(!dest.join("a.txt").exists(), "the old run's files are gone");
        assert!(dest.join("b.txt").exists());

        // A failed run (dropped uncommitted) leaves the previous run and no temporary files.
        let out = OutputDir::prepare(&dest, true).unwrap();
        std::fs::write(out.path().join("c.txt"), "three").unwrap();
        drop(out);
        assert!(dest.join("b.txt").exists() && !dest.join("c.txt").exists());
        let leftovers = std::fs::read_dir(&root).unwrap().count();
        assert_eq!(leftovers, 1, "only the destination remains");

        // A directory tsov did not write is never removed.
        let foreign = root.join("foreign");
        std::fs::create_dir_all(&foreign).unwrap();
        std::fs::write(foreign.join("thesis.tex"), "keep").unwrap();
        let e = OutputDir::prepare(&foreign, true).unwrap_err().to_string();
        assert!(e.contains("refusing to remove"), "{e}");
        assert!(OutputDir::prepare(&root.join("run/b.txt"), true).is_err());
        assert!(OutputDir::prepare(Path::new(".."), true).is_err());
        std::fs::remove_dir_all(&root).unwrap();
    }
}
