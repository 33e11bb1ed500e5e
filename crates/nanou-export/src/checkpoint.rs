//! Reading a student checkpoint for export (through nanou-train's one loader), with or without
//! QAT observers.

use std::path::Path;

use burn::prelude::*;
use nanou_train::{Checkpoint, ModelKind, NanoU, NanoUConfig, QuantState, RunRecord, TrainError};

use crate::error::{ExportError, Result};

/// A decoded student checkpoint.
pub struct LoadedStudent {
    /// The network in inference mode (running BN statistics).
    pub model: NanoU,
    /// QAT observers when the checkpoint has complete ones.
    pub observers: Option<QuantState>,
    /// Why observers are unusable, when they are.
    pub observers_missing: Option<String>,
    /// Provenance of the training run.
    pub manifest: RunRecord,
}

/// Loads a Nano-U student checkpoint; a teacher or a shape mismatch is an error naming the file.
pub fn load_student_checkpoint(path: &Path, device: &Device) -> Result<LoadedStudent> {
    let ckpt = Checkpoint::load(path).map_err(|source| ExportError::Checkpoint { path: path.into(), source })?;
    if ckpt.state.kind == ModelKind::Teacher {
        return Err(ExportError::UnsupportedModel {
            path: path.into(),
            kind: "BU-Net teacher",
            reason: "its concatenated skips have no INT8 export path yet; evaluate it in float with `nanou eval`",
        });
    }
    let config = NanoUConfig::new();
    let mismatch = |reason: String| ExportError::ConfigMismatch { path: path.into(), reason };
    let stored = ckpt.into_student(path, &config, device).map_err(|e| match e {
        TrainError::Record { reason, .. } => mismatch(reason),
        source => ExportError::Checkpoint { path: path.into(), source },
    })?;
    let points = config.quant_points();
    let (observers, observers_missing) = match stored.observers {
        None => (None, Some("the checkpoint stores no observers (float training)".to_string())),
        Some(q) if q.observers.len() != points => {
            return Err(mismatch(format!("{} activation observers, the Nano-U graph has {points}", q.observers.len())));
        }
        Some(q) => match q.observers.iter().position(|o| o.batches == 0) {
            Some(i) => (None, Some(format!("observer {i} of {points} never saw a batch"))),
            None => (Some(q), None),
        },
    };
    Ok(LoadedStudent { model: stored.model, observers, observers_missing, manifest: stored.manifest })
}
