//! DEPTHWISE_CONV_2D lowering: the kernels' [`DepthwiseParams`] built once over the shared
//! [`FilterStep`]; the step runs [`nanou_kernels::depthwise_conv::depthwise_conv_2d`].

use nanou_kernels::depthwise_conv::{DepthwiseParams, depthwise_conv_2d};
use nanou_kernels::{KernelError, Shape4, WindowSpec};
use nanou_tflite::DepthwiseConv2DOptions;

use super::ctx::OpCtx;
use super::filter::FilterStep;
use super::window::Window;
use crate::error::Result;

/// Precomputed DEPTHWISE_CONV_2D.
#[derive(Clone, Debug, PartialEq)]
pub struct DepthwiseStep {
    /// Geometry (output channels = input channels × depth multiplier).
    pub win: Window,
    /// Channel multiplier: output channel `c·m + j` reads input channel `c`.
    pub depth_multiplier: usize,
    /// Weights `[kh][kw][out_c]`, bias and requantization.
    pub filter: FilterStep,
}

/// Builds the step from the operator's tensors (validated by [`crate::lower()`]).
pub fn lower(ctx: &OpCtx, o: &DepthwiseConv2DOptions) -> Result<DepthwiseStep> {
    let input = ctx.nhwc(ctx.input_index(0)?)?;
    let [_, kh, kw, oc] = ctx.nhwc(ctx.input_index(1)?)?;
    // TFLite derives the multiplier from the shapes; the option is only a hint.
    let depth_multiplier = oc / input[3];
    let spec = WindowSpec::new(o.padding.into(), kh, kw, o.stride_h, o.stride_w)
        .with_dilation(o.dilation_h, o.dilation_w);
    let (window, filter) = FilterStep::lower(ctx, oc, |qx, scales, qy, m| {
        let x_shape = Shape4::from_dims(input);
        let p = DepthwiseParams::new(spec, depth_multiplier, x_shape, qx, scales, qy, o.activation.into(), m)?;
        Ok((p.window, p.input_offset, p.output_offset, p.activation))
    })?;
    Ok(DepthwiseStep {
        win: Window::from_kernel(input, oc, window),
        depth_multiplier,
        filter,
    })
}

impl DepthwiseStep {
    /// The kernels' params over this step's multipliers.
    pub fn params(&self) -> DepthwiseParams<'_> {
        let f = &self.filter;
        DepthwiseParams {
            window: self.win.kernel(),
            depth_multiplier: self.depth_multiplier,
            input_offset: f.input_offset,
            output_offset: f.output_offset,
            multipliers: &f.multipliers,
            activation: f.range,
        }
    }

    /// Runs the depthwise convolution over one NHWC input.
    pub fn run(&self, x: &[i8], y: &mut [i8]) -> std::result::Result<(), KernelError> {
        self.filter.run_windowed(depthwise_conv_2d, &self.params(), &self.win, x, y)
    }
}
