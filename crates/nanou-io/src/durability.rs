//! fsync helpers: a rename only survives a power cut once the data it points to and the
//! directory entry itself are on disk.

use std::fs::File;
use std::path::Path;

use crate::error::{Error, Result};

/// Whether two metadata describe the same file (device and inode); `None` where the platform
/// does not say.
pub(crate) fn same_file(a: &std::fs::Metadata, b: &std::fs::Metadata) -> Option<bool> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        Some(a.dev() == b.dev() && a.ino() == b.ino())
    }
    #[cfg(not(unix))]
    {
        let _ = (a, b);
        None
    }
}

/// The folder that holds `path` (`.` for a bare name).
pub(crate) fn parent_of(path: &Path) -> &Path {
    path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."))
}

/// Persists a directory entry; best effort where directories cannot be opened.
pub(crate) fn sync_dir(dir: &Path) {
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
}

/// fsyncs every file and folder under `root` (a folder about to be published).
pub(crate) fn sync_tree(root: &Path) -> Result<()> {
    for entry in std::fs::read_dir(root).map_err(Error::io("read", root))? {
        let path = entry.map_err(Error::io("read", root))?.path();
        if path.is_dir() {
            sync_tree(&path)?;
        } else {
            File::open(&path).and_then(|f| f.sync_all()).map_err(Error::io("fsync", &path))?;
        }
    }
    sync_dir(root);
    Ok(())
}
