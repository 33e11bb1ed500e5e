//! nanou-export: INT8 TFLite export of trained Nano-U students (SPEC §5).
//!
//! # Public API
//! * [`export_checkpoint`]`(&ExportRequest)` → [`Exported`] (bytes, graph, ranges): loads a
//!   student checkpoint, takes its QAT observer ranges or calibrates on the val split (PTQ),
//!   and emits the 35-op graph (+ optional LOGISTIC) with the `nanou_manifest` metadata.
//! * [`build_graph`]`(&StudentExport, &GraphOptions)`: the graph alone, from the training
//!   crate's export description (`nanou_train::export::export_student`).
//! * [`read_metadata`]: the metadata back from a graph.
//!
//! Weights and biases are quantized by the training crate's own functions
//! (`nanou_train::export::{quantize_weights, quantize_bias}`), the same code its fake
//! quantization uses, so what training simulated is what this emits.

pub mod calibrate;
pub mod checkpoint;
pub mod error;
pub mod graph;
pub mod weight_order;
pub mod metadata;
pub mod student;

pub use calibrate::calibrate;
pub use checkpoint::{LoadedStudent, load_student_checkpoint};
pub use error::{ExportError, Result};
pub use graph::{GraphOptions, LOGISTIC_OUTPUT, build_graph};
pub use metadata::{Calibration, read_metadata};
pub use nanou_tflite::contract::METADATA_KEY;
pub use student::{ExportRequest, Exported, encode, export_checkpoint, logit_params, write_model};
