//! Row stages built for flash (`model!(…, optimize = size)`): one out-of-line instance per
//! kernel kind, every depth and window passed at run time, so a model links each kind's code
//! once however many layers and shapes it has: the pointwise and 3×3 depthwise convs and the
//! max pool loop over channels with each channel's parameters in registers
//! (`conv::by_channel`, `depthwise_conv::by_channel_3x3`, `pool::by_channel`); other
//! depthwise windows run the general kernel.
//! The speed stages ([`super::fixed`]) trade this for one instance per shape.

use crate::conv::ConvParams;
use crate::depthwise_conv::DepthwiseParams;
use crate::error::KernelError;
use crate::pool::PoolParams;
use crate::shape::Shape4;

use super::LineBuffer;
use super::rows::depthwise_row_view;
use crate::depthwise_conv::{by_channel_3x3, depthwise_rows_general};
use crate::error::invalid;

/// [`super::depthwise_row`] for a 3×3, stride-1, undilated, depth-multiplier-1 window (else an
/// error), one channel at a time, any depth.
#[inline(never)]
#[allow(clippy::too_many_arguments)]
pub fn depthwise_row_3x3_compact(p: &DepthwiseParams<'_>, input_shape: Shape4, lines: &LineBuffer<'_>, filter: &[i8], bias: Option<&[i32]>, out_row: usize, out: &mut [i8]) -> Result<(), KernelError> {
    let (shifted, sub, data) = depthwise_row_view(p, input_shape, lines, filter, bias, out_row, out)?;
    if !by_channel_3x3::takes(&shifted) {
        return Err(invalid(crate::depthwise_conv::OP, "window", "the 3×3 stage needs a 3×3 stride-1 undilated window of multiplier 1"));
    }
    by_channel_3x3::depthwise_3x3_by_channel(&shifted, sub, data, filter, bias, out);
    Ok(())
}

/// [`super::depthwise_row`] without the fast-path dispatch: the general loop, any window.
#[inline(never)]
#[allow(clippy::too_many_arguments)]
pub fn depthwise_row_compact(p: &DepthwiseParams<'_>, input_shape: Shape4, lines: &LineBuffer<'_>, filter: &[i8], bias: Option<&[i32]>, out_row: usize, out: &mut [i8]) -> Result<(), KernelError> {
    let (shifted, sub, data) = depthwise_row_view(p, input_shape, lines, filter, bias, out_row, out)?;
    depthwise_rows_general(&shifted, sub, data, filter, bias, sub.c * p.depth_multiplier, 0..1, out);
    Ok(())
}

/// [`super::pointwise_row`] without the fast-path dispatch: one output channel at a time.
#[inline(never)]
pub fn pointwise_row_compact(p: &ConvParams<'_>, in_c: usize, out_c: usize, in_row: &[i8], filter: &[i8], bias: Option<&[i32]>, out: &mut [i8]) -> Result<(), KernelError> {
    super::rows::check_pointwise_row(p, in_c, out_c, in_row, filter, bias, out)?;
    crate::conv::by_channel::pointwise_by_channel(p, in_c, out_c, in_row, filter, bias, out);
    Ok(())
}

/// [`super::max_pool_row`] without the per-depth dispatch.
#[inline(never)]
pub fn max_pool_row_compact(p: &PoolParams, input_shape: Shape4, lines: &LineBuffer<'_>, out_row: usize, out: &mut [i8]) -> Result<(), KernelError> {
    super::rows::max_pool_row_on::<true>(p, input_shape, lines, out_row, out)
}

/// [`super::upsample_row_fixed`] over `c` channels given at run time.
#[inline(never)]
pub fn upsample_row_compact(cols: &[u16], c: usize, src_row: &[i8], out: &mut [i8]) -> Result<(), KernelError> {
    super::upsample::upsample_row_mapped(cols, c, src_row, out)
}
