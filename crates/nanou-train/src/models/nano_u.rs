//! The Nano-U student (SPEC §2), trained with INT8 fake quantization.

use burn::prelude::*;
use burn::tensor::module::{interpolate, max_pool2d};
use burn::tensor::ops::{InterpolateMode, InterpolateOptions, MaxPoolOptions};
use nanou_kernels::quant::QuantParams;

use crate::models::dwsep::{DwSep, DwSepConfig};
use crate::error::Result as TrainResult;
use crate::quant::fake_quant::fake_quant;
use crate::quant::observer::{QuantMode, QuantState};
use crate::quant::qconv_bn::BnConfig;
use crate::quant::qconv_head::{QConvHead, QConvHeadConfig};

/// Quantization of the network input, from the model contract.
pub const INPUT_QPARAMS: QuantParams = nanou_tflite::contract::INPUT_QUANT;

/// Configuration of [`NanoU`].
#[derive(Config, Debug)]
pub struct NanoUConfig {
    /// Width of the first stage; stages use [w, 2w, 4w, 4w, 4w, 2w, w] (SPEC: w = 4).
    #[config(default = 4)]
    pub base_width: usize,
    /// Input channels (RGB).
    #[config(default = 3)]
    pub channels_in: usize,
    /// Batch-norm settings of every block.
    #[config(default = "BnConfig::new()")]
    pub bn: BnConfig,
}

/// One stage: optional nearest upsample, two [`DwSep`] blocks, optional max-pool.
#[derive(Module, Debug)]
pub struct NanoStage {
    /// Nearest-neighbour upsampling factor `[h, w]` before the blocks (`[1, 1]`: none).
    pub upsample: [usize; 2],
    /// The two blocks.
    pub blocks: Vec<DwSep>,
    /// Max-pool kernel = stride `[h, w]` after the blocks (`[1, 1]`: none).
    pub pool: [usize; 2],
}

/// Nano-U: 7 stages of two depthwise-separable blocks, no skips, 1×1 logit head.
#[derive(Module, Debug)]
pub struct NanoU {
    /// enc1, enc2, enc3, bottleneck, dec1, dec2, dec3.
    pub stages: Vec<NanoStage>,
    /// Output 1×1 conv with bias.
    pub head: QConvHead,
}

/// Stage layout: (upsample, width multiplier of `base_width`, pool).
const LAYOUT: [([usize; 2], usize, [usize; 2]); 7] = [
    ([1, 1], 1, [2, 2]),
    ([1, 1], 2, [2, 2]),
    ([1, 1], 4, [3, 2]),
    ([1, 1], 4, [1, 1]),
    ([3, 2], 4, [1, 1]),
    ([2, 2], 2, [1, 1]),
    ([2, 2], 1, [1, 1]),
];

impl NanoUConfig {
    /// Builds the model.
    pub fn init(&self, device: &Device) -> NanoU {
        let mut c = self.channels_in;
        let mut stages = Vec::with_capacity(LAYOUT.len());
        for (upsample, mult, pool) in LAYOUT {
            let width = self.base_width * mult;
            let blocks = (0..2)
                .map(|i| {
                    DwSepConfig::new(if i == 0 { c } else { width }, width).with_bn(self.bn.clone()).init(device)
                })
                .collect();
            c = width;
            stages.push(NanoStage { upsample, blocks, pool });
        }
        NanoU { stages, head: QConvHeadConfig::new(c).init(device) }
    }

    /// Number of activation quantization points (2 per block + the logits).
    pub fn quant_points(&self) -> usize {
        LAYOUT.len() * 2 * 2 + 1
    }
}

impl NanoStage {
    /// Forward pass of one stage; `q` is the quantization of `x` (`None` in float mode).
    pub fn forward(&self, x: Tensor<4>, q: Option<QuantParams>, qs: &mut QuantState) -> TrainResult<(Tensor<4>, Option<QuantParams>)> {
        let mut x = x;
        if self.upsample != [1, 1] {
            let [_, _, h, w] = x.dims();
            let size = [h * self.upsample[0], w * self.upsample[1]];
            // Integer factors: floor and half-pixel nearest both pick source index dst / factor,
            // and the values stay on the input's quantization grid (TFLite keeps its params).
            x = interpolate(x, InterpolateOptions::new(InterpolateMode::Nearest).with_output_size(size));
        }
        let mut q = q;
        for block in &self.blocks {
            (x, q) = block.forward(x, q, qs)?;
        }
        if self.pool != [1, 1] {
            // VALID max-pool with stride = kernel; max commutes with monotone fake quantization.
            x = max_pool2d(x, MaxPoolOptions::new(self.pool).with_stride(self.pool));
        }
        Ok((x, q))
    }
}

impl NanoU {
    /// Logits `[n, 1, h, w]` for a normalized NCHW input in [-1, 1]. `qs.mode` selects float,
    /// QAT (observe + fake-quantize) or frozen fake quantization; call `qs.begin` first.
    pub fn forward(&self, x: Tensor<4>, qs: &mut QuantState) -> TrainResult<Tensor<4>> {
        let (mut x, mut q) = match qs.mode {
            QuantMode::Float => (x, None),
            _ => (fake_quant(x, INPUT_QPARAMS), Some(INPUT_QPARAMS)),
        };
        for stage in &self.stages {
            (x, q) = stage.forward(x, q, qs)?;
        }
        Ok(self.head.forward(x, q, qs)?.0)
    }

    /// A fresh [`QuantState`] with one observer per quantization point.
    pub fn new_quant_state(&self, momentum: f32) -> QuantState {
        let points = self.stages.iter().map(|s| s.blocks.len() * 2).sum::<usize>() + 1;
        QuantState::new(points, momentum, QuantMode::Observe)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nano_u_has_4212_parameters_and_3351_after_bn_fold() {
        let device = Device::flex();
        let model = NanoUConfig::new().init(&device);
        assert_eq!(model.num_params(), 4_212);
        // Folding removes γ, β, μ, σ² (4 per channel) and adds one bias per channel.
        let folded: usize = model
            .stages
            .iter()
            .flat_map(|s| s.blocks.iter())
            .flat_map(|b| [b.depthwise.folded(), b.pointwise.folded()])
            .chain([model.head.folded()])
            .map(|f| f.weight.len() + f.bias.len())
            .sum();
        assert_eq!(folded, 3_351);
        assert_eq!(model.new_quant_state(0.01).observers.len(), NanoUConfig::new().quant_points());
    }

    #[test]
    fn output_is_one_logit_per_pixel_at_60x80() {
        let device = Device::flex();
        let model = NanoUConfig::new().init(&device);
        let mut qs = model.new_quant_state(0.01);
        qs.begin(QuantMode::Float);
        let y = model.forward(Tensor::zeros([2, 3, 60, 80], &device), &mut qs).unwrap();
        assert_eq!(y.dims(), [2, 1, 60, 80]);
    }
}
