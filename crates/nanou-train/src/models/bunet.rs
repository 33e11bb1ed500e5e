//! The BU-Net teacher (SPEC §3) with properly aligned skips.

use burn::prelude::*;
use burn::tensor::ops::PadMode;

use nanou_flex_ops::{conv, resample};
use crate::error::{Result as TrainResult, TrainError};
use crate::models::teacher_dwsep::{TeacherDwSep, TeacherDwSepConfig};

/// Configuration of [`BuNet`].
#[derive(Config, Debug)]
pub struct BuNetConfig {
    /// Encoder stage widths (the deepest is also the bottleneck width).
    #[config(default = "vec![64, 128, 256, 512, 1024]")]
    pub widths: Vec<usize>,
    /// Multiplies every width (rounded, at least 1), to train a smaller teacher on a CPU.
    #[config(default = 1.0)]
    pub width_multiplier: f64,
    /// Separable convs per block.
    #[config(default = 3)]
    pub convs_per_block: usize,
    /// Input channels.
    #[config(default = 3)]
    pub channels_in: usize,
    /// Batch-norm running-statistics momentum of every block.
    #[config(default = 0.01)]
    pub bn_momentum: f64,
}

/// A block of `convs_per_block` depthwise-separable convs.
#[derive(Module, Debug)]
pub struct TeacherBlock {
    /// The convs, in order.
    pub convs: Vec<TeacherDwSep>,
}

/// U-Net: encoder blocks with 2×2 max-pool between them, a bottleneck, decoder blocks (nearest
/// 2× upsample, concat skip, block), 1×1 head. The input is zero-padded (centred) to a multiple
/// of 2^stages so every skip aligns exactly, and the logits are cropped back to the input size.
#[derive(Module, Debug)]
pub struct BuNet {
    /// Encoder blocks, shallow to deep.
    pub encoder: Vec<TeacherBlock>,
    /// Bottleneck block.
    pub bottleneck: TeacherBlock,
    /// Decoder blocks, deep to shallow.
    pub decoder: Vec<TeacherBlock>,
    /// 1×1 conv to one logit, with bias.
    pub head: burn::nn::conv::Conv2d,
}

impl BuNetConfig {
    /// Effective widths after the multiplier.
    pub fn effective_widths(&self) -> Vec<usize> {
        self.widths
            .iter()
            .map(|&w| ((w as f64 * self.width_multiplier).round() as usize).max(1))
            .collect()
    }

    /// Checks the configuration.
    pub fn validate(&self) -> TrainResult<()> {
        if self.widths.is_empty() {
            return Err(TrainError::Config { field: "widths", reason: "at least one stage".into() });
        }
        if !(self.width_multiplier > 0.0 && self.width_multiplier.is_finite()) {
            return Err(TrainError::Config {
                field: "width_multiplier",
                reason: format!("{} is not a positive number", self.width_multiplier),
            });
        }
        if self.convs_per_block == 0 {
            return Err(TrainError::Config { field: "convs_per_block", reason: "must be ≥ 1".into() });
        }
        Ok(())
    }

    /// (in, out) channels of every block, in the order encoder, bottleneck, decoder.
    fn block_channels(&self) -> Vec<(usize, usize)> {
        let widths = self.effective_widths();
        let mut blocks = Vec::new();
        let mut c = self.channels_in;
        for &w in &widths {
            blocks.push((c, w));
            c = w;
        }
        let bottleneck = *widths.last().unwrap_or(&1);
        blocks.push((c, bottleneck));
        c = bottleneck;
        for &w in widths.iter().rev() {
            blocks.push((c + w, w));
            c = w;
        }
        blocks
    }

    fn block_config(&self, (ci, co): (usize, usize)) -> Vec<TeacherDwSepConfig> {
        (0..self.convs_per_block)
            .map(|i| TeacherDwSepConfig::new(if i == 0 { ci } else { co }, co).with_bn_momentum(self.bn_momentum))
            .collect()
    }

    /// Parameter count (incl. BN statistics) computed from the configuration alone.
    pub fn param_count(&self) -> usize {
        let convs: usize = self
            .block_channels()
            .into_iter()
            .flat_map(|b| self.block_config(b))
            .map(|c| c.param_count())
            .sum();
        let last = self.effective_widths()[0];
        convs + last + 1
    }

    /// Builds the model.
    pub fn init(&self, device: &Device) -> TrainResult<BuNet> {
        self.validate()?;
        let stages = self.widths.len();
        let mut blocks = self
            .block_channels()
            .into_iter()
            .map(|b| TeacherBlock { convs: self.block_config(b).iter().map(|c| c.init(device)).collect() })
            .collect::<Vec<_>>();
        let decoder = blocks.split_off(stages + 1);
        let bottleneck = blocks.pop().expect("bottleneck block");
        let head = burn::nn::conv::Conv2dConfig::new([self.effective_widths()[0], 1], [1, 1]).init(device);
        Ok(BuNet { encoder: blocks, bottleneck, decoder, head })
    }
}

impl TeacherBlock {
    fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        self.convs.iter().fold(x, |x, c| c.forward(x))
    }
}

impl BuNet {
    /// Logits `[n, 1, h, w]` for an NCHW input of any size.
    pub fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        let [_, _, h, w] = x.dims();
        let multiple = 1usize << self.encoder.len();
        let (ph, pw) = (h.div_ceil(multiple) * multiple - h, w.div_ceil(multiple) * multiple - w);
        let (top, left) = (ph / 2, pw / 2);
        let mut x = x.pad([(top, ph - top), (left, pw - left)], PadMode::Constant(0.0));
        let mut skips = Vec::with_capacity(self.encoder.len());
        for block in &self.encoder {
            let y = block.forward(x);
            skips.push(y.clone());
            x = resample::max_pool2(y);
        }
        x = self.bottleneck.forward(x);
        for block in &self.decoder {
            let skip = skips.pop().expect("one skip per decoder block");
            x = block.forward(resample::upsample_cat(x, skip));
        }
        let y = conv::conv2d(x, self.head.weight.val(), self.head.bias.as_ref().map(|b| b.val()));
        y.slice(s![.., .., top..top + h, left..left + w])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn full_teacher_has_12_85_m_parameters() {
        let config = BuNetConfig::new();
        let n = config.param_count();
        assert!((n as f64 - 12.85e6).abs() / 12.85e6 < 0.01, "{n}");
        // The analytic count is what burn allocates (checked on a small multiplier: fast).
        let small = BuNetConfig::new().with_width_multiplier(0.125);
        let model = small.init(&Device::flex()).unwrap();
        assert_eq!(model.num_params(), small.param_count());
    }

    #[test]
    fn output_is_exactly_60x80() {
        let config = BuNetConfig::new().with_width_multiplier(1.0 / 16.0);
        let model = config.init(&Device::flex()).unwrap();
        let y = model.forward(Tensor::zeros([1, 3, 60, 80], &Device::flex()));
        assert_eq!(y.dims(), [1, 1, 60, 80]);
    }

    #[test]
    fn bad_multiplier_is_a_config_error() {
        let err = BuNetConfig::new().with_width_multiplier(-1.0).init(&Device::flex()).unwrap_err();
        assert!(err.to_string().contains("width_multiplier"), "{err}");
    }
}
