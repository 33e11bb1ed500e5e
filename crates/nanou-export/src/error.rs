//! Errors of the exporter: every one names the checkpoint, layer or field at fault.

use std::path::PathBuf;

/// Everything that stops an export. The exporter never falls back silently (SPEC §9.5).
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// The checkpoint could not be read or decoded.
    #[error("checkpoint `{path}`: {source}")]
    Checkpoint {
        /// The file.
        path: PathBuf,
        /// Underlying error.
        source: nanou_train::TrainError,
    },
    /// The checkpoint holds a network the exporter does not emit.
    #[error("checkpoint `{path}` holds a {kind}: only the Nano-U student is exported to INT8 ({reason})")]
    UnsupportedModel {
        /// The file.
        path: PathBuf,
        /// What it holds.
        kind: &'static str,
        /// Why it is not exported.
        reason: &'static str,
    },
    /// The stored model does not match the Nano-U configuration the exporter builds.
    #[error("checkpoint `{path}` does not match the Nano-U configuration: {reason}")]
    ConfigMismatch {
        /// The file.
        path: PathBuf,
        /// What differs.
        reason: String,
    },
    /// The checkpoint has no (or incomplete) activation observers and no calibration data
    /// was given.
    #[error("checkpoint `{path}` has no observed activation ranges ({reason}); pass --data DIR to calibrate on its val split")]
    NoCalibrationData {
        /// The file.
        path: PathBuf,
        /// Which observers are missing.
        reason: String,
    },
    /// Calibration was asked for but the split is empty.
    #[error("calibration split `{split}` is empty")]
    EmptyCalibration {
        /// Split name.
        split: String,
    },
    /// A folded weight, bias or range is NaN or infinite.
    #[error("layer `{layer}`: {field} is not finite")]
    NonFinite {
        /// Layer path.
        layer: String,
        /// Which value.
        field: &'static str,
    },
    /// The op sequence does not chain (shapes or channel counts disagree).
    #[error("layer `{layer}`: {reason}")]
    Topology {
        /// Layer path or op.
        layer: String,
        /// What is wrong.
        reason: String,
    },
    /// The int32 bias does not fit.
    #[error("layer `{layer}`: bias {value} at scale {scale:e} overflows int32")]
    BiasOverflow {
        /// Layer path.
        layer: String,
        /// Float bias.
        value: f32,
        /// Bias scale s_in·s_w.
        scale: f32,
    },
    /// The built graph failed the engine's validation (an exporter bug, reported, not hidden).
    #[error("exported graph is invalid: {0}")]
    Validate(#[from] nanou_tflite::ValidateError),
    /// Encoding the flatbuffer failed.
    #[error("encoding the .tflite: {0}")]
    Write(#[from] nanou_tflite::WriteError),
    /// The training code failed while calibrating.
    #[error("calibration: {0}")]
    Calibration(nanou_train::TrainError),
    /// Writing the output failed.
    #[error("write `{path}`: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Underlying error.
        source: std::io::Error,
    },
    /// The output could not be written safely (see nanou-io).
    #[error(transparent)]
    Output(#[from] nanou_io::Error),
}

/// Result alias of this crate.
pub type Result<T> = std::result::Result<T, ExportError>;
