//! The persisted score of one (T, α) point on one fold.

use std::path::Path;

use nanou_eval::Metrics;
use serde::{Deserialize, Serialize};

use crate::atomic_write::write_atomic;
use crate::error::{Result, TrainError};

/// What a student job records about itself once scored. Holds no wall-clock time, so
/// re-scoring the same checkpoint rewrites the same bytes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FoldResult {
    /// Grid point name (`T4_a0.5`).
    pub point: String,
    /// Distillation temperature.
    pub temperature: f32,
    /// Distillation weight α.
    pub alpha: f32,
    /// The scored dataset (a fold folder; its `test` split was scored).
    pub data: String,
    /// Images of the scored fold.
    pub images: usize,
    /// F0.5 on the scored fold (pixels pooled), the ranking metric.
    pub f05: f64,
    /// Binary mIoU on the scored fold, the tie-break.
    pub miou: f64,
    /// All scores on the scored fold.
    pub metrics: Metrics,
    /// Epoch selected by early stopping on the held-apart sequences.
    pub best_epoch: Option<usize>,
    /// Epochs trained.
    pub epochs: usize,
    /// The scored checkpoint.
    pub checkpoint: String,
}

impl FoldResult {
    /// Writes the result atomically (pretty JSON).
    pub fn write(&self, path: &Path) -> Result<()> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|source| TrainError::Io { op: "create results folder", path: dir.into(), source })?;
        }
        let mut json = serde_json::to_vec_pretty(self)
            .map_err(|e| TrainError::Corrupt { what: "fold result", path: path.into(), reason: e.to_string() })?;
        json.push(b'\n');
        write_atomic(path, &json)
    }

    /// Reads a result file.
    pub fn read(path: &Path) -> Result<Self> {
        let bytes = std::fs::read(path).map_err(|source| TrainError::Io { op: "read fold result", path: path.into(), source })?;
        serde_json::from_slice(&bytes).map_err(|e| TrainError::Corrupt { what: "fold result", path: path.into(), reason: e.to_string() })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_and_names_a_corrupt_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("results/T4_a0.5_fold1.json");
        let r = FoldResult {
            point: "T4_a0.5".into(),
            temperature: 4.0,
            alpha: 0.5,
            data: "out/folds/fold1".into(),
            images: 3,
            f05: 0.75,
            miou: 0.5,
            metrics: Metrics::default(),
            best_epoch: Some(0),
            epochs: 1,
            checkpoint: "x/best.ckpt".into(),
        };
        r.write(&path).unwrap();
        assert_eq!(FoldResult::read(&path).unwrap(), r);
        std::fs::write(&path, "{").unwrap();
        assert!(FoldResult::read(&path).unwrap_err().to_string().contains("T4_a0.5_fold1.json"));
    }
}
