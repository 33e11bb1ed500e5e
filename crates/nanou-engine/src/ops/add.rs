//! ADD lowering (int8, numpy-style broadcasting up to 4-D): the kernels' [`AddParams`] built
//! once; the step runs [`nanou_kernels::add::add`] (or `add_in_place` on an aliased plan).

use nanou_kernels::add::{AddParams, add, add_in_place};
use nanou_kernels::{KernelError, Shape4};
use nanou_tflite::Activation;

use super::ctx::OpCtx;
use crate::error::Result;

/// Precomputed ADD.
#[derive(Clone, Debug, PartialEq)]
pub struct AddStep {
    /// Whether the inputs differ in shape (then the kernel broadcasts).
    pub broadcast: bool,
    /// Input shapes padded to 4-D.
    pub shapes: [Shape4; 2],
    /// Output shape padded to 4-D.
    pub out_shape: Shape4,
    /// From `AddParams::new` (TFLite's Prepare).
    pub params: AddParams,
}

/// Builds the step from the operator's tensors (validated by [`crate::lower()`]: the shapes
/// broadcast to the output's).
pub fn lower(ctx: &OpCtx, activation: Activation) -> Result<AddStep> {
    let (a_t, b_t, y_t) = (
        ctx.input_index(0)?,
        ctx.input_index(1)?,
        ctx.output_index(0)?,
    );
    for t in [a_t, b_t] {
        if ctx.tensor(t)?.data.is_some() {
            return Err(ctx.bad_tensor(t, "constant ADD operands are not supported"));
        }
    }
    let (pa, pb, py) = (ctx.shape4(a_t)?, ctx.shape4(b_t)?, ctx.shape4(y_t)?);
    let (qa, qb, qy) = (ctx.quant(a_t)?, ctx.quant(b_t)?, ctx.quant(y_t)?);
    let params = AddParams::new(qa, qb, qy, activation.into()).map_err(|e| ctx.kernel_error(e))?;
    Ok(AddStep {
        broadcast: pa != pb,
        shapes: [pa, pb],
        out_shape: py,
        params,
    })
}

impl AddStep {
    /// `y = a + b` (broadcasting when the shapes differ).
    pub fn run(&self, a: &[i8], b: &[i8], y: &mut [i8]) -> std::result::Result<(), KernelError> {
        let [sa, sb] = self.shapes;
        add(&self.params, sa, a, sb, b, self.out_shape, y)
    }

    /// `xy = xy + other` where `xy` is input `which` (0 or 1); same shapes only.
    pub fn run_in_place(
        &self,
        xy: &mut [i8],
        other: &[i8],
        which: usize,
    ) -> std::result::Result<(), KernelError> {
        add_in_place(&self.params, xy, other, which == 0)
    }
}
