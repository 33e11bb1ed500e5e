//! nanou-train: burn models (Nano-U student, BU-Net teacher), fake quantization that matches the
//! INT8 exporter, quantization-aware distillation, training loops and checkpoints.
//!
//! # Rooms
//! * [`models`]: [`NanoUConfig`]/[`NanoU`] (SPEC §2, fake-quantized, BN folded), [`BuNetConfig`]/
//!   [`BuNet`] (SPEC §3, aligned skips, width multiplier), [`seeded_init`].
//! * [`quant`]: [`activation_qparams`] (the one TFLite-nudged rule), fake quantization,
//!   [`QuantState`]/[`MinMaxObserver`] (EMA observers), the quantized layers.
//! * [`run`]: [`train_teacher`]/[`train_student`], [`DistillLoss`], [`ReduceLrOnPlateau`],
//!   [`EarlyStopping`]; best of several student starts ([`run::restarts`], `[restarts]` in a
//!   preset); transfer ([`train_student_from`] with a [`StudentInit`]: init checkpoint + [`Freeze`]).
//! * [`store`]: [`Checkpoint`] (and the one loader of its models), [`RunRecord`], run folders.
//! * [`cv`]: cross-validation (grid points, job list, persisted fold results, ranking).
//! * [`config`]: [`TrainConfig`] (TOML presets); [`export::export_student`] (folded float
//!   weights + observed ranges for the exporter); [`error`].
//!
//! The CPU speed of both networks comes from the `nanou-flex-ops` crate (burn backend
//! extensions for the convolutions, batch norm and resampling).

pub mod config;
pub mod cv;
pub mod error;
pub mod export;
pub mod models;
pub mod quant;
pub mod run;
pub mod store;

pub use models::bunet::{BuNet, BuNetConfig};
pub use store::checkpoint::{Checkpoint, CheckpointState, EpochRecord, ModelKind};
pub use config::{SelectBy, TrainConfig};
pub use run::early_stop::EarlyStopping;
pub use error::{Result, TrainError};
pub use quant::fake_quant::activation_qparams;
pub use models::init::seeded_init;
pub use run::loss::DistillLoss;
pub use store::run_record::RunRecord;
pub use models::nano_u::{INPUT_QPARAMS, NanoU, NanoUConfig};
pub use quant::observer::{MinMaxObserver, QuantMode, QuantState};
pub use run::plateau::ReduceLrOnPlateau;
pub use run::freeze::{Freeze, StudentInit};
pub use store::run_folder::{RunContents, continue_flag, job_done, run_contents};
pub use run::spec::{Event, RunSpec, TrainSummary};
pub use run::student::{train_student, train_student_from};
pub use run::trainer::train_teacher;
pub use store::model_record::{StoredStudent, load_student, load_teacher};
