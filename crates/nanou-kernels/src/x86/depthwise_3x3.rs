//! x86-64: the interior of one output row of the 3×3 stride-1 depthwise conv, vectorized over
//! the row's bytes instead of pixel by pixel.
//!
//! Lane `j` of a flattened NHWC row is channel `j % C` of pixel `j / C`. A block of [`LANES`]
//! consecutive output bytes that starts at a multiple of `C` (and `C` divides [`LANES`]) has
//! channel `l % C` in lane `l`, so the weights, bias and requantization become fixed lane
//! patterns and every tap is one contiguous load: 32 int8 lanes per tap, whatever `C` is
//! (Nano-U's 4 and 8 channels fill only a quarter of a vector in the per-pixel form). The sums
//! and the byte-floored requantization are the portable kernel's, lane for lane.

use core::ops::Range;

use crate::quant::ChannelRequant;

/// Output bytes computed together: two 512-bit vectors of i32 accumulators.
const LANES: usize = 32;

/// The per-lane weights (per tap), folded bias and floored-form requantization parameters
/// ([`ChannelRequant::floored_params`]) of one layer, repeated every `C` lanes.
pub(crate) struct RowPattern {
    w: [[i16; LANES]; 9],
    bias: [i32; LANES],
    mult: [i32; LANES],
    nudge: [i64; LANES],
    shift: [u32; LANES],
}

impl RowPattern {
    /// The pattern of a layer whose requantization is byte-floored (the caller checks), or
    /// `None` when `C` does not divide [`LANES`].
    #[inline(always)]
    pub(crate) fn new<const C: usize>(w: &[[i16; C]; 9], folded_bias: &[i32; C], requant: &ChannelRequant<C>) -> Option<Self> {
        if C == 0 || !LANES.is_multiple_of(C) {
            return None;
        }
        let params: [(i32, i64, u32); LANES] = core::array::from_fn(|l| requant.floored_params(l % C));
        Some(Self {
            w: core::array::from_fn(|t| core::array::from_fn(|l| w[t][l % C])),
            bias: core::array::from_fn(|l| folded_bias[l % C]),
            mult: params.map(|p| p.0),
            nudge: params.map(|p| p.1),
            shift: params.map(|p| p.2),
        })
    }
}

/// Output pixels `cols` of one row, all of whose taps lie inside the image: `taps` holds the
/// three input rows (`row_len` bytes each) and input pixel `ox - pad_left + tx` feeds tap
/// `tx` of output pixel `ox`. Returns `false` (nothing written) when `cols` holds fewer than
/// [`LANES`] bytes; the last block overlaps the one before instead of running short.
#[inline(always)]
pub(crate) fn interior_row<const C: usize>(pat: &RowPattern, taps: &[i8], row_len: usize, cols: Range<usize>, pad_left: usize, out_row: &mut [i8]) -> bool {
    let (lo, hi) = (cols.start * C, cols.end * C);
    if hi < lo + LANES || cols.start < pad_left {
        return false;
    }
    let (r0, rest) = taps.split_at(row_len);
    let (r1, r2) = rest.split_at(row_len);
    let rows = [r0, r1, r2];
    let mut j = lo;
    while j < hi {
        // Every block start is a multiple of C (lo, hi and LANES are).
        let j0 = j.min(hi - LANES);
        let out: &mut [i8; LANES] = match (&mut out_row[j0..j0 + LANES]).try_into() {
            Ok(o) => o,
            Err(_) => return false,
        };
        block::<C>(pat, &rows, j0 - pad_left * C, out);
        j = j0 + LANES;
    }
    true
}

/// One block: output bytes whose tap (0, 0) is input byte `at` of the first row.
#[inline(always)]
fn block<const C: usize>(pat: &RowPattern, rows: &[&[i8]; 3], at: usize, out: &mut [i8; LANES]) {
    let mut acc = pat.bias;
    for (ty, row) in rows.iter().enumerate() {
        let run = &row[at..at + 2 * C + LANES];
        for tx in 0..3 {
            let x = &run[tx * C..tx * C + LANES];
            let w = &pat.w[ty * 3 + tx];
            for l in 0..LANES {
                // |x · w| <= 128 · 127 fits i16 (the input offset is folded into the bias).
                acc[l] = acc[l].wrapping_add((x[l] as i16 * w[l]) as i32);
            }
        }
    }
    for l in 0..LANES {
        let high = ((acc[l] as i64 * pat.mult[l] as i64 + pat.nudge[l]) >> 32) as i32;
        out[l] = ((high >> pat.shift[l]).clamp(0, 255) - 128) as i8;
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use std::vec::Vec;

    use super::*;
    use crate::quant::{ActivationRange, FixedMultiplier, FusedActivation, QuantParams, multiply_by_quantized_multiplier};
    use crate::test_bytes::bytes;

    /// Every interior pixel of a 3-row strip equals TFLite's reference sum
    /// `bias + Σ (x + input_offset)·w`, requantized with `MultiplyByQuantizedMultiplier`,
    /// plus the output zero point -128 and ReLU's clamp: the byte-floored form.
    fn check<const C: usize>(w: usize, seed: u32) {
        let row_len = w * C;
        let x = bytes(seed, 3 * row_len);
        let filter = bytes(seed ^ 0x77, 9 * C);
        let input_offset = 11; // input zero point -11
        let bias: Vec<i32> = (0..C).map(|c| c as i32 * 173 - 800).collect();
        let m: Vec<FixedMultiplier> = (0..C).map(|c| FixedMultiplier::from_real(0.0007 + c as f64 * 3.1e-4)).collect();
        let act = ActivationRange::int8(FusedActivation::Relu, QuantParams { scale: 0.1, zero_point: -128 });
        let requant = ChannelRequant::<C>::new(&m, -128, act);
        assert!(requant.byte_floored());
        let wt: [[i16; C]; 9] = core::array::from_fn(|t| core::array::from_fn(|c| filter[t * C + c] as i16));
        let folded: [i32; C] = core::array::from_fn(|c| bias[c] + input_offset * (0..9).map(|t| filter[t * C + c] as i32).sum::<i32>());
        let pat = RowPattern::new::<C>(&wt, &folded, &requant).expect("C divides LANES");
        let mut got = std::vec![0x55_i8; row_len];
        assert!(interior_row::<C>(&pat, &x, row_len, 1..w - 1, 1, &mut got));
        for ox in 1..w - 1 {
            for c in 0..C {
                let mut acc = bias[c];
                for t in 0..9 {
                    let (ty, tx) = (t / 3, t % 3);
                    acc += (x[ty * row_len + (ox - 1 + tx) * C + c] as i32 + input_offset) * filter[t * C + c] as i32;
                }
                let v = multiply_by_quantized_multiplier(acc, m[c].multiplier, m[c].shift) - 128;
                assert_eq!(got[ox * C + c] as i32, v.clamp(act.min, act.max), "C={C} w={w} pixel {ox} channel {c}");
            }
        }
        assert_eq!((got[..C].to_vec(), got[row_len - C..].to_vec()), (std::vec![0x55; C], std::vec![0x55; C]), "border pixels untouched");
    }

    #[test]
    fn interior_rows_equal_the_reference_sum() {
        // Widths whose interiors are a multiple of 32 bytes and ones that need an overlapping last block.
        check::<1>(34, 1);
        check::<1>(45, 2);
        check::<2>(19, 3);
        check::<4>(10, 4);
        check::<4>(23, 5);
        check::<8>(6, 6);
        check::<8>(13, 7);
        check::<16>(4, 8);
        check::<32>(3, 9);
    }

    #[test]
    fn narrow_rows_and_depths_off_the_pattern_are_declined() {
        let requant = ChannelRequant::<3>::new(&[FixedMultiplier::from_real(0.01); 3], -128, ActivationRange { min: -128, max: 127 });
        assert!(RowPattern::new::<3>(&[[0; 3]; 9], &[0; 3], &requant).is_none());
        let requant = ChannelRequant::<4>::new(&[FixedMultiplier::from_real(0.01); 4], -128, ActivationRange { min: -128, max: 127 });
        let pat = RowPattern::new::<4>(&[[0; 4]; 9], &[0; 4], &requant).unwrap();
        let x = [0_i8; 3 * 9 * 4];
        let mut out = [0_i8; 9 * 4];
        assert!(!interior_row::<4>(&pat, &x, 9 * 4, 1..8, 1, &mut out), "7 pixels × 4 channels < 32 bytes");
    }
}
