//! The 3×3 depthwise conv built for flash (`stream::depthwise_row_compact`): stride 1, no
//! dilation, depth multiplier 1, any depth at run time, one channel at a time over the whole
//! row, each input column read once. Column `ix` of the three tap rows gives the three column
//! sums `q_fx(ix) = Σ_fy (x[fy][ix] + off) · w[fy][fx]`, and output `ox` is
//! `bias + q0(ix0) + q1(ix0 + 1) + q2(ix0 + 2)` (`ix0 = ox - pad_left`): two running partial
//! sums carry the window along the row. A tap outside the image is skipped, as in TFLite's
//! reference loop: a column outside contributes no sums, a tap row outside has zero weights.
//! The input offset is added once per column sum (`off · Σ_fy w`), exact in wrapping i32.

use super::general::DepthwiseParams;
use crate::quant::LaneRequant;
use crate::shape::{Shape4, valid_taps};

/// Whether [`depthwise_3x3_by_channel`] computes this window.
pub(crate) fn takes(p: &DepthwiseParams<'_>) -> bool {
    let w = &p.window;
    w.kernel_h == 3 && w.kernel_w == 3 && w.stride_h == 1 && w.stride_w == 1 && w.dilation_h == 1 && w.dilation_w == 1 && p.depth_multiplier == 1
}

/// Output row 0 of `p` ([`takes`] holds; the window placed on these rows) over the single image
/// `s` (`s.n == 1`) into `out` (`out_w · c` bytes); sizes are checked by the caller.
pub(crate) fn depthwise_3x3_by_channel(p: &DepthwiseParams<'_>, s: Shape4, input: &[i8], filter: &[i8], bias: Option<&[i32]>, out: &mut [i8]) {
    let (w, c_n) = (&p.window, s.c);
    let row_len = s.w * c_n;
    let iy0 = -(w.pad_top as isize);
    let (fy0, fy1) = valid_taps(iy0, 3, 1, s.h);
    // Tap row fy's input row; a row outside the image reads the first valid one with zero
    // weights. All three are `len` long (0 if no tap row is inside: then only the bias is
    // left), so one index check covers them.
    let len = if fy0 < fy1 { row_len } else { 0 };
    let start = |fy: usize| (iy0 + fy as isize) as usize * row_len;
    let first = if fy0 < fy1 { start(fy0) } else { 0 };
    let rows: [&[i8]; 3] = core::array::from_fn(|fy| &input[if (fy0..fy1).contains(&fy) { start(fy) } else { first }..][..len]);
    for c in 0..c_n {
        let wt: [[i32; 3]; 3] = core::array::from_fn(|fy| core::array::from_fn(|fx| if (fy0..fy1).contains(&fy) { filter[(3 * fy + fx) * c_n + c] as i32 } else { 0 }));
        let k: [i32; 3] = core::array::from_fn(|fx| p.input_offset.wrapping_mul(wt[0][fx] + wt[1][fx] + wt[2][fx]));
        let b = bias.map_or(0, |b| b[c]);
        let lane = LaneRequant::new(p.multipliers[c], p.output_offset, p.activation);
        let mut outs = out[c..].iter_mut().step_by(c_n).take(w.out_w);
        // Index of column ix = t - pad_left in a row (wrapping below 0: then past every row).
        let mut i = c.wrapping_sub(w.pad_left * c_n);
        let (mut pend0, mut pend1) = (0_i32, 0_i32);
        for t in 0..w.out_w + 2 {
            let mut q = [0_i32; 3];
            if i < len {
                let x: [i32; 3] = core::array::from_fn(|fy| rows[fy][i] as i32);
                for (fx, q) in q.iter_mut().enumerate() {
                    *q = k[fx].wrapping_add(x[0] * wt[0][fx]).wrapping_add(x[1] * wt[1][fx]).wrapping_add(x[2] * wt[2][fx]);
                }
            }
            if t >= 2
                && let Some(o) = outs.next()
            {
                *o = lane.apply(b.wrapping_add(pend1).wrapping_add(q[2]));
            }
            pend1 = pend0.wrapping_add(q[1]);
            pend0 = q[0];
            i = i.wrapping_add(c_n);
        }
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use std::vec;
    use std::vec::Vec;

    use super::*;
    use crate::quant::{FixedMultiplier, FusedActivation, QuantParams};
    use crate::shape::{Padding, WindowSpec};
    use crate::test_bytes::bytes;

    /// Equals the general kernel (TFLite's reference loop) on every output row of small images,
    /// SAME and VALID padding (so rows with one, two and three tap rows, and both border
    /// columns), depths with and without a specialisation, both requantization forms.
    #[test]
    fn equals_the_general_kernel_on_every_row() {
        for (k, &(h, wd, c)) in [(4, 5, 3), (3, 6, 8), (5, 4, 5), (1, 3, 16), (2, 1, 4)].iter().enumerate() {
            let s = Shape4::new(1, h, wd, c);
            let x = bytes(k as u32 + 3, s.len());
            let filter = bytes(k as u32 + 91, 9 * c);
            let bias: Vec<i32> = (0..c).map(|i| i as i32 * 97 - 400).collect();
            for padding in [Padding::Same, Padding::Valid] {
                for (act, zp) in [(FusedActivation::Relu, -128), (FusedActivation::None, 7)] {
                    let scales: Vec<f32> = (0..c).map(|i| 0.003 + i as f32 * 2e-4).collect();
                    let mut m = vec![FixedMultiplier::default(); c];
                    let (qi, qo) = (QuantParams { scale: 0.05, zero_point: -5 }, QuantParams { scale: 0.04, zero_point: zp });
                    let Ok(p) = DepthwiseParams::new(WindowSpec::new(padding, 3, 3, 1, 1), 1, s, qi, &scales, qo, act, &mut m) else { continue };
                    assert!(takes(&p));
                    let w = p.window;
                    if w.out_h == 0 || w.out_w == 0 {
                        continue;
                    }
                    let mut want = vec![0_i8; w.out_h * w.out_w * c];
                    super::super::general::depthwise_rows(&p, s, &x, &filter, Some(&bias), c, 0..w.out_h, &mut want);
                    for (r, want) in want.chunks_exact(w.out_w * c).enumerate() {
                        // The row stage's view: the window moved onto the rows output row r reads.
                        let iy = r as isize - w.pad_top as isize;
                        let (lo, hi) = (iy.max(0) as usize, ((iy + 3) as usize).min(h));
                        let mut shifted = p;
                        shifted.window.pad_top = (lo as isize - iy) as usize;
                        shifted.window.out_h = 1;
                        let sub = Shape4::new(1, hi - lo, wd, c);
                        let mut got = vec![0x55_i8; w.out_w * c];
                        depthwise_3x3_by_channel(&shifted, sub, &x[lo * wd * c..hi * wd * c], &filter, Some(&bias), &mut got);
                        assert_eq!(&got[..], want, "{h}×{wd}×{c} {padding:?} {act:?} row {r}");
                    }
                }
            }
        }
    }
}
