//! DEPTHWISE_CONV_2D, as TFLite's `reference_integer_ops::DepthwiseConvPerChannel`.
//!
//! Filter layout `[1, kernel_h, kernel_w, out_c]` with `out_c = in_c · depth_multiplier`;
//! output channel `ic · depth_multiplier + m` reads input channel `ic`. Per-channel weights
//! are quantized along dimension 3.
//!
//! [`depthwise_conv_2d`] checks the sizes; `depthwise_rows` picks the kernel: the general loop
//! (`general.rs`) or, for 3×3 stride-1 windows, the fast path `fast_3x3.rs`, which builds on it.

#[cfg(feature = "fast-paths")]
pub(crate) mod fast_3x3;
#[cfg(feature = "fast-paths")]
pub mod dsp_3x3;
#[cfg(all(feature = "fast-paths", target_arch = "riscv32"))]
mod rv32_slide;
pub(crate) mod by_channel_3x3;
mod general;

pub use general::DepthwiseParams;
pub(crate) use general::{OP, depthwise_rows as depthwise_rows_general};

use crate::conv::check_conv_sizes;
use crate::error::{KernelError, check_size};
use crate::shape::Shape4;

/// DEPTHWISE_CONV_2D over NHWC `input` with a `[1, kh, kw, out_c]` filter.
#[allow(clippy::too_many_arguments)]
pub fn depthwise_conv_2d(
    p: &DepthwiseParams<'_>,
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
    check_size(OP, "filter.n", 1, filter_shape.n)?;
    check_size(OP, "filter.c", output_shape.c, filter_shape.c)?;
    check_size(OP, "output.c", input_shape.c * p.depth_multiplier, output_shape.c)?;
    if output.is_empty() {
        return Ok(());
    }
    depthwise_rows(p, input_shape, input, filter, bias, output_shape.c, 0..input_shape.n * w.out_h, output);
    Ok(())
}

/// Computes the output rows `rows` (indices into the flattened `n · out_h` rows) into
/// `output`, which holds exactly those rows. Sizes are checked by the callers.
#[allow(clippy::too_many_arguments)]
pub(crate) fn depthwise_rows(
    p: &DepthwiseParams<'_>,
    input_shape: Shape4,
    input: &[i8],
    filter: &[i8],
    bias: Option<&[i32]>,
    out_c: usize,
    rows: core::ops::Range<usize>,
    output: &mut [i8],
) {
    #[cfg(feature = "fast-paths")]
    {
        let w = &p.window;
        if w.kernel_h == 3 && w.kernel_w == 3 && w.stride_h == 1 && w.stride_w == 1 && w.dilation_h == 1 && w.dilation_w == 1
            && p.depth_multiplier == 1 && fast_3x3::try_depthwise_3x3(p, input_shape, input, filter, bias, rows.clone(), output) {
            return;
        }
    }
    general::depthwise_rows(p, input_shape, input, filter, bias, out_c, rows, output);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quant::{ActivationRange, FixedMultiplier, FusedActivation, QuantParams};
    use crate::shape::{Padding, Window, WindowSpec};

    const FULL: ActivationRange = ActivationRange { min: -128, max: 127 };
    const ONE: FixedMultiplier = FixedMultiplier { multiplier: 1 << 30, shift: 1 };

    #[test]
    fn same_3x3_per_channel_on_corner_pixels() {
        // Input 1×2×2×2, channel 0 = [1, 2, 3, 4], channel 1 = [10, 20, 30, 40] (zp 0).
        // Filter 3×3 per channel: channel 0 all ones; channel 1 has only the centre tap = 2.
        // SAME pads 1 on each side, so every output of ch0 sums all 4 inputs = 10, and ch1
        // is 2 × the pixel itself: [20, 40, 60, 80].
        let input = [1_i8, 10, 2, 20, 3, 30, 4, 40];
        let mut filter = [0_i8; 18];
        for t in 0..9 {
            filter[t * 2] = 1;
        }
        filter[4 * 2 + 1] = 2;
        let p = DepthwiseParams {
            window: Window::plan(OP, WindowSpec::new(Padding::Same, 3, 3, 1, 1), 2, 2).unwrap(),
            depth_multiplier: 1,
            input_offset: 0,
            output_offset: 0,
            multipliers: &[ONE, ONE],
            activation: FULL,
        };
        let mut out = [0_i8; 8];
        let s = Shape4::new(1, 2, 2, 2);
        depthwise_conv_2d(&p, s, &input, Shape4::new(1, 3, 3, 2), &filter, None, s, &mut out).unwrap();
        assert_eq!(out, [10, 20, 10, 40, 10, 60, 10, 80]);
    }

    #[test]
    fn depth_multiplier_maps_output_channel_to_input_channel() {
        // 1×1 kernel, in_c 2, multiplier 2 → out_c 4: out[ic*2+m] = x[ic] * w[ic*2+m].
        // x = [3, -4] with zp 1 (offset -1 → 2, -5); w = [1, 2, 3, 4]
        // → [2, 4, -15, -20], bias [0, 1, 0, 0] → [2, 5, -15, -20]; output zp 10.
        let mut storage = [FixedMultiplier::default(); 4];
        let p = DepthwiseParams::new(
            WindowSpec::new(Padding::Valid, 1, 1, 1, 1),
            2,
            Shape4::new(1, 1, 1, 2),
            QuantParams { scale: 0.25, zero_point: 1 },
            &[4.0],
            QuantParams { scale: 1.0, zero_point: 10 },
            FusedActivation::None,
            &mut storage,
        )
        .unwrap();
        let mut out = [0_i8; 4];
        depthwise_conv_2d(&p, Shape4::new(1, 1, 1, 2), &[3, -4], Shape4::new(1, 1, 1, 4), &[1, 2, 3, 4], Some(&[0, 1, 0, 0]), Shape4::new(1, 1, 1, 4), &mut out)
            .unwrap();
        assert_eq!(out, [12, 15, -5, -10]);
    }

    #[test]
    fn relu_clamps_negative_accumulators_to_the_zero_point() {
        // out zp -5, ReLU → min -5. x = -3 (zp 0), w = 1 → -3 - 5 = -8 → clamped to -5.
        let p = DepthwiseParams {
            window: Window::plan(OP, WindowSpec::new(Padding::Valid, 1, 1, 1, 1), 1, 1).unwrap(),
            depth_multiplier: 1,
            input_offset: 0,
            output_offset: -5,
            multipliers: &[ONE],
            activation: ActivationRange::int8(FusedActivation::Relu, QuantParams { scale: 1.0, zero_point: -5 }),
        };
        let s = Shape4::new(1, 1, 1, 1);
        let mut out = [0_i8; 1];
        depthwise_conv_2d(&p, s, &[-3], s, &[1], None, s, &mut out).unwrap();
        assert_eq!(out, [-5]);
    }

    #[test]
    fn many_channels_cross_the_accumulator_block() {
        // 70 channels > CHANNEL_BLOCK: channel c has input c - 35 and weight 1, so the
        // output is the input.
        let c = 70;
        let input: [i8; 70] = core::array::from_fn(|i| i as i8 - 35);
        let filter = [1_i8; 70];
        let m = [ONE; 70];
        let p = DepthwiseParams {
            window: Window::plan(OP, WindowSpec::new(Padding::Valid, 1, 1, 1, 1), 1, 1).unwrap(),
            depth_multiplier: 1,
            input_offset: 0,
            output_offset: 0,
            multipliers: &m,
            activation: FULL,
        };
        let mut out = [0_i8; 70];
        let s = Shape4::new(1, 1, 1, c);
        depthwise_conv_2d(&p, s, &input, s, &filter, None, s, &mut out).unwrap();
        assert_eq!(out, input);
    }
}
