//! The general DEPTHWISE_CONV_2D kernel, TFLite's `reference_integer_ops::DepthwiseConvPerChannel`
//! loop, with its parameters (TFLite's Prepare), which the fast path shares.

use crate::conv::{channel_multipliers, finish};
use crate::error::{KernelError, invalid};
use crate::quant::{ActivationRange, FixedMultiplier, FusedActivation, QuantParams};
use crate::shape::{Shape4, Window, WindowSpec, valid_taps};

pub(crate) const OP: &str = "DEPTHWISE_CONV_2D";

/// Precomputed DEPTHWISE_CONV_2D parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DepthwiseParams<'a> {
    /// Geometry placed on the input.
    pub window: Window,
    /// Output channels per input channel.
    pub depth_multiplier: usize,
    /// `-input_zero_point`.
    pub input_offset: i32,
    /// `output_zero_point`.
    pub output_offset: i32,
    /// One requantization multiplier per output channel.
    pub multipliers: &'a [FixedMultiplier],
    /// Fused activation bounds.
    pub activation: ActivationRange,
}

impl<'a> DepthwiseParams<'a> {
    /// Computes the parameters as TFLite's Prepare does; `storage` receives one multiplier
    /// per output channel (`s_in · s_w[c] / s_out`).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        spec: WindowSpec,
        depth_multiplier: usize,
        input_shape: Shape4,
        input: QuantParams,
        filter_scales: &[f32],
        output: QuantParams,
        activation: FusedActivation,
        storage: &'a mut [FixedMultiplier],
    ) -> Result<Self, KernelError> {
        if depth_multiplier == 0 {
            return Err(invalid(OP, "depth_multiplier", "must be at least 1"));
        }
        let window = Window::plan(OP, spec, input_shape.h, input_shape.w)?;
        channel_multipliers(OP, input, filter_scales, output, storage)?;
        Ok(Self {
            window,
            depth_multiplier,
            input_offset: -input.zero_point,
            output_offset: output.zero_point,
            multipliers: storage,
            activation: ActivationRange::int8(activation, output),
        })
    }
}

/// Output channels accumulated together: the per-pixel accumulators live on the stack.
const CHANNEL_BLOCK: usize = 64;

/// [`super::depthwise_rows`] for any window, stride, dilation and depth multiplier (also what
/// the stream stages built for flash call directly, `stream::compact`).
#[allow(clippy::too_many_arguments)]
pub(crate) fn depthwise_rows(p: &DepthwiseParams<'_>, input_shape: Shape4, input: &[i8], filter: &[i8], bias: Option<&[i32]>, out_c: usize, rows: core::ops::Range<usize>, output: &mut [i8]) {
    let w = &p.window;
    let mult = p.depth_multiplier;
    let mut out_px = output.chunks_exact_mut(out_c);
    for r in rows {
        let (b, oy) = (r / w.out_h, r % w.out_h);
        {
            let iy0 = (oy * w.stride_h) as isize - w.pad_top as isize;
            let (fy0, fy1) = valid_taps(iy0, w.kernel_h, w.dilation_h, input_shape.h);
            for ox in 0..w.out_w {
                let ix0 = (ox * w.stride_w) as isize - w.pad_left as isize;
                let (fx0, fx1) = valid_taps(ix0, w.kernel_w, w.dilation_w, input_shape.w);
                let out = out_px.next().unwrap_or_default();
                for c0 in (0..out_c).step_by(CHANNEL_BLOCK) {
                    let len = CHANNEL_BLOCK.min(out_c - c0);
                    let mut acc = [0_i32; CHANNEL_BLOCK];
                    let acc = &mut acc[..len];
                    for fy in fy0..fy1 {
                        let iy = (iy0 + (fy * w.dilation_h) as isize) as usize;
                        for fx in fx0..fx1 {
                            let ix = (ix0 + (fx * w.dilation_w) as isize) as usize;
                            let f = &filter[(fy * w.kernel_w + fx) * out_c + c0..][..len];
                            let px = input_shape.offset(b, iy, ix, 0);
                            if mult == 1 {
                                // Channel-aligned: a plain multiply-accumulate over the block.
                                let x = &input[px + c0..][..len];
                                for ((a, &x), &f) in acc.iter_mut().zip(x).zip(f) {
                                    *a = a.wrapping_add((x as i32 + p.input_offset) * f as i32);
                                }
                            } else {
                                let x = &input[px..][..input_shape.c];
                                for (j, (a, &f)) in acc.iter_mut().zip(f).enumerate() {
                                    let xv = x[(c0 + j) / mult] as i32 + p.input_offset;
                                    *a = a.wrapping_add(xv * f as i32);
                                }
                            }
                        }
                    }
                    for (j, (o, &a)) in out[c0..c0 + len].iter_mut().zip(acc.iter()).enumerate() {
                        let oc = c0 + j;
                        *o = finish(a, bias.map_or(0, |b| b[oc]), p.multipliers[oc], p.output_offset, p.activation);
                    }
                }
            }
        }
    }
}
