//! BU-Net's depthwise-separable conv: DW 3×3 → BN → PW 1×1 → BN → ReLU.

use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::{BatchNorm, BatchNormConfig, PaddingConfig2d};
use burn::prelude::*;

use nanou_flex_ops::batch_norm::batch_norm;
use nanou_flex_ops::conv;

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
    /// Forward pass. Training goes conv → BN (batch statistics) → conv → BN + ReLU (fused on
    /// the CPU); inference folds each BN into its conv, which saves four passes over every
    /// activation.
    pub fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        if x.device().is_autodiff() {
            let x = batch_norm(&self.bn_depthwise, conv::conv2d(x, self.depthwise.weight.val(), None), false);
            batch_norm(&self.bn_pointwise, conv::conv2d(x, self.pointwise.weight.val(), None), true)
        } else {
            let (weight, bias) = folded(&self.depthwise, &self.bn_depthwise);
            let x = conv::conv2d(x, weight, Some(bias));
            let (weight, bias) = folded(&self.pointwise, &self.bn_pointwise);
            conv::conv2d_relu(x, weight, Some(bias))
        }
    }
}

/// `bn(conv(x))` with running statistics as one conv: weight `w·s` and bias `β − μ·s` for the
/// per-output-channel scale `s = γ/√(var + ε)`.
fn folded(conv: &Conv2d, bn: &BatchNorm) -> (Tensor<4>, Tensor<1>) {
    let scale = bn.gamma.val() / bn.running_var.value().add_scalar(bn.epsilon).sqrt();
    let [c] = scale.dims();
    let weight = conv.weight.val() * scale.clone().reshape([c, 1, 1, 1]);
    let bias = bn.beta.val() - bn.running_mean.value() * scale;
    (weight, bias)
}

#[cfg(test)]
mod tests {
    use burn::module::RunningState;
    use burn::tensor::Distribution;

    use super::*;

    /// The folded inference path against burn's own conv and batch norm.
    #[test]
    fn folded_inference_equals_conv_then_batch_norm() {
        let device = Device::flex();
        device.seed(3);
        let mut layer = TeacherDwSepConfig::new(6, 10).init(&device);
        let u = |c: usize, lo: f64, hi: f64| Tensor::<1>::random([c], Distribution::Uniform(lo, hi), &device);
        for (bn, c) in [(&mut layer.bn_depthwise, 6), (&mut layer.bn_pointwise, 10)] {
            bn.gamma = burn::module::Param::from_tensor(u(c, 0.5, 2.0));
            bn.beta = burn::module::Param::from_tensor(u(c, -1.0, 1.0));
            bn.running_mean = RunningState::new(u(c, -0.5, 0.5));
            bn.running_var = RunningState::new(u(c, 0.2, 3.0));
        }
        let x = Tensor::<4>::random([2, 6, 7, 9], Distribution::Normal(0.0, 1.0), &device);
        let reference = {
            let y = layer.bn_depthwise.forward(layer.depthwise.forward(x.clone()));
            burn::tensor::activation::relu(layer.bn_pointwise.forward(layer.pointwise.forward(y)))
        };
        let diff = (layer.forward(x) - reference.clone()).abs().max().into_scalar::<f32>();
        let scale = reference.abs().max().into_scalar::<f32>();
        assert!(diff <= 1e-5 * scale, "max difference {diff} (activations up to {scale})");
    }
}
