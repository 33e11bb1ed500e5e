//! Temporary siblings: `.NAME.tmp-PID-N`, hidden (dataset listings skip dot files) and unique
//! per process and call, so that two writers never share one. A writer holds a lock on its
//! temporary while it is in flight; one left by a killed process is unlocked, which is how
//! [`remove_stale`] tells it from one still being written.

use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use crate::error::{Error, Result};

static NEXT: AtomicU64 = AtomicU64::new(0);

const MARK: &str = ".tmp-";

/// The final component of `target`, which every output must have.
pub(crate) fn file_name(target: &Path) -> Result<String> {
    target.file_name().map(|n| n.to_string_lossy().into_owned()).ok_or_else(|| Error::Io {
        op: "use as an output",
        path: target.to_path_buf(),
        source: std::io::Error::new(std::io::ErrorKind::InvalidInput, "the path has no file name"),
    })
}

/// A fresh temporary path beside `target`.
pub(crate) fn temp_sibling(target: &Path) -> Result<PathBuf> {
    let n = NEXT.fetch_add(1, Ordering::Relaxed);
    Ok(target.with_file_name(format!(".{}{MARK}{}-{n}", file_name(target)?, std::process::id())))
}

/// Whether `name` is a temporary of this crate (of any target).
pub fn is_temp_name(name: &str) -> bool {
    let Some(rest) = name.strip_prefix('.') else { return false };
    let Some((_, tail)) = rest.rsplit_once(MARK) else { return false };
    let digits = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit());
    tail.split_once('-').is_some_and(|(pid, n)| digits(pid) && digits(n))
}

/// Whether `name` is a temporary of the target named `target_name`.
pub(crate) fn is_temp_of(name: &str, target_name: &str) -> bool {
    is_temp_name(name) && name[1..].strip_prefix(target_name).is_some_and(|rest| rest.starts_with(MARK))
}

/// Locks a temporary for as long as the returned handle lives; `None` where the platform cannot
/// (then [`remove_stale`] leaves it alone).
pub(crate) fn hold(path: &Path) -> Option<File> {
    let f = File::open(path).ok()?;
    f.try_lock().ok()?;
    Some(f)
}

/// Removes the temporaries in `dir` that `wanted` selects and no live writer holds.
pub(crate) fn remove_stale(dir: &Path, wanted: impl Fn(&str) -> bool) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for entry in entries.filter_map(|e| e.ok()) {
        let name = entry.file_name().to_string_lossy().into_owned();
        if !wanted(&name) {
            continue;
        }
        let path = entry.path();
        let Ok(f) = File::open(&path) else { continue };
        if f.try_lock().is_err() {
            continue; // a writer is still at work
        }
        // Best effort: a leftover costs disk space, never correctness.
        let _ = if path.is_dir() { std::fs::remove_dir_all(&path) } else { std::fs::remove_file(&path) };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn temp_names_are_recognised_and_tied_to_their_target() {
        let t = temp_sibling(Path::new("/x/model.tflite")).unwrap();
        let name = t.file_name().unwrap().to_str().unwrap();
        assert!(is_temp_name(name), "{name}");
        assert!(is_temp_of(name, "model.tflite"));
        assert!(!is_temp_of(name, "model"));
        for not in ["model.tflite", ".model.tflite", ".a.tmp-", ".a.tmp-12", ".a.tmp-x-1", "a.tmp-1-2"] {
            assert!(!is_temp_name(not), "{not}");
        }
    }

    #[test]
    fn stale_temporaries_go_and_held_ones_stay() {
        let dir = tempfile::tempdir().unwrap();
        let stale = temp_sibling(&dir.path().join("a")).unwrap();
        let live = temp_sibling(&dir.path().join("a")).unwrap();
        std::fs::write(&stale, b"x").unwrap();
        std::fs::write(&live, b"y").unwrap();
        std::fs::write(dir.path().join("a"), b"keep").unwrap();
        let _held = hold(&live).unwrap();
        remove_stale(dir.path(), |n| is_temp_of(n, "a"));
        assert!(!stale.exists());
        assert!(live.exists());
        assert!(dir.path().join("a").exists());
    }
}
