//! Errors of the output discipline; each names the path(s) involved.

use std::path::PathBuf;

/// Why an output could not be written or claimed.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file-system call failed.
    #[error("{op} {path}: {source}")]
    Io {
        /// What was being done ("write", "rename into place", ...).
        op: &'static str,
        /// The path it was done on (the final target where there is one).
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// An output path overlaps an input path.
    #[error("refusing to write {output_role} {output}: it {relation} the input {input_role} {input}")]
    Overlap {
        /// The output's option (`--out`, `--output`, ...).
        output_role: String,
        /// The output path as given.
        output: PathBuf,
        /// "is the same file as", "lies inside", "contains".
        relation: &'static str,
        /// The input's option.
        input_role: String,
        /// The input path as given.
        input: PathBuf,
    },
    /// Another process holds the run folder's lock.
    #[error("{path} is in use by {}", holder.map_or("another process".to_string(), |p| format!("pid {p}")))]
    InUse {
        /// The locked folder.
        path: PathBuf,
        /// The pid written into the lock file, when it could be read.
        holder: Option<u32>,
    },
    /// A folder that must be absent or empty holds files.
    #[error("{path} already exists and is not empty")]
    Occupied {
        /// The folder.
        path: PathBuf,
    },
}

impl Error {
    pub(crate) fn io(op: &'static str, path: impl Into<PathBuf>) -> impl FnOnce(std::io::Error) -> Error {
        let path = path.into();
        move |source| Error::Io { op, path, source }
    }
}

/// Result alias of this crate.
pub type Result<T> = std::result::Result<T, Error>;
