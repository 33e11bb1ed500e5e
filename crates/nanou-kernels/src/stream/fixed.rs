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
use crate::error::{KernelError, check_size, invalid};
use crate::pool::PoolParams;
#[cfg(feature = "fast-paths")]
use crate::quant::{ActivationRange, FixedMultiplier};
use crate::quant::requant_form;
use crate::shape::Shape4;

#[cfg(feature = "fast-paths")]
use super::depthwise_input_rows;
use super::{LineBuffer, pool_input_rows};

#[cfg(feature = "fast-paths")]
const DW: &str = crate::depthwise_conv::OP;
#[cfg(feature = "fast-paths")]
const PW: &str = crate::conv::OP;

/// [`super::pointwise_row`] for exactly `CI → CO` channels: one row of a 1×1, stride-1 CONV_2D,
/// with the requantization variants `FORM` ([`requant_form`]; the code generator passes
/// [`requant_form::of`] the layer's parameters).
pub fn pointwise_row_fixed<const CI: usize, const CO: usize, const FORM: u8>(p: &ConvParams<'_>, in_row: &[i8], filter: &[i8], bias: Option<&[i32]>, out: &mut [i8]) -> Result<(), KernelError> {
    #[cfg(feature = "fast-paths")]
    {
        let w = &p.window;
        if w.kernel_h != 1 || w.kernel_w != 1 || w.stride_h != 1 || w.stride_w != 1 {
            return Err(invalid(PW, "window", "a pointwise row stage needs a 1×1 stride-1 conv"));
        }
        let pixels = in_row.len() / CI.max(1);
        check_size(PW, "input_row", pixels * CI, in_row.len())?;
        check_size(PW, "output_row", pixels * CO, out.len())?;
        check_size(PW, "filter", CO * CI, filter.len())?;
        check_size(PW, "multipliers", CO, p.multipliers.len())?;
        if let Some(b) = bias {
            check_size(PW, "bias", CO, b.len())?;
        }
        check_form::<FORM>(PW, p.multipliers, p.output_offset, p.activation)?;
        crate::conv_1x1::pointwise_fixed::<CI, CO, FORM>(p, in_row, filter, bias, out);
        Ok(())
    }
    #[cfg(not(feature = "fast-paths"))]
    super::pointwise_row(p, CI, CO, in_row, filter, bias, out)
}

/// [`super::depthwise_row`] for a 3×3, stride-1, undilated, depth-multiplier-1 depthwise conv
/// over exactly `C` channels, with the requantization variants `FORM` (as
/// [`pointwise_row_fixed`]).
pub fn depthwise_row_3x3<const C: usize, const FORM: u8>(p: &DepthwiseParams<'_>, input_shape: Shape4, lines: &LineBuffer<'_>, filter: &[i8], bias: Option<&[i32]>, out_row: usize, out: &mut [i8]) -> Result<(), KernelError> {
    #[cfg(feature = "fast-paths")]
    {
        let w = &p.window;
        let plain = w.stride_h == 1 && w.stride_w == 1 && w.dilation_h == 1 && w.dilation_w == 1;
        if w.kernel_h != 3 || w.kernel_w != 3 || !plain || p.depth_multiplier != 1 {
            return Err(invalid(DW, "window", "the 3×3 row stage needs a 3×3 stride-1 undilated window, multiplier 1"));
        }
        check_size(DW, "input.n", 1, input_shape.n)?;
        check_size(DW, "input.c", C, input_shape.c)?;
        check_size(DW, "line_buffer.row_len", input_shape.w * C, lines.row_len())?;
        check_size(DW, "output_row", w.out_w * C, out.len())?;
        check_size(DW, "filter", 9 * C, filter.len())?;
        check_size(DW, "multipliers", C, p.multipliers.len())?;
        if let Some(b) = bias {
            check_size(DW, "bias", C, b.len())?;
        }
        if out_row >= w.out_h {
            return Err(invalid(DW, "out_row", "row index past the output height"));
        }
        check_form::<FORM>(DW, p.multipliers, p.output_offset, p.activation)?;
        let rows = depthwise_input_rows(p, out_row, input_shape.h);
        let data = lines.rows(DW, rows.clone())?;
        // The window shifted onto the buffered rows, as in `depthwise_row`.
        let iy0 = out_row as isize - w.pad_top as isize;
        let mut shifted = *p;
        shifted.window.pad_top = (rows.start as isize - iy0) as usize;
        shifted.window.out_h = 1;
        let sub = Shape4::new(1, rows.len(), input_shape.w, C);
        crate::depthwise_3x3::depthwise_3x3::<C, FORM>(&shifted, sub, data, filter, bias, 0..1, out);
        Ok(())
    }
    #[cfg(not(feature = "fast-paths"))]
    super::depthwise_row(p, input_shape, lines, filter, bias, out_row, out)
}

/// Rejects parameters that do not take the variant a [`requant_form::BYTE_FLOORED`] stage was
/// compiled for (its arithmetic would be wrong for them).
#[cfg(feature = "fast-paths")]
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
    use crate::quant::{FixedMultiplier, FusedActivation, QuantParams};
    use crate::shape::{Padding, WindowSpec};
    use crate::stream::{depthwise_row, max_pool_row, pointwise_row};

    fn bytes(seed: u32, n: usize) -> Vec<i8> {
        let mut s = seed;
        (0..n)
            .map(|_| {
                s ^= s << 13;
                s ^= s >> 17;
                s ^= s << 5;
                (s >> 24) as i8
            })
            .collect()
    }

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
