//! The pointwise conv built for flash (`stream::pointwise_row_compact`): both depths at run
//! time, one output channel at a time over the whole row. The channel's requantization
//! ([`LaneRequant`]) and its bias with the input offset folded in
//! (`Σ (x + off)·w = Σ x·w + off·Σ w`, exact in wrapping i32) are set up once per row and
//! channel, in registers: no per-depth instance and no table on the stack.

use super::general::ConvParams;
use crate::quant::LaneRequant;

/// 1×1 stride-1 conv of `input` (pixels × `in_c`, `in_c > 0`) into `output` (pixels × `out_c`);
/// sizes are checked by the caller.
pub(crate) fn pointwise_by_channel(p: &ConvParams<'_>, in_c: usize, out_c: usize, input: &[i8], filter: &[i8], bias: Option<&[i32]>, output: &mut [i8]) {
    pointwise_by_channel_as::<PAIRS>(p, in_c, out_c, input, filter, bias, output);
}

/// Whether input depths divisible by 4 take dot products of 16-bit lane pairs
/// ([`crate::dual16`]: SXTB16 and SMLAD, two multiply-accumulates an instruction, with the Arm
/// DSP extension; elsewhere the plain loop is shorter). The lane helpers come with `fast-paths`.
const PAIRS: bool = cfg!(all(nanou_dsp, feature = "fast-paths"));

/// Deepest input (in words of four channels) the lane pairs take: the channel's packed
/// weights live on the stack.
const MAX_WORDS: usize = 16;

/// [`pointwise_by_channel`], with the lane pairs where `PAIRS` and the depth allows (a
/// parameter so that the host tests run both forms).
fn pointwise_by_channel_as<const PAIRS: bool>(p: &ConvParams<'_>, in_c: usize, out_c: usize, input: &[i8], filter: &[i8], bias: Option<&[i32]>, output: &mut [i8]) {
    #[cfg_attr(not(feature = "fast-paths"), allow(unused_variables))]
    let pairs = PAIRS && in_c.is_multiple_of(4) && in_c <= 4 * MAX_WORDS;
    for (oc, w) in filter.chunks_exact(in_c).enumerate().take(out_c) {
        let sum = w.iter().fold(0_i32, |s, &v| s.wrapping_add(v as i32));
        let folded = bias.map_or(0, |b| b[oc]).wrapping_add(p.input_offset.wrapping_mul(sum));
        let lane = LaneRequant::new(p.multipliers[oc], p.output_offset, p.activation);
        let pixels = input.chunks_exact(in_c).zip(output[oc..].iter_mut().step_by(out_c));
        #[cfg(feature = "fast-paths")]
        if pairs {
            use crate::dual16::{dot2, even_bytes, odd_bytes, word};
            // Even and odd bytes of each weight word, as the input words are split below.
            let mut wp = [(0_u32, 0_u32); MAX_WORDS];
            for (wp, w) in wp.iter_mut().zip(w.chunks_exact(4)) {
                let v = word(w);
                *wp = (even_bytes(v), odd_bytes(v));
            }
            let wp = &wp[..in_c / 4];
            for (x, o) in pixels {
                let acc = x.chunks_exact(4).zip(wp).fold(folded, |a, (x, &(we, wo))| {
                    let v = word(x);
                    dot2(dot2(a, even_bytes(v), we), odd_bytes(v), wo)
                });
                *o = lane.apply(acc);
            }
            continue;
        }
        for (x, o) in pixels {
            let acc = x.iter().zip(w).fold(folded, |a, (&x, &w)| a.wrapping_add(x as i32 * w as i32));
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
    use crate::conv::fast_1x1::pointwise_general;
    use crate::quant::{FixedMultiplier, FusedActivation, QuantParams};
    use crate::shape::{Padding, Shape4, WindowSpec};
    use crate::test_bytes::bytes;

    /// Equals the general kernel's dot product per output channel, in both forms (the lane
    /// pairs for depths divisible by 4 up to 64, else the plain loop), for depths with and
    /// without a specialisation, both requantization forms (ReLU at zero point -128 takes the
    /// floored one) and a left-shift multiplier.
    #[test]
    fn equals_the_general_dot_product() {
        let mut varied = 0;
        for (k, &(ci, co)) in [(3, 4), (16, 8), (5, 7), (1, 1), (24, 3), (8, 16), (64, 2), (68, 3)].iter().enumerate() {
            let pixels = 9;
            let x = bytes(k as u32 + 1, pixels * ci);
            let filter = bytes(k as u32 + 77, co * ci);
            let bias: Vec<i32> = (0..co).map(|c| c as i32 * 131 - 700).collect();
            for (act, zp, scale) in [(FusedActivation::Relu, -128, 0.002), (FusedActivation::None, 5, 0.002), (FusedActivation::Relu6, -128, 3.0)] {
                let scales: Vec<f32> = (0..co).map(|c| scale + c as f32 * 1e-4).collect();
                let mut m = vec![FixedMultiplier::default(); co];
                let qi = QuantParams { scale: 0.05, zero_point: -3 };
                let qo = QuantParams { scale: 0.04, zero_point: zp };
                let p = ConvParams::new(WindowSpec::new(Padding::Valid, 1, 1, 1, 1), Shape4::new(1, 1, pixels, ci), qi, &scales, qo, act, &mut m).unwrap();
                let (mut want, mut got) = (vec![0_i8; pixels * co], vec![0x55_i8; pixels * co]);
                pointwise_general(&p, ci, co, &x, &filter, Some(&bias), &mut want);
                pointwise_by_channel_as::<false>(&p, ci, co, &x, &filter, Some(&bias), &mut got);
                assert_eq!(got, want, "{ci}→{co} {act:?} zp {zp} scale {scale}");
                got.fill(0x55);
                pointwise_by_channel_as::<true>(&p, ci, co, &x, &filter, Some(&bias), &mut got);
                assert_eq!(got, want, "lane pairs, {ci}→{co} {act:?} zp {zp} scale {scale}");
                varied += want.iter().any(|&v| v != want[0]) as usize;
            }
        }
        assert!(varied >= 20, "only {varied} of 24 cases have non-constant outputs");
    }
}
