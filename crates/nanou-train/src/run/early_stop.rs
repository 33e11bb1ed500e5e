//! Early stopping on a validation metric.

use serde::{Deserialize, Serialize};

/// Whether larger or smaller values of the monitored metric are better.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Goal {
    /// Lower is better (loss).
    Minimize,
    /// Higher is better (mIoU).
    Maximize,
}

impl Goal {
    /// Whether `value` is strictly better than `than`.
    pub fn better(self, value: f64, than: f64) -> bool {
        match self {
            Goal::Minimize => value < than,
            Goal::Maximize => value > than,
        }
    }
}

/// Stops after `patience` epochs without a strict improvement and remembers the best epoch.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EarlyStopping {
    /// Epochs without improvement tolerated.
    pub patience: usize,
    /// Direction of improvement.
    pub goal: Goal,
    /// Best value so far.
    #[serde(with = "crate::store::lossless_float::option")]
    pub best: Option<f64>,
    /// Epoch (0-based) of the best value.
    pub best_epoch: Option<usize>,
    /// Epochs since the best.
    pub wait: usize,
}

/// What one epoch's value means for the run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// New best: save it as the selected model.
    Improved,
    /// Not better, keep going.
    Continue,
    /// Patience exhausted: stop.
    Stop,
}

impl EarlyStopping {
    /// A fresh stopper.
    pub fn new(patience: usize, goal: Goal) -> Self {
        Self { patience, goal, best: None, best_epoch: None, wait: 0 }
    }

    /// Records the value of `epoch`. Non-finite values never improve.
    pub fn step(&mut self, epoch: usize, value: f64) -> Verdict {
        if value.is_finite() && self.best.is_none_or(|b| self.goal.better(value, b)) {
            self.best = Some(value);
            self.best_epoch = Some(epoch);
            self.wait = 0;
            return Verdict::Improved;
        }
        self.wait += 1;
        if self.exhausted() { Verdict::Stop } else { Verdict::Continue }
    }

    /// Patience ran out: the run stopped (or would stop) here.
    pub fn exhausted(&self) -> bool {
        self.wait >= self.patience
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stops_after_patience_and_keeps_best_epoch() {
        let mut e = EarlyStopping::new(2, Goal::Maximize);
        assert_eq!(e.step(0, 0.5), Verdict::Improved);
        assert_eq!(e.step(1, 0.7), Verdict::Improved);
        assert_eq!(e.step(2, 0.7), Verdict::Continue); // equal is not better
        assert_eq!(e.step(3, 0.6), Verdict::Stop);
        assert_eq!((e.best, e.best_epoch), (Some(0.7), Some(1)));
    }

    #[test]
    fn minimize_and_nan() {
        let mut e = EarlyStopping::new(1, Goal::Minimize);
        assert_eq!(e.step(0, f64::NAN), Verdict::Stop);
        let mut e = EarlyStopping::new(3, Goal::Minimize);
        assert_eq!(e.step(0, 1.0), Verdict::Improved);
        assert_eq!(e.step(1, 0.9), Verdict::Improved);
        assert_eq!(e.step(2, f64::INFINITY), Verdict::Continue);
    }
}
