//! CONV_2D, int8 activations × int8 per-channel weights → int8, as TFLite's
//! `reference_integer_ops::ConvPerChannel`.
//!
//! Filter layout OHWI (`[out_c, kernel_h, kernel_w, in_c]`), bias int32 with scale
//! `s_in · s_w[c]`. Taps that fall in the padding are skipped, which equals reading the input
//! zero point there: `acc += (x + input_offset) · w` is 0 for `x = zero_point`.
//!
//! [`conv_2d`] checks the sizes and picks the kernel: the general loop (`general.rs`) or, for 1×1
//! stride-1 windows, the fast path `fast_1x1.rs`, which builds on the general kernel's arithmetic.

pub(crate) mod by_channel;
#[cfg(feature = "fast-paths")]
pub mod dsp_1x1;
#[cfg(all(feature = "fast-paths", target_arch = "riscv32"))]
mod rv32_1x1;
pub(crate) mod fast_1x1;
mod general;

pub use general::ConvParams;
pub(crate) use general::{OP, channel_multipliers, finish};

use crate::error::{KernelError, check_size, invalid};
use crate::shape::{Shape4, Window};

/// Checks every size CONV_2D and DEPTHWISE_CONV_2D rely on.
#[allow(clippy::too_many_arguments)]
pub(crate) fn check_conv_sizes(
    op: &'static str,
    window: &Window,
    multipliers: usize,
    input_shape: Shape4,
    input_len: usize,
    filter_shape: Shape4,
    filter: &[i8],
    bias: Option<&[i32]>,
    output_shape: Shape4,
    output_len: usize,
) -> Result<(), KernelError> {
    check_size(op, "input", input_shape.len(), input_len)?;
    check_size(op, "filter", filter_shape.len(), filter.len())?;
    check_size(op, "output", output_shape.len(), output_len)?;
    check_size(op, "filter.h", window.kernel_h, filter_shape.h)?;
    check_size(op, "filter.w", window.kernel_w, filter_shape.w)?;
    check_size(op, "output.n", input_shape.n, output_shape.n)?;
    check_size(op, "output.h", window.out_h, output_shape.h)?;
    check_size(op, "output.w", window.out_w, output_shape.w)?;
    check_size(op, "multipliers", output_shape.c, multipliers)?;
    if let Some(b) = bias {
        check_size(op, "bias", output_shape.c, b.len())?;
    }
    Ok(())
}

/// CONV_2D over NHWC `input` with an OHWI `filter`, writing NHWC `output`.
#[allow(clippy::too_many_arguments)]
pub fn conv_2d(
    p: &ConvParams<'_>,
    input_shape: Shape4,
    input: &[i8],
    filter_shape: Shape4,
    filter: &[i8],
    bias: Option<&[i32]>,
    output_shape: Shape4,
    output: &mut [i8],
) -> Result<(), KernelError> {
    let w = &p.window;
    check_conv_sizes(OP, w, p.multipliers.len(), input_shape, input.len(), filter_shape, filter, bias, output_shape, output.len())?;
    check_size(OP, "output.c", filter_shape.n, output_shape.c)?;
    if filter_shape.c != input_shape.c {
        // TFLite also allows grouped convs (input depth a multiple of filter depth); the
        // exporter never emits them.
        return Err(invalid(OP, "filter.c", "must equal the input depth (grouped convs unsupported)"));
    }
    if output.is_empty() {
        return Ok(());
    }
    let in_c = input_shape.c;
    let pointwise = w.kernel_h == 1 && w.kernel_w == 1 && w.stride_h == 1 && w.stride_w == 1;
    if pointwise {
        fast_1x1::pointwise(p, in_c, output_shape.c, input, filter, bias, output);
    } else {
        general::convolve(p, input_shape, input, filter_shape, filter, bias, output_shape, output);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quant::{ActivationRange, FixedMultiplier, FusedActivation, QuantParams};
    use crate::shape::{Padding, WindowSpec};

    fn unit_multiplier() -> FixedMultiplier {
        FixedMultiplier::from_real(1.0)
    }

    #[test]
    fn same_3x3_on_2x2_skips_padding_and_applies_offsets() {
        // Input 1×2×2×1 = [1, 2, 3, 4], zero point -1 (offset +1 → values 2,3,4,5).
        // Filter 3×3 all ones, out_c 1; SAME, stride 1 → every output sees all 4 inputs
        // (pad 1 before, 1 after); padded taps contribute 0. acc = 2+3+4+5 = 14, bias 6 → 20.
        // Multiplier 0.5 → 10; output zero point 3 → 13.
        let input = [1_i8, 2, 3, 4];
        let filter = [1_i8; 9];
        let mut storage = [FixedMultiplier::default(); 1];
        let p = ConvParams::new(
            WindowSpec::new(Padding::Same, 3, 3, 1, 1),
            Shape4::new(1, 2, 2, 1),
            QuantParams { scale: 0.5, zero_point: -1 },
            &[1.0],
            QuantParams { scale: 1.0, zero_point: 3 },
            FusedActivation::None,
            &mut storage,
        )
        .unwrap();
        assert_eq!((p.window.pad_top, p.window.pad_left), (1, 1));
        let mut out = [0_i8; 4];
        conv_2d(&p, Shape4::new(1, 2, 2, 1), &input, Shape4::new(1, 3, 3, 1), &filter, Some(&[6]), Shape4::new(1, 2, 2, 1), &mut out)
            .unwrap();
        assert_eq!(out, [13; 4]);
    }

    #[test]
    fn stride2_same_pads_bottom_right_only() {
        // Input 1×4×1×1 rows [10, 20, 30, 40] (zp 0), kernel 3×1 weights [1, 2, 3], stride 2.
        // out = 2 rows; total pad = (2-1)*2 + 3 - 4 = 1 → 0 on top, 1 at the bottom.
        // row 0 covers rows 0..2: 10*1 + 20*2 + 30*3 = 140; row 1 covers 2..4 + pad:
        // 30*1 + 40*2 + 0 = 110. Multiplier 0.1 → 14 and 11.
        let mut storage = [FixedMultiplier::default(); 1];
        let p = ConvParams::new(
            WindowSpec::new(Padding::Same, 3, 1, 2, 1),
            Shape4::new(1, 4, 1, 1),
            QuantParams { scale: 0.1, zero_point: 0 },
            &[1.0],
            QuantParams { scale: 1.0, zero_point: 0 },
            FusedActivation::None,
            &mut storage,
        )
        .unwrap();
        let mut out = [0_i8; 2];
        conv_2d(&p, Shape4::new(1, 4, 1, 1), &[10, 20, 30, 40], Shape4::new(1, 3, 1, 1), &[1, 2, 3], None, Shape4::new(1, 2, 1, 1), &mut out)
            .unwrap();
        assert_eq!(out, [14, 11]);
    }

    #[test]
    fn per_channel_multipliers_rounding_ties_and_saturation() {
        // 1×1 conv, in_c 2, out_c 3, input [3, -5] (zp 0).
        // oc0 w [1, 0]: acc 3, multiplier 0.5 → 1.5 rounds away from zero → 2.
        // oc1 w [0, 1]: acc -5, multiplier 0.5 = (2^30, shift 0): the tie is decided by
        // SaturatingRoundingDoublingHighMul, whose nudge rounds negative ties toward zero:
        // (-5·2^30 + 1 - 2^30) / 2^31 = -2.99… truncates to -2.
        // oc2 w [127, -127]: acc 381+635 = 1016, multiplier 1 → 1016 saturates to 127.
        let input = [3_i8, -5];
        let filter = [1_i8, 0, 0, 1, 127, -127];
        let m = [FixedMultiplier::from_real(0.5), FixedMultiplier::from_real(0.5), unit_multiplier()];
        let p = ConvParams {
            window: Window::plan(OP, WindowSpec::new(Padding::Valid, 1, 1, 1, 1), 1, 1).unwrap(),
            input_offset: 0,
            output_offset: 0,
            multipliers: &m,
            activation: ActivationRange { min: -128, max: 127 },
        };
        let mut out = [0_i8; 3];
        conv_2d(&p, Shape4::new(1, 1, 1, 2), &input, Shape4::new(3, 1, 1, 2), &filter, None, Shape4::new(1, 1, 1, 3), &mut out).unwrap();
        assert_eq!(out, [2, -2, 127]);
    }

    #[test]
    fn relu6_clamps_in_the_quantized_domain() {
        // Output scale 0.05, zp -128: ReLU6 range is [-128, round(6/0.05) - 128 = -8].
        // Inputs 1×1×1×1 value 100, weight 1, multiplier 1: 100 - 128 = -28 (inside);
        // with bias 200: 300 - 128 = 172 → clamped to -8.
        let mut storage = [FixedMultiplier::default(); 1];
        let out_q = QuantParams { scale: 0.05, zero_point: -128 };
        let p = ConvParams::new(
            WindowSpec::new(Padding::Valid, 1, 1, 1, 1),
            Shape4::new(1, 1, 1, 1),
            QuantParams { scale: 0.05, zero_point: 0 },
            &[1.0],
            out_q,
            FusedActivation::Relu6,
            &mut storage,
        )
        .unwrap();
        let mut out = [0_i8; 1];
        let s = Shape4::new(1, 1, 1, 1);
        conv_2d(&p, s, &[100], s, &[1], None, s, &mut out).unwrap();
        assert_eq!(out, [-28]);
        conv_2d(&p, s, &[100], s, &[1], Some(&[200]), s, &mut out).unwrap();
        assert_eq!(out, [-8]);
    }

    #[test]
    fn dilation_2_reads_every_other_pixel() {
        // Input 1×1×5×1 = [1..=5], kernel 1×3 ones, dilation 2, VALID: effective width 5,
        // one output = 1 + 3 + 5 = 9.
        let p = ConvParams {
            window: Window::plan(OP, WindowSpec::new(Padding::Valid, 1, 3, 1, 1).with_dilation(1, 2), 1, 5).unwrap(),
            input_offset: 0,
            output_offset: 0,
            multipliers: &[FixedMultiplier { multiplier: 1 << 30, shift: 1 }],
            activation: ActivationRange { min: -128, max: 127 },
        };
        let mut out = [0_i8; 1];
        conv_2d(&p, Shape4::new(1, 1, 5, 1), &[1, 2, 3, 4, 5], Shape4::new(1, 1, 3, 1), &[1, 1, 1], None, Shape4::new(1, 1, 1, 1), &mut out)
            .unwrap();
        assert_eq!(out, [9]);
    }

    #[test]
    fn wrong_sizes_are_errors_not_panics() {
        let m = [unit_multiplier()];
        let p = ConvParams {
            window: Window::plan(OP, WindowSpec::new(Padding::Valid, 1, 1, 1, 1), 1, 1).unwrap(),
            input_offset: 0,
            output_offset: 0,
            multipliers: &m,
            activation: ActivationRange { min: -128, max: 127 },
        };
        let s = Shape4::new(1, 1, 1, 1);
        let mut out = [0_i8; 1];
        let e = conv_2d(&p, s, &[1, 2], s, &[1], None, s, &mut out).unwrap_err();
        assert_eq!(e, KernelError::SizeMismatch { op: OP, field: "input", expected: 1, got: 2 });
        let e = conv_2d(&p, s, &[1], s, &[1], Some(&[1, 2]), s, &mut out).unwrap_err();
        assert!(matches!(e, KernelError::SizeMismatch { field: "bias", .. }));
    }
}
