//! Per-row stages that call the kernels' own row arithmetic.

use core::ops::Range;

use crate::conv::{ConvParams, conv_2d};
use crate::depthwise_conv::{DepthwiseParams, depthwise_rows};
use crate::error::{KernelError, check_size, invalid};
use crate::pool::by_channel::max_pool_by_channel;
use crate::pool::{PoolParams, check_pool_sizes, max_pool_2d};
use crate::shape::{Shape4, Window, valid_taps};

use super::LineBuffer;

const DW: &str = crate::depthwise_conv::OP;
const PW: &str = crate::conv::OP;

/// Input rows (of an `in_h`-row image) that depthwise output row `out_row` reads; padded
/// taps are skipped, as TFLite does, so the range is clipped to the image.
pub fn depthwise_input_rows(p: &DepthwiseParams<'_>, out_row: usize, in_h: usize) -> Range<usize> {
    window_input_rows(&p.window, out_row, in_h)
}

/// Input rows (of an `in_h`-row image) that CONV_2D output row `out_row` reads.
pub fn conv_input_rows(p: &ConvParams<'_>, out_row: usize, in_h: usize) -> Range<usize> {
    window_input_rows(&p.window, out_row, in_h)
}

/// Input rows (of an `in_h`-row image) that pooling output row `out_row` reads.
pub fn pool_input_rows(p: &PoolParams, out_row: usize, in_h: usize) -> Range<usize> {
    window_input_rows(&p.window, out_row, in_h)
}

/// `window` moved onto the buffered input rows `rows` so that its one output row is `out_row`:
/// row `rows.start` of the image becomes row 0, and the first tap row moves by the same
/// amount, which only ever adds padding rows (skipped taps) above. Same taps, same arithmetic.
pub(crate) fn window_on_rows(window: &Window, out_row: usize, rows: &Range<usize>) -> Window {
    let iy0 = (out_row * window.stride_h) as isize - window.pad_top as isize;
    Window { pad_top: (rows.start as isize - iy0) as usize, out_h: 1, ..*window }
}

/// The checks every row stage makes of its request: one image, a line buffer of the input's
/// row length, and an output row that exists.
pub(crate) fn check_row_request(op: &'static str, input_shape: Shape4, lines: &LineBuffer<'_>, out_row: usize, out_h: usize) -> Result<(), KernelError> {
    check_size(op, "input.n", 1, input_shape.n)?;
    check_size(op, "line_buffer.row_len", input_shape.w * input_shape.c, lines.row_len())?;
    if out_row >= out_h {
        return Err(invalid(op, "out_row", "row index past the output height"));
    }
    Ok(())
}

/// Input rows a sliding window's output row reads, clipped to the image.
fn window_input_rows(w: &Window, out_row: usize, in_h: usize) -> Range<usize> {
    let iy0 = (out_row * w.stride_h) as isize - w.pad_top as isize;
    let (f0, f1) = valid_taps(iy0, w.kernel_h, w.dilation_h, in_h);
    if f0 >= f1 {
        return 0..0;
    }
    let lo = (iy0 + (f0 * w.dilation_h) as isize) as usize;
    let hi = (iy0 + ((f1 - 1) * w.dilation_h) as isize) as usize + 1;
    lo..hi
}

/// Depthwise output row `out_row` of a single image of shape `input_shape` (n = 1), reading
/// its input rows from `lines`; `out` is `out_w · out_c` bytes.
///
/// The kernel's row function runs on the buffered rows seen as a small image, with the
/// window shifted so its one output row is `out_row`: the same taps, the same arithmetic.
#[allow(clippy::too_many_arguments)]
pub fn depthwise_row(
    p: &DepthwiseParams<'_>,
    input_shape: Shape4,
    lines: &LineBuffer<'_>,
    filter: &[i8],
    bias: Option<&[i32]>,
    out_row: usize,
    out: &mut [i8],
) -> Result<(), KernelError> {
    let (shifted, sub, data) = depthwise_row_view(p, input_shape, lines, filter, bias, out_row, out)?;
    depthwise_rows(&shifted, sub, data, filter, bias, sub.c * p.depth_multiplier, 0..1, out);
    Ok(())
}

/// What every depthwise row stage checks and sets up: the request's sizes, then the buffered
/// rows output row `out_row` reads as a small image (`data`, of shape `sub`) and the window
/// shifted onto them (`shifted`, one output row).
pub(super) fn depthwise_row_view<'l, 'm>(
    p: &DepthwiseParams<'m>,
    input_shape: Shape4,
    lines: &'l LineBuffer<'_>,
    filter: &[i8],
    bias: Option<&[i32]>,
    out_row: usize,
    out: &[i8],
) -> Result<(DepthwiseParams<'m>, Shape4, &'l [i8]), KernelError> {
    let w = &p.window;
    let out_c = input_shape.c * p.depth_multiplier;
    check_row_request(DW, input_shape, lines, out_row, w.out_h)?;
    check_size(DW, "output_row", w.out_w * out_c, out.len())?;
    check_size(DW, "filter", w.kernel_h * w.kernel_w * out_c, filter.len())?;
    check_size(DW, "multipliers", out_c, p.multipliers.len())?;
    if let Some(b) = bias {
        check_size(DW, "bias", out_c, b.len())?;
    }
    let rows = depthwise_input_rows(p, out_row, input_shape.h);
    let sub = Shape4::new(1, rows.len(), input_shape.w, input_shape.c);
    let data = lines.rows(DW, rows.clone())?;
    Ok((DepthwiseParams { window: window_on_rows(w, out_row, &rows), ..*p }, sub, data))
}

/// One row of a 1×1, stride-1 CONV_2D: `in_row` holds pixels of `in_c` channels, `out`
/// the same pixels with `out_c` channels.
#[allow(clippy::too_many_arguments)]
pub fn pointwise_row(p: &ConvParams<'_>, in_c: usize, out_c: usize, in_row: &[i8], filter: &[i8], bias: Option<&[i32]>, out: &mut [i8]) -> Result<(), KernelError> {
    check_pointwise_row(p, in_c, out_c, in_row, filter, bias, out)?;
    crate::conv::fast_1x1::pointwise(p, in_c, out_c, in_row, filter, bias, out);
    Ok(())
}

/// The checks of a [`pointwise_row`] request: a 1×1 stride-1 window and sizes that agree.
#[allow(clippy::too_many_arguments)]
pub(super) fn check_pointwise_row(p: &ConvParams<'_>, in_c: usize, out_c: usize, in_row: &[i8], filter: &[i8], bias: Option<&[i32]>, out: &[i8]) -> Result<(), KernelError> {
    let w = &p.window;
    if w.kernel_h != 1 || w.kernel_w != 1 || w.stride_h != 1 || w.stride_w != 1 {
        return Err(invalid(PW, "window", "a pointwise row stage needs a 1×1 stride-1 conv"));
    }
    if in_c == 0 {
        return Err(invalid(PW, "input.c", "no input channels"));
    }
    let pixels = in_row.len() / in_c;
    check_size(PW, "input_row", pixels * in_c, in_row.len())?;
    check_size(PW, "output_row", pixels * out_c, out.len())?;
    check_size(PW, "filter", out_c * in_c, filter.len())?;
    check_size(PW, "multipliers", out_c, p.multipliers.len())?;
    if let Some(b) = bias {
        check_size(PW, "bias", out_c, b.len())?;
    }
    Ok(())
}

/// MAX_POOL_2D output row `out_row` of a single image of shape `input_shape` (n = 1), reading
/// its input rows from `lines`; `out` is `out_w · c` bytes. Runs the pooling kernel itself on
/// the buffered rows with the window shifted onto them, as [`depthwise_row`] does.
pub fn max_pool_row(p: &PoolParams, input_shape: Shape4, lines: &LineBuffer<'_>, out_row: usize, out: &mut [i8]) -> Result<(), KernelError> {
    max_pool_row_on::<false>(p, input_shape, lines, out_row, out)
}

/// [`max_pool_row`], running one loop for every depth when `BY_CHANNEL` (as [`depthwise_row_on`]).
#[inline(always)]
pub(super) fn max_pool_row_on<const BY_CHANNEL: bool>(p: &PoolParams, input_shape: Shape4, lines: &LineBuffer<'_>, out_row: usize, out: &mut [i8]) -> Result<(), KernelError> {
    const OP: &str = "MAX_POOL_2D";
    let w = &p.window;
    check_row_request(OP, input_shape, lines, out_row, w.out_h)?;
    let rows = pool_input_rows(p, out_row, input_shape.h);
    let data = lines.rows(OP, rows.clone())?;
    let shifted = PoolParams { window: window_on_rows(w, out_row, &rows), ..*p };
    let sub = Shape4::new(1, rows.len(), input_shape.w, input_shape.c);
    let out_shape = Shape4::new(1, 1, w.out_w, input_shape.c);
    if BY_CHANNEL {
        check_pool_sizes(OP, &shifted, sub, data, out_shape, out)?;
        max_pool_by_channel(&shifted, sub, data, out)
    } else {
        max_pool_2d(&shifted, sub, data, out_shape, out)
    }
}

/// CONV_2D output row `out_row` of a single image of shape `input_shape` (n = 1), any window
/// (strided, dilated, padded), reading its input rows from `lines`; `out` is `out_w · out_c`
/// bytes. Runs [`conv_2d`] itself on the buffered rows with the window shifted onto them, as
/// [`depthwise_row`] does (a 1×1 stride-1 window thus takes the pointwise fast path).
#[allow(clippy::too_many_arguments)]
pub fn conv_row(
    p: &ConvParams<'_>,
    input_shape: Shape4,
    lines: &LineBuffer<'_>,
    filter_shape: Shape4,
    filter: &[i8],
    bias: Option<&[i32]>,
    out_row: usize,
    out: &mut [i8],
) -> Result<(), KernelError> {
    let w = &p.window;
    check_row_request(PW, input_shape, lines, out_row, w.out_h)?;
    let rows = conv_input_rows(p, out_row, input_shape.h);
    let data = lines.rows(PW, rows.clone())?;
    let shifted = ConvParams { window: window_on_rows(w, out_row, &rows), ..*p };
    let sub = Shape4::new(1, rows.len(), input_shape.w, input_shape.c);
    conv_2d(&shifted, sub, data, filter_shape, filter, bias, Shape4::new(1, 1, w.out_w, filter_shape.n), out)
}
