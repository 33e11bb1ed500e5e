//! The result of scoring one model on one split, and its one-line summary.

use nanou_eval::{Agreement, EvalSummary};

/// The result of scoring one model on one split.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Outcome {
    /// What was scored ("INT8 host engine", "student QAT-float", "teacher FP32", ...).
    pub kind: String,
    /// Images scored.
    pub images: usize,
    /// Metrics.
    pub summary: EvalSummary,
    /// INT8 outputs against LiteRT BUILTIN_REF (`.tflite` only, when the oracle ran).
    pub litert: Option<Agreement>,
    /// Why the LiteRT comparison did not run.
    pub litert_note: Option<String>,
    /// Thresholded predictions of the first [`KEEP_PREDICTIONS`] images (for report pictures).
    #[serde(skip)]
    pub first_preds: Vec<Vec<bool>>,
}

/// How many images' predictions an [`Outcome`] keeps.
pub const KEEP_PREDICTIONS: usize = 6;

impl Outcome {
    /// The one-line summary of a score on `split`.
    pub fn one_line(&self, split: &str) -> String {
        let m = &self.summary.metrics;
        let mut s = format!(
            "{} on {split} ({} images): mIoU {:.4} F1 {:.4} P {:.4} R {:.4} F0.5 {:.4} | image-wise mIoU {}",
            self.kind,
            self.images,
            m.miou,
            m.f1,
            m.precision,
            m.recall,
            m.f05,
            self.summary.image_wise.miou.map_or("n/a".to_string(), |v| format!("{v:.4}"))
        );
        match (&self.litert, &self.litert_note) {
            (Some(a), _) => s += &format!(" | {:.4}% of INT8 pixels identical to LiteRT BUILTIN_REF (max {} LSB)", 100.0 * a.share(), a.max_abs_diff),
            (None, Some(note)) => s += &format!(" | LiteRT comparison not run: {note}"),
            _ => {}
        }
        s
    }
}
