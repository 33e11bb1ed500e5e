//! x86-64 AVX2: the byte-floored requantization ([`ChannelRequant::floored_params`]) of 8 i32
//! lanes at once, each lane with its own channel's parameters, and the packing of its results
//! into bytes. AVX2 has no 64-bit arithmetic shift, but the rule only keeps the high dword of
//! each 64-bit `acc · m + nudge`, so VPMULDQ (even dwords, then the odd ones shifted down) and
//! a dword blend give it exactly. The clamp to `0..=255` comes free with the saturating packs
//! into bytes.

use core::arch::x86_64::*;

use crate::quant::ChannelRequant;

/// Per-lane parameters: lane `l` requantizes as channel `channel(l)`.
pub(crate) struct Floored8 {
    mult: __m256i,
    /// `mult` with the odd lanes moved down to the even dwords (VPMULDQ's inputs).
    mult_odd: __m256i,
    nudge_even: __m256i,
    nudge_odd: __m256i,
    shift: __m256i,
}

impl Floored8 {
    /// The lanes of channels `channel(0..8)` of a byte-floored layer (the caller checks).
    #[target_feature(enable = "avx2")]
    pub(crate) fn new<const C: usize>(requant: &ChannelRequant<C>, channel: impl Fn(usize) -> usize) -> Self {
        let (mut mult, mut nudge, mut shift) = ([0; 8], [0; 8], [0; 8]);
        for l in 0..8 {
            (mult[l], nudge[l], shift[l]) = requant.floored_params(channel(l));
        }
        Self::from_lanes(&mult, &nudge, &shift)
    }

    /// Lane `l` from `(mult[l], nudge[l], shift[l])` ([`ChannelRequant::floored_params`]).
    #[target_feature(enable = "avx2")]
    #[inline]
    pub(crate) fn from_lanes(mult: &[i32; 8], nudge: &[i64; 8], shift: &[u32; 8]) -> Self {
        let (mut nudge_even, mut nudge_odd) = ([0_i64; 4], [0_i64; 4]);
        for k in 0..4 {
            (nudge_even[k], nudge_odd[k]) = (nudge[2 * k], nudge[2 * k + 1]);
        }
        // SAFETY: each array is 32 bytes, read unaligned.
        let m = unsafe { _mm256_loadu_si256(mult.as_ptr().cast()) };
        // SAFETY: as above.
        unsafe {
            Self {
                mult: m,
                mult_odd: _mm256_srli_epi64::<32>(m),
                nudge_even: _mm256_loadu_si256(nudge_even.as_ptr().cast()),
                nudge_odd: _mm256_loadu_si256(nudge_odd.as_ptr().cast()),
                shift: _mm256_loadu_si256(shift.as_ptr().cast()),
            }
        }
    }

    /// `((acc · m + nudge) >> 32) as i32 >> shift` per lane: the value before the clamp to
    /// `0..=255`, which [`pack32`] (or [`bytes_of_words`]) applies by saturating.
    #[target_feature(enable = "avx2")]
    #[inline]
    pub(crate) fn apply(&self, acc: __m256i) -> __m256i {
        let even = _mm256_add_epi64(_mm256_mul_epi32(acc, self.mult), self.nudge_even);
        let odd = _mm256_add_epi64(_mm256_mul_epi32(_mm256_srli_epi64::<32>(acc), self.mult_odd), self.nudge_odd);
        // The high dword of each 64-bit sum: even lanes shifted down, odd lanes in place.
        let high = _mm256_blend_epi32::<0xAA>(_mm256_srli_epi64::<32>(even), odd);
        _mm256_srav_epi32(high, self.shift)
    }
}

/// The 32 bytes `clamp(v, 0, 255) - 128` of four [`Floored8::apply`] results, lanes `a`, then
/// `b`, `c`, `d`.
#[target_feature(enable = "avx2")]
#[inline]
pub(crate) fn pack32(a: __m256i, b: __m256i, c: __m256i, d: __m256i) -> __m256i {
    // The packs work per 128-bit half: dword k of the result holds lanes 4k..4k+4 of
    // a, b, c, d, a, b, c, d (upper halves last); the permute puts them back in order.
    let bytes = _mm256_packus_epi16(_mm256_packs_epi32(a, b), _mm256_packs_epi32(c, d));
    to_int8(_mm256_permutevar8x32_epi32(bytes, _mm256_setr_epi32(0, 4, 1, 5, 2, 6, 3, 7)))
}

/// The 32 bytes `clamp(v, 0, 255) - 128` of two vectors of 16 i16 values (in order), after
/// `_mm256_packs_epi32` of [`Floored8::apply`] results.
#[target_feature(enable = "avx2")]
#[inline]
pub(crate) fn bytes_of_words(lo: __m256i, hi: __m256i) -> __m256i {
    // Quadwords of the pack: lo 0..8, hi 0..8, lo 8..16, hi 8..16.
    to_int8(_mm256_permute4x64_epi64::<0b11_01_10_00>(_mm256_packus_epi16(lo, hi)))
}

/// Unsigned saturated bytes `0..=255` minus 128: the sign bit flipped.
#[target_feature(enable = "avx2")]
#[inline]
fn to_int8(v: __m256i) -> __m256i {
    _mm256_xor_si256(v, _mm256_set1_epi8(-128))
}

#[cfg(test)]
mod tests {
    extern crate std;
    use std::vec::Vec;

    use super::*;
    use crate::quant::{ActivationRange, FixedMultiplier, FusedActivation, QuantParams, multiply_by_quantized_multiplier};

    /// TFLite's rule, computed independently: `MultiplyByQuantizedMultiplier` (round half
    /// away from zero, then rounding right shift), zero point -128, ReLU's clamp.
    fn reference(acc: i32, m: FixedMultiplier) -> i8 {
        (multiply_by_quantized_multiplier(acc, m.multiplier, m.shift) - 128).clamp(-128, 127) as i8
    }

    /// Accumulators around each rounding tie `k · 2^s ± 2^(s-1)` of the channel's total shift
    /// `s`, the i32 extremes and values near zero, over multipliers with shifts from 1 to 31.
    #[test]
    fn lanes_equal_the_scalar_rule_over_shifts_and_ties() {
        if !std::is_x86_feature_detected!("avx2") {
            return;
        }
        let act = ActivationRange::int8(FusedActivation::Relu, QuantParams { scale: 0.1, zero_point: -128 });
        let mut checked = 0;
        for s in 1..=31_i32 {
            // Multipliers m / 2^31 with m near 2^30 and 2^31 - 1, times 2^-s' with the total
            // right shift `s` (the multiplier's own 31 bits aside).
            for (k, frac) in [0.5_f64, 0.5000001, 0.75, 0.999_999_9].into_iter().enumerate() {
                let real = frac * 2f64.powi(-s + 1);
                let m = FixedMultiplier::from_real(real);
                let ms: [FixedMultiplier; 8] = core::array::from_fn(|l| if l % 2 == k % 2 { m } else { FixedMultiplier::from_real(real * 0.61) });
                let requant = ChannelRequant::<8>::new(&ms, -128, act);
                if !requant.byte_floored() {
                    continue;
                }
                let mut accs: Vec<i32> = std::vec![i32::MIN, i32::MIN + 1, i32::MAX, i32::MAX - 1, 0, 1, -1, 2, -2];
                let shift = (-ms[0].shift + 31).clamp(0, 62) as u32;
                for t in -6_i64..=6 {
                    // Around the tie of the multiplied value: acc ≈ (t + 1/2) · 2^shift / m.
                    let tie = ((t as f64 + 0.5) * 2f64.powi(shift as i32) / ms[0].multiplier as f64).round() as i64;
                    for d in -2..=2 {
                        if let Ok(a) = i32::try_from(tie + d) {
                            accs.push(a);
                        }
                    }
                }
                let f = unsafe { Floored8::new(&requant, |l| l) };
                for chunk in accs.chunks(8) {
                    let lanes: [i32; 8] = core::array::from_fn(|l| chunk[l % chunk.len()]);
                    let mut got = [0_i8; 8];
                    // SAFETY: AVX2 was detected above; 8 bytes stored into `got`.
                    unsafe {
                        let v = f.apply(_mm256_loadu_si256(lanes.as_ptr().cast()));
                        _mm_storel_epi64(got.as_mut_ptr().cast(), _mm256_castsi256_si128(pack32(v, v, v, v)));
                    }
                    for l in 0..8 {
                        assert_eq!(got[l], reference(lanes[l], ms[l]), "shift {s} lane {l} acc {}", lanes[l]);
                        checked += 1;
                    }
                }
            }
        }
        assert!(checked > 5000, "{checked} lanes checked");
    }

    /// `pack32` keeps the order a, b, c, d and clamps every lane to `0..=255` before taking
    /// 128 off (hand-written lanes, some outside the range).
    #[test]
    fn pack32_keeps_lane_order_and_clamps() {
        if !std::is_x86_feature_detected!("avx2") {
            return;
        }
        let mut lanes: [i32; 32] = core::array::from_fn(|l| l as i32 * 8);
        (lanes[3], lanes[12], lanes[30], lanes[31]) = (-5, i32::MIN, 1000, i32::MAX);
        let mut got = [0_i8; 32];
        // SAFETY: AVX2 detected; 4 × 32 bytes read, 32 bytes written.
        unsafe {
            let v: [__m256i; 4] = core::array::from_fn(|k| _mm256_loadu_si256(lanes[8 * k..].as_ptr().cast()));
            _mm256_storeu_si256(got.as_mut_ptr().cast(), pack32(v[0], v[1], v[2], v[3]));
        }
        let mut want: [i8; 32] = core::array::from_fn(|l| (l as i32 * 8 - 128) as i8);
        (want[3], want[12], want[30], want[31]) = (-128, -128, 127, 127);
        assert_eq!(got, want);
    }
}
