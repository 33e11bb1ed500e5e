//! Errors of the evaluator: every variant names the buffer, file or field at fault.

use std::path::PathBuf;

/// What can go wrong while scoring predictions or writing a report.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// A prediction buffer and its ground-truth mask differ in length.
    #[error("{what}: prediction has {pred} pixels but ground truth has {gt}")]
    LengthMismatch {
        /// Which buffers were compared (e.g. "probabilities", "int8 logits").
        what: &'static str,
        /// Length of the prediction buffer.
        pred: usize,
        /// Length of the ground-truth buffer.
        gt: usize,
    },
    /// A ground-truth pixel is neither 0, 1 nor the ignore label 255.
    #[error("ground truth pixel {index} has label {value}; expected 0, 1 or 255 (ignore)")]
    InvalidLabel {
        /// Flat index of the pixel.
        index: usize,
        /// The offending label.
        value: u8,
    },
    /// A threshold is not strictly inside (0, 1).
    #[error("threshold {0} is not strictly between 0 and 1")]
    InvalidThreshold(f32),
    /// Quantization parameters cannot describe an int8 output.
    #[error(
        "invalid output quantization: scale {scale} (must be finite and > 0), zero point {zero_point} (must be in -128..=127)"
    )]
    InvalidQuantization {
        /// Scale as given.
        scale: f32,
        /// Zero point as given.
        zero_point: i32,
    },
    /// An image buffer does not match the dimensions it was given with.
    #[error("{what}: buffer has {len} bytes but {width}x{height}x{channels} needs {expected}")]
    ImageSize {
        /// Which image (e.g. "overlay image", "qualitative sample 3 ground truth").
        what: String,
        /// Buffer length.
        len: usize,
        /// Declared width.
        width: u32,
        /// Declared height.
        height: u32,
        /// Channels per pixel.
        channels: u32,
        /// Required length.
        expected: usize,
    },
    /// A training-curves CSV is malformed.
    #[error("training curves CSV {path}: line {line}: {reason}")]
    Csv {
        /// The CSV file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        reason: String,
    },
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// PNG encoding failed.
    #[error("encoding {what} as PNG: {source}")]
    Png {
        /// Which picture.
        what: String,
        /// The underlying error.
        #[source]
        source: image::ImageError,
    },
    /// plotters failed while drawing a chart.
    #[error("drawing {what}: {reason}")]
    Plot {
        /// Which chart.
        what: &'static str,
        /// plotters' message.
        reason: String,
    },
    /// The report input is inconsistent.
    #[error("report input: {0}")]
    Report(String),
    /// An output could not be written safely (see nanou-io).
    #[error(transparent)]
    Output(#[from] nanou_io::Error),
}

/// Result alias of this crate.
pub type Result<T> = std::result::Result<T, EvalError>;
