//! ReduceLROnPlateau (burn has none), with Keras' semantics.

use serde::{Deserialize, Serialize};

/// Multiplies the learning rate by `factor` when the monitored value (validation loss, lower is
/// better) has not improved by more than `min_delta` for `patience` epochs; never below `min_lr`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ReduceLrOnPlateau {
    /// Multiplicative factor (SPEC: 0.2).
    #[serde(with = "crate::store::lossless_float")]
    pub factor: f64,
    /// Epochs without improvement before a reduction (SPEC: 10).
    pub patience: usize,
    /// Floor of the learning rate (SPEC: 1e-6).
    #[serde(with = "crate::store::lossless_float")]
    pub min_lr: f64,
    /// Absolute improvement that counts (Keras default 1e-4).
    #[serde(with = "crate::store::lossless_float")]
    pub min_delta: f64,
    /// Current learning rate.
    #[serde(with = "crate::store::lossless_float")]
    pub lr: f64,
    /// Best value seen.
    #[serde(with = "crate::store::lossless_float::option")]
    pub best: Option<f64>,
    /// Epochs since the last improvement or reduction.
    pub wait: usize,
}

impl ReduceLrOnPlateau {
    /// A scheduler starting at `lr`.
    pub fn new(lr: f64, factor: f64, patience: usize, min_lr: f64) -> Self {
        Self { factor, patience, min_lr, min_delta: 1e-4, lr, best: None, wait: 0 }
    }

    /// Records one epoch's monitored value; returns the learning rate for the next epoch.
    /// A non-finite value counts as "no improvement".
    pub fn step(&mut self, value: f64) -> f64 {
        let improved = value.is_finite() && self.best.is_none_or(|b| value < b - self.min_delta);
        if improved {
            self.best = Some(value);
            self.wait = 0;
            return self.lr;
        }
        self.wait += 1;
        if self.wait >= self.patience {
            self.lr = (self.lr * self.factor).max(self.min_lr);
            self.wait = 0;
        }
        self.lr
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reduces_after_patience_epochs_without_improvement() {
        let mut s = ReduceLrOnPlateau::new(1e-3, 0.2, 3, 1e-6);
        assert_eq!(s.step(1.0), 1e-3); // first value is an improvement
        assert_eq!(s.step(0.5), 1e-3);
        assert_eq!(s.step(0.5), 1e-3); // wait 1
        assert_eq!(s.step(0.49995), 1e-3); // within min_delta: wait 2
        let lr = s.step(0.6); // wait 3 → reduce
        assert!((lr - 2e-4).abs() < 1e-15);
        assert_eq!(s.wait, 0);
        assert!((s.step(0.3) - 2e-4).abs() < 1e-15); // improvement keeps the new rate
    }

    #[test]
    fn never_goes_below_min_lr() {
        let mut s = ReduceLrOnPlateau::new(1e-5, 0.2, 1, 1e-6);
        s.step(1.0);
        assert!((s.step(2.0) - 2e-6).abs() < 1e-18);
        assert_eq!(s.step(f64::NAN), 1e-6);
        assert_eq!(s.step(2.0), 1e-6);
    }
}
