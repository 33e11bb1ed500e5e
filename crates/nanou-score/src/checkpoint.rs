//! A training checkpoint (teacher FP32, student FP32 or its QAT fake-quantized twin) over a split.

use std::path::Path;

use anyhow::Context;
use burn::prelude::*;
use nanou_data::Sample;
use nanou_eval::Evaluator;
use nanou_eval::threshold::logit_of;
use nanou_export::load_student_checkpoint;
use nanou_tflite::contract::{INPUT_H, INPUT_W};
use nanou_train::run::batch::make_batch;
use nanou_train::{Checkpoint, ModelKind, QuantMode, load_teacher};

use crate::outcome::{KEEP_PREDICTIONS, Outcome};

/// Scores the checkpoint at `path` on `samples` (on the CPU).
pub fn evaluate_checkpoint(path: &Path, samples: &[Sample], threshold: f32) -> anyhow::Result<Outcome> {
    let device = Device::flex();
    let ckpt = Checkpoint::load(path).with_context(|| format!("reading checkpoint {}", path.display()))?;
    let mut ev = Evaluator::new(threshold)?;
    let kind;
    let mut forward: Box<dyn FnMut(Tensor<4>) -> anyhow::Result<Tensor<4>>> = match ckpt.state.kind {
        ModelKind::Teacher => {
            let teacher = load_teacher(path, &device)?;
            kind = "teacher FP32".to_string();
            Box::new(move |x| Ok(teacher.forward(x)))
        }
        ModelKind::Student => {
            let loaded = load_student_checkpoint(path, &device)?;
            let (mut quant, mode) = match loaded.observers {
                Some(q) => (q, QuantMode::Frozen),
                None => (loaded.model.new_quant_state(0.01), QuantMode::Float),
            };
            kind = if mode == QuantMode::Frozen { "student QAT-float" } else { "student FP32" }.to_string();
            let model = loaded.model;
            Box::new(move |x| {
                quant.begin(mode);
                Ok(model.forward(x, &mut quant)?)
            })
        }
    };
    let cut = logit_of(threshold);
    let mut first_preds = Vec::new();
    for chunk in samples.chunks(32) {
        let refs: Vec<&Sample> = chunk.iter().collect();
        let batch = make_batch(&refs, None, &device)?;
        let logits = forward(batch.images)?.into_data().try_to_vec::<f32>().map_err(|e| anyhow::anyhow!("{e:?}"))?;
        for (s, z) in chunk.iter().zip(logits.chunks(INPUT_H * INPUT_W)) {
            ev.add_logits(&s.sequence, z, &s.mask)?;
            if first_preds.len() < KEEP_PREDICTIONS {
                first_preds.push(z.iter().map(|&v| f64::from(v) > cut).collect());
            }
        }
    }
    Ok(Outcome { kind, images: samples.len(), summary: ev.summary(), litert: None, litert_note: None, first_preds })
}
