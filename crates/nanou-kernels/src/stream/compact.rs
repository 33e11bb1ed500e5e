//! Row stages built for flash (`model!(…, optimize = size)`): one out-of-line instance per
//! kernel kind, every depth and window passed at run time, so a model links each kind's code
//! once however many layers and shapes it has. They run the general kernels' loops (TFLite's
//! reference arithmetic) that the fast paths are tested against, never a specialisation;
//! the speed stages ([`super::fixed`]) trade this for one instance per shape.

use crate::conv::ConvParams;
use crate::depthwise_conv::DepthwiseParams;
use crate::error::KernelError;
use crate::pool::PoolParams;
use crate::shape::Shape4;

use super::LineBuffer;

/// [`super::depthwise_row`] without the fast-path dispatch (any window, depth and multiplier).
#[inline(never)]
#[allow(clippy::too_many_arguments)]
pub fn depthwise_row_compact(p: &DepthwiseParams<'_>, input_shape: Shape4, lines: &LineBuffer<'_>, filter: &[i8], bias: Option<&[i32]>, out_row: usize, out: &mut [i8]) -> Result<(), KernelError> {
    super::rows::depthwise_row_on::<true>(p, input_shape, lines, filter, bias, out_row, out)
}

/// [`super::pointwise_row`] without the fast-path dispatch: one dot product per output channel.
#[inline(never)]
pub fn pointwise_row_compact(p: &ConvParams<'_>, in_c: usize, out_c: usize, in_row: &[i8], filter: &[i8], bias: Option<&[i32]>, out: &mut [i8]) -> Result<(), KernelError> {
    super::rows::check_pointwise_row(p, in_c, out_c, in_row, filter, bias, out)?;
    crate::conv::fast_1x1::pointwise_general(p, in_c, out_c, in_row, filter, bias, out);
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
