//! The learning rate of each training step.
//!
//! Two schedules: the paper's ReduceLROnPlateau ([`crate::run::plateau`], driven by validation), and
//! a linear warm-up followed by a cosine decay over the phase's epochs, which is a pure function
//! of the step and so cannot be steered by a noisy validation epoch.

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

/// Which schedule a phase follows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ScheduleKind {
    /// ReduceLROnPlateau with the `[plateau]` settings (per epoch).
    Plateau,
    /// Linear warm-up, then cosine decay to `final_lr_fraction · lr` (per batch).
    Cosine,
}

/// `[schedule]` in a preset.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ScheduleConfig {
    /// The schedule.
    pub kind: ScheduleKind,
    /// Epochs of linear warm-up from `lr / warmup steps` to `lr` (cosine only).
    pub warmup_epochs: usize,
    /// The last step's learning rate as a fraction of the initial one (cosine only).
    pub final_lr_fraction: f64,
    /// Epochs the cosine spans; 0 = the phase's epoch limit. A restart candidate that trains
    /// only a few epochs keeps the full run's horizon, so its continuation is the run its seed
    /// alone gives.
    pub horizon_epochs: usize,
}

/// The default recipe's schedule: one epoch of warm-up, then cosine. A config that names only
/// some `[schedule]` fields keeps the others from here, so it never falls back to plateau.
impl Default for ScheduleConfig {
    fn default() -> Self {
        Self { kind: ScheduleKind::Cosine, warmup_epochs: 1, final_lr_fraction: 0.01, horizon_epochs: 0 }
    }
}

/// Where a step lies in its phase.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Step {
    /// Epoch (0-based).
    pub epoch: usize,
    /// Batch within the epoch (0-based).
    pub batch: usize,
    /// Batches per epoch.
    pub batches: usize,
    /// Epochs of the phase.
    pub epochs: usize,
}

impl ScheduleConfig {
    /// Epochs the schedule spans in a phase of `phase_epochs`.
    pub fn horizon(&self, phase_epochs: usize) -> usize {
        if self.horizon_epochs == 0 { phase_epochs } else { self.horizon_epochs }
    }
}

impl ScheduleConfig {
    /// The cosine schedule's rate at `step` for base rate `lr`; `None` for the plateau schedule,
    /// whose rate lives in the checkpointed [`crate::ReduceLrOnPlateau`].
    pub fn cosine_lr(&self, lr: f64, step: Step) -> Option<f64> {
        if self.kind != ScheduleKind::Cosine {
            return None;
        }
        let t = (step.epoch * step.batches + step.batch) as f64;
        let warmup = (self.warmup_epochs.min(step.epochs) * step.batches) as f64;
        if t < warmup {
            return Some(lr * (t + 1.0) / warmup);
        }
        let total = (step.epochs * step.batches) as f64;
        let progress = ((t - warmup) / (total - warmup - 1.0).max(1.0)).min(1.0);
        let floor = lr * self.final_lr_fraction;
        Some(floor + (lr - floor) * 0.5 * (1.0 + (PI * progress).cos()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cosine(warmup_epochs: usize) -> ScheduleConfig {
        ScheduleConfig { kind: ScheduleKind::Cosine, warmup_epochs, final_lr_fraction: 0.1, horizon_epochs: 0 }
    }

    fn at(epoch: usize, batch: usize) -> Step {
        Step { epoch, batch, batches: 10, epochs: 5 }
    }

    #[test]
    fn warm_up_rises_linearly_to_the_base_rate() {
        let s = cosine(1);
        assert_eq!(s.cosine_lr(1.0, at(0, 0)), Some(0.1));
        assert_eq!(s.cosine_lr(1.0, at(0, 4)), Some(0.5));
        assert_eq!(s.cosine_lr(1.0, at(0, 9)), Some(1.0));
    }

    #[test]
    fn cosine_starts_at_the_base_rate_and_ends_at_the_floor() {
        let s = cosine(1);
        // After 10 warm-up steps, 39 decay steps remain: t = 10 → cos 0, t = 49 → cos π.
        assert_eq!(s.cosine_lr(2.0, at(1, 0)), Some(2.0));
        let last = s.cosine_lr(2.0, at(4, 9)).unwrap();
        assert!((last - 0.2).abs() < 1e-12, "{last}");
        // Half way through the decay the rate is the mean of base and floor.
        let s0 = cosine(0);
        let mid = Step { epoch: 0, batch: 5, batches: 11, epochs: 1 };
        assert!((s0.cosine_lr(1.0, mid).unwrap() - 0.55).abs() < 1e-12);
    }

    #[test]
    fn never_rises_after_warm_up() {
        let s = cosine(2);
        let rates: Vec<f64> = (19..50).map(|t| s.cosine_lr(1.0, at(t / 10, t % 10)).unwrap()).collect();
        assert!(rates.windows(2).all(|w| w[1] <= w[0]), "{rates:?}");
        assert_eq!(rates[0], 1.0);
        assert!(rates.iter().all(|&r| (0.1..=1.0).contains(&r)));
    }

    #[test]
    fn the_plateau_schedule_has_no_step_rate() {
        let plateau = ScheduleConfig { kind: ScheduleKind::Plateau, ..ScheduleConfig::default() };
        assert_eq!(plateau.cosine_lr(1.0, at(0, 0)), None);
    }
}
