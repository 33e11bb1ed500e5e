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
///
/// A symlink is followed (its target is replaced, the link kept); a device or pipe
/// (`/dev/null`, `/dev/stdout`) is written through, since renaming over it would replace it.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let resolved;
    let path = match std::fs::symlink_metadata(path) {
        Ok(m) if m.file_type().is_symlink() => {
            resolved = fs::canonicalize(path).map_err(Error::io("resolve", path))?;
            resolved.as_path()
        }
        _ => path,
    };
    if fs::metadata(path).is_ok_and(|m| !m.is_file() && !m.is_dir()) {
        return fs::OpenOptions::new().write(true).open(path).and_then(|mut f| f.write_all(bytes)).map_err(Error::io("write", path));
    }
    // Said before the temporary: its own error would name only the temporary's failure.
    let parent = parent_of(path);
    match fs::metadata(parent) {
        Ok(m) if m.is_dir() => {}
        Ok(_) => return Err(Error::Io { op: "write into", path: parent.to_path_buf(), source: std::io::Error::other("not a folder") }),
        Err(e) => return Err(Error::Io { op: "write into the folder", path: parent.to_path_buf(), source: e }),
    }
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

    #[cfg(unix)]
    #[test]
    fn symlinks_keep_pointing_at_the_new_bytes_and_devices_are_written_through() {
        let dir = tempfile::tempdir().unwrap();
        let real = dir.path().join("real.bin");
        fs::write(&real, b"old").unwrap();
        let link = dir.path().join("link.bin");
        std::os::unix::fs::symlink(&real, &link).unwrap();
        write_atomic(&link, b"new").unwrap();
        assert!(fs::symlink_metadata(&link).unwrap().file_type().is_symlink());
        assert_eq!(fs::read(&real).unwrap(), b"new");
        write_atomic(Path::new("/dev/null"), b"gone").unwrap();
        assert!(!fs::metadata("/dev/null").unwrap().is_file(), "/dev/null is still a device");
    }

    #[test]
    fn a_missing_or_file_parent_is_named() {
        let dir = tempfile::tempdir().unwrap();
        let missing = dir.path().join("no/such/dir");
        let err = write_atomic(&missing.join("o.npy"), b"x").unwrap_err().to_string();
        assert!(err.contains(&format!("write into the folder {}", missing.display())) && err.contains("No such file"), "{err}");
        let file = dir.path().join("f");
        fs::write(&file, b"").unwrap();
        let err = write_atomic(&file.join("o.npy"), b"x").unwrap_err().to_string();
        assert!(err.contains(&format!("write into {}: not a folder", file.display())), "{err}");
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
