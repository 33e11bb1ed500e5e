//! SOFTMAX int8 over the innermost axis, via `nanou_kernels::softmax` (TFLite's fixed-point
//! reference: output scale 1/256, zero point -128).

use nanou_kernels::KernelError;
use nanou_kernels::softmax::{SoftmaxParams, softmax};

use super::ctx::OpCtx;
use crate::error::Result;

/// Precomputed SOFTMAX.
#[derive(Clone, Debug, PartialEq)]
pub struct SoftmaxStep {
    /// Fixed-point parameters from `SoftmaxParams::new` (TFLite's Prepare).
    pub params: SoftmaxParams,
    /// Length of the innermost axis.
    pub depth: usize,
}

/// Builds the step from the operator's tensors (validated by [`crate::lower()`]: the output
/// has the input's shape).
pub fn lower(ctx: &OpCtx, beta: f32) -> Result<SoftmaxStep> {
    let (x_t, y_t) = (ctx.input_index(0)?, ctx.output_index(0)?);
    let depth = *ctx
        .tensor(x_t)?
        .shape
        .last()
        .ok_or_else(|| ctx.bad_tensor(x_t, "scalar input"))?;
    if depth == 0 {
        return Err(ctx.bad_tensor(x_t, "empty innermost axis"));
    }
    let params = SoftmaxParams::new(beta, ctx.quant(x_t)?, ctx.quant(y_t)?)
        .map_err(|e| ctx.kernel_error(e))?;
    Ok(SoftmaxStep { params, depth })
}

impl SoftmaxStep {
    /// Softmax of every row.
    pub fn run(&self, x: &[i8], y: &mut [i8]) -> std::result::Result<(), KernelError> {
        softmax(&self.params, self.depth, x, y)
    }
}
