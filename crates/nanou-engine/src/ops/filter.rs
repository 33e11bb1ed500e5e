//! What CONV_2D, DEPTHWISE_CONV_2D and FULLY_CONNECTED steps share: constant int8 weights, an
//! int32 bias and the per-channel requantization their kernel's params constructor (TFLite's
//! Prepare) computed. Each op adds only its geometry.

use nanou_kernels::quant::{ActivationRange, FixedMultiplier, QuantParams};
use nanou_kernels::{KernelError, Shape4};

use super::ctx::OpCtx;
use super::window::Window;
use crate::error::Result;

/// The constants of a filter op (input 1 the weights, input 2 the optional bias).
#[derive(Clone, Debug, PartialEq)]
pub struct FilterStep {
    /// Weights in the op's layout (OHWI, `[1, kh, kw, out_c]`, `[out, in]`).
    pub weights: Vec<i8>,
    /// Their shape, with leading 1s to 4-D.
    pub shape: Shape4,
    /// Bias per output channel (zeros when the op has none).
    pub bias: Vec<i32>,
    /// `-input_zero_point`.
    pub input_offset: i32,
    /// Output zero point.
    pub output_offset: i32,
    /// Per-channel `s_in · s_w[c] / s_out` as fixed point.
    pub multipliers: Vec<FixedMultiplier>,
    /// Fused activation clamp.
    pub range: ActivationRange,
}

/// The signature `conv_2d` and `depthwise_conv_2d` share: params, input shape and data, filter
/// shape and data, bias, output shape and data.
pub(crate) type WindowedKernel<P> = fn(
    &P,
    Shape4,
    &[i8],
    Shape4,
    &[i8],
    Option<&[i32]>,
    Shape4,
    &mut [i8],
) -> std::result::Result<(), KernelError>;

/// What a filter op's kernel params constructor gives back: its geometry (a window, or `()` for
/// FULLY_CONNECTED), the input offset, the output offset and the activation clamp.
pub(crate) type Prepared<G> = (G, i32, i32, ActivationRange);

impl FilterStep {
    /// Lowers the constants of a filter op with `channels` output channels, running its kernel's
    /// params constructor once: `prepare` gets the input and output quantization, one weight
    /// scale per channel and storage for as many multipliers. Returns the geometry it planned
    /// with the step.
    pub(crate) fn lower<G>(
        ctx: &OpCtx,
        channels: usize,
        prepare: impl FnOnce(
            QuantParams,
            &[f32],
            QuantParams,
            &mut [FixedMultiplier],
        ) -> std::result::Result<Prepared<G>, KernelError>,
    ) -> Result<(G, FilterStep)> {
        let (x_t, w_t, y_t) = (
            ctx.input_index(0)?,
            ctx.input_index(1)?,
            ctx.output_index(0)?,
        );
        let scales = ctx.weight_scales(w_t, channels)?;
        let mut multipliers = vec![FixedMultiplier::default(); channels];
        let (geometry, input_offset, output_offset, range) =
            prepare(ctx.quant(x_t)?, &scales, ctx.quant(y_t)?, &mut multipliers)
                .map_err(|e| ctx.kernel_error(e))?;
        let step = FilterStep {
            weights: ctx.const_i8(w_t)?,
            shape: ctx.shape4(w_t)?,
            bias: ctx.bias(2, channels)?,
            input_offset,
            output_offset,
            multipliers,
            range,
        };
        Ok((geometry, step))
    }

    /// Runs a sliding-window filter kernel (`kernel` with `params`) over one NHWC input laid out
    /// by `win`, with these weights and bias.
    pub(crate) fn run_windowed<P>(
        &self,
        kernel: WindowedKernel<P>,
        params: &P,
        win: &Window,
        x: &[i8],
        y: &mut [i8],
    ) -> std::result::Result<(), KernelError> {
        let (input, output) = (win.input_shape(), win.output_shape());
        kernel(params, input, x, self.shape, &self.weights, Some(&self.bias), output, y)
    }
}
