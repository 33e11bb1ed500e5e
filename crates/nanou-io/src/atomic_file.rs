//! Crash-safe file replacement: write a temporary beside the target, fsync, rename over it.

use std::fs::{self, File};
use std::io::Write;
use std::path::Path;

use crate::durability::{parent_of, sync_dir};
use crate::error::{Error, Result};
use crate::temp_name::{hold, temp_sibling};

/// Replaces `path` with `bytes` atomically: readers see the old file or the new one, never a
/// torn write, also on a full disk or after a kill. On failure the previous file is untouched
/// and the temporary removed (one left by a kill is unlocked, and cleaned up later).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = temp_sibling(path)?;
    let result = (|| {
        let mut f = File::create_new(&tmp).map_err(Error::io("create a temporary for", path))?;
        let _held = hold(&tmp);
        f.write_all(bytes).map_err(Error::io("write", path))?;
        f.sync_all().map_err(Error::io("fsync", path))?;
        drop(f);
        fs::rename(&tmp, path).map_err(Error::io("rename into place", path))?;
        sync_dir(parent_of(path));
        Ok(())
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replaces_content_and_leaves_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.bin");
        write_atomic(&p, b"one").unwrap();
        write_atomic(&p, b"two").unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"two");
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn failed_write_keeps_previous_file() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.bin");
        write_atomic(&p, b"good").unwrap();
        // Renaming a file over a non-empty directory fails: the target path is a directory.
        let blocked = dir.path().join("blocked");
        fs::create_dir(&blocked).unwrap();
        fs::write(blocked.join("x"), b"x").unwrap();
        let err = write_atomic(&blocked, b"new").unwrap_err();
        assert!(err.to_string().contains("blocked"), "{err}");
        // A missing directory fails at create; the earlier file is intact either way.
        assert!(write_atomic(&dir.path().join("missing/a.bin"), b"new").is_err());
        assert_eq!(fs::read(&p).unwrap(), b"good");
        let leftovers: Vec<_> = fs::read_dir(dir.path()).unwrap().filter_map(|e| e.ok())
            .filter(|e| crate::is_temp_name(&e.file_name().to_string_lossy())).collect();
        assert!(leftovers.is_empty());
    }
}
