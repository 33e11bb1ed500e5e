//! Any byte string given to the checkpoint reader yields `Ok` or `Err`, never a panic or an
//! allocation abort, and so does building the model a decoded checkpoint holds (what `eval`,
//! `export`, `train student --teacher` and `--resume` do next). Every input is tried twice: as
//! it is (the checksum check), and with its last 32 bytes replaced by the valid checksum of the
//! rest, so that mutations reach the framing, the JSON state and the burnpack records behind it.
#![no_main]

use std::path::Path;

use burn::prelude::Device;
use libfuzzer_sys::fuzz_target;
use nanou_train::{Checkpoint, ModelKind, NanoUConfig};
use sha2::{Digest, Sha256};

fn load(bytes: &[u8]) {
    let path = Path::new("fuzz.ckpt");
    if let Ok(ckpt) = Checkpoint::decode(bytes, path) {
        let device = Device::flex();
        match ckpt.state.kind {
            ModelKind::Teacher => drop(ckpt.into_teacher(path, &device)),
            ModelKind::Student => drop(ckpt.into_student(path, &NanoUConfig::new(), &device)),
        }
    }
}

fuzz_target!(|data: &[u8]| {
    load(data);
    if let Some(end) = data.len().checked_sub(32) {
        let mut fixed = data[..end].to_vec();
        fixed.extend_from_slice(&Sha256::digest(&data[..end]));
        load(&fixed);
    }
});
