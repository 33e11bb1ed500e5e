//! RESIZE_NEAREST_NEIGHBOR, as TFLite's `reference_ops::ResizeNearestNeighbor`.
//!
//! Values are copied, so the output keeps the input quantization. The source index of each
//! output row/column follows TFLite's `GetNearestNeighbor`, computed in `f32` like TFLite.

use crate::error::{KernelError, check_size, invalid};
use crate::quant::round_half_away_f32;
use crate::shape::Shape4;

const OP: &str = "RESIZE_NEAREST_NEIGHBOR";

/// RESIZE_NEAREST_NEIGHBOR options.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct ResizeNearestParams {
    /// Map corner pixel centres onto each other (scale `(in-1)/(out-1)`, rounded).
    pub align_corners: bool,
    /// Sample at pixel centres (offset 0.5 before scaling).
    pub half_pixel_centers: bool,
}

/// TFLite's `GetNearestNeighbor`: the input index read by output index `out_index`.
#[inline]
pub fn nearest_index(p: ResizeNearestParams, out_index: usize, input_size: usize, output_size: usize) -> usize {
    let scale = if p.align_corners && output_size > 1 {
        (input_size as i32 - 1) as f32 / (output_size - 1) as f32
    } else {
        input_size as f32 / output_size as f32
    };
    let offset = if p.half_pixel_centers { 0.5_f32 } else { 0.0 };
    let pos = (out_index as f32 + offset) * scale;
    // `pos` is never negative, so truncation is `floor`.
    let idx = if p.align_corners { round_half_away_f32(pos) as i32 } else { pos as i32 };
    // TFLite clamps to the last index (and to 0 with half-pixel centres).
    idx.min(input_size as i32 - 1).max(0) as usize
}

/// Resizes the H and W axes of `input` to `output_shape` by nearest-neighbour copy.
pub fn resize_nearest(p: ResizeNearestParams, input_shape: Shape4, input: &[i8], output_shape: Shape4, output: &mut [i8]) -> Result<(), KernelError> {
    check_size(OP, "input", input_shape.len(), input.len())?;
    check_size(OP, "output", output_shape.len(), output.len())?;
    check_size(OP, "output.n", input_shape.n, output_shape.n)?;
    check_size(OP, "output.c", input_shape.c, output_shape.c)?;
    if output.is_empty() {
        return Ok(());
    }
    if input_shape.h == 0 || input_shape.w == 0 {
        return Err(invalid(OP, "input", "cannot resize an empty image to a non-empty one"));
    }
    let c = input_shape.c;
    let out_row_len = output_shape.w * c;
    let mut out_start = 0;
    for b in 0..input_shape.n {
        let mut previous: Option<(usize, usize)> = None; // (source row, output offset)
        for oy in 0..output_shape.h {
            let iy = nearest_index(p, oy, input_shape.h, output_shape.h);
            match previous {
                // Upsampling reads the same source row for consecutive output rows: copy the
                // row already gathered instead of gathering it again (measured ~2× on Nano-U).
                Some((prev_iy, prev_start)) if prev_iy == iy => {
                    output.copy_within(prev_start..prev_start + out_row_len, out_start);
                }
                _ => {
                    let in_row = &input[input_shape.offset(b, iy, 0, 0)..][..input_shape.w * c];
                    gather_row(p, c, input_shape.w, in_row, &mut output[out_start..][..out_row_len]);
                    previous = Some((iy, out_start));
                }
            }
            out_start += out_row_len;
        }
    }
    Ok(())
}

/// One output row from source row `in_row` (`in_w` pixels of `c` bytes): pixel `ox` copies
/// source pixel `nearest_index(ox)`. The usual depths copy as fixed-size moves; a `memcpy`
/// call a pixel was most of the op's time on the host.
fn gather_row(p: ResizeNearestParams, c: usize, in_w: usize, in_row: &[i8], out_row: &mut [i8]) {
    match c {
        1 => gather_row_fixed::<1>(p, in_w, in_row, out_row),
        2 => gather_row_fixed::<2>(p, in_w, in_row, out_row),
        3 => gather_row_fixed::<3>(p, in_w, in_row, out_row),
        4 => gather_row_fixed::<4>(p, in_w, in_row, out_row),
        8 => gather_row_fixed::<8>(p, in_w, in_row, out_row),
        16 => gather_row_fixed::<16>(p, in_w, in_row, out_row),
        _ => {
            let out_w = out_row.len() / c;
            for (ox, px) in out_row.chunks_exact_mut(c).enumerate() {
                px.copy_from_slice(&in_row[nearest_index(p, ox, in_w, out_w) * c..][..c]);
            }
        }
    }
}

#[inline(always)]
fn gather_row_fixed<const C: usize>(p: ResizeNearestParams, in_w: usize, in_row: &[i8], out_row: &mut [i8]) {
    let out_w = out_row.len() / C;
    let (src, _) = in_row.as_chunks::<C>();
    let (dst, _) = out_row.as_chunks_mut::<C>();
    for (ox, px) in dst.iter_mut().enumerate() {
        // `nearest_index` is below `in_w`, the number of whole pixels in `src`.
        *px = src[nearest_index(p, ox, in_w, out_w)];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PLAIN: ResizeNearestParams = ResizeNearestParams { align_corners: false, half_pixel_centers: false };
    const HALF: ResizeNearestParams = ResizeNearestParams { align_corners: false, half_pixel_centers: true };
    const ALIGN: ResizeNearestParams = ResizeNearestParams { align_corners: true, half_pixel_centers: false };

    fn map(p: ResizeNearestParams, input: usize, output: usize) -> [usize; 8] {
        let mut m = [usize::MAX; 8];
        for (i, v) in m.iter_mut().enumerate().take(output) {
            *v = nearest_index(p, i, input, output);
        }
        m
    }

    #[test]
    fn integer_upscale_index_maps() {
        // 2 → 4, scale 0.5. Plain: floor(i*0.5) = 0,0,1,1. Half-pixel: floor((i+.5)*.5) =
        // floor(.25,.75,1.25,1.75) = 0,0,1,1. Align corners: scale 1/3, round(i/3) =
        // round(0, .33, .67, 1) = 0,0,1,1.
        assert_eq!(&map(PLAIN, 2, 4)[..4], &[0, 0, 1, 1]);
        assert_eq!(&map(HALF, 2, 4)[..4], &[0, 0, 1, 1]);
        assert_eq!(&map(ALIGN, 2, 4)[..4], &[0, 0, 1, 1]);
        // 5 → 15 (Nano-U dec1, ×3): half-pixel floor((i+.5)/3) = 0,0,0,1,1,1,2,2 for i<8.
        assert_eq!(map(HALF, 5, 15), [0, 0, 0, 1, 1, 1, 2, 2]);
    }

    #[test]
    fn non_integer_scales_and_clamping() {
        // 3 → 5, scale 0.6. Plain: floor(0, .6, 1.2, 1.8, 2.4) = 0,0,1,1,2.
        assert_eq!(&map(PLAIN, 3, 5)[..5], &[0, 0, 1, 1, 2]);
        // Half-pixel: floor(.3, .9, 1.5, 2.1, 2.7) = 0,0,1,2,2.
        assert_eq!(&map(HALF, 3, 5)[..5], &[0, 0, 1, 2, 2]);
        // Align corners: scale 2/4 = 0.5: round(0, .5, 1, 1.5, 2) = 0,1,1,2,2 (ties away).
        assert_eq!(&map(ALIGN, 3, 5)[..5], &[0, 1, 1, 2, 2]);
        // Downscale 5 → 2, scale 2.5. Plain: floor(0, 2.5) = 0,2; half: floor(1.25, 3.75) = 1,3.
        assert_eq!(&map(PLAIN, 5, 2)[..2], &[0, 2]);
        assert_eq!(&map(HALF, 5, 2)[..2], &[1, 3]);
        // Align corners with a single output: falls back to scale in/out, index 0.
        assert_eq!(map(ALIGN, 4, 1)[0], 0);
        // Half-pixel upscale 1 → 3 always reads index 0 (clamped by input_size - 1).
        assert_eq!(&map(HALF, 1, 3)[..3], &[0, 0, 0]);
    }

    #[test]
    fn resize_copies_whole_pixels() {
        // 1×1×2×2 [[1, 2], [3, 4]] → 1×2×4×2 plain ×2: every row = p0 p0 p1 p1.
        let mut out = [0_i8; 16];
        resize_nearest(PLAIN, Shape4::new(1, 1, 2, 2), &[1, 2, 3, 4], Shape4::new(1, 2, 4, 2), &mut out).unwrap();
        assert_eq!(out, [1, 2, 1, 2, 3, 4, 3, 4, 1, 2, 1, 2, 3, 4, 3, 4]);
    }
}
