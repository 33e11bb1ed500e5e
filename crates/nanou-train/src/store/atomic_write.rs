//! [`nanou_io::write_atomic`] with this crate's error type, for the checkpoint, metrics and
//! manifest writers (the one implementation lives in nanou-io).

use std::path::Path;

use crate::error::Result;

/// Replaces `path` with `bytes` atomically (see [`nanou_io::write_atomic`]).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    Ok(nanou_io::write_atomic(path, bytes)?)
}
