//! The 3×3 depthwise conv built for flash (`stream::depthwise_row_compact`): stride 1, no
//! dilation, depth multiplier 1, any depth at run time, one channel at a time over the whole
//! row. Per row and channel the nine weights, the channel's requantization ([`LaneRequant`])
//! and, for pixels whose taps are all inside the image, the bias with the input offset folded
//! in (`Σ (x + off)·w = Σ x·w + off·Σ w` over the row's valid tap rows, exact in wrapping i32)
//! are set up once. Border pixels skip the outside taps and add the offset per tap, as TFLite's
//! reference loop does.

use super::general::DepthwiseParams;
use crate::quant::LaneRequant;
use crate::shape::{Shape4, valid_taps};

/// Whether [`depthwise_3x3_by_channel`] computes this window.
pub(crate) fn takes(p: &DepthwiseParams<'_>) -> bool {
    let w = &p.window;
    w.kernel_h == 3 && w.kernel_w == 3 && w.stride_h == 1 && w.stride_w == 1 && w.dilation_h == 1 && w.dilation_w == 1 && p.depth_multiplier == 1
}

/// Output row 0 of `p` ([`takes`] holds, `out_h` counted from the window's placement) over the
/// single image `s` (`s.n == 1`) into `out` (`out_w · c` bytes); sizes are checked by the caller.
pub(crate) fn depthwise_3x3_by_channel(p: &DepthwiseParams<'_>, s: Shape4, input: &[i8], filter: &[i8], bias: Option<&[i32]>, out: &mut [i8]) {
    let (w, c_n) = (&p.window, s.c);
    let row_len = s.w * c_n;
    let iy0 = -(w.pad_top as isize);
    let (fy0, fy1) = valid_taps(iy0, 3, 1, s.h);
    for c in 0..c_n {
        let wt: [i32; 9] = core::array::from_fn(|t| filter[t * c_n + c] as i32);
        let b = bias.map_or(0, |b| b[c]);
        let valid_sum = (fy0..fy1).fold(0_i32, |a, fy| a.wrapping_add(wt[3 * fy] + wt[3 * fy + 1] + wt[3 * fy + 2]));
        let folded = b.wrapping_add(p.input_offset.wrapping_mul(valid_sum));
        let lane = LaneRequant::new(p.multipliers[c], p.output_offset, p.activation);
        for (ox, o) in out[c..].iter_mut().step_by(c_n).enumerate().take(w.out_w) {
            let ix0 = ox as isize - w.pad_left as isize;
            let (fx0, fx1) = valid_taps(ix0, 3, 1, s.w);
            let mut acc;
            if fx0 == 0 && fx1 == 3 {
                acc = folded;
                let at = ix0 as usize * c_n + c;
                for fy in fy0..fy1 {
                    let x = &input[(iy0 + fy as isize) as usize * row_len + at..];
                    acc = acc.wrapping_add(x[0] as i32 * wt[3 * fy] + x[c_n] as i32 * wt[3 * fy + 1] + x[2 * c_n] as i32 * wt[3 * fy + 2]);
                }
            } else {
                acc = b;
                for fy in fy0..fy1 {
                    let row = (iy0 + fy as isize) as usize * row_len;
                    for fx in fx0..fx1 {
                        let x = input[row + (ix0 + fx as isize) as usize * c_n + c] as i32;
                        acc = acc.wrapping_add((x + p.input_offset) * wt[3 * fy + fx]);
                    }
                }
            }
            *o = lane.apply(acc);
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
