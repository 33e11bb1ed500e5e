//! BU-Net's depthwise-separable conv: DW 3×3 → BN → PW 1×1 → BN → ReLU.

use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::{BatchNorm, BatchNormConfig, PaddingConfig2d};
use burn::prelude::*;

/// Configuration of a [`TeacherDwSep`].
#[derive(Config, Debug)]
pub struct TeacherDwSepConfig {
    /// Input channels.
    pub channels_in: usize,
    /// Output channels.
    pub channels_out: usize,
    /// Batch-norm running-statistics momentum (Keras momentum 0.99).
    #[config(default = 0.01)]
    pub bn_momentum: f64,
}

/// Float depthwise-separable conv of the teacher (no conv biases: BN follows each conv).
#[derive(Module, Debug)]
pub struct TeacherDwSep {
    /// Depthwise 3×3.
    pub depthwise: Conv2d,
    /// BN after the depthwise conv.
    pub bn_depthwise: BatchNorm,
    /// Pointwise 1×1.
    pub pointwise: Conv2d,
    /// BN after the pointwise conv.
    pub bn_pointwise: BatchNorm,
}

impl TeacherDwSepConfig {
    /// Builds the layer.
    pub fn init(&self, device: &Device) -> TeacherDwSep {
        let (ci, co) = (self.channels_in, self.channels_out);
        TeacherDwSep {
            depthwise: Conv2dConfig::new([ci, ci], [3, 3])
                .with_groups(ci)
                .with_padding(PaddingConfig2d::Explicit(1, 1, 1, 1))
                .with_bias(false)
                .init(device),
            bn_depthwise: BatchNormConfig::new(ci).with_epsilon(1e-3).with_momentum(self.bn_momentum).init(device),
            pointwise: Conv2dConfig::new([ci, co], [1, 1]).with_bias(false).init(device),
            bn_pointwise: BatchNormConfig::new(co).with_epsilon(1e-3).with_momentum(self.bn_momentum).init(device),
        }
    }

    /// Parameters (incl. BN running statistics) without allocating.
    pub fn param_count(&self) -> usize {
        let (ci, co) = (self.channels_in, self.channels_out);
        9 * ci + 4 * ci + ci * co + 4 * co
    }
}

impl TeacherDwSep {
    /// Forward pass.
    pub fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        let x = self.bn_depthwise.forward(self.depthwise.forward(x));
        let x = self.bn_pointwise.forward(self.pointwise.forward(x));
        burn::tensor::activation::relu(x)
    }
}
