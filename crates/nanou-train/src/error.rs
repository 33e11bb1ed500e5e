//! Errors of the training crate.

use std::path::PathBuf;

/// Everything that can go wrong while building, training, checkpointing or exporting a model.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    /// A configuration value is out of its valid range.
    #[error("invalid config field `{field}`: {reason}")]
    Config {
        /// Name of the offending field.
        field: &'static str,
        /// Why it is rejected.
        reason: String,
    },
    /// A batch or sample does not have the shape the model expects.
    #[error("bad sample `{name}`: {reason}")]
    Sample {
        /// Sample name.
        name: String,
        /// What is wrong with it.
        reason: String,
    },
    /// The loss became NaN or infinite; the last good checkpoint is kept.
    #[error("loss is {value} at epoch {epoch}, batch {batch}: training stopped, last good checkpoint kept")]
    NonFiniteLoss {
        /// Epoch (0-based) where it happened.
        epoch: usize,
        /// Batch index inside the epoch.
        batch: usize,
        /// The offending value.
        value: f32,
    },
    /// Reading or writing a file failed.
    #[error("{op} `{path}`: {source}")]
    Io {
        /// What was being done ("write checkpoint", "read manifest", ...).
        op: &'static str,
        /// The file.
        path: PathBuf,
        /// Underlying error.
        source: std::io::Error,
    },
    /// A checkpoint or manifest could not be decoded.
    #[error("corrupt {what} `{path}`: {reason}")]
    Corrupt {
        /// What kind of artefact.
        what: &'static str,
        /// The file.
        path: PathBuf,
        /// Decoder message.
        reason: String,
    },
    /// An output could not be written safely (see nanou-io).
    #[error(transparent)]
    Output(#[from] nanou_io::Error),
    /// An observer was read before it saw any data.
    #[error("activation observer {index} has no range yet (model never ran in training mode)")]
    UncalibratedObserver {
        /// Index of the quantization point.
        index: usize,
    },
}

/// Result alias of this crate.
pub type Result<T> = std::result::Result<T, TrainError>;
