//! nanou-score: a model's scores on a dataset split, for the CLI's `eval`, `train --score-out`
//! and `pipeline` verbs.
//!
//! # Public API
//! * [`evaluate`]`(model, samples, threshold, oracle)` → [`Outcome`]: a `.tflite` run by the
//!   host INT8 engine ([`evaluate_host_engine`], with the LiteRT agreement), or a training
//!   checkpoint (teacher FP32, student FP32 or its QAT fake-quantized twin).
//! * [`run_engine`] → [`EngineRun`] (the int8 inputs and outputs), [`score_int8`] (metrics of
//!   int8 outputs of any engine), [`compiled_agreement`] (the `nanou-compiled` binary against
//!   the host engine), [`litert_agreement`] (LiteRT BUILTIN_REF against the host engine).
//! * [`find_oracle`]: the LiteRT oracle of the source checkout, or every place it looked.
//! * [`load_split`], [`parse_split`]: the split to score.

mod checkpoint;
mod compiled;
mod engine;
mod litert;
mod oracle;
mod outcome;
mod split;

pub use checkpoint::evaluate_checkpoint;
pub use compiled::{compiled_agreement, run_compiled};
pub use engine::{EngineRun, evaluate_host_engine, int8_input, run_engine, score_int8};
pub use litert::litert_agreement;
pub use oracle::{Oracle, find_oracle, workspace_root};
pub use outcome::{KEEP_PREDICTIONS, Outcome};
pub use split::{load_split, parse_split};

use std::path::Path;

use anyhow::bail;
use nanou_data::Sample;

/// Scores `model` (`.tflite` or checkpoint) on `samples`; `oracle` adds the LiteRT comparison
/// for a `.tflite`.
pub fn evaluate(model: &Path, samples: &[Sample], threshold: f32, oracle: bool) -> anyhow::Result<Outcome> {
    if samples.is_empty() {
        bail!("no samples to evaluate");
    }
    if nanou_tflite::is_tflite_file(model) {
        Ok(evaluate_host_engine(model, samples, threshold, oracle)?.0)
    } else {
        evaluate_checkpoint(model, samples, threshold)
    }
}
