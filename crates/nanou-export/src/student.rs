//! Checkpoint → `.tflite`: load, take or calibrate ranges, describe, build, encode.

use std::path::Path;

use burn::prelude::*;
use nanou_data::Sample;
use nanou_eval::{Int8Threshold, OutputDomain};
use nanou_tflite::Graph;
use nanou_train::QuantState;
use nanou_train::export::{ExportOp, StudentExport, export_student};

use crate::calibrate::calibrate;
use crate::checkpoint::load_student_checkpoint;
use crate::error::{ExportError, Result};
use crate::graph::{GraphOptions, LOGISTIC_OUTPUT, build_graph};
use crate::metadata::{Calibration, MetadataInputs, metadata_entry};

/// What to export.
pub struct ExportRequest<'a> {
    /// Student checkpoint.
    pub checkpoint: &'a Path,
    /// Val-split samples and their dataset root, for PTQ when the checkpoint has no observers
    /// (or when `recalibrate` is set).
    pub calibration: Option<(&'a [Sample], &'a str)>,
    /// Calibrate even when QAT observers exist.
    pub recalibrate: bool,
    /// Append LOGISTIC.
    pub sigmoid: bool,
}

/// An exported model.
pub struct Exported {
    /// The `.tflite` bytes.
    pub bytes: Vec<u8>,
    /// The graph they encode.
    pub graph: Graph,
    /// The export description (folded weights, ranges).
    pub student: StudentExport,
    /// The ranges used.
    pub quant: QuantState,
    /// Where they came from.
    pub calibration: Calibration,
}

/// Exports a student checkpoint to INT8 TFLite.
pub fn export_checkpoint(req: &ExportRequest<'_>) -> Result<Exported> {
    let device = Device::flex();
    let loaded = load_student_checkpoint(req.checkpoint, &device)?;
    let (quant, calibration) = match (loaded.observers, req.calibration, req.recalibrate) {
        (Some(q), _, false) => (q, Calibration::QatObservers),
        (_, Some((samples, root)), _) => {
            (calibrate(&loaded.model, samples, &device)?, Calibration::ValSplit { data: root.to_string(), images: samples.len() })
        }
        (_, None, _) => {
            return Err(ExportError::NoCalibrationData {
                path: req.checkpoint.into(),
                reason: loaded.observers_missing.unwrap_or_else(|| "--recalibrate was asked".into()),
            });
        }
    };
    let student = export_student(&loaded.model, &quant).map_err(ExportError::Calibration)?;
    let checkpoint = req.checkpoint.display().to_string();
    let (graph, bytes) = encode(&student, &loaded.manifest, &checkpoint, req.sigmoid, &calibration)?;
    Ok(Exported { bytes, graph, student, quant, calibration })
}

/// Builds and encodes the graph of `student` with its metadata.
pub fn encode(
    student: &StudentExport,
    run: &nanou_train::RunRecord,
    checkpoint: &str,
    sigmoid: bool,
    calibration: &Calibration,
) -> Result<(Graph, Vec<u8>)> {
    let output = if sigmoid { LOGISTIC_OUTPUT } else { logit_params(student)? };
    let domain = if sigmoid { OutputDomain::Probability } else { OutputDomain::Logit };
    let min_positive = Int8Threshold::new(0.5, output, domain)
        .map_err(|e| ExportError::Topology { layer: "output".into(), reason: e.to_string() })?
        .min_positive;
    let manifest = MetadataInputs { run, checkpoint, input: student.input, output, sigmoid, min_positive, calibration };
    let opts = GraphOptions {
        sigmoid,
        description: format!("nanou Nano-U INT8 (exported from {checkpoint})"),
        metadata: vec![metadata_entry(&manifest)],
    };
    let graph = build_graph(student, &opts)?;
    let bytes = nanou_tflite::write(&graph)?;
    Ok((graph, bytes))
}

/// Quantization of the logit tensor (the last conv's output).
pub fn logit_params(student: &StudentExport) -> Result<nanou_kernels::quant::QuantParams> {
    student
        .ops
        .iter()
        .rev()
        .find_map(|op| match op {
            ExportOp::Conv { output, .. } => Some(*output),
            _ => None,
        })
        .ok_or_else(|| ExportError::Topology { layer: "output".into(), reason: "the model has no conv layer".into() })
}

/// Writes `bytes` to `path` (creating its folder), atomically: a full disk or a kill never
/// leaves a truncated `.tflite` under its final name.
pub fn write_model(path: &Path, bytes: &[u8]) -> Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|source| ExportError::Io { path: path.into(), source })?;
    }
    Ok(nanou_io::write_atomic(path, bytes)?)
}
