//! Errors of lowering, loading and running a model.

use nanou_tflite::ValidateError;
use thiserror::Error;

/// Everything that can go wrong between a `.tflite` file and its output.
#[derive(Debug, Error)]
pub enum EngineError {
    /// The operator or one of its tensors is outside what the engine runs.
    #[error("op {index} ({op}): {reason}")]
    Unsupported {
        index: usize,
        op: &'static str,
        reason: String,
    },
    /// A tensor referenced by an operator is malformed (shape, dtype, quantization, data).
    #[error("op {index} ({op}), tensor {tensor} `{name}`: {reason}")]
    BadTensor {
        index: usize,
        op: &'static str,
        tensor: usize,
        name: String,
        reason: String,
    },
    /// The graph as a whole is malformed (inputs, outputs, ordering).
    #[error("graph: {0}")]
    Graph(String),
    /// The caller passed buffers of the wrong size.
    #[error("{what}: expected {expected} bytes, got {got}")]
    Size {
        what: &'static str,
        expected: usize,
        got: usize,
    },
    /// Reading or parsing the model file failed.
    #[error("{path}: {reason}")]
    Load { path: String, reason: String },
    /// `NANOU_SIMD` names no level, or one this CPU lacks.
    #[error("{0}")]
    Simd(String),
}

/// The op rules' verdict ([`nanou_tflite::validate_with`]) in the engine's terms: the same
/// operator, tensor and reason.
impl From<ValidateError> for EngineError {
    fn from(e: ValidateError) -> Self {
        match e {
            ValidateError::Operator { operator, op, problem } => EngineError::Unsupported {
                index: operator,
                op,
                reason: problem,
            },
            ValidateError::Tensor { operator, op, tensor, name, problem } => EngineError::BadTensor {
                index: operator,
                op,
                tensor,
                name,
                reason: problem,
            },
            ValidateError::NotInt8 { operator, op, tensor, name, dtype } => EngineError::BadTensor {
                index: operator,
                op,
                tensor,
                name,
                reason: format!("dtype {dtype:?}, expected Int8"),
            },
            ValidateError::Graph { problem } => EngineError::Graph(problem),
        }
    }
}

/// Shorthand for results of this crate.
pub type Result<T> = std::result::Result<T, EngineError>;
