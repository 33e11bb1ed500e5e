//! An output must not equal, contain or lie inside an input: `--out SRC --force` would
//! replace the source, `--output MODEL` the model. Paths are compared canonically (symlinks,
//! `..`, relative paths), with an output that does not exist yet resolved through its nearest
//! existing ancestor.

use std::path::{Component, Path, PathBuf};

use crate::durability::same_file;
use crate::error::{Error, Result};

/// A path and the option it was given with, for messages.
#[derive(Clone, Copy, Debug)]
pub struct Role<'a> {
    /// The option (`--out`, `--src`, `MODEL`, ...).
    pub flag: &'a str,
    /// The path as the user gave it.
    pub path: &'a Path,
}

impl<'a> Role<'a> {
    /// A role.
    pub fn new(flag: &'a str, path: &'a Path) -> Self {
        Self { flag, path }
    }
}

/// Refuses `output` if it is the same path (or the same file, through a hard link) as an input,
/// lies inside one, or contains one; the error names both.
pub fn refuse_overlap(output: Role<'_>, inputs: &[Role<'_>]) -> Result<()> {
    let out = resolve(output.path)?;
    for input in inputs {
        let inp = resolve(input.path)?;
        let relation = if out == inp || hard_linked(output.path, input.path) {
            "is the same as"
        } else if out.starts_with(&inp) {
            "lies inside"
        } else if inp.starts_with(&out) {
            "contains"
        } else {
            continue;
        };
        return Err(Error::Overlap {
            output_role: output.flag.to_string(),
            output: output.path.to_path_buf(),
            relation,
            input_role: input.flag.to_string(),
            input: input.path.to_path_buf(),
        });
    }
    Ok(())
}

/// The canonical form of `path`: its existing part through the file system, the rest
/// lexically.
fn resolve(path: &Path) -> Result<PathBuf> {
    let abs = if path.is_absolute() {
        path.to_path_buf()
    } else {
        std::env::current_dir().map_err(Error::io("resolve", path))?.join(path)
    };
    let mut resolved = PathBuf::new();
    let mut exists = true;
    for c in abs.components() {
        match c {
            Component::Prefix(_) | Component::RootDir => resolved.push(c),
            Component::CurDir => {}
            Component::ParentDir if exists => resolved = canonical(&resolved.join(".."), path)?.unwrap_or(resolved),
            Component::ParentDir => {
                resolved.pop();
            }
            Component::Normal(name) => {
                resolved.push(name);
                if exists {
                    match canonical(&resolved, path)? {
                        Some(c) => resolved = c,
                        None => exists = false,
                    }
                }
            }
        }
    }
    Ok(resolved)
}

/// `Some(canonical path)`, or `None` where it does not exist.
fn canonical(p: &Path, shown: &Path) -> Result<Option<PathBuf>> {
    match std::fs::canonicalize(p) {
        Ok(c) => Ok(Some(c)),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(Error::Io { op: "resolve", path: shown.to_path_buf(), source: e }),
    }
}

/// Two existing paths naming one file (a hard link has no canonical form to compare).
fn hard_linked(a: &Path, b: &Path) -> bool {
    match (std::fs::metadata(a), std::fs::metadata(b)) {
        (Ok(x), Ok(y)) => same_file(&x, &y).unwrap_or(false),
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn relation(out: &Path, inp: &Path) -> Option<&'static str> {
        match refuse_overlap(Role::new("--out", out), &[Role::new("--src", inp)]) {
            Ok(()) => None,
            Err(Error::Overlap { relation, .. }) => Some(relation),
            Err(e) => panic!("{e}"),
        }
    }

    #[test]
    fn equal_inside_and_containing_paths_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let src = dir.path().join("src");
        std::fs::create_dir_all(src.join("img")).unwrap();
        std::fs::write(src.join("img/a.png"), b"x").unwrap();
        assert_eq!(relation(&src, &src), Some("is the same as"));
        assert_eq!(relation(&src.join("img"), &src), Some("lies inside"));
        assert_eq!(relation(&src.join("new/deeper"), &src), Some("lies inside"), "a missing output resolves through its ancestor");
        assert_eq!(relation(dir.path(), &src), Some("contains"));
        assert_eq!(relation(&src.join("img/../img/a.png"), &src.join("img/a.png")), Some("is the same as"));
        assert_eq!(relation(&src.join("missing/../img/a.png"), &src.join("img/a.png")), Some("is the same as"));
        assert_eq!(relation(&dir.path().join("src2"), &src), None, "a shared name prefix is not containment");
        assert_eq!(relation(&dir.path().join("out"), &src), None);
    }

    #[cfg(unix)]
    #[test]
    fn symlinks_and_hard_links_are_seen_through() {
        let dir = tempfile::tempdir().unwrap();
        let model = dir.path().join("m.tflite");
        std::fs::write(&model, b"m").unwrap();
        std::os::unix::fs::symlink(dir.path(), dir.path().join("alias")).unwrap();
        std::fs::hard_link(&model, dir.path().join("hard.tflite")).unwrap();
        assert_eq!(relation(&dir.path().join("alias/m.tflite"), &model), Some("is the same as"));
        assert_eq!(relation(&dir.path().join("hard.tflite"), &model), Some("is the same as"));
    }

    #[test]
    fn the_message_names_both_paths() {
        let dir = tempfile::tempdir().unwrap();
        let err = refuse_overlap(Role::new("--output", dir.path()), &[Role::new("--input", dir.path())]).unwrap_err().to_string();
        let shown = dir.path().display().to_string();
        assert_eq!(err, format!("refusing to write --output {shown}: it is the same as the input --input {shown}"));
    }
}
