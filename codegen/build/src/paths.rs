//! Lexical path arithmetic for naming specs and pointing one crate at another.
//!
//! Lexical on purpose: the names end up in generated code and manifests, so they must not
//! depend on symlinks or on whether a file exists yet.

use std::path::{Component, Path, PathBuf};

/// The crate being built (`CARGO_MANIFEST_DIR`), else the working directory.
pub(crate) fn manifest_dir() -> PathBuf {
    std::env::var_os("CARGO_MANIFEST_DIR")
        .map(PathBuf::from)
        .or_else(|| std::env::current_dir().ok())
        .unwrap_or_default()
}

/// `path` without `.` components and with each `..` folded into the component before it.
pub(crate) fn normalize(path: &Path) -> PathBuf {
    let mut out = PathBuf::new();
    for c in path.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => match out.components().next_back() {
                Some(Component::Normal(_)) => {
                    out.pop();
                }
                // `/..` is `/`.
                Some(Component::RootDir | Component::Prefix(_)) => {}
                _ => out.push(".."),
            },
            other => out.push(other.as_os_str()),
        }
    }
    out
}

/// `path` with `/` separators on every platform (the form generated code and manifests use).
pub(crate) fn slash(path: &Path) -> String {
    let parts: Vec<String> = path
        .components()
        .filter(|c| !matches!(c, Component::CurDir))
        .map(|c| match c {
            Component::RootDir => String::new(),
            other => other.as_os_str().to_string_lossy().into_owned(),
        })
        .collect();
    if parts.is_empty() {
        ".".to_string()
    } else {
        parts.join("/")
    }
}

/// `file` relative to `root`, when it lies inside it.
pub(crate) fn name_under(file: &Path, root: &Path) -> Option<String> {
    normalize(file)
        .strip_prefix(normalize(root))
        .ok()
        .filter(|rel| rel.components().next().is_some())
        .map(slash)
}

/// The path that leads from directory `from` to `to`, both absolute; `None` when they share
/// nothing below the file-system root (then an absolute path is the clearer reference).
pub(crate) fn relative(from: &Path, to: &Path) -> Option<PathBuf> {
    let (from, to) = (normalize(from), normalize(to));
    let (f, t): (Vec<Component>, Vec<Component>) =
        (from.components().collect(), to.components().collect());
    let common = f.iter().zip(&t).take_while(|(a, b)| a == b).count();
    let shares_a_dir = f
        .iter()
        .take(common)
        .any(|c| matches!(c, Component::Normal(_)));
    if !from.is_absolute() || !to.is_absolute() || !shares_a_dir {
        return None;
    }
    let mut out = PathBuf::new();
    for _ in common..f.len() {
        out.push("..");
    }
    for c in &t[common..] {
        out.push(c.as_os_str());
    }
    if out.as_os_str().is_empty() {
        out.push(".");
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normalize_folds_dots() {
        assert_eq!(normalize(Path::new("a/./b/../c")), PathBuf::from("a/c"));
        assert_eq!(normalize(Path::new("../a/..")), PathBuf::from(".."));
        assert_eq!(normalize(Path::new("/..")), PathBuf::from("/"));
    }

    #[test]
    fn specs_are_named_from_the_root() {
        let root = Path::new("/w/ws");
        assert_eq!(
            name_under(Path::new("/w/ws/gen/../fish/specs/f.nmpc"), root).as_deref(),
            Some("fish/specs/f.nmpc")
        );
        assert_eq!(name_under(Path::new("/w/other/f.nmpc"), root), None);
        assert_eq!(slash(Path::new("./model/u.nmpc")), "model/u.nmpc");
    }

    #[test]
    fn relative_paths_climb_to_the_common_dir() {
        assert_eq!(
            relative(Path::new("/w/a/b"), Path::new("/w/runtime")),
            Some(PathBuf::from("../../runtime"))
        );
        assert_eq!(
            relative(Path::new("/elsewhere/x"), Path::new("/w/runtime")),
            None
        );
        assert_eq!(
            relative(Path::new("/w/a"), Path::new("/w/a")),
            Some(PathBuf::from("."))
        );
    }
}
