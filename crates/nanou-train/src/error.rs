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
    /// A training loss, or an epoch's validation loss or metric, became NaN or infinite: the
    /// run stopped without saving that epoch, so every checkpoint on disk holds finite values.
    #[error("training diverged at epoch {epoch}: {what} is {value}; stopped without saving it (lower the learning rate); {}", last_good_text(.last_good))]
    Diverged {
        /// Epoch (0-based) where it happened.
        epoch: usize,
        /// What became non-finite ("training loss of batch 3", "validation loss", ...).
        what: String,
        /// The offending value.
        value: f64,
        /// The last checkpoint this run saved or resumed from, and its finished epochs.
        last_good: Option<(PathBuf, usize)>,
    },
    /// Cross-validation results asked for before their jobs have finished.
    #[error("no result yet for {}: those jobs have not finished", .0.join(", "))]
    MissingResults(Vec<String>),
    /// `--resume` with data or settings other than the run's own.
    #[error("cannot resume {path}: {reason}")]
    ResumeMismatch {
        /// The checkpoint.
        path: PathBuf,
        /// What differs.
        reason: String,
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
    /// A stored model record that does not decode or does not fit the network built for it.
    #[error("corrupt model record `{path}`: {reason}")]
    Record {
        /// The file.
        path: PathBuf,
        /// What does not fit.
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

fn last_good_text(last_good: &Option<(PathBuf, usize)>) -> String {
    match last_good {
        Some((path, epochs)) => format!("last loadable checkpoint: {} ({epochs} finished epochs)", path.display()),
        None => "no epoch finished with finite values, so this run wrote no checkpoint".into(),
    }
}

/// Result alias of this crate.
pub type Result<T> = std::result::Result<T, TrainError>;
