//! Activation range observers (exponential moving average of per-batch min/max).

use nanou_kernels::quant::QuantParams;
use serde::{Deserialize, Serialize};

use crate::quant::fake_quant::activation_qparams;

/// EMA min/max observer of one activation tensor, as tfmot's `MovingAverageQuantizer`:
/// the first batch sets the range, later batches move it by `momentum`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MinMaxObserver {
    /// Smoothed minimum.
    #[serde(with = "crate::store::lossless_float")]
    pub min: f32,
    /// Smoothed maximum.
    #[serde(with = "crate::store::lossless_float")]
    pub max: f32,
    /// Number of batches observed.
    pub batches: u64,
}

impl MinMaxObserver {
    /// Folds one batch's range into the moving average.
    pub fn observe(&mut self, batch_min: f32, batch_max: f32, momentum: f32) {
        if self.batches == 0 {
            self.min = batch_min;
            self.max = batch_max;
        } else {
            self.min += momentum * (batch_min - self.min);
            self.max += momentum * (batch_max - self.max);
        }
        self.batches += 1;
    }

    /// Quantization parameters of the current range, `None` before any batch.
    pub fn qparams(&self) -> Option<QuantParams> {
        (self.batches > 0).then(|| activation_qparams(self.min, self.max))
    }
}

/// How the fake-quantization points of a model behave in one forward pass.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum QuantMode {
    /// No quantization at all: the plain float network.
    Float,
    /// Update observers with this batch, then fake-quantize with the updated ranges (QAT).
    Observe,
    /// Fake-quantize with the frozen observer ranges (validation, export twin).
    Frozen,
}

/// The observers of every quantization point of a model, in forward order, and the mode of
/// the current pass. Kept outside the burn module so that parameter counts stay those of the
/// network and so that the exporter can read ranges without a device.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct QuantState {
    /// One observer per quantization point, in forward order.
    pub observers: Vec<MinMaxObserver>,
    /// EMA momentum of the observers.
    #[serde(with = "crate::store::lossless_float")]
    pub momentum: f32,
    /// Behaviour of the next forward pass.
    pub mode: QuantMode,
    /// Next quantization point of the current pass.
    #[serde(skip)]
    cursor: usize,
}

impl QuantState {
    /// `points` fresh observers.
    pub fn new(points: usize, momentum: f32, mode: QuantMode) -> Self {
        Self { observers: vec![MinMaxObserver::default(); points], momentum, mode, cursor: 0 }
    }

    /// Starts a forward pass in `mode`.
    pub fn begin(&mut self, mode: QuantMode) {
        self.mode = mode;
        self.cursor = 0;
    }

    /// Claims the next quantization point of the current pass.
    pub(crate) fn next_index(&mut self) -> usize {
        let i = self.cursor;
        self.cursor += 1;
        if i >= self.observers.len() {
            // A model with more points than declared: grow rather than fail, observers are
            // data, not topology. Declared counts are checked in tests.
            self.observers.push(MinMaxObserver::default());
        }
        i
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_batch_sets_range_then_ema() {
        let mut o = MinMaxObserver::default();
        assert_eq!(o.qparams(), None);
        o.observe(-1.0, 3.0, 0.5);
        assert_eq!((o.min, o.max), (-1.0, 3.0));
        o.observe(-3.0, 1.0, 0.5);
        assert_eq!((o.min, o.max), (-2.0, 2.0));
        assert_eq!(o.batches, 2);
        assert!(o.qparams().is_some());
    }
}
