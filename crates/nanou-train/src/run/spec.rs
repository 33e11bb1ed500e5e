//! What a training run is given ([`RunSpec`]), what it reports while it runs ([`Event`]) and
//! how it ended ([`TrainSummary`]): shared by the loop, the restarts and the callers.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use burn::prelude::*;
use nanou_data::Sample;

use crate::config::TrainConfig;
use crate::store::checkpoint::EpochRecord;

/// Something the loop reports while it runs.
#[derive(Clone, Debug)]
pub enum Event {
    /// A training batch finished.
    Batch {
        /// Epoch (0-based).
        epoch: usize,
        /// Batch index.
        batch: usize,
        /// Batches per epoch.
        batches: usize,
        /// This batch's loss.
        loss: f32,
    },
    /// An epoch finished (after validation).
    Epoch(EpochRecord),
    /// A restart candidate starts (or resumes) training (see [`crate::run::restarts`]).
    Candidate {
        /// Its seed.
        seed: u64,
        /// 0-based index among the candidates.
        index: usize,
        /// Number of candidates.
        count: usize,
        /// Epochs it trains.
        epochs: usize,
    },
    /// The candidate that goes on was chosen.
    Chosen {
        /// Its seed.
        seed: u64,
        /// Its best value of the selection metric.
        metric: f64,
        /// Epochs the continued run trains in all.
        epochs: usize,
    },
}

/// Inputs shared by both loops.
pub struct RunSpec<'a> {
    /// Configuration (preset).
    pub config: &'a TrainConfig,
    /// Training samples.
    pub train: &'a [Sample],
    /// Validation samples (early stopping, LR schedule, best-epoch selection).
    pub val: &'a [Sample],
    /// Output directory for checkpoints, metrics and manifest.
    pub out_dir: &'a Path,
    /// Training device (autodiff is enabled on it by the loop).
    pub device: Device,
    /// Continue from `out_dir/last.ckpt`.
    pub resume: bool,
    /// Set (e.g. by a Ctrl-C handler) to checkpoint at the next batch boundary and return.
    pub stop: Arc<AtomicBool>,
    /// Where the data came from (for the manifest).
    pub data_root: String,
}

impl RunSpec<'_> {
    /// The same data, device and stop flag under another config, folder or resume flag.
    pub(crate) fn with<'b>(&'b self, config: &'b TrainConfig, out_dir: &'b Path, resume: bool) -> RunSpec<'b> {
        RunSpec { config, out_dir, resume, train: self.train, val: self.val, device: self.device.clone(), stop: self.stop.clone(), data_root: self.data_root.clone() }
    }
}

/// How a run ended.
#[derive(Clone, Debug, PartialEq)]
pub struct TrainSummary {
    /// Epochs completed in total (including earlier runs when resumed).
    pub epochs_done: usize,
    /// Best epoch and its metric value.
    pub best_epoch: Option<usize>,
    /// Value of the selection metric at the best epoch.
    pub best_metric: Option<f64>,
    /// Validation mIoU of the best epoch.
    pub best_val_miou: Option<f64>,
    /// Stopped by early stopping.
    pub early_stopped: bool,
    /// Stopped by the stop flag (checkpoint saved, resumable).
    pub interrupted: bool,
    /// The resumable checkpoint.
    pub last_checkpoint: PathBuf,
    /// The selected model.
    pub best_checkpoint: PathBuf,
}
