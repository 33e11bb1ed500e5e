//! Convolution + batch norm + ReLU with BN folded into the weights and INT8 fake quantization.

use burn::module::{Param, RunningState};
use burn::nn::Initializer;
use burn::prelude::*;
use nanou_kernels::quant::QuantParams;

use nanou_flex_ops::conv;
use crate::error::Result as TrainResult;
use crate::quant::observer::QuantState;
use crate::quant::quant_point::{quantize_activation, quantized_conv_parameters};

/// Batch-norm settings of a [`QConvBn`], and of the blocks and networks built from it.
#[derive(Config, Debug)]
pub struct BnConfig {
    /// Epsilon (Keras' default, as the reference models).
    #[config(default = 1e-3)]
    pub epsilon: f64,
    /// Running-statistics momentum (Keras momentum 0.99).
    #[config(default = 0.01)]
    pub momentum: f64,
    /// Initial shift β (Keras: 0).
    #[config(default = 0.0)]
    pub beta_init: f64,
}

/// Configuration of a [`QConvBn`].
#[derive(Config, Debug)]
pub struct QConvBnConfig {
    /// Input channels.
    pub channels_in: usize,
    /// Output channels (must equal `channels_in` when `depthwise`).
    pub channels_out: usize,
    /// Square kernel size (SAME padding, stride 1).
    #[config(default = 1)]
    pub kernel_size: usize,
    /// Depthwise (one filter per input channel) instead of a full convolution.
    #[config(default = false)]
    pub depthwise: bool,
    /// Batch-norm settings.
    #[config(default = "BnConfig::new()")]
    pub bn: BnConfig,
}

/// `ReLU(BN(conv(x)))` trained as the exporter will run it: the BN is folded into the conv
/// (`w' = w·γ/√(var+ε)`, `b' = β − μ·γ/√(var+ε)`), `w'` is fake-quantized per output channel,
/// `b'` to int32 at scale `s_in·s_w[c]`, and the ReLU output per tensor with an observer.
///
/// BN statistics (standard QAT folding, Jacob et al. 2018): in training the batch statistics
/// of the unquantized `conv(x, w)` are used for the fold (with gradients through them) and
/// update the running statistics; in evaluation the running statistics are folded. The extra
/// float convolution that computes the batch statistics is the price of training exactly the
/// folded, quantized layer that is exported.
#[derive(Module, Debug)]
pub struct QConvBn {
    /// Unfolded conv weight `[out, in/groups, k, k]`, no bias.
    pub weight: Param<Tensor<4>>,
    /// BN scale γ.
    pub gamma: Param<Tensor<1>>,
    /// BN shift β.
    pub beta: Param<Tensor<1>>,
    /// BN running mean.
    pub running_mean: RunningState<Tensor<1>>,
    /// BN running (biased) variance.
    pub running_var: RunningState<Tensor<1>>,
    /// Convolution groups (= channels for depthwise).
    pub groups: usize,
    /// Symmetric SAME padding for stride 1 and an odd kernel.
    pub padding: usize,
    /// BN epsilon.
    pub epsilon: f64,
    /// BN momentum.
    pub momentum: f64,
}

/// Folded float parameters of one conv layer, as the exporter needs them.
#[derive(Clone, Debug, PartialEq)]
pub struct FoldedConv {
    /// Folded weight, burn layout `[out, in/groups, kh, kw]`, row-major.
    pub weight: Vec<f32>,
    /// Weight shape.
    pub weight_shape: [usize; 4],
    /// Folded bias, one per output channel.
    pub bias: Vec<f32>,
    /// Convolution groups (1 = CONV_2D, = channels for DEPTHWISE_CONV_2D).
    pub groups: usize,
}

impl QConvBnConfig {
    /// Builds the layer (Keras-like init: He-uniform conv weight, γ = 1, β = 0).
    pub fn init(&self, device: &Device) -> QConvBn {
        let k = self.kernel_size;
        let groups = if self.depthwise { self.channels_in } else { 1 };
        let per_group = self.channels_in / groups;
        let fan_in = (per_group * k * k) as f64;
        let bound = (6.0 / fan_in).sqrt();
        let weight = Initializer::Uniform { min: -bound, max: bound }
            .init([self.channels_out, per_group, k, k], device);
        let c = self.channels_out;
        QConvBn {
            weight,
            gamma: Initializer::Ones.init([c], device),
            beta: Initializer::Constant { value: self.bn.beta_init }.init([c], device),
            running_mean: RunningState::new(Tensor::zeros([c], device)),
            running_var: RunningState::new(Tensor::ones([c], device)),
            groups,
            padding: k / 2,
            epsilon: self.bn.epsilon,
            momentum: self.bn.momentum,
        }
    }
}

impl QConvBn {
    /// Batch statistics (training on an autodiff device) or running statistics.
    fn statistics(&self, x: &Tensor<4>) -> (Tensor<1>, Tensor<1>) {
        if !x.device().is_autodiff() {
            return (self.running_mean.value(), self.running_var.value());
        }
        let z = conv::conv2d(x.clone(), self.weight.val(), None);
        let [_, c, _, _] = z.dims();
        let mean = z.clone().mean_dims(&[0, 2, 3]).reshape([c]);
        let centered = z - mean.clone().reshape([1, c, 1, 1]);
        let var = centered.square().mean_dims(&[0, 2, 3]).reshape([c]);
        let m = self.momentum;
        let rm = self.running_mean.value_sync().mul_scalar(1.0 - m) + mean.clone().detach().mul_scalar(m);
        let rv = self.running_var.value_sync().mul_scalar(1.0 - m) + var.clone().detach().mul_scalar(m);
        self.running_mean.update(rm.detach());
        self.running_var.update(rv.detach());
        (mean, var)
    }

    /// Folded float weight and bias for the given statistics.
    fn fold(&self, mean: Tensor<1>, var: Tensor<1>) -> (Tensor<4>, Tensor<1>) {
        let [c] = mean.dims();
        let inv = self.gamma.val() / var.add_scalar(self.epsilon).sqrt();
        let weight = self.weight.val() * inv.clone().reshape([c, 1, 1, 1]);
        let bias = self.beta.val() - mean * inv;
        (weight, bias)
    }

    /// Forward pass. `input_q` is the quantization of `x` (needed for the int32 bias scale);
    /// returns the activation and its quantization (`None` in float mode).
    pub fn forward(
        &self,
        x: Tensor<4>,
        input_q: Option<QuantParams>,
        qs: &mut QuantState,
    ) -> TrainResult<(Tensor<4>, Option<QuantParams>)> {
        let (mean, var) = self.statistics(&x);
        let (weight, bias) = self.fold(mean, var);
        let (weight, bias, requant) = quantized_conv_parameters(weight, bias, qs.mode, input_q);
        let y = burn::tensor::activation::relu(conv::conv2d(x, weight, Some(bias)));
        quantize_activation(y, qs, requant)
    }

    /// The BN-folded float parameters (running statistics), for export.
    pub fn folded(&self) -> FoldedConv {
        let mean = self.running_mean.value().without_autodiff();
        let var = self.running_var.value().without_autodiff();
        let (w, b) = self.fold(mean, var);
        let weight_shape = w.dims();
        FoldedConv {
            weight: w.without_autodiff().into_data().try_to_vec::<f32>().unwrap_or_default(),
            weight_shape,
            bias: b.without_autodiff().into_data().try_to_vec::<f32>().unwrap_or_default(),
            groups: self.groups,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quant::observer::QuantMode;
    use burn::tensor::Distribution;
    use burn::tensor::module::{batch_norm, batch_norm_train, conv2d};
    use burn::tensor::ops::ConvOptions;

    impl QConvBn {
        /// burn's own convolution options for this layer: the tests' oracle.
        fn options(&self) -> ConvOptions<2> {
            ConvOptions::new([1, 1], [self.padding, self.padding], [1, 1], self.groups)
        }
    }

    fn layer(device: &Device, depthwise: bool) -> QConvBn {
        let (ci, co) = if depthwise { (5, 5) } else { (5, 7) };
        let mut l = QConvBnConfig::new(ci, co).with_kernel_size(3).with_depthwise(depthwise).init(device);
        let u = |lo, hi| Tensor::<1>::random([co], Distribution::Uniform(lo, hi), device);
        l.gamma = Param::from_tensor(u(0.5, 2.0));
        l.beta = Param::from_tensor(u(-1.0, 1.0));
        l.running_mean = RunningState::new(u(-0.5, 0.5));
        l.running_var = RunningState::new(u(0.2, 3.0));
        l
    }

    fn max_abs_diff(a: Tensor<4>, b: Tensor<4>) -> f32 {
        (a - b).abs().max().into_scalar::<f32>()
    }

    #[test]
    fn folded_conv_equals_conv_then_bn_in_eval() {
        let device = Device::flex();
        device.seed(7);
        for depthwise in [true, false] {
            let l = layer(&device, depthwise);
            let x = Tensor::<4>::random([2, 5, 9, 11], Distribution::Uniform(-1.0, 1.0), &device);
            let mut qs = QuantState::new(1, 0.01, QuantMode::Float);
            qs.begin(QuantMode::Float);
            let (got, q) = l.forward(x.clone(), None, &mut qs).unwrap();
            assert!(q.is_none());
            let z = conv2d(x, l.weight.val(), None, l.options());
            let bn = batch_norm(z, l.gamma.val(), l.beta.val(), l.running_mean.value(), l.running_var.value(), l.epsilon);
            let want = burn::tensor::activation::relu(bn);
            let d = max_abs_diff(got, want);
            assert!(d < 1e-5, "depthwise={depthwise}: {d}");
        }
    }

    #[test]
    fn training_fold_uses_batch_statistics_and_updates_running_ones() {
        let device = Device::flex().autodiff();
        device.seed(8);
        let l = layer(&device, false);
        let x = Tensor::<4>::random([3, 5, 6, 7], Distribution::Uniform(-1.0, 1.0), &device);
        let before = l.running_mean.value().into_data().try_to_vec::<f32>().unwrap();
        let mut qs = QuantState::new(1, 0.01, QuantMode::Float);
        qs.begin(QuantMode::Float);
        let (got, _) = l.forward(x.clone(), None, &mut qs).unwrap();
        let z = conv2d(x, l.weight.val(), None, l.options());
        let reference = batch_norm_train(z, l.gamma.val(), l.beta.val(), l.epsilon);
        let want = burn::tensor::activation::relu(reference.output);
        let d = max_abs_diff(got, want);
        assert!(d < 1e-5, "{d}");
        let after = l.running_mean.value_sync().into_data().try_to_vec::<f32>().unwrap();
        let batch_mean = reference.mean.into_data().try_to_vec::<f32>().unwrap();
        for ((a, b), m) in after.iter().zip(&before).zip(&batch_mean) {
            assert!((a - (0.99 * b + 0.01 * m)).abs() < 1e-6);
        }
    }
}
