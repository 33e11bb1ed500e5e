//! nanou-train: burn models (Nano-U student, BU-Net teacher), fake quantization that matches the
//! INT8 exporter, quantization-aware distillation, training loops and checkpoints.
//!
//! # Public API
//! * Models: [`NanoUConfig`]/[`NanoU`] (SPEC §2, fake-quantized, BN folded), [`BuNetConfig`]/
//!   [`BuNet`] (SPEC §3, aligned skips, width multiplier).
//! * Quantization: [`activation_qparams`] (the one TFLite-nudged rule), [`fake_quant`] module,
//!   [`QuantState`]/[`MinMaxObserver`] (EMA observers), [`export::export_student`] (folded
//!   float weights + observed ranges for the exporter).
//! * Training: [`DistillLoss`], [`ReduceLrOnPlateau`], [`EarlyStopping`], [`TrainConfig`]
//!   (TOML presets), [`train_teacher`]/[`train_student`], [`Checkpoint`], [`RunManifest`].
//! * Best of several student starts: [`restarts`] (`[restarts]` in a preset).
//! * Transfer: [`train_student_from`] with a [`StudentInit`] (init checkpoint + [`Freeze`]).
//! * Cross-validation: [`cv`] (grid points, job list, persisted fold results, ranking).
//!
//! The CPU speed of both networks comes from the `nanou-flex-ops` crate (burn backend
//! extensions for the convolutions, batch norm and resampling).

pub mod atomic_write;
pub mod batch;
pub mod bunet;
pub mod checkpoint;
pub mod config;
pub mod cv;
pub mod dwsep;
pub mod early_stop;
pub mod error;
pub mod export;
pub mod fake_quant;
pub mod init;
pub mod freeze;
pub mod loss;
pub mod lossless_float;
pub mod manifest;
pub mod metrics_csv;
pub mod nano_u;
pub mod observer;
pub mod plateau;
pub mod qconv_bn;
pub mod qconv_head;
pub mod quant_point;
pub mod restarts;
pub mod run_folder;
pub mod schedule;
pub mod teacher_dwsep;
pub mod trainer;

pub use bunet::{BuNet, BuNetConfig};
pub use checkpoint::{Checkpoint, CheckpointState, EpochRecord, ModelKind};
pub use config::{SelectBy, TrainConfig};
pub use early_stop::EarlyStopping;
pub use error::{Result, TrainError};
pub use fake_quant::activation_qparams;
pub use init::seeded_init;
pub use loss::DistillLoss;
pub use manifest::RunManifest;
pub use nano_u::{INPUT_QPARAMS, NanoU, NanoUConfig};
pub use observer::{MinMaxObserver, QuantMode, QuantState};
pub use plateau::ReduceLrOnPlateau;
pub use freeze::{Freeze, StudentInit};
pub use run_folder::{RunContents, continue_flag, job_done, run_contents};
pub use trainer::{Event, RunSpec, TrainSummary, load_student, load_teacher, train_student, train_student_from, train_teacher};
