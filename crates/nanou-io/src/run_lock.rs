//! Run folders are owned: `train`, `cv` and `pipeline` hold an exclusive lock on their `--out`
//! for as long as they run, so a second process is refused instead of silently sharing (and
//! then owning) every file. The kernel drops the lock when its holder dies, so a killed run
//! never leaves a folder locked.

use std::fs::{File, OpenOptions, TryLockError};
use std::io::Write;
use std::path::{Path, PathBuf};

use crate::durability::same_file;
use crate::error::{Error, Result};
use crate::set_aside::set_aside;
use crate::temp_name::{is_temp_name, remove_stale};

/// The lock file inside a run folder; it holds the pid of the process that owns the folder.
/// Only the lock's holder deletes it, while holding it, and only with the folder it created
/// (see `Drop`): a process that opened the file meanwhile finds it gone and retries, so two
/// processes never hold two different lock files of one folder.
pub const LOCK_FILE: &str = ".nanou-lock";

/// An exclusive lock on a run folder, released on drop.
#[derive(Debug)]
pub struct RunLock {
    _file: File,
    dir: PathBuf,
    /// Whether [`RunLock::acquire`] made the folder: then a run that fails before writing
    /// anything into it leaves none behind.
    created: bool,
}

impl RunLock {
    /// Creates `dir` if needed and locks it, or fails with [`Error::InUse`] naming the holder.
    /// Temporaries left in `dir` by a killed writer are removed (nobody else writes there now).
    /// A folder it creates is removed again on drop if the lock file is all it holds then.
    pub fn acquire(dir: &Path) -> Result<Self> {
        let created = match std::fs::metadata(dir) {
            Ok(m) if !m.is_dir() => return Err(Error::Io { op: "use as an output folder", path: dir.to_path_buf(), source: std::io::Error::other("a file is in the way") }),
            Ok(_) => false,
            Err(_) => true,
        };
        let path = dir.join(LOCK_FILE);
        // A folder moved aside (or an empty one removed by its creator) between open and lock
        // leaves us holding its old lock file: retry on the file now at `path`.
        for _ in 0..8 {
            std::fs::create_dir_all(dir).map_err(Error::io("create", dir))?;
            let file = match OpenOptions::new().read(true).write(true).create(true).truncate(false).open(&path) {
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => continue, // its creator just removed it
                r => r.map_err(Error::io("open", &path))?,
            };
            match file.try_lock() {
                Ok(()) => {}
                Err(TryLockError::WouldBlock) => return Err(Error::InUse { path: dir.to_path_buf(), holder: holder(&path) }),
                Err(TryLockError::Error(e)) => return Err(Error::Io { op: "lock", path, source: e }),
            }
            if !still_at(&file, &path) {
                continue;
            }
            file.set_len(0).map_err(Error::io("write", &path))?;
            (&file).write_all(format!("{}\n", std::process::id()).as_bytes()).map_err(Error::io("write", &path))?;
            remove_stale(dir, is_temp_name);
            return Ok(Self { _file: file, dir: dir.to_path_buf(), created });
        }
        Err(Error::InUse { path: dir.to_path_buf(), holder: None })
    }

    /// The locked folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Moves the locked folder to `NAME.old-<time>` (under the lock, so no process can be
    /// writing into it meanwhile) and locks a fresh empty folder in its place. Returns the new
    /// lock and where the old folder went.
    pub fn set_aside(self) -> Result<(Self, PathBuf)> {
        // Once moved, `self.dir` names the fresh folder (or, if acquiring fails, another
        // process's): this lock must never remove it.
        let mut moved = self;
        moved.created = false;
        let old = set_aside(&moved.dir)?;
        let fresh = Self::acquire(&moved.dir)?;
        drop(moved);
        Ok((fresh, old))
    }
}

impl Drop for RunLock {
    /// Removes a folder this lock created if nothing but the lock file is in it, unlinking the
    /// file while still holding it: a process that opened it meanwhile finds it gone
    /// ([`still_at`]) and retries.
    fn drop(&mut self) {
        if self.created && holds_only_the_lock_file(&self.dir) {
            let _ = std::fs::remove_file(self.dir.join(LOCK_FILE));
            let _ = std::fs::remove_dir(&self.dir);
        }
    }
}

fn holds_only_the_lock_file(dir: &Path) -> bool {
    let Ok(entries) = std::fs::read_dir(dir) else { return false };
    let names: Vec<_> = entries.map(|e| e.map(|e| e.file_name())).collect::<std::io::Result<_>>().unwrap_or_default();
    names.len() == 1 && names[0] == LOCK_FILE
}

/// Fails with [`Error::InUse`] when a live process holds `dir`'s lock; otherwise returns its
/// lock file locked (`None` if `dir` has none), so that no run can start in `dir` until the
/// caller, which is about to move it aside, drops it. Creates nothing.
pub fn hold_if_free(dir: &Path) -> Result<Option<File>> {
    let path = dir.join(LOCK_FILE);
    let file = match OpenOptions::new().read(true).write(true).open(&path) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(Error::Io { op: "open", path, source: e }),
    };
    match file.try_lock() {
        Ok(()) => Ok(Some(file)),
        Err(TryLockError::WouldBlock) => Err(Error::InUse { path: dir.to_path_buf(), holder: holder(&path) }),
        Err(TryLockError::Error(e)) => Err(Error::Io { op: "lock", path, source: e }),
    }
}

/// The pid a lock file names, if it can be read yet.
fn holder(path: &Path) -> Option<u32> {
    std::fs::read_to_string(path).ok()?.trim().parse().ok()
}

/// Whether the locked `file` is still the one at `path` (not moved aside meanwhile).
fn still_at(file: &File, path: &Path) -> bool {
    match (file.metadata(), std::fs::metadata(path)) {
        (Ok(a), Ok(b)) => same_file(&a, &b).unwrap_or(true),
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_holder_is_refused_with_the_first_ones_pid() {
        let dir = tempfile::tempdir().unwrap();
        let run = dir.path().join("run");
        let lock = RunLock::acquire(&run).unwrap();
        let err = RunLock::acquire(&run).unwrap_err();
        assert_eq!(err.to_string(), format!("{} is in use by pid {}", run.display(), std::process::id()));
        drop(lock);
        RunLock::acquire(&run).unwrap();
    }

    #[test]
    fn a_folder_it_made_goes_again_unless_something_was_written() {
        let dir = tempfile::tempdir().unwrap();
        let run = dir.path().join("run");
        drop(RunLock::acquire(&run).unwrap());
        assert!(!run.exists(), "an empty folder of a run that wrote nothing was left");
        let lock = RunLock::acquire(&run).unwrap();
        std::fs::write(run.join("metrics.csv"), b"epoch\n").unwrap();
        drop(lock);
        assert_eq!(std::fs::read(run.join("metrics.csv")).unwrap(), b"epoch\n");
        // A folder the user made stays, empty or not.
        let mine = dir.path().join("mine");
        std::fs::create_dir(&mine).unwrap();
        drop(RunLock::acquire(&mine).unwrap());
        assert!(mine.is_dir());
        // Setting aside a folder it made keeps the fresh one while that is held.
        let lock = RunLock::acquire(&dir.path().join("again")).unwrap();
        let (fresh, _old) = lock.set_aside().unwrap();
        assert!(fresh.dir().join(LOCK_FILE).is_file());
        assert!(RunLock::acquire(fresh.dir()).is_err(), "the fresh folder is still locked");
    }

    #[test]
    fn a_file_in_the_way_is_named() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("run");
        std::fs::write(&file, b"notes").unwrap();
        let err = RunLock::acquire(&file).unwrap_err().to_string();
        assert_eq!(err, format!("use as an output folder {}: a file is in the way", file.display()));
        assert_eq!(std::fs::read(&file).unwrap(), b"notes");
    }

    #[test]
    fn a_folder_is_held_for_moving_only_when_no_run_holds_it() {
        let dir = tempfile::tempdir().unwrap();
        let run = dir.path().join("run");
        std::fs::create_dir(&run).unwrap();
        assert!(hold_if_free(&run).unwrap().is_none(), "a folder without a lock file");
        assert!(!run.join(LOCK_FILE).exists(), "hold_if_free must not create a lock file");
        let lock = RunLock::acquire(&run).unwrap();
        let err = hold_if_free(&run).unwrap_err();
        assert_eq!(err.to_string(), format!("{} is in use by pid {}", run.display(), std::process::id()));
        drop(lock);
        let held = hold_if_free(&run).unwrap().expect("the lock file, held");
        assert!(RunLock::acquire(&run).is_err(), "a run started while the folder is held");
        drop(held);
        RunLock::acquire(&run).unwrap();
    }

    #[test]
    fn setting_aside_keeps_the_old_run_and_locks_an_empty_folder() {
        let dir = tempfile::tempdir().unwrap();
        let run = dir.path().join("run");
        let lock = RunLock::acquire(&run).unwrap();
        std::fs::write(run.join("best.ckpt"), b"old").unwrap();
        let (lock, old) = lock.set_aside().unwrap();
        assert_eq!(std::fs::read(old.join("best.ckpt")).unwrap(), b"old");
        let names: Vec<_> = std::fs::read_dir(&run).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(names, [LOCK_FILE]);
        assert!(RunLock::acquire(&run).is_err(), "the fresh folder is locked");
        drop(lock);
    }
}
