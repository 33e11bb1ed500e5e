//! RESIZE_NEAREST_NEIGHBOR lowering: the output size comes from the validated tensors; the step
//! runs [`nanou_kernels::resize_nearest::resize_nearest`].

use nanou_kernels::resize_nearest::{ResizeNearestParams, resize_nearest};
use nanou_kernels::{KernelError, Shape4};
use nanou_tflite::ResizeNearestOptions;

use super::ctx::OpCtx;
use crate::error::Result;

/// Precomputed nearest-neighbour resize.
#[derive(Clone, Debug, PartialEq)]
pub struct ResizeStep {
    /// Input N, H, W, C.
    pub input: [usize; 4],
    /// Output N, H, W, C.
    pub output: [usize; 4],
    /// The op's flags, as the kernel takes them.
    pub params: ResizeNearestParams,
}

/// Builds the step from the operator's tensors (validated by [`crate::lower()`]: the output is
/// `[n, size[0], size[1], c]`).
pub fn lower(ctx: &OpCtx, o: &ResizeNearestOptions) -> Result<ResizeStep> {
    let (x_t, y_t) = (ctx.input_index(0)?, ctx.output_index(0)?);
    let (input, output) = (ctx.nhwc(x_t)?, ctx.nhwc(y_t)?);
    // The nearest-index map needs a pixel to map from and to.
    if input[1] == 0 || input[2] == 0 {
        return Err(ctx.bad_tensor(x_t, "empty input"));
    }
    if output[1] == 0 || output[2] == 0 {
        return Err(ctx.bad_tensor(y_t, "empty output size"));
    }
    Ok(ResizeStep {
        input,
        output,
        params: ResizeNearestParams {
            align_corners: o.align_corners,
            half_pixel_centers: o.half_pixel_centers,
        },
    })
}

impl ResizeStep {
    /// Resizes one NHWC input.
    pub fn run(&self, x: &[i8], y: &mut [i8]) -> std::result::Result<(), KernelError> {
        resize_nearest(
            self.params,
            Shape4::from_dims(self.input),
            x,
            Shape4::from_dims(self.output),
            y,
        )
    }
}
