//! Fast path of DEPTHWISE_CONV_2D for 3×3, stride 1, dilation 1, depth multiplier 1 — the
//! depthwise layer of every Nano-U block.
//!
//! Same arithmetic as the general kernel. With the channel count `C` known at compile time
//! the 9 taps unroll into vector multiply-adds over channels. Interior pixels (all taps
//! inside the image) use the input offset folded into the bias; border pixels add the
//! offset per tap, because TFLite skips padded taps rather than reading them.

use core::ops::Range;

use crate::depthwise_conv::DepthwiseParams;
use crate::quant::ChannelRequant;
use crate::shape::{Shape4, valid_taps};

/// Interior output pixels computed together. Their products `x · w` (both int8, offset
/// folded into the bias) are at most 128·127 in magnitude, so they are formed in i16.
const PIXELS: usize = 4;

/// Runs the 3×3 depthwise conv if `c` has a specialisation; returns `false` otherwise.
pub(crate) fn try_depthwise_3x3(p: &DepthwiseParams<'_>, s: Shape4, input: &[i8], filter: &[i8], bias: Option<&[i32]>, rows: Range<usize>, output: &mut [i8]) -> bool {
    match s.c {
        1 => depthwise_3x3::<1>(p, s, input, filter, bias, rows, output),
        2 => depthwise_3x3::<2>(p, s, input, filter, bias, rows, output),
        3 => depthwise_3x3::<3>(p, s, input, filter, bias, rows, output),
        4 => depthwise_3x3::<4>(p, s, input, filter, bias, rows, output),
        8 => depthwise_3x3::<8>(p, s, input, filter, bias, rows, output),
        16 => depthwise_3x3::<16>(p, s, input, filter, bias, rows, output),
        32 => depthwise_3x3::<32>(p, s, input, filter, bias, rows, output),
        _ => return false,
    }
    true
}

crate::cpu::dispatch_avx2! {
    /// The 3×3 kernel for exactly `C` channels (any `C`; the stream stages call it directly).
    pub(crate) fn depthwise_3x3<const C: usize>(p: &DepthwiseParams<'_>, s: Shape4, input: &[i8], filter: &[i8], bias: Option<&[i32]>, rows: Range<usize>, output: &mut [i8]) => depthwise_3x3_impl;
}

#[inline(always)]
fn depthwise_3x3_impl<const C: usize>(p: &DepthwiseParams<'_>, s: Shape4, input: &[i8], filter: &[i8], bias: Option<&[i32]>, rows: Range<usize>, output: &mut [i8]) {
    // i16 weights: products of two i16-range values let SSE2 use 16-bit multiplies.
    let mut w = [[0_i16; C]; 9];
    let mut bias_c = [0_i32; C];
    let mut folded_bias = [0_i32; C];
    for c in 0..C {
        let mut sum = 0_i32;
        for (t, wt) in w.iter_mut().enumerate() {
            wt[c] = filter[t * C + c] as i16;
            sum += wt[c] as i32;
        }
        bias_c[c] = bias.map_or(0, |b| b[c]);
        folded_bias[c] = bias_c[c].wrapping_add(p.input_offset.wrapping_mul(sum));
    }
    let requant = ChannelRequant::<C>::new(p.multipliers, p.output_offset, p.activation);
    let win = &p.window;
    let row_len = s.w * C;
    let out_row_len = win.out_w * C;
    let mut out_rows = output.chunks_exact_mut(out_row_len);
    // Output columns whose 3 taps all lie inside the input.
    let x_lo = win.pad_left.min(win.out_w);
    let x_hi = (s.w + win.pad_left).saturating_sub(2).clamp(x_lo, win.out_w);
    for r in rows {
        let (b, oy) = (r / win.out_h, r % win.out_h);
        {
            let iy0 = oy as isize - win.pad_top as isize;
            let (fy0, fy1) = valid_taps(iy0, 3, 1, s.h);
            let out_row = out_rows.next().unwrap_or_default();
            let full_rows = fy0 == 0 && fy1 == 3;
            let mut ox = 0;
            while ox < win.out_w {
                if full_rows && ox >= x_lo && ox + PIXELS <= x_hi {
                    // PIXELS interior pixels: one contiguous input run per tap.
                    let mut acc = [folded_bias; PIXELS];
                    let base = s.offset(b, iy0 as usize, ox - win.pad_left, 0);
                    for ty in 0..3 {
                        let run = &input[base + ty * row_len..][..(PIXELS + 2) * C];
                        for tx in 0..3 {
                            let wt = &w[ty * 3 + tx];
                            for (px, a) in acc.iter_mut().enumerate() {
                                let x = &run[(px + tx) * C..][..C];
                                for c in 0..C {
                                    a[c] = a[c].wrapping_add((x[c] as i16 * wt[c]) as i32);
                                }
                            }
                        }
                    }
                    for (px, a) in acc.iter().enumerate() {
                        requant.apply(a, &mut out_row[(ox + px) * C..][..C]);
                    }
                    ox += PIXELS;
                    continue;
                }
                let ix0 = ox as isize - win.pad_left as isize;
                let (fx0, fx1) = valid_taps(ix0, 3, 1, s.w);
                let mut acc;
                if full_rows && fx0 == 0 && fx1 == 3 {
                    acc = folded_bias;
                    let base = s.offset(b, iy0 as usize, ix0 as usize, 0);
                    for ty in 0..3 {
                        let px = &input[base + ty * row_len..][..3 * C];
                        for tx in 0..3 {
                            let wt = &w[ty * 3 + tx];
                            let x = &px[tx * C..][..C];
                            for c in 0..C {
                                acc[c] = acc[c].wrapping_add((x[c] as i16 * wt[c]) as i32);
                            }
                        }
                    }
                } else {
                    acc = bias_c;
                    for ty in fy0..fy1 {
                        let iy = (iy0 + ty as isize) as usize;
                        for tx in fx0..fx1 {
                            let ix = (ix0 + tx as isize) as usize;
                            let x = &input[s.offset(b, iy, ix, 0)..][..C];
                            let wt = &w[ty * 3 + tx];
                            for c in 0..C {
                                acc[c] = acc[c].wrapping_add((x[c] as i32 + p.input_offset) * wt[c] as i32);
                            }
                        }
                    }
                }
                requant.apply(&acc, &mut out_row[ox * C..][..C]);
                ox += 1;
            }
        }
    }
}
