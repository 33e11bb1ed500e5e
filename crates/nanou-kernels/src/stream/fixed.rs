//! Row stages specialised for channel counts known at compile time.
//!
//! The general stages ([`super::pointwise_row`], [`super::depthwise_row`],
//! [`super::max_pool_row`]) pick a fast path by matching the channel count at run time, which
//! links every specialisation into the firmware. The code generator knows each layer's shape,
//! so it calls these instead and only the instances a model uses are compiled. The arithmetic
//! is the very same function the run-time dispatch would pick (for a depth the dispatch has no
//! specialisation for, the same const-generic code instantiated at that depth, whose results
//! equal the general kernel's: tested below and by the macro tests against the host runtime).
//! Without the `fast-paths` feature they fall back to the general stages.

use crate::conv::ConvParams;
use crate::depthwise_conv::DepthwiseParams;
use core::ops::Range;

use crate::error::{KernelError, check_size, invalid};
use crate::pool::PoolParams;
use crate::resize_nearest::{ResizeNearestParams, nearest_index};
use crate::quant::{ActivationRange, FixedMultiplier, requant_form};
use crate::shape::Shape4;

use super::depthwise_input_rows;
use super::{LineBuffer, pool_input_rows};

const DW: &str = crate::depthwise_conv::OP;
#[cfg(feature = "fast-paths")]
const PW: &str = crate::conv::OP;

/// [`super::pointwise_row`] for exactly `CI → CO` channels: one row of a 1×1, stride-1 CONV_2D,
/// with the requantization variants `FORM` ([`requant_form`]; the code generator passes
/// [`requant_form::of`] the layer's parameters).
pub fn pointwise_row_fixed<const CI: usize, const CO: usize, const FORM: u8>(p: &ConvParams<'_>, in_row: &[i8], filter: &[i8], bias: Option<&[i32]>, out: &mut [i8]) -> Result<(), KernelError> {
    #[cfg(feature = "fast-paths")]
    {
        check_pointwise_row::<CI, CO, FORM>(p, in_row, out)?;
        check_size(PW, "filter", CO * CI, filter.len())?;
        if let Some(b) = bias {
            check_size(PW, "bias", CO, b.len())?;
        }
        crate::conv::fast_1x1::pointwise_fixed::<CI, CO, FORM>(p, in_row, filter, bias, out);
        Ok(())
    }
    #[cfg(not(feature = "fast-paths"))]
    super::pointwise_row(p, CI, CO, in_row, filter, bias, out)
}

/// In a 3×3 depthwise stage, `(shifted, sub, data)`: the buffered rows that output row
/// `out_row` reads (`data`), as an image of those rows (`sub`), and the window shifted onto
/// them for one output row, after checking the line buffer against the input and the output
/// row `out`. (A macro: as a function, even inlined, it cost the RV32 build 1.7 % more
/// instructions.)
#[cfg(feature = "fast-paths")]
macro_rules! buffered_window {
    ($c:expr, $p:expr, $input_shape:expr, $lines:expr, $out_row:expr, $out:expr) => {{
        let (p, input_shape, out_row) = ($p, $input_shape, $out_row);
        let w = &p.window;
        check_size(DW, "input.n", 1, input_shape.n)?;
        check_size(DW, "input.c", $c, input_shape.c)?;
        check_size(DW, "line_buffer.row_len", input_shape.w * $c, $lines.row_len())?;
        check_size(DW, "output_row", w.out_w * $c, $out.len())?;
        let rows = depthwise_input_rows(p, out_row, input_shape.h);
        let data = $lines.rows(DW, rows.clone())?;
        // The window shifted onto the buffered rows, as in `depthwise_row`.
        let iy0 = out_row as isize - w.pad_top as isize;
        let mut shifted = *p;
        shifted.window.pad_top = (rows.start as isize - iy0) as usize;
        shifted.window.out_h = 1;
        (shifted, Shape4::new(1, rows.len(), input_shape.w, $c), data)
    }};
}

/// [`pointwise_row_fixed`] of a byte-floored layer whose depths the table kernel takes
/// ([`dsp_1x1::takes`](crate::conv::dsp_1x1::takes)), given also its
/// [`dsp_1x1::table`](crate::conv::dsp_1x1::table) as `table`: Cortex-M4/M7 compute from the
/// table alone, so a compiled model links neither the layer's filter and bias nor a second
/// kernel; RV32 takes the folded biases and requantization lanes from the table and the
/// weights from `filter` (no set-up per row); elsewhere this is the
/// [`requant_form::BYTE_FLOORED`] stage over `filter` and `bias`.
#[inline(always)]
pub fn pointwise_row_table<const CI: usize, const CO: usize>(p: &ConvParams<'_>, in_row: &[i8], filter: &[i8], bias: Option<&[i32]>, table: &[u32], out: &mut [i8]) -> Result<(), KernelError> {
    #[cfg(all(feature = "fast-paths", any(nanou_dsp, target_arch = "riscv32")))]
    {
        use crate::conv::dsp_1x1::{channel_words, takes};
        let _ = bias;
        check_pointwise_row::<CI, CO, { requant_form::BYTE_FLOORED }>(p, in_row, out)?;
        if !takes(CI, CO) || table.len() != CO * channel_words(CI) {
            return Err(invalid(PW, "table", "its depths differ from the layer's"));
        }
        #[cfg(nanou_dsp)]
        {
            let _ = filter;
            crate::conv::dsp_1x1::row::<CI, CO>(table, in_row, out);
        }
        #[cfg(not(nanou_dsp))]
        {
            check_size(PW, "filter", CO * CI, filter.len())?;
            crate::conv::dsp_1x1::rv32_row::<CI, CO>(table, filter, in_row, out);
        }
        Ok(())
    }
    #[cfg(not(all(feature = "fast-paths", any(nanou_dsp, target_arch = "riscv32"))))]
    {
        let _ = table;
        pointwise_row_fixed::<CI, CO, { requant_form::BYTE_FLOORED }>(p, in_row, filter, bias, out)
    }
}

/// The checks the pointwise row stages make of everything but the filter and bias: a 1×1
/// stride-1 window, rows of whole pixels, `CO` multipliers, the requantization variant.
#[cfg(feature = "fast-paths")]
#[inline(always)]
fn check_pointwise_row<const CI: usize, const CO: usize, const FORM: u8>(p: &ConvParams<'_>, in_row: &[i8], out: &[i8]) -> Result<(), KernelError> {
    let w = &p.window;
    if w.kernel_h != 1 || w.kernel_w != 1 || w.stride_h != 1 || w.stride_w != 1 {
        return Err(invalid(PW, "window", "a pointwise row stage needs a 1×1 stride-1 conv"));
    }
    let pixels = in_row.len() / CI.max(1);
    check_size(PW, "input_row", pixels * CI, in_row.len())?;
    check_size(PW, "output_row", pixels * CO, out.len())?;
    check_size(PW, "multipliers", CO, p.multipliers.len())?;
    check_form::<FORM>(PW, p.multipliers, p.output_offset, p.activation)
}

/// [`super::depthwise_row`] for a 3×3, stride-1, undilated, depth-multiplier-1 depthwise conv
/// over exactly `C` channels, with the requantization variants `FORM` (as
/// [`pointwise_row_fixed`]).
pub fn depthwise_row_3x3<const C: usize, const FORM: u8>(p: &DepthwiseParams<'_>, input_shape: Shape4, lines: &LineBuffer<'_>, filter: &[i8], bias: Option<&[i32]>, out_row: usize, out: &mut [i8]) -> Result<(), KernelError> {
    #[cfg(feature = "fast-paths")]
    {
        check_3x3_layer::<C, FORM>(p, filter, bias, out_row)?;
        let (shifted, sub, data) = buffered_window!(C, p, input_shape, lines, out_row, out);
        crate::depthwise_conv::fast_3x3::depthwise_3x3::<C, FORM>(&shifted, sub, data, filter, bias, 0..1, out);
        Ok(())
    }
    #[cfg(not(feature = "fast-paths"))]
    super::depthwise_row(p, input_shape, lines, filter, bias, out_row, out)
}

/// [`depthwise_row_3x3`] of a byte-floored layer whose depth `C` is 4, 8 or 16, given also
/// its [`dsp_3x3::table`](crate::depthwise_conv::dsp_3x3::table) as `table` (groups `0..C / 4`,
/// flattened): Cortex-M4/M7 and RV32 compute from the table alone, so a compiled model links
/// neither the layer's filter and bias nor a second kernel; elsewhere this is the
/// [`requant_form::BYTE_FLOORED`] stage over `filter` and `bias`.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn depthwise_row_3x3_table<const C: usize>(p: &DepthwiseParams<'_>, input_shape: Shape4, lines: &LineBuffer<'_>, filter: &[i8], bias: Option<&[i32]>, table: &[u32], out_row: usize, out: &mut [i8]) -> Result<(), KernelError> {
    #[cfg(all(feature = "fast-paths", any(nanou_dsp, target_arch = "riscv32")))]
    {
        let _ = (filter, bias);
        table_depthwise_row_3x3::<C>(p, input_shape, lines, table, out_row, out)
    }
    #[cfg(not(all(feature = "fast-paths", any(nanou_dsp, target_arch = "riscv32"))))]
    {
        let _ = table;
        depthwise_row_3x3::<C, { requant_form::BYTE_FLOORED }>(p, input_shape, lines, filter, bias, out_row, out)
    }
}

/// [`depthwise_row_3x3_table`] from the table, out of line: one copy per depth (on the DSP
/// extension 0.6 KB less flash for TinyAgri than one per layer, for 0.6 % more instructions).
/// Cortex-M4/M7 run the table's four-channel assembly, RV32 slides it channel by channel.
#[cfg(all(feature = "fast-paths", any(nanou_dsp, target_arch = "riscv32")))]
#[inline(never)]
fn table_depthwise_row_3x3<const C: usize>(p: &DepthwiseParams<'_>, input_shape: Shape4, lines: &LineBuffer<'_>, table: &[u32], out_row: usize, out: &mut [i8]) -> Result<(), KernelError> {
    use crate::depthwise_conv::dsp_3x3::{GROUP_WORDS, takes};
    let (groups, []) = table.as_chunks::<GROUP_WORDS>() else {
        return Err(invalid(DW, "table", "not a whole number of four-channel groups"));
    };
    if !takes(C) || groups.len() != C / 4 {
        return Err(invalid(DW, "table", "its depth differs from the layer's"));
    }
    check_3x3_window::<C, { requant_form::BYTE_FLOORED }>(p, out_row)?;
    let (shifted, sub, data) = buffered_window!(C, p, input_shape, lines, out_row, out);
    #[cfg(nanou_dsp)]
    crate::depthwise_conv::dsp_3x3::rows::<C>(groups, &shifted, sub, data, 0..1, out);
    #[cfg(target_arch = "riscv32")]
    // A VALID row narrower than the window has nothing to write.
    if !crate::depthwise_conv::fast_3x3::table_row::<C>(|c| crate::depthwise_conv::dsp_3x3::channel(groups, c), &shifted, sub, data, out) && shifted.window.out_w > 0 {
        return Err(invalid(DW, "window", "a padding that the table's sliding rows cannot fold in"));
    }
    Ok(())
}

/// [`depthwise_row_3x3`] over the nearest upsampling (`resize`) of the image whose rows
/// `lines` holds (`src`: its shape), read through the upsampling so that the upsampled rows
/// never exist. `up` is the upsampled shape (the conv's input), `cols[ix]` the source column
/// of upsampled column `ix` (TFLite's rule, [`nearest_index`]; the code generator tabulates it).
#[allow(clippy::too_many_arguments)]
pub fn depthwise_row_3x3_upsampled<const C: usize, const FORM: u8>(p: &DepthwiseParams<'_>, resize: ResizeNearestParams, src: Shape4, up: Shape4, lines: &LineBuffer<'_>, cols: &[u16], filter: &[i8], bias: Option<&[i32]>, out_row: usize, out: &mut [i8]) -> Result<(), KernelError> {
    let w = &p.window;
    check_3x3_layer::<C, FORM>(p, filter, bias, out_row)?;
    check_size(DW, "input.n", 1, src.n)?;
    check_size(DW, "input.c", C, src.c)?;
    check_size(DW, "upsampled.c", C, up.c)?;
    check_size(DW, "line_buffer.row_len", src.w * C, lines.row_len())?;
    check_size(DW, "output_row", w.out_w * C, out.len())?;
    check_size(DW, "upsampled.w", w.out_w, up.w)?;
    check_size(DW, "upsampled.h", w.out_h, up.h)?;
    check_size(DW, "column_map", up.w, cols.len())?;
    if cols.iter().any(|&c| c as usize >= src.w) {
        return Err(invalid(DW, "column_map", "a source column past the source width"));
    }
    let mut rows: [Option<&[i8]>; 3] = [None; 3];
    for (t, row) in rows.iter_mut().enumerate() {
        let iy = (out_row + t) as isize - w.pad_top as isize;
        if (0..up.h as isize).contains(&iy) {
            let sr = nearest_index(resize, iy as usize, src.h, up.h);
            *row = Some(lines.rows(DW, sr..sr + 1)?);
        }
    }
    #[cfg(feature = "fast-paths")]
    crate::depthwise_conv::fast_3x3::depthwise_3x3_upsampled::<C, FORM>(p, rows, cols, filter, bias, out);
    #[cfg(not(feature = "fast-paths"))]
    upsampled_general(p, rows, cols, filter, bias, out);
    Ok(())
}

/// [`depthwise_row_3x3_upsampled`]'s arithmetic without the fast paths: TFLite's sum over the
/// taps inside the image, one channel at a time.
#[cfg(not(feature = "fast-paths"))]
fn upsampled_general(p: &DepthwiseParams<'_>, rows: [Option<&[i8]>; 3], cols: &[u16], filter: &[i8], bias: Option<&[i32]>, out: &mut [i8]) {
    let c_n = p.multipliers.len();
    for (x, px) in out.chunks_exact_mut(c_n).enumerate() {
        let ix0 = x as isize - p.window.pad_left as isize;
        let (fx0, fx1) = crate::shape::valid_taps(ix0, 3, 1, cols.len());
        for (c, o) in px.iter_mut().enumerate() {
            let mut acc = bias.map_or(0, |b| b[c]);
            for (ty, row) in rows.iter().enumerate() {
                let Some(row) = row else { continue };
                for tx in fx0..fx1 {
                    let sx = cols[(ix0 + tx as isize) as usize] as usize;
                    acc = acc.wrapping_add((row[sx * c_n + c] as i32 + p.input_offset) * filter[(ty * 3 + tx) * c_n + c] as i32);
                }
            }
            *o = p.activation.clamp(p.multipliers[c].apply(acc).wrapping_add(p.output_offset)) as i8;
        }
    }
}

/// Source rows (of an `src_h`-row image) that output row `out_row` of
/// [`depthwise_row_3x3_upsampled`] reads (`up_h`: the upsampled height).
pub fn upsampled_depthwise_input_rows(p: &DepthwiseParams<'_>, resize: ResizeNearestParams, out_row: usize, src_h: usize, up_h: usize) -> Range<usize> {
    let up = depthwise_input_rows(p, out_row, up_h);
    if up.is_empty() {
        return 0..0;
    }
    nearest_index(resize, up.start, src_h, up_h)..nearest_index(resize, up.end - 1, src_h, up_h) + 1
}

/// The checks the 3×3 depthwise row stages make of the layer: [`check_3x3_window`], and the
/// filter and bias sizes.
#[inline(always)]
fn check_3x3_layer<const C: usize, const FORM: u8>(p: &DepthwiseParams<'_>, filter: &[i8], bias: Option<&[i32]>, out_row: usize) -> Result<(), KernelError> {
    check_3x3_window::<C, FORM>(p, out_row)?;
    check_size(DW, "filter", 9 * C, filter.len())?;
    if let Some(b) = bias {
        check_size(DW, "bias", C, b.len())?;
    }
    Ok(())
}

/// A 3×3, stride-1, undilated, multiplier-1 window over `C` channels, its multipliers, the
/// output row, and the requantization variant.
#[inline(always)]
fn check_3x3_window<const C: usize, const FORM: u8>(p: &DepthwiseParams<'_>, out_row: usize) -> Result<(), KernelError> {
    let w = &p.window;
    let plain = w.stride_h == 1 && w.stride_w == 1 && w.dilation_h == 1 && w.dilation_w == 1;
    if w.kernel_h != 3 || w.kernel_w != 3 || !plain || p.depth_multiplier != 1 {
        return Err(invalid(DW, "window", "the 3×3 row stages need a 3×3 stride-1 undilated window, multiplier 1"));
    }
    check_size(DW, "multipliers", C, p.multipliers.len())?;
    if out_row >= w.out_h {
        return Err(invalid(DW, "out_row", "row index past the output height"));
    }
    check_form::<FORM>(DW, p.multipliers, p.output_offset, p.activation)
}

/// Rejects parameters that do not take the variant a [`requant_form::BYTE_FLOORED`] stage was
/// compiled for (its arithmetic would be wrong for them).
fn check_form<const FORM: u8>(op: &'static str, multipliers: &[FixedMultiplier], output_offset: i32, act: ActivationRange) -> Result<(), KernelError> {
    if FORM == requant_form::BYTE_FLOORED && requant_form::of(multipliers, output_offset, act) != FORM {
        return Err(invalid(op, "requant_form", "compiled for byte-floored requantization, which these parameters do not take"));
    }
    Ok(())
}

/// [`super::max_pool_row`] over exactly `C` channels.
///
/// The request checks and the shifted window are spelled out here rather than shared with
/// `rows.rs`: routing them through the shared helpers changed LLVM's inlining of the fixed
/// stages and cost 1.4 % more instructions per TinyAgri inference on the Cortex-M4F.
pub fn max_pool_row_fixed<const C: usize>(p: &PoolParams, input_shape: Shape4, lines: &LineBuffer<'_>, out_row: usize, out: &mut [i8]) -> Result<(), KernelError> {
    const OP: &str = "MAX_POOL_2D";
    let w = &p.window;
    check_size(OP, "input.n", 1, input_shape.n)?;
    check_size(OP, "line_buffer.row_len", input_shape.w * input_shape.c, lines.row_len())?;
    if out_row >= w.out_h {
        return Err(invalid(OP, "out_row", "row index past the output height"));
    }
    let rows = pool_input_rows(p, out_row, input_shape.h);
    let data = lines.rows(OP, rows.clone())?;
    let iy0 = (out_row * w.stride_h) as isize - w.pad_top as isize;
    let mut shifted = *p;
    shifted.window.pad_top = (rows.start as isize - iy0) as usize;
    shifted.window.out_h = 1;
    let sub = Shape4::new(1, rows.len(), input_shape.w, input_shape.c);
    crate::pool::max_pool_2d_fixed::<C>(&shifted, sub, data, Shape4::new(1, 1, w.out_w, C), out)
}

#[cfg(test)]
mod tests {
    extern crate std;
    use std::vec;
    use std::vec::Vec;

    use super::*;
    use crate::test_bytes::bytes;
    use crate::quant::{FixedMultiplier, FusedActivation, QuantParams};
    use crate::shape::{Padding, WindowSpec};
    use crate::stream::{depthwise_row, max_pool_row, pointwise_row};
    use crate::resize_nearest::{ResizeNearestParams, nearest_index};


    const QI: QuantParams = QuantParams { scale: 0.05, zero_point: 7 };
    const QO: QuantParams = QuantParams { scale: 0.3, zero_point: -9 };

    /// Depths with and without a run-time specialisation (5 and 7 have none): the fixed stage
    /// equals the general one, which the chain tests tie to the whole-tensor kernels.
    fn check<const C: usize, const CO: usize>() {
        let (h, w) = (4, 6);
        let s = Shape4::new(1, h, w, C);
        let x = bytes(C as u32 * 31 + 1, s.len());
        let scales: Vec<f32> = (0..C.max(CO)).map(|i| 0.004 + i as f32 * 1e-4).collect();
        let bias: Vec<i32> = (0..C.max(CO)).map(|i| i as i32 * 37 - 100).collect();
        let mut st = vec![0_i8; 3 * w * C];
        let mut lines = LineBuffer::new(&mut st, w * C, 3).unwrap();
        let (mut m, mut mp) = (vec![FixedMultiplier::default(); C], vec![FixedMultiplier::default(); CO]);
        let pd = DepthwiseParams::new(WindowSpec::new(Padding::Same, 3, 3, 1, 1), 1, s, QI, &scales[..C], QO, FusedActivation::Relu6, &mut m).unwrap();
        let pp = crate::conv::ConvParams::new(WindowSpec::new(Padding::Valid, 1, 1, 1, 1), s, QI, &scales[..CO], QO, FusedActivation::None, &mut mp).unwrap();
        let pool = PoolParams::new("MAX_POOL_2D", WindowSpec::new(Padding::Same, 3, 2, 1, 2), s, QI, FusedActivation::Relu).unwrap();
        let (fd, fp) = (bytes(5, 9 * C), bytes(6, CO * C));
        for r in 0..h {
            while lines.end() < (r + 2).min(h) {
                let rr = lines.end();
                lines.push_with(|slot| slot.copy_from_slice(&x[rr * w * C..][..w * C]));
            }
            let (mut a, mut b) = (vec![0_i8; w * C], vec![0_i8; w * C]);
            depthwise_row(&pd, s, &lines, &fd, Some(&bias[..C]), r, &mut a).unwrap();
            depthwise_row_3x3::<C, { requant_form::EITHER }>(&pd, s, &lines, &fd, Some(&bias[..C]), r, &mut b).unwrap();
            assert_eq!(a, b, "depthwise C={C} row {r}");
            let (mut a, mut b) = (vec![0_i8; w * CO], vec![0_i8; w * CO]);
            let row = lines.rows("T", r..r + 1).unwrap();
            pointwise_row(&pp, C, CO, row, &fp, Some(&bias[..CO]), &mut a).unwrap();
            pointwise_row_fixed::<C, CO, { requant_form::EITHER }>(&pp, row, &fp, Some(&bias[..CO]), &mut b).unwrap();
            assert_eq!(a, b, "pointwise {C}→{CO} row {r}");
            let ow = pool.window.out_w;
            let (mut a, mut b) = (vec![0_i8; ow * C], vec![0_i8; ow * C]);
            if pool_input_rows(&pool, r, h).end <= lines.end() {
                max_pool_row(&pool, s, &lines, r, &mut a).unwrap();
                max_pool_row_fixed::<C>(&pool, s, &lines, r, &mut b).unwrap();
                assert_eq!(a, b, "max pool C={C} row {r}");
            }
        }
    }

    #[test]
    fn fixed_stages_equal_the_general_stages() {
        check::<1, 4>();
        check::<3, 4>();
        check::<5, 7>();
        check::<8, 16>();
        check::<16, 8>();
        check::<7, 5>();
    }

    /// The upsampled stage equals RESIZE_NEAREST_NEIGHBOR then the whole-tensor depthwise
    /// kernel, for ×2 and ×3 factors, every nearest rule, both requantization forms.
    fn check_upsampled<const C: usize>(src_h: usize, src_w: usize, f: usize, resize: ResizeNearestParams, qo: QuantParams, seed: u32) {
        let (src, up) = (Shape4::new(1, src_h, src_w, C), Shape4::new(1, src_h * f, src_w * f, C));
        let x = bytes(seed, src.len());
        let mut upsampled = vec![0_i8; up.len()];
        crate::resize_nearest::resize_nearest(resize, src, &x, up, &mut upsampled).unwrap();
        let filter = bytes(seed ^ 0x77, 9 * C);
        let bias: Vec<i32> = (0..C).map(|c| c as i32 * 53 - 250).collect();
        let scales: Vec<f32> = (0..C).map(|c| 0.003 + c as f32 * 2e-4).collect();
        let mut m = vec![FixedMultiplier::default(); C];
        let p = DepthwiseParams::new(WindowSpec::new(Padding::Same, 3, 3, 1, 1), 1, up, QI, &scales, qo, FusedActivation::Relu, &mut m).unwrap();
        let mut want = vec![0_i8; up.len()];
        crate::depthwise_conv::depthwise_conv_2d(&p, up, &upsampled, Shape4::new(1, 3, 3, C), &filter, Some(&bias), up, &mut want).unwrap();
        let cols: Vec<u16> = (0..up.w).map(|ix| nearest_index(resize, ix, src.w, up.w) as u16).collect();
        let mut st = vec![0_i8; 3 * src.w * C];
        let mut lines = LineBuffer::new(&mut st, src.w * C, 3).unwrap();
        for r in 0..up.h {
            let need = upsampled_depthwise_input_rows(&p, resize, r, src.h, up.h);
            while lines.end() < need.end {
                let rr = lines.end();
                lines.push_with(|slot| slot.copy_from_slice(&x[rr * src.w * C..][..src.w * C]));
            }
            let mut got = vec![0_i8; up.w * C];
            depthwise_row_3x3_upsampled::<C, { requant_form::EITHER }>(&p, resize, src, up, &lines, &cols, &filter, Some(&bias), r, &mut got).unwrap();
            assert_eq!(got, want[r * up.w * C..][..up.w * C], "C={C} ×{f} {resize:?} row {r}");
        }
    }

    #[test]
    fn upsampled_stage_equals_resize_then_depthwise() {
        let rules = [
            ResizeNearestParams { align_corners: false, half_pixel_centers: false },
            ResizeNearestParams { align_corners: false, half_pixel_centers: true },
            ResizeNearestParams { align_corners: true, half_pixel_centers: false },
        ];
        let byte = QuantParams { scale: 0.3, zero_point: -128 };
        for (i, &rule) in rules.iter().enumerate() {
            let s = i as u32 * 10;
            check_upsampled::<3>(3, 4, 2, rule, QO, s + 1);
            check_upsampled::<4>(2, 3, 3, rule, byte, s + 2);
            check_upsampled::<8>(3, 2, 2, rule, QO, s + 3);
            check_upsampled::<16>(2, 5, 2, rule, byte, s + 4);
        }
    }

    #[test]
    fn fixed_stages_reject_the_wrong_depth() {
        let s = Shape4::new(1, 2, 2, 4);
        let mut m = [FixedMultiplier::default(); 4];
        let pd = DepthwiseParams::new(WindowSpec::new(Padding::Same, 3, 3, 1, 1), 1, s, QI, &[0.01; 4], QO, FusedActivation::None, &mut m).unwrap();
        let mut st = [0_i8; 16];
        let lines = LineBuffer::new(&mut st, 8, 2).unwrap();
        let mut out = [0_i8; 8];
        assert!(depthwise_row_3x3::<8, { requant_form::EITHER }>(&pd, s, &lines, &[0; 36], None, 0, &mut out).is_err());
    }

    #[test]
    #[cfg(feature = "fast-paths")]
    fn byte_floored_stages_reject_other_parameters() {
        // Zero point 7 with no activation takes the general variant only.
        let s = Shape4::new(1, 2, 2, 4);
        let mut m = [FixedMultiplier::default(); 4];
        let pd = DepthwiseParams::new(WindowSpec::new(Padding::Same, 3, 3, 1, 1), 1, s, QI, &[0.01; 4], QI, FusedActivation::None, &mut m).unwrap();
        let mut st = [0_i8; 16];
        let lines = LineBuffer::new(&mut st, 8, 2).unwrap();
        let mut out = [0_i8; 8];
        let e = depthwise_row_3x3::<4, { requant_form::BYTE_FLOORED }>(&pd, s, &lines, &[0; 36], None, 0, &mut out).unwrap_err();
        assert!(matches!(e, KernelError::InvalidParam { field: "requant_form", .. }), "{e}");
        let mut mp = [FixedMultiplier::default(); 4];
        let pp = ConvParams::new(WindowSpec::new(Padding::Valid, 1, 1, 1, 1), s, QI, &[0.01; 4], QI, FusedActivation::None, &mut mp).unwrap();
        let e = pointwise_row_fixed::<4, 4, { requant_form::BYTE_FLOORED }>(&pp, &[0; 8], &[0; 16], None, &mut out).unwrap_err();
        assert!(matches!(e, KernelError::InvalidParam { field: "requant_form", .. }), "{e}");
    }
}
