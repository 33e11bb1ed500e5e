//! A `.tflite` run by the host INT8 engine over a split, and the metrics of int8 outputs.

use std::path::Path;

use anyhow::{Context, bail};
use nanou_data::Sample;
use nanou_engine::Model;
use nanou_eval::{Evaluator, Int8Threshold};
use nanou_kernels::quant::{QuantParams, quantize_f32};
use nanou_tflite::contract::{INPUT_H, INPUT_SHAPE, INPUT_W, OUTPUT_SHAPE, OutputDomain};

use crate::litert::litert_agreement;
use crate::outcome::{KEEP_PREDICTIONS, Outcome};

/// What the host engine computed over a set of samples.
pub struct EngineRun {
    /// Stacked int8 inputs (the one preprocessing path, quantized with the model's input).
    pub inputs: Vec<i8>,
    /// Stacked int8 outputs, one 60×80 mask per sample.
    pub outputs: Vec<i8>,
    /// Quantization of the outputs.
    pub output_q: QuantParams,
}

/// INT8 input of a sample: the preprocessing path's floats, quantized with the model's input.
pub fn int8_input(s: &Sample, q: QuantParams) -> Vec<i8> {
    s.image.iter().map(|&v| quantize_f32(v, q)).collect()
}

fn params_of(info: &nanou_engine::TensorInfo) -> anyhow::Result<QuantParams> {
    info.quant.with_context(|| format!("tensor `{}` is not quantized", info.name))
}

/// Runs the host engine over all samples, spread over the current rayon pool.
pub fn run_engine(model: &Path, samples: &[Sample]) -> anyhow::Result<EngineRun> {
    let engine = Model::load(model).with_context(|| format!("loading {}", model.display()))?;
    let (input, output) = (engine.input().clone(), engine.output().clone());
    if input.shape != INPUT_SHAPE {
        bail!("{}: input shape {:?} does not match the data ({INPUT_SHAPE:?}, NHWC)", model.display(), input.shape);
    }
    if output.shape != OUTPUT_SHAPE {
        bail!("{}: output shape {:?} is not a 60×80 one-channel mask ({OUTPUT_SHAPE:?}): wrong model type for this data", model.display(), output.shape);
    }
    let (in_q, output_q) = (params_of(&input)?, params_of(&output)?);
    let xs: Vec<i8> = samples.iter().flat_map(|s| int8_input(s, in_q)).collect();
    let mut ys = vec![0i8; samples.len() * INPUT_H * INPUT_W];
    engine
        .run_batch_parallel(&xs, &mut ys)
        .with_context(|| format!("running {} over {} samples", model.display(), samples.len()))?;
    Ok(EngineRun { inputs: xs, outputs: ys, output_q })
}

/// Scores a `.tflite` run by the host engine (with the LiteRT comparison when `oracle`), and
/// returns what the engine computed, for callers that compare other engines with it.
pub fn evaluate_host_engine(model: &Path, samples: &[Sample], threshold: f32, oracle: bool) -> anyhow::Result<(Outcome, EngineRun)> {
    let run = run_engine(model, samples)?;
    let mut outcome = score_int8("INT8 host engine", model, samples, &run.outputs, run.output_q, threshold)?;
    if oracle {
        match litert_agreement(model, &run.inputs, &run.outputs, samples.len())? {
            Ok(a) => outcome.litert = Some(a),
            Err(note) => outcome.litert_note = Some(note),
        }
    } else {
        outcome.litert_note = Some("--no-oracle".into());
    }
    Ok((outcome, run))
}

/// Scores the int8 outputs `ys` of `model` (one 60×80 mask per sample, in order).
pub fn score_int8(kind: &str, model: &Path, samples: &[Sample], ys: &[i8], out_q: QuantParams, threshold: f32) -> anyhow::Result<Outcome> {
    let graph = nanou_tflite::read_file(model).with_context(|| format!("reading {}", model.display()))?;
    let domain = OutputDomain::of(&graph, out_q);
    let mut ev = Evaluator::new(threshold)?;
    let cut = Int8Threshold::new(threshold, out_q, domain)?;
    let mut first_preds = Vec::new();
    for (s, y) in samples.iter().zip(ys.chunks(INPUT_H * INPUT_W)) {
        ev.add_int8(&s.sequence, y, &s.mask, out_q, domain)?;
        if first_preds.len() < KEEP_PREDICTIONS {
            first_preds.push(y.iter().map(|&q| cut.is_positive(q)).collect());
        }
    }
    Ok(Outcome { kind: kind.into(), images: samples.len(), summary: ev.summary(), litert: None, litert_note: None, first_preds })
}
