//! The output 1×1 convolution (with bias, linear) of Nano-U, fake-quantized.

use burn::module::Param;
use burn::nn::Initializer;
use burn::prelude::*;
use nanou_kernels::quant::QuantParams;

use nanou_flex_ops::conv;
use crate::error::Result as TrainResult;
use crate::quant::observer::QuantState;
use crate::quant::qconv_bn::FoldedConv;
use crate::quant::quant_point::{quantize_activation, quantized_conv_parameters};

/// Configuration of a [`QConvHead`].
#[derive(Config, Debug)]
pub struct QConvHeadConfig {
    /// Input channels.
    pub channels_in: usize,
    /// Output channels (logits).
    #[config(default = 1)]
    pub channels_out: usize,
}

/// 1×1 conv with bias and no activation; its output (the logits) is an int8 tensor too.
#[derive(Module, Debug)]
pub struct QConvHead {
    /// Weight `[out, in, 1, 1]`.
    pub weight: Param<Tensor<4>>,
    /// Bias `[out]`.
    pub bias: Param<Tensor<1>>,
}

impl QConvHeadConfig {
    /// Builds the layer (Glorot-uniform weight, zero bias, as Keras).
    pub fn init(&self, device: &Device) -> QConvHead {
        let bound = (6.0 / (self.channels_in + self.channels_out) as f64).sqrt();
        QConvHead {
            weight: Initializer::Uniform { min: -bound, max: bound }
                .init([self.channels_out, self.channels_in, 1, 1], device),
            bias: Initializer::Zeros.init([self.channels_out], device),
        }
    }
}

impl QConvHead {
    /// Forward pass; returns the (fake-quantized) logits and their quantization.
    pub fn forward(
        &self,
        x: Tensor<4>,
        input_q: Option<QuantParams>,
        qs: &mut QuantState,
    ) -> TrainResult<(Tensor<4>, Option<QuantParams>)> {
        let (weight, bias, requant) = quantized_conv_parameters(self.weight.val(), self.bias.val(), qs.mode, input_q);
        let y = conv::conv2d(x, weight, Some(bias));
        quantize_activation(y, qs, requant)
    }

    /// Float parameters for export (nothing to fold).
    pub fn folded(&self) -> FoldedConv {
        let w = self.weight.val().without_autodiff();
        FoldedConv {
            weight_shape: w.dims(),
            weight: w.into_data().try_to_vec::<f32>().unwrap_or_default(),
            bias: self.bias.val().without_autodiff().into_data().try_to_vec::<f32>().unwrap_or_default(),
            groups: 1,
        }
    }
}
