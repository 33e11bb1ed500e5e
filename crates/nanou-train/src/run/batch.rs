//! Turning samples into NCHW tensors, with per-batch deterministic augmentation.

use burn::prelude::*;
use nanou_data::{Augment, INPUT_H, INPUT_W, IGNORE, Sample};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::error::{Result, TrainError};

/// A batch on a device: images `[n, 3, H, W]`, labels and validity `[n, 1, H, W]` as 0/1 floats.
pub struct Batch {
    /// Normalized images.
    pub images: Tensor<4>,
    /// 1 where traversable.
    pub labels: Tensor<4>,
    /// 1 where the label is not "ignore".
    pub valid: Tensor<4>,
}

/// SplitMix64 finalizer: decorrelates (seed, epoch, batch) into independent RNG seeds.
pub fn mix_seed(seed: u64, a: u64, b: u64) -> u64 {
    let mut z = seed ^ a.wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ b.wrapping_mul(0xc2b2_ae3d_27d4_eb4f);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// RNG of batch `batch` of epoch `epoch`: a pure function of the position, so a resumed run
/// draws exactly what the uninterrupted one drew.
pub fn batch_rng(seed: u64, epoch: usize, batch: usize) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(mix_seed(seed, epoch as u64 + 1, batch as u64 + 1))
}

/// The sample order of `epoch`.
pub fn epoch_order(seed: u64, epoch: usize, n: usize) -> Vec<usize> {
    use rand::seq::SliceRandom;
    let mut order: Vec<usize> = (0..n).collect();
    order.shuffle(&mut ChaCha8Rng::seed_from_u64(mix_seed(seed, epoch as u64 + 1, 0)));
    order
}

/// Checks that a sample is a 60×80 RGB image with a matching mask.
pub fn check_sample(s: &Sample) -> Result<()> {
    let (h, w) = (INPUT_H, INPUT_W);
    if s.image.len() != h * w * 3 || s.mask.len() != h * w {
        return Err(TrainError::Sample {
            name: s.name.clone(),
            reason: format!("expected {h}×{w}×3 image and {h}×{w} mask, got {} and {} values", s.image.len(), s.mask.len()),
        });
    }
    Ok(())
}

/// Builds a batch from `samples`, augmenting each with `augment` drawn from `rng` if given.
pub fn make_batch(
    samples: &[&Sample],
    augment: Option<(&Augment, &mut ChaCha8Rng)>,
    device: &Device,
) -> Result<Batch> {
    let (h, w) = (INPUT_H, INPUT_W);
    let n = samples.len();
    let mut images = vec![0f32; n * 3 * h * w];
    let mut labels = vec![0f32; n * h * w];
    let mut valid = vec![0f32; n * h * w];
    let mut augment = augment;
    for (i, s) in samples.iter().enumerate() {
        check_sample(s)?;
        let mut img = s.image.clone();
        let mut mask = s.mask.clone();
        if let Some((aug, rng)) = augment.as_mut() {
            aug.apply(&mut img, &mut mask, h, w, &mut **rng);
        }
        // HWC → CHW.
        for p in 0..h * w {
            for c in 0..3 {
                images[i * 3 * h * w + c * h * w + p] = img[p * 3 + c];
            }
            let m = mask[p];
            labels[i * h * w + p] = f32::from(m == 1);
            valid[i * h * w + p] = f32::from(m != IGNORE);
        }
    }
    let t = |v: Vec<f32>, c: usize| Tensor::<4>::from_data(TensorData::new(v, [n, c, h, w]), device);
    Ok(Batch { images: t(images, 3), labels: t(labels, 1), valid: t(valid, 1) })
}
