//! Tiny in-memory terrain for training tests: the traversable label is the lower part of the
//! image below a per-sample horizon, and traversable pixels are greener, so it is learnable.

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use burn::prelude::Device;
use nanou_data::{Augment, INPUT_H, INPUT_W, Sample};
use nanou_train::config::PhaseConfig;
use nanou_train::{RunSpec, TrainConfig};

/// A quick configuration named `name`: a 1/32-width teacher and the student both train
/// `epochs` epochs of batch `batch_size`, without rotation, with fast-moving observers.
#[allow(dead_code)] // not every test binary that includes this module trains
pub fn quick_config(name: &str, epochs: usize, batch_size: usize) -> TrainConfig {
    let phase = PhaseConfig { epochs, batch_size, lr: 5e-3, weight_decay: 1e-4, early_stop_patience: 10, sample_budget: 0 };
    TrainConfig {
        name: name.into(),
        teacher_width: 1.0 / 32.0,
        teacher: phase.clone(),
        student: phase,
        augment: Augment { rotate_deg: 0.0, ..Augment::default() },
        observer_momentum: 0.1,
        ..Default::default()
    }
}

/// A fresh run (not resuming, never stopped) of `config` on the flex device, writing to `out`.
#[allow(dead_code)] // not every test binary that includes this module builds its own runs
pub fn run_spec<'a>(config: &'a TrainConfig, train: &'a [Sample], val: &'a [Sample], out: &'a Path) -> RunSpec<'a> {
    RunSpec {
        config,
        train,
        val,
        out_dir: out,
        device: Device::flex(),
        resume: false,
        stop: Arc::new(AtomicBool::new(false)),
        data_root: "synthetic".into(),
    }
}

/// `n` deterministic samples; every 7th pixel row of the first sample is "ignore" (255).
pub fn samples(n: usize, salt: u32) -> Vec<Sample> {
    let (h, w) = (INPUT_H, INPUT_W);
    let mut state = 0x1234_5678_u32 ^ salt.wrapping_mul(0x9e37_79b9);
    let mut next = move || {
        state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
        (state >> 8) as f32 / (1 << 24) as f32
    };
    (0..n)
        .map(|i| {
            let horizon = (h as f32 * (0.3 + 0.4 * next())) as usize;
            let mut image = vec![0f32; h * w * 3];
            let mut mask = vec![0u8; h * w];
            for y in 0..h {
                for x in 0..w {
                    let ground = y >= horizon;
                    let p = y * w + x;
                    let noise = 0.3 * (next() - 0.5);
                    image[p * 3] = if ground { -0.2 } else { 0.3 } + noise;
                    image[p * 3 + 1] = if ground { 0.6 } else { -0.4 } + noise;
                    image[p * 3 + 2] = if ground { -0.5 } else { 0.5 } + noise;
                    mask[p] = u8::from(ground);
                    if i == 0 && y % 7 == 0 {
                        mask[p] = 255;
                    }
                }
            }
            Sample { image, mask, name: format!("s{salt}_{i}.png"), sequence: format!("seq{}", i % 3) }
        })
        .collect()
}
