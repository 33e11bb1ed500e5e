//! Output folders of the resumable verbs (`pipeline`, `cv`): a run writes only into an empty
//! folder or one that its own earlier start recorded, so it never replaces a user's files that
//! happen to share a name with its outputs (`model.tflite`, `teacher/best.ckpt`, …).

use std::ffi::OsString;
use std::path::Path;

use anyhow::{Context, bail};
use nanou_io::{LOCK_FILE, is_temp_name};

/// Refuses an existing `dir` that holds no `record` file and any entry besides nanou's lock and
/// temporaries and `own`, the entries an unrecorded start of `verb` may leave behind. Called
/// before the lock, so that a foreign folder is not even given a lock file.
pub fn refuse_foreign(dir: &Path, record: &str, own: &[&str], verb: &str) -> anyhow::Result<()> {
    if !dir.is_dir() || dir.join(record).exists() {
        return Ok(());
    }
    if let Some(name) = first_entry_besides(dir, own)? {
        bail!(
            "{} holds files that no `nanou {verb}` run made (for one, {}) and no {record}: choose a new or empty --out \
             (the run would write its outputs there, replacing files of the same names)",
            dir.display(),
            name.to_string_lossy()
        );
    }
    Ok(())
}

/// The first entry of `dir` that is not nanou's lock, one of its temporaries or in `own`.
pub fn first_entry_besides(dir: &Path, own: &[&str]) -> anyhow::Result<Option<OsString>> {
    for entry in std::fs::read_dir(dir).with_context(|| format!("reading {}", dir.display()))? {
        let name = entry.with_context(|| format!("reading {}", dir.display()))?.file_name();
        if name != LOCK_FILE && !name.to_str().is_some_and(is_temp_name) && !own.iter().any(|o| name == *o) {
            return Ok(Some(name));
        }
    }
    Ok(None)
}
