//! Post-training calibration (PTQ) of a student whose checkpoint has no observed ranges.

use burn::prelude::*;
use nanou_data::Sample;
use nanou_train::run::batch::make_batch;
use nanou_train::{NanoU, QuantMode, QuantState};

use crate::error::{ExportError, Result};

/// Calibration batch size (inference only).
const BATCH: usize = 32;

/// Observes every activation of `model` over `samples` (the val split) and returns the ranges.
///
/// Each range is the mean of the per-batch min/max (the observer's EMA with momentum
/// `1/(k+1)` at batch `k`), taken in `Observe` mode, so every layer sees its inputs already
/// fake-quantized by the ranges before it, as the INT8 graph will.
pub fn calibrate(model: &NanoU, samples: &[Sample], device: &Device) -> Result<QuantState> {
    if samples.is_empty() {
        return Err(ExportError::EmptyCalibration { split: "val".into() });
    }
    let mut quant = model.new_quant_state(1.0);
    for (k, chunk) in samples.chunks(BATCH).enumerate() {
        let refs: Vec<&Sample> = chunk.iter().collect();
        let batch = make_batch(&refs, None, device).map_err(ExportError::Calibration)?;
        quant.momentum = 1.0 / (k as f32 + 1.0);
        quant.begin(QuantMode::Observe);
        model.forward(batch.images, &mut quant).map_err(ExportError::Calibration)?;
    }
    Ok(quant)
}
