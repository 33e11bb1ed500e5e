//! Nano-U's depthwise-separable block.

use burn::prelude::*;
use nanou_kernels::quant::QuantParams;

use crate::error::Result as TrainResult;
use crate::quant::observer::QuantState;
use crate::quant::qconv_bn::{BnConfig, QConvBn, QConvBnConfig};

/// Configuration of a [`DwSep`] block.
#[derive(Config, Debug)]
pub struct DwSepConfig {
    /// Input channels.
    pub channels_in: usize,
    /// Output channels of the pointwise conv.
    pub channels_out: usize,
    /// Batch-norm settings of both stages.
    #[config(default = "BnConfig::new()")]
    pub bn: BnConfig,
}

/// `DWSep(c)`: depthwise 3×3 (SAME, no bias) → BN → ReLU → pointwise 1×1 (no bias) → BN → ReLU,
/// both convs BN-folded and fake-quantized (two activation quantization points).
#[derive(Module, Debug)]
pub struct DwSep {
    /// Depthwise 3×3 stage.
    pub depthwise: QConvBn,
    /// Pointwise 1×1 stage.
    pub pointwise: QConvBn,
}

impl DwSepConfig {
    /// Builds the block.
    pub fn init(&self, device: &Device) -> DwSep {
        let c = self.channels_in;
        DwSep {
            depthwise: QConvBnConfig::new(c, c)
                .with_kernel_size(3)
                .with_depthwise(true)
                .with_bn(self.bn.clone())
                .init(device),
            pointwise: QConvBnConfig::new(c, self.channels_out).with_bn(self.bn.clone()).init(device),
        }
    }
}

impl DwSep {
    /// Forward pass; see [`QConvBn::forward`].
    pub fn forward(
        &self,
        x: Tensor<4>,
        q: Option<QuantParams>,
        qs: &mut QuantState,
    ) -> TrainResult<(Tensor<4>, Option<QuantParams>)> {
        let (x, q) = self.depthwise.forward(x, q, qs)?;
        self.pointwise.forward(x, q, qs)
    }
}
