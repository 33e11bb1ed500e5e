//! CONV_2D lowering: the kernels' [`ConvParams`] built once over the shared [`FilterStep`]; the
//! step runs [`nanou_kernels::conv::conv_2d`].

use nanou_kernels::conv::{ConvParams, conv_2d};
use nanou_kernels::{KernelError, Shape4, WindowSpec};
use nanou_tflite::Conv2DOptions;

use super::ctx::OpCtx;
use super::filter::FilterStep;
use super::window::Window;
use crate::error::Result;

/// Precomputed CONV_2D.
#[derive(Clone, Debug, PartialEq)]
pub struct ConvStep {
    /// Geometry.
    pub win: Window,
    /// Weights `[out_c][kh][kw][in_c]`, bias and requantization.
    pub filter: FilterStep,
}

/// Builds the step from the operator's tensors (validated by [`crate::lower()`]).
pub fn lower(ctx: &OpCtx, o: &Conv2DOptions) -> Result<ConvStep> {
    let input = ctx.nhwc(ctx.input_index(0)?)?;
    let [oc, kh, kw, _] = ctx.nhwc(ctx.input_index(1)?)?;
    let spec = WindowSpec::new(o.padding.into(), kh, kw, o.stride_h, o.stride_w)
        .with_dilation(o.dilation_h, o.dilation_w);
    let (window, filter) = FilterStep::lower(ctx, oc, |qx, scales, qy, m| {
        let p = ConvParams::new(spec, Shape4::from_dims(input), qx, scales, qy, o.activation.into(), m)?;
        Ok((p.window, p.input_offset, p.output_offset, p.activation))
    })?;
    Ok(ConvStep {
        win: Window::from_kernel(input, oc, window),
        filter,
    })
}

impl ConvStep {
    /// The kernels' params over this step's multipliers.
    pub fn params(&self) -> ConvParams<'_> {
        let f = &self.filter;
        ConvParams {
            window: self.win.kernel(),
            input_offset: f.input_offset,
            output_offset: f.output_offset,
            multipliers: &f.multipliers,
            activation: f.range,
        }
    }

    /// Runs the convolution over one NHWC input.
    pub fn run(&self, x: &[i8], y: &mut [i8]) -> std::result::Result<(), KernelError> {
        self.filter.run_windowed(conv_2d, &self.params(), &self.win, x, y)
    }
}
