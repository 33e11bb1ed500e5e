//! The model record inside a checkpoint, and the one loader that builds a stored student or
//! teacher from it (training, transfer and the exporter all read checkpoints through here).

use std::path::Path;

use burn::module::Module;
use burn::prelude::*;
use burn::store::ModuleRecord;
use burn::tensor::Bytes;

use crate::config::TrainConfig;
use crate::error::{Result, TrainError};
use crate::models::bunet::BuNet;
use crate::models::nano_u::{NanoU, NanoUConfig};
use crate::quant::observer::QuantState;
use crate::store::checkpoint::{Checkpoint, ModelKind};
use crate::store::run_record::RunRecord;

/// A student checkpoint, decoded.
pub struct StoredStudent {
    /// The network as built (training mode; `.valid()` gives the inference one).
    pub model: NanoU,
    /// Its activation observers; `None` for a float-trained student.
    pub observers: Option<QuantState>,
    /// Provenance of the training run.
    pub manifest: RunRecord,
}

impl Checkpoint {
    /// The student of this checkpoint (read from `path`, named in errors), built by `config` on
    /// `device`, which decides what the record does not hold (BN momentum). A teacher is an error.
    pub fn into_student(self, path: &Path, config: &NanoUConfig, device: &Device) -> Result<StoredStudent> {
        if self.state.kind != ModelKind::Student {
            return Err(TrainError::Corrupt { what: "student checkpoint", path: path.into(), reason: "holds a teacher".into() });
        }
        let model = load_model(config.init(device), self.model, path)?;
        Ok(StoredStudent { model, observers: self.state.observers, manifest: self.state.manifest })
    }

    /// The teacher of this checkpoint in inference mode on `device`, built as the configuration
    /// stored with it says (its width). A student is an error.
    pub fn into_teacher(self, path: &Path, device: &Device) -> Result<BuNet> {
        if self.state.kind != ModelKind::Teacher {
            return Err(TrainError::Corrupt { what: "teacher checkpoint", path: path.into(), reason: "holds a student".into() });
        }
        let corrupt = |reason: String| TrainError::Corrupt { what: "teacher checkpoint config", path: path.into(), reason };
        let config: TrainConfig = serde_json::from_value(self.state.manifest.config.clone()).map_err(|e| corrupt(e.to_string()))?;
        // The width sizes the network: an out-of-range value must not reach the allocator.
        config.validate().map_err(|e| corrupt(e.to_string()))?;
        let model = config.teacher_architecture().init(device)?;
        Ok(load_model(model, self.model, path)?.valid())
    }
}

/// Loads a trained teacher checkpoint in inference mode on `device`.
pub fn load_teacher(path: &Path, device: &Device) -> Result<BuNet> {
    Checkpoint::load(path)?.into_teacher(path, device)
}

/// Loads a trained student checkpoint in inference mode, with its observers (required).
pub fn load_student(path: &Path, device: &Device) -> Result<(NanoU, QuantState)> {
    let stored = Checkpoint::load(path)?.into_student(path, &NanoUConfig::new(), device)?;
    let quant = stored
        .observers
        .ok_or_else(|| TrainError::Corrupt { what: "student checkpoint", path: path.into(), reason: "no student observers".into() })?;
    Ok((stored.model.valid(), quant))
}

/// `model` with the weights of a stored record (from `path`, named in errors); a record that
/// does not decode or does not fit the network is [`TrainError::Record`].
pub fn load_model<M: Module>(model: M, bytes: Vec<u8>, path: &Path) -> Result<M> {
    let mismatch = |e: burn::store::RecordError| TrainError::Record { path: path.into(), reason: e.to_string() };
    let record = ModuleRecord::from_bytes(Bytes::from_bytes_vec(bytes)).map_err(mismatch)?;
    model.try_load_record(record).map_err(mismatch)
}

/// The record bytes of `model` (to be saved at `path`, named in errors).
pub fn model_bytes<M: Module + Clone>(model: &M, path: &Path) -> Result<Vec<u8>> {
    let bytes = model.clone().into_record().into_bytes().map_err(|e| TrainError::Corrupt {
        what: "model record",
        path: path.into(),
        reason: e.to_string(),
    })?;
    Ok(bytes.to_vec())
}
