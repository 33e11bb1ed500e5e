//! PAD lowering (int8, up to 4-D): the kernels' [`PadParams`] built once; the step runs
//! [`nanou_kernels::pad::pad`], which fills with the output zero point (real 0).

use nanou_kernels::pad::{PadParams, pad};
use nanou_kernels::{KernelError, Shape4};

use super::ctx::OpCtx;
use crate::error::Result;

/// Precomputed PAD.
#[derive(Clone, Debug, PartialEq)]
pub struct PadStep {
    /// Input shape padded to 4-D.
    pub input: [usize; 4],
    /// Output shape padded to 4-D.
    pub output: [usize; 4],
    /// Padding per dim and fill value.
    pub params: PadParams,
}

/// Builds the step from the operator's tensors (validated by [`crate::lower()`]: non-negative
/// paddings `[rank, 2]`, the output the input plus them).
pub fn lower(ctx: &OpCtx) -> Result<PadStep> {
    let (x_t, p_t, y_t) = (
        ctx.input_index(0)?,
        ctx.input_index(1)?,
        ctx.output_index(0)?,
    );
    let (input, output) = (ctx.shape4(x_t)?.dims(), ctx.shape4(y_t)?.dims());
    let pads = ctx.const_i32(p_t)?;
    // The leading dimensions the 4-D view adds are not padded.
    let added = 4 - ctx.tensor(x_t)?.shape.len();
    let before = std::array::from_fn(|d| if d < added { 0 } else { pads[2 * (d - added)] as usize });
    let after = std::array::from_fn(|d| output[d] - input[d] - before[d]);
    let fill = ctx.quant(y_t)?.zero_point;
    Ok(PadStep {
        input,
        output,
        params: PadParams::new(before, after, fill, None),
    })
}

impl PadStep {
    /// Pads `x` into `y`.
    pub fn run(&self, x: &[i8], y: &mut [i8]) -> std::result::Result<(), KernelError> {
        pad(
            &self.params,
            Shape4::from_dims(self.input),
            x,
            Shape4::from_dims(self.output),
            y,
        )
    }
}
