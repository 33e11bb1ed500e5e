//! MAX_POOL_2D and AVERAGE_POOL_2D lowering: the kernels' [`PoolParams`] built once; the steps
//! run [`nanou_kernels::pool::max_pool_2d`] and [`nanou_kernels::pool::average_pool_2d`].

use nanou_kernels::pool::{PoolParams, average_pool_2d, max_pool_2d};
use nanou_kernels::quant::ActivationRange;
use nanou_kernels::{KernelError, Shape4, WindowSpec};
use nanou_tflite::Pool2DOptions;

use super::ctx::OpCtx;
use super::window::Window;
use crate::error::Result;

/// Precomputed pooling (max or average, chosen by the step kind).
#[derive(Clone, Debug, PartialEq)]
pub struct PoolStep {
    /// Geometry (filter = pool window, dilation 1).
    pub win: Window,
    /// Fused activation clamp.
    pub range: ActivationRange,
}

/// Builds the step from the operator's tensors (validated by [`crate::lower()`]).
pub fn lower(ctx: &OpCtx, o: &Pool2DOptions) -> Result<PoolStep> {
    let (x_t, y_t) = (ctx.input_index(0)?, ctx.output_index(0)?);
    let input = ctx.nhwc(x_t)?;
    let spec = WindowSpec::new(o.padding.into(), o.filter_h, o.filter_w, o.stride_h, o.stride_w);
    // The clamp is in the output's quantized domain (equal to the input's for LiteRT files).
    let p = PoolParams::new(
        ctx.name(),
        spec,
        Shape4::from_dims(input),
        ctx.quant(y_t)?,
        o.activation.into(),
    )
    .map_err(|e| ctx.kernel_error(e))?;
    Ok(PoolStep {
        win: Window::from_kernel(input, input[3], p.window),
        range: p.activation,
    })
}

impl PoolStep {
    /// The kernels' params.
    pub fn params(&self) -> PoolParams {
        PoolParams {
            window: self.win.kernel(),
            activation: self.range,
        }
    }

    /// Max pooling over one NHWC input.
    pub fn run_max(&self, x: &[i8], y: &mut [i8]) -> std::result::Result<(), KernelError> {
        let w = &self.win;
        max_pool_2d(&self.params(), w.input_shape(), x, w.output_shape(), y)
    }

    /// Average pooling over one NHWC input.
    pub fn run_average(&self, x: &[i8], y: &mut [i8]) -> std::result::Result<(), KernelError> {
        let w = &self.win;
        average_pool_2d(&self.params(), w.input_shape(), x, w.output_shape(), y)
    }
}
