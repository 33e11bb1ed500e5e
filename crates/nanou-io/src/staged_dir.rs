//! A folder output is built under a hidden sibling and published by one rename, so a reader
//! (or a rerun) sees no folder or a complete one, never half a dataset.

use std::fs::File;
use std::path::{Path, PathBuf};

use crate::durability::{parent_of, sync_dir, sync_tree};
use crate::error::{Error, Result};
use crate::run_lock::hold_if_free;
use crate::set_aside::set_aside;
use crate::temp_name::{file_name, hold, is_temp_of, remove_stale, temp_sibling};

/// What publishing does when the target folder already holds files.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum IfOccupied {
    /// Fail with [`Error::Occupied`] (checked when staging starts and again at publish).
    Refuse,
    /// Move the old folder to `NAME.old-<time>` ([`crate::set_aside`]), never delete it.
    SetAside,
}

/// Whether `dir` exists and holds anything; a file in its place is an error.
pub fn is_occupied(dir: &Path) -> Result<bool> {
    match std::fs::symlink_metadata(dir) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(false),
        Err(e) => Err(Error::Io { op: "inspect", path: dir.to_path_buf(), source: e }),
        // A link is not followed: publishing renames the new folder over the link itself.
        Ok(m) if !m.is_dir() => Err(Error::Io {
            op: "use as an output folder",
            path: dir.to_path_buf(),
            source: std::io::Error::new(
                std::io::ErrorKind::AlreadyExists,
                if m.file_type().is_symlink() { "a symbolic link is in the way (give the folder it points to)" } else { "a file is in the way" },
            ),
        }),
        Ok(_) => Ok(std::fs::read_dir(dir).map_err(Error::io("read", dir))?.next().is_some()),
    }
}

/// A folder being built beside its target; dropped unpublished, it is removed.
#[derive(Debug)]
pub struct StagedDir {
    tmp: PathBuf,
    target: PathBuf,
    if_occupied: IfOccupied,
    _held: Option<File>,
    published: bool,
}

impl StagedDir {
    /// Starts staging `target`. With [`IfOccupied::Refuse`] an occupied target fails now,
    /// before any work. Temporaries of `target` left by killed processes are removed.
    pub fn new(target: &Path, if_occupied: IfOccupied) -> Result<Self> {
        if is_occupied(target)? {
            match if_occupied {
                IfOccupied::Refuse => return Err(Error::Occupied { path: target.to_path_buf() }),
                // A run in progress there is refused now, before any work (and again at publish).
                IfOccupied::SetAside => drop(hold_if_free(target)?),
            }
        }
        let name = file_name(target)?;
        let parent = parent_of(target);
        std::fs::create_dir_all(parent).map_err(Error::io("create", parent))?;
        remove_stale(parent, |n| is_temp_of(n, &name));
        let tmp = temp_sibling(target)?;
        std::fs::create_dir(&tmp).map_err(Error::io("create a temporary for", target))?;
        let held = hold(&tmp);
        Ok(Self { tmp, target: target.to_path_buf(), if_occupied, _held: held, published: false })
    }

    /// The temporary folder to write into.
    pub fn path(&self) -> &Path {
        &self.tmp
    }

    /// fsyncs the staged tree and renames it to the target. Returns where an old target was
    /// moved ([`IfOccupied::SetAside`]).
    pub fn publish(mut self) -> Result<Option<PathBuf>> {
        sync_tree(&self.tmp)?;
        let aside = match (is_occupied(&self.target)?, self.if_occupied) {
            (false, _) => None,
            (true, IfOccupied::Refuse) => return Err(Error::Occupied { path: self.target.clone() }),
            (true, IfOccupied::SetAside) => {
                // Held while it moves: a run writing there would lose its folder mid-run.
                let _held = hold_if_free(&self.target)?;
                Some(set_aside(&self.target)?)
            }
        };
        // An empty target folder is replaced by the rename; one filled meanwhile makes it fail.
        if let Err(e) = std::fs::rename(&self.tmp, &self.target) {
            if let Some(old) = &aside {
                let _ = std::fs::rename(old, &self.target);
            }
            return Err(match e.kind() {
                std::io::ErrorKind::DirectoryNotEmpty => Error::Occupied { path: self.target.clone() },
                _ => Error::Io { op: "rename into place", path: self.target.clone(), source: e },
            });
        }
        sync_dir(parent_of(&self.target));
        self.published = true;
        Ok(aside)
    }
}

impl Drop for StagedDir {
    fn drop(&mut self) {
        if !self.published {
            // Best effort: the error that caused the drop is the one worth reporting.
            let _ = std::fs::remove_dir_all(&self.tmp);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
        v.sort();
        v
    }

    #[test]
    fn publishes_whole_or_not_at_all() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("data");
        {
            let s = StagedDir::new(&out, IfOccupied::Refuse).unwrap();
            std::fs::write(s.path().join("half"), b"x").unwrap();
            // dropped unpublished, as on an error
        }
        assert_eq!(names(dir.path()), Vec::<String>::new());
        let s = StagedDir::new(&out, IfOccupied::Refuse).unwrap();
        std::fs::write(s.path().join("all"), b"x").unwrap();
        assert_eq!(s.publish().unwrap(), None);
        assert_eq!(names(dir.path()), ["data"]);
        assert_eq!(names(&out), ["all"]);
    }

    #[test]
    fn an_occupied_target_is_refused_or_set_aside_never_deleted() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("data");
        std::fs::create_dir(&out).unwrap();
        std::fs::write(out.join("old"), b"keep").unwrap();
        assert!(matches!(StagedDir::new(&out, IfOccupied::Refuse), Err(Error::Occupied { .. })));
        let s = StagedDir::new(&out, IfOccupied::SetAside).unwrap();
        std::fs::write(s.path().join("new"), b"n").unwrap();
        let old = s.publish().unwrap().expect("the old folder moved");
        assert_eq!(std::fs::read(old.join("old")).unwrap(), b"keep");
        assert_eq!(names(&out), ["new"]);
    }

    #[test]
    fn an_empty_target_folder_is_replaced_and_a_file_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("data");
        std::fs::create_dir(&out).unwrap();
        StagedDir::new(&out, IfOccupied::Refuse).unwrap().publish().unwrap();
        let file = dir.path().join("f");
        std::fs::write(&file, b"x").unwrap();
        assert!(StagedDir::new(&file, IfOccupied::SetAside).unwrap_err().to_string().contains("a file is in the way"));
        #[cfg(unix)]
        {
            let link = file.with_file_name("link");
            std::os::unix::fs::symlink(file.parent().unwrap(), &link).unwrap();
            assert!(StagedDir::new(&link, IfOccupied::SetAside).unwrap_err().to_string().contains("a symbolic link is in the way"));
        }
    }
}
