//! CONCATENATION lowering (int8, up to 4-D). TFLite requires every int8 input to share the
//! output's quantization; the step runs [`nanou_kernels::concat::concatenation`].

use nanou_kernels::concat::{ConcatInput, ConcatParams, concatenation};
use nanou_kernels::{KernelError, Shape4};
use nanou_tflite::Activation;

use super::ctx::OpCtx;
use crate::error::Result;

/// Most inputs one CONCATENATION may have (the runtime gathers them without allocating).
pub const MAX_INPUTS: usize = 16;

/// Precomputed concatenation.
#[derive(Clone, Debug, PartialEq)]
pub struct ConcatStep {
    /// Axis and output quantization, with the axis moved into the 4-D shape.
    pub params: ConcatParams,
    /// Input shapes padded to 4-D.
    pub inputs: Vec<Shape4>,
    /// Output shape padded to 4-D.
    pub output: Shape4,
}

/// Builds the step from the operator's tensors (validated by [`crate::lower()`]: one rank, equal
/// off the axis, the output their sum along it).
pub fn lower(ctx: &OpCtx, axis: i32, activation: Activation) -> Result<ConcatStep> {
    if activation != Activation::None {
        return Err(ctx.unsupported("fused activation on int8 CONCATENATION"));
    }
    if ctx.op.inputs.len() > MAX_INPUTS {
        return Err(ctx.unsupported(&format!(
            "{} inputs (at most {MAX_INPUTS})",
            ctx.op.inputs.len()
        )));
    }
    let y_t = ctx.output_index(0)?;
    let output = ctx.shape4(y_t)?;
    let qy = ctx.quant(y_t)?;
    let mut inputs = Vec::new();
    for i in 0..ctx.op.inputs.len() {
        let t = ctx.input_index(i)?;
        if ctx.tensor(t)?.data.is_some() {
            return Err(ctx.bad_tensor(t, "constant CONCATENATION inputs are not supported"));
        }
        // TFLite requantizes other inputs; the engine's kernel copies bytes.
        if ctx.quant(t)? != qy {
            return Err(ctx.bad_tensor(
                t,
                "int8 CONCATENATION inputs must share the output quantization",
            ));
        }
        inputs.push(ctx.shape4(t)?);
    }
    // The rules put `axis` in `-rank..rank`; negative counts from the end.
    let rank = ctx.tensor(y_t)?.shape.len();
    let ax = axis.rem_euclid(rank as i32) as usize;
    Ok(ConcatStep {
        params: ConcatParams {
            axis: ax + 4 - rank,
            output: qy,
        },
        inputs,
        output,
    })
}

impl ConcatStep {
    /// Concatenates `xs` (in input order) into `y`.
    pub fn run(&self, xs: &[&[i8]], y: &mut [i8]) -> std::result::Result<(), KernelError> {
        // At most MAX_INPUTS inputs: a fixed array avoids a per-run allocation.
        let unused = ConcatInput {
            shape: Shape4::default(),
            data: &[],
            quant: self.params.output,
        };
        let mut inputs = [unused; MAX_INPUTS];
        for ((slot, &shape), &data) in inputs.iter_mut().zip(&self.inputs).zip(xs) {
            *slot = ConcatInput {
                shape,
                data,
                quant: self.params.output,
            };
        }
        concatenation(&self.params, &inputs[..xs.len()], self.output, y)
    }
}
