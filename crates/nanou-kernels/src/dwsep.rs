//! A fused depthwise-separable block: DEPTHWISE_CONV_2D followed by a 1×1 CONV_2D, streamed
//! one output row at a time so the intermediate tensor never exists in full.
//!
//! Bit-identical to running [`depthwise_conv_2d`](crate::depthwise_conv::depthwise_conv_2d)
//! then [`conv_2d`](crate::conv::conv_2d): the depthwise row is requantized to int8 (with its
//! own output quantization and activation) exactly as the unfused graph stores it. Only the
//! scratch row (`out_w · mid_c` bytes) is needed instead of the whole `h · w · mid_c` map,
//! which is what bounds peak RAM on a microcontroller.

use crate::conv::{ConvParams, check_conv_sizes};
use crate::depthwise_conv::{DepthwiseParams, depthwise_rows};
use crate::error::{KernelError, check_size, invalid};
use crate::shape::Shape4;

const OP: &str = "DEPTHWISE_SEPARABLE";

/// The two halves of the block and their constants.
#[derive(Clone, Copy, Debug)]
pub struct DepthwiseSeparable<'a> {
    /// Depthwise parameters (window planned on the block input).
    pub depthwise: DepthwiseParams<'a>,
    /// Depthwise filter shape `[1, kh, kw, mid_c]`.
    pub dw_filter_shape: Shape4,
    /// Depthwise filter.
    pub dw_filter: &'a [i8],
    /// Depthwise bias (`mid_c`), if any.
    pub dw_bias: Option<&'a [i32]>,
    /// Pointwise parameters: a 1×1, stride-1 window planned on the depthwise output.
    pub pointwise: ConvParams<'a>,
    /// Pointwise filter shape `[out_c, 1, 1, mid_c]`.
    pub pw_filter_shape: Shape4,
    /// Pointwise filter.
    pub pw_filter: &'a [i8],
    /// Pointwise bias (`out_c`), if any.
    pub pw_bias: Option<&'a [i32]>,
}

impl DepthwiseSeparable<'_> {
    /// Shape of the (never materialised) depthwise output.
    pub fn mid_shape(&self, input_shape: Shape4) -> Shape4 {
        let w = &self.depthwise.window;
        Shape4::new(input_shape.n, w.out_h, w.out_w, input_shape.c * self.depthwise.depth_multiplier)
    }

    /// Bytes of scratch the block needs at least: one depthwise output row.
    pub fn scratch_len(&self, input_shape: Shape4) -> usize {
        let m = self.mid_shape(input_shape);
        m.w * m.c
    }
}

/// Runs the block on `input`, writing `output`; `scratch` holds at least
/// [`DepthwiseSeparable::scratch_len`] bytes (one row); each multiple of it streams one
/// more row per step.
pub fn depthwise_separable(
    block: &DepthwiseSeparable<'_>,
    input_shape: Shape4,
    input: &[i8],
    output_shape: Shape4,
    output: &mut [i8],
    scratch: &mut [i8],
) -> Result<(), KernelError> {
    let (dw, pw) = (&block.depthwise, &block.pointwise);
    let mid = block.mid_shape(input_shape);
    check_conv_sizes(crate::depthwise_conv::OP, &dw.window, dw.multipliers.len(), input_shape, input.len(), block.dw_filter_shape, block.dw_filter, block.dw_bias, mid, mid.len())?;
    check_size(crate::depthwise_conv::OP, "filter.n", 1, block.dw_filter_shape.n)?;
    check_size(crate::depthwise_conv::OP, "filter.c", mid.c, block.dw_filter_shape.c)?;
    let w = &pw.window;
    if w.kernel_h != 1 || w.kernel_w != 1 || w.stride_h != 1 || w.stride_w != 1 {
        return Err(invalid(OP, "pointwise.window", "the second conv must be 1×1 with stride 1"));
    }
    check_conv_sizes(crate::conv::OP, w, pw.multipliers.len(), mid, mid.len(), block.pw_filter_shape, block.pw_filter, block.pw_bias, output_shape, output.len())?;
    check_size(crate::conv::OP, "filter.c", mid.c, block.pw_filter_shape.c)?;
    check_size(crate::conv::OP, "output.c", block.pw_filter_shape.n, output_shape.c)?;
    let row = mid.w * mid.c;
    if scratch.len() < row {
        return Err(KernelError::SizeMismatch { op: OP, field: "scratch", expected: row, got: scratch.len() });
    }
    if output.is_empty() {
        return Ok(());
    }
    // As many rows per step as the scratch holds: more rows amortise the per-call setup
    // (weight transposition, requantization lanes), fewer save RAM.
    let rows_per_step = scratch.len() / row;
    let out_row = output_shape.w * output_shape.c;
    let total_rows = mid.n * mid.h;
    for (step, out) in output.chunks_mut(rows_per_step * out_row).enumerate() {
        let r0 = step * rows_per_step;
        let r1 = (r0 + rows_per_step).min(total_rows);
        let mid_rows = &mut scratch[..(r1 - r0) * row];
        depthwise_rows(dw, input_shape, input, block.dw_filter, block.dw_bias, mid.c, r0..r1, mid_rows);
        crate::conv::fast_1x1::pointwise(pw, mid.c, output_shape.c, mid_rows, block.pw_filter, block.pw_bias, out);
    }
    Ok(())
}
