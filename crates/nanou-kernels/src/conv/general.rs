//! The general CONV_2D kernel, TFLite's `reference_integer_ops::ConvPerChannel` loop, with the
//! parameters (TFLite's Prepare) and per-accumulator arithmetic the fast paths share.

use crate::error::KernelError;
use crate::quant::{ActivationRange, FixedMultiplier, FusedActivation, QuantParams, per_channel_multipliers};
use crate::shape::{Shape4, Window, WindowSpec, valid_taps};

pub(crate) const OP: &str = "CONV_2D";

/// Precomputed CONV_2D parameters (TFLite's `ConvParams` + per-channel data).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConvParams<'a> {
    /// Geometry placed on the input (output size, leading padding).
    pub window: Window,
    /// `-input_zero_point`.
    pub input_offset: i32,
    /// `output_zero_point`.
    pub output_offset: i32,
    /// One requantization multiplier per output channel.
    pub multipliers: &'a [FixedMultiplier],
    /// Fused activation bounds.
    pub activation: ActivationRange,
}

impl<'a> ConvParams<'a> {
    /// Computes the parameters as TFLite's Prepare does. `storage` (one entry per output
    /// channel) receives the multipliers `s_in · s_w[c] / s_out`; `filter_scales` holds one
    /// scale (per-tensor) or one per output channel.
    pub fn new(
        spec: WindowSpec,
        input_shape: Shape4,
        input: QuantParams,
        filter_scales: &[f32],
        output: QuantParams,
        activation: FusedActivation,
        storage: &'a mut [FixedMultiplier],
    ) -> Result<Self, KernelError> {
        let window = Window::plan(OP, spec, input_shape.h, input_shape.w)?;
        channel_multipliers(OP, input, filter_scales, output, storage)?;
        Ok(Self {
            window,
            input_offset: -input.zero_point,
            output_offset: output.zero_point,
            multipliers: storage,
            activation: ActivationRange::int8(activation, output),
        })
    }
}

/// Fills `storage` with one multiplier `s_in · s_w[c] / s_out` per output channel, from one
/// filter scale (per-tensor) or one per channel: the per-channel part of a filter op's Prepare.
pub(crate) fn channel_multipliers(op: &'static str, input: QuantParams, filter_scales: &[f32], output: QuantParams, storage: &mut [FixedMultiplier]) -> Result<(), KernelError> {
    if per_channel_multipliers(input.scale, filter_scales, output.scale, storage) {
        return Ok(());
    }
    Err(KernelError::SizeMismatch { op, field: "filter_scales", expected: storage.len(), got: filter_scales.len() })
}

/// `Σ (x + offset) · w` over two equally long runs; written as a zipped iterator so the
/// compiler vectorizes it without bounds checks.
#[inline(always)]
pub(crate) fn dot_with_offset(x: &[i8], w: &[i8], offset: i32) -> i32 {
    x.iter().zip(w).fold(0_i32, |acc, (&x, &w)| acc.wrapping_add((x as i32 + offset) * w as i32))
}

/// Bias, requantization, output offset and activation clamp for one accumulator.
#[inline(always)]
pub(crate) fn finish(acc: i32, bias: i32, m: FixedMultiplier, output_offset: i32, act: ActivationRange) -> i8 {
    let v = m.apply(acc.wrapping_add(bias)).wrapping_add(output_offset);
    act.clamp(v) as i8
}

/// Any window, stride and dilation; sizes are checked by [`super::conv_2d`].
#[allow(clippy::too_many_arguments)]
pub(super) fn convolve(p: &ConvParams<'_>, input_shape: Shape4, input: &[i8], filter_shape: Shape4, filter: &[i8], bias: Option<&[i32]>, output_shape: Shape4, output: &mut [i8]) {
    let w = &p.window;
    let in_c = input_shape.c;
    let filter_len = filter_shape.h * filter_shape.w * in_c;
    let mut out_px = output.chunks_exact_mut(output_shape.c);
    for b in 0..input_shape.n {
        for oy in 0..w.out_h {
            let iy0 = (oy * w.stride_h) as isize - w.pad_top as isize;
            let (fy0, fy1) = valid_taps(iy0, w.kernel_h, w.dilation_h, input_shape.h);
            for ox in 0..w.out_w {
                let ix0 = (ox * w.stride_w) as isize - w.pad_left as isize;
                let (fx0, fx1) = valid_taps(ix0, w.kernel_w, w.dilation_w, input_shape.w);
                let out = out_px.next().unwrap_or_default();
                for (oc, (o, f)) in out.iter_mut().zip(filter.chunks_exact(filter_len)).enumerate() {
                    let mut acc = 0_i32;
                    for fy in fy0..fy1 {
                        let iy = (iy0 + (fy * w.dilation_h) as isize) as usize;
                        let f_row = &f[fy * w.kernel_w * in_c..][..w.kernel_w * in_c];
                        if w.dilation_w == 1 {
                            // Dense rows: the valid taps form one contiguous run of pixels.
                            let ix = (ix0 + fx0 as isize) as usize;
                            let run = (fx1 - fx0) * in_c;
                            let x = &input[input_shape.offset(b, iy, ix, 0)..][..run];
                            acc = acc.wrapping_add(dot_with_offset(x, &f_row[fx0 * in_c..][..run], p.input_offset));
                        } else {
                            for fx in fx0..fx1 {
                                let ix = (ix0 + (fx * w.dilation_w) as isize) as usize;
                                let x = &input[input_shape.offset(b, iy, ix, 0)..][..in_c];
                                acc = acc.wrapping_add(dot_with_offset(x, &f_row[fx * in_c..][..in_c], p.input_offset));
                            }
                        }
                    }
                    let bias = bias.map_or(0, |b| b[oc]);
                    *o = finish(acc, bias, p.multipliers[oc], p.output_offset, p.activation);
                }
            }
        }
    }
}
