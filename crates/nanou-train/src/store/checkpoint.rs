//! Training checkpoints: one self-describing file holding the model, the optimizer state and
//! the JSON training state, replaced atomically after every epoch.
//!
//! Layout: `NANOUCK2`, then three length-prefixed (u64 LE) sections: the JSON header
//! ([`CheckpointState`]), the model's burnpack bytes, the optimizer's burnpack bytes (may be
//! empty); then the sha256 of all bytes before it, which loading verifies first. Float fields
//! that may be non-finite use [`crate::store::lossless_float`]. `NANOUCK1` files (no checksum) load too.

use std::path::Path;

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::store::atomic_write::write_atomic;
use crate::run::early_stop::EarlyStopping;
use crate::error::{Result, TrainError};
use crate::store::run_record::RunRecord;
use crate::quant::observer::QuantState;
use crate::run::plateau::ReduceLrOnPlateau;

/// Magic of the current format (with checksum).
const MAGIC: &[u8; 8] = b"NANOUCK2";
/// Magic of the first format: the same sections, no checksum.
const MAGIC_V1: &[u8; 8] = b"NANOUCK1";
/// A sha256 digest.
const CHECKSUM_LEN: usize = 32;

/// Which network a checkpoint holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ModelKind {
    /// BU-Net teacher.
    Teacher,
    /// Nano-U student.
    Student,
}

/// Where the next training step resumes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Position {
    /// Epoch to run (0-based).
    pub epoch: usize,
    /// First batch of that epoch still to run (non-zero after a Ctrl-C mid-epoch).
    pub batch: usize,
}

/// Running sums of the epoch in progress (so an interrupted epoch reports the same loss).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EpochSums {
    /// Sum of batch losses × batch sizes.
    #[serde(with = "crate::store::lossless_float")]
    pub loss_sum: f64,
    /// Samples seen.
    pub samples: usize,
}

/// One row of the training history.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpochRecord {
    /// Epoch (0-based).
    pub epoch: usize,
    /// Mean training loss.
    #[serde(with = "crate::store::lossless_float")]
    pub train_loss: f64,
    /// Validation loss.
    #[serde(with = "crate::store::lossless_float")]
    pub val_loss: f64,
    /// Validation mIoU at p > 0.5.
    #[serde(with = "crate::store::lossless_float")]
    pub val_miou: f64,
    /// Learning rate used in the epoch.
    #[serde(with = "crate::store::lossless_float")]
    pub lr: f64,
    /// Seconds spent in the epoch.
    #[serde(with = "crate::store::lossless_float")]
    pub seconds: f64,
}

/// Everything but the tensors.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CheckpointState {
    /// Teacher or student.
    pub kind: ModelKind,
    /// Resume position.
    pub position: Position,
    /// Partial sums of the current epoch.
    pub sums: EpochSums,
    /// Seed: with the position it determines every shuffle and augmentation draw.
    pub seed: u64,
    /// LR scheduler state.
    pub scheduler: ReduceLrOnPlateau,
    /// Early-stopping state (holds the best metric and its epoch).
    pub early_stopping: EarlyStopping,
    /// Activation observers (student only).
    pub observers: Option<QuantState>,
    /// History of finished epochs.
    pub history: Vec<EpochRecord>,
    /// Set once training ended (early stop or all epochs).
    pub finished: bool,
    /// Provenance.
    pub manifest: RunRecord,
}

/// A decoded checkpoint.
pub struct Checkpoint {
    /// Training state.
    pub state: CheckpointState,
    /// burnpack bytes of the model record.
    pub model: Vec<u8>,
    /// burnpack bytes of the optimizer record (empty for model-only artefacts).
    pub optimizer: Vec<u8>,
}

impl Checkpoint {
    /// The file's bytes: [`MAGIC`], the three sections, then the sha256 of everything before it.
    pub fn encode(&self, path: &Path) -> Result<Vec<u8>> {
        let header = serde_json::to_vec(&self.state).map_err(|e| TrainError::Corrupt {
            what: "checkpoint state",
            path: path.to_path_buf(),
            reason: e.to_string(),
        })?;
        let mut out = Vec::with_capacity(8 + 24 + header.len() + self.model.len() + self.optimizer.len() + CHECKSUM_LEN);
        out.extend_from_slice(MAGIC);
        for section in [&header[..], &self.model, &self.optimizer] {
            out.extend_from_slice(&(section.len() as u64).to_le_bytes());
            out.extend_from_slice(section);
        }
        let digest = Sha256::digest(&out);
        out.extend_from_slice(&digest);
        Ok(out)
    }

    /// Encodes and writes the checkpoint atomically (temp file + fsync + rename).
    pub fn save(&self, path: &Path) -> Result<()> {
        write_atomic(path, &self.encode(path)?)
    }

    /// Reads and decodes a checkpoint.
    pub fn load(path: &Path) -> Result<Self> {
        let bytes = std::fs::read(path)
            .map_err(|source| TrainError::Io { op: "read checkpoint", path: path.to_path_buf(), source })?;
        Self::decode(&bytes, path)
    }

    /// Decodes checkpoint bytes; `path` only names the file in errors. The checksum is verified
    /// before anything is parsed; a `NANOUCK1` file (before checksums) is read without one.
    pub fn decode(bytes: &[u8], path: &Path) -> Result<Self> {
        let corrupt = |reason: String| TrainError::Corrupt { what: "checkpoint", path: path.to_path_buf(), reason };
        let body = match bytes.get(..8) {
            Some(m) if m == MAGIC => {
                let end = bytes.len().checked_sub(CHECKSUM_LEN).filter(|&e| e >= 8).ok_or_else(|| {
                    corrupt(format!("truncated: {} bytes, too short to hold its checksum", bytes.len()))
                })?;
                let (body, stored) = bytes.split_at(end);
                if Sha256::digest(body).as_slice() != stored {
                    return Err(corrupt(
                        "checksum mismatch: the file was damaged or truncated after it was written".into(),
                    ));
                }
                body
            }
            Some(m) if m == MAGIC_V1 => bytes,
            _ => return Err(corrupt("not a nanou checkpoint (bad magic)".into())),
        };
        let mut rest = &body[8..];
        let mut sections = Vec::with_capacity(3);
        for name in ["state", "model", "optimizer"] {
            let Some((len, tail)) = rest.split_first_chunk::<8>() else {
                return Err(corrupt(format!("truncated before the {name} section")));
            };
            let len = usize::try_from(u64::from_le_bytes(*len)).unwrap_or(usize::MAX);
            if tail.len() < len {
                return Err(corrupt(format!("{name} section is truncated ({} of {len} bytes)", tail.len())));
            }
            let (section, tail) = tail.split_at(len);
            sections.push(section);
            rest = tail;
        }
        if !rest.is_empty() {
            return Err(corrupt(format!("{} unexpected bytes after the optimizer section", rest.len())));
        }
        let state = serde_json::from_slice(sections[0]).map_err(|e| corrupt(format!("state: {e}")))?;
        Ok(Self { state, model: sections[1].to_vec(), optimizer: sections[2].to_vec() })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::run::early_stop::Goal;

    fn state() -> CheckpointState {
        let mut observers = QuantState::new(2, 0.1, crate::quant::observer::QuantMode::Observe);
        observers.observers[0] = crate::quant::observer::MinMaxObserver { min: f32::NAN, max: f32::INFINITY, batches: 3 };
        let mut scheduler = ReduceLrOnPlateau::new(1e-3, 0.2, 3, 1e-6);
        scheduler.best = Some(f64::NEG_INFINITY);
        let mut early_stopping = EarlyStopping::new(4, Goal::Maximize);
        early_stopping.best = Some(0.5);
        CheckpointState {
            kind: ModelKind::Student,
            position: Position { epoch: 2, batch: 1 },
            sums: EpochSums { loss_sum: f64::NAN, samples: 4 },
            seed: 7,
            scheduler,
            early_stopping,
            observers: Some(observers),
            history: vec![
                EpochRecord { epoch: 0, train_loss: 0.5, val_loss: 0.25, val_miou: 0.5, lr: 1e-3, seconds: 1.5 },
                EpochRecord { epoch: 1, train_loss: f64::INFINITY, val_loss: f64::NAN, val_miou: f64::NEG_INFINITY, lr: 1e-3, seconds: 1.0 },
            ],
            finished: false,
            manifest: RunRecord::new(serde_json::json!({ "name": "t" }), 7, "abc".into(), "data".into()),
        }
    }

    fn checkpoint() -> Checkpoint {
        Checkpoint { state: state(), model: vec![1, 2, 3, 4, 5], optimizer: vec![9; 7] }
    }

    /// Bit patterns of every float of a state, in a fixed order (NaN ≠ NaN for `PartialEq`).
    fn float_bits(s: &CheckpointState) -> Vec<u64> {
        let mut v = vec![s.sums.loss_sum.to_bits(), s.scheduler.lr.to_bits(), s.scheduler.best.unwrap().to_bits()];
        for r in &s.history {
            v.extend([r.train_loss, r.val_loss, r.val_miou, r.lr, r.seconds].map(f64::to_bits));
        }
        for o in &s.observers.as_ref().unwrap().observers {
            v.extend([o.min, o.max].map(|x| u64::from(x.to_bits())));
        }
        v
    }

    #[test]
    fn non_finite_metrics_survive_save_and_load() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("x.ckpt");
        let c = checkpoint();
        c.save(&path).unwrap();
        let back = Checkpoint::load(&path).unwrap();
        assert_eq!(float_bits(&back.state), float_bits(&c.state));
        assert!(back.state.history[1].val_loss.is_nan() && back.state.history[1].train_loss == f64::INFINITY);
        assert_eq!((back.model, back.optimizer), (c.model, c.optimizer));
        assert_eq!((back.state.position, back.state.early_stopping), (c.state.position, c.state.early_stopping));
    }

    /// Any single flipped bit, in a section, a length, the magic's version digit or the checksum
    /// itself, and any truncation, is refused with a message naming the file.
    #[test]
    fn damaged_bytes_are_refused_with_the_file_named() {
        let path = Path::new("runs/t/last.ckpt");
        let bytes = checkpoint().encode(path).unwrap();
        assert!(Checkpoint::decode(&bytes, path).is_ok());
        for at in 7..bytes.len() {
            let mut bad = bytes.clone();
            bad[at] ^= 0x10;
            let e = Checkpoint::decode(&bad, path).err().unwrap_or_else(|| panic!("flip at {at} accepted")).to_string();
            assert!(e.contains("runs/t/last.ckpt"), "{e}");
            if at >= 8 {
                assert!(e.contains("checksum mismatch"), "flip at {at}: {e}");
            }
        }
        for len in [0, 5, 8, 39, 40, bytes.len() / 2, bytes.len() - 1] {
            let e = Checkpoint::decode(&bytes[..len], path).err().unwrap_or_else(|| panic!("length {len} accepted")).to_string();
            assert!(e.contains("runs/t/last.ckpt"), "{e}");
        }
    }

    /// The first format had no checksum and wrote non-finite floats as `null`: such a file
    /// loads, its nulls as NaN; trailing bytes after its sections are refused.
    #[test]
    fn checkpoints_of_the_first_format_still_load() {
        let mut json = serde_json::to_value(state()).unwrap();
        json["history"][1]["val_loss"] = serde_json::Value::Null;
        json["sums"]["loss_sum"] = serde_json::Value::Null;
        let mut v1 = b"NANOUCK1".to_vec();
        for section in [serde_json::to_vec(&json).unwrap(), vec![1, 2, 3], vec![]] {
            v1.extend_from_slice(&(section.len() as u64).to_le_bytes());
            v1.extend_from_slice(&section);
        }
        let c = Checkpoint::decode(&v1, Path::new("old.ckpt")).unwrap();
        assert!(c.state.history[1].val_loss.is_nan() && c.state.sums.loss_sum.is_nan());
        assert_eq!((c.model, c.optimizer), (vec![1, 2, 3], vec![]));
        v1.push(0);
        let e = Checkpoint::decode(&v1, Path::new("old.ckpt")).err().unwrap().to_string();
        assert!(e.contains("old.ckpt") && e.contains("unexpected bytes"), "{e}");
    }
}
