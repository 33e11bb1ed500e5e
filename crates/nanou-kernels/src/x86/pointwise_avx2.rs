//! x86-64 AVX2: the pointwise (1×1) conv with VPMADDWD over 16-bit channel pairs.
//!
//! One step computes 32 consecutive output bytes (`32 / CO` pixels) in four registers of 8 i32
//! lanes; register `r`'s lane `l` is output byte `8r + l`: pixel `(8r + l) / CO`, channel
//! `(8r + l) % CO`. Its input pixels' bytes are widened to i16, so each dword is a pair of
//! input channels; for pair `g`, a dword permute puts the lane's pixel's pair in the lane and
//! VPMADDWD adds `x[2g]·w[2g] + x[2g+1]·w[2g+1]` for the lane's channel, exactly (both
//! products are at most 128 · 128). Not VPMADDUBSW: its 16-bit sums saturate. The sums are the
//! portable kernel's `Σ x·w` in i32, then [`Floored8`] requantizes; pixels left over after the
//! whole steps are the caller's.

use core::arch::x86_64::*;

use super::floored8::{Floored8, pack32};
use crate::cpu::SimdLevel;
use crate::quant::ChannelRequant;

/// Output bytes of one step.
const STEP: usize = 32;

/// Input bytes of the pixels one register reads (`max(1, 8 / CO)` pixels).
const fn reg_in_bytes(ci: usize, co: usize) -> usize {
    ci * if co >= 8 { 1 } else { 8 / co }
}

/// Whether the shape has this kernel: whole channel pairs, `CO` in {2, 4, 8, 16} (a register
/// holds whole pixels or half of one), and one register's input pixels within 16 bytes (8
/// dwords, the permute's reach) and loadable as 4, 8 or 16 bytes.
const fn fits(ci: usize, co: usize) -> bool {
    let bytes = reg_in_bytes(ci, co);
    ci > 0 && ci.is_multiple_of(2) && matches!(co, 2 | 4 | 8 | 16) && matches!(bytes, 4 | 8 | 16)
}

/// Runs the pointwise conv `CI → CO` over the whole steps of `input` (pixels × `CI`, offset
/// folded into `folded_bias`) when the chosen level is [`SimdLevel::Avx2`], the layer is
/// byte-floored and the shape [`fits`]; returns how many pixels it wrote (0: none).
#[inline(always)]
pub(crate) fn try_pointwise<const CI: usize, const CO: usize>(input: &[i8], filter: &[i8], folded_bias: &[i32; CO], requant: &ChannelRequant<CO>, byte_floored: bool, output: &mut [i8]) -> usize {
    let per_step = STEP / CO;
    let steps = (input.len() / CI).min(output.len() / CO) / per_step;
    if !byte_floored || !fits(CI, CO) || crate::cpu::simd_level() != SimdLevel::Avx2 || filter.len() < CI * CO || steps == 0 {
        return 0;
    }
    let pixels = steps * per_step;
    // SAFETY: the level is only selectable when the CPU has AVX2; the kernel reads and writes
    // within the slices given (whole steps).
    unsafe { pointwise::<CI, CO>(&input[..pixels * CI], filter, folded_bias, requant, &mut output[..pixels * CO]) };
    pixels
}

/// Lane patterns of one layer: per register (`CO = 16`: two patterns, else one) and channel
/// pair the weight pairs, per pair the input permutation, and bias and requantization.
struct Layer {
    weights: [[__m256i; 8]; 2],
    gather: [__m256i; 8],
    bias: [__m256i; 2],
    requant: [Floored8; 2],
}

#[target_feature(enable = "avx2")]
fn layer<const CI: usize, const CO: usize>(filter: &[i8], folded_bias: &[i32; CO], requant: &ChannelRequant<CO>) -> Layer {
    let load = |v: [i32; 8]| unsafe { _mm256_loadu_si256(v.as_ptr().cast()) };
    let channel = |r: usize, l: usize| (8 * r + l) % CO;
    let mut weights = [[_mm256_setzero_si256(); 8]; 2];
    let mut gather = [_mm256_setzero_si256(); 8];
    for g in 0..CI / 2 {
        for (r, w) in weights.iter_mut().enumerate() {
            w[g] = load(core::array::from_fn(|l| {
                let w = &filter[channel(r, l) * CI + 2 * g..][..2];
                (w[0] as i16 as u16 as u32 | (w[1] as i16 as u16 as u32) << 16) as i32
            }));
        }
        // Lane l reads pixel l / CO of the register's (none past the first when CO >= 8).
        gather[g] = load(core::array::from_fn(|l| ((l / CO) * (CI / 2) + g) as i32));
    }
    Layer {
        weights,
        gather,
        bias: core::array::from_fn(|r| load(core::array::from_fn(|l| folded_bias[channel(r, l)]))),
        requant: core::array::from_fn(|r| Floored8::new(requant, |l| channel(r, l))),
    }
}

/// A register's input pixels, widened to i16: `reg_in_bytes` (4, 8 or 16) bytes from `x`.
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn widened<const BYTES: usize>(x: *const i8) -> __m256i {
    // SAFETY (all three): the caller has `BYTES` readable bytes at `x`.
    let v = match BYTES {
        16 => unsafe { _mm_loadu_si128(x.cast()) },
        8 => unsafe { _mm_loadl_epi64(x.cast()) },
        _ => unsafe { _mm_cvtsi32_si128(x.cast::<i32>().read_unaligned()) },
    };
    _mm256_cvtepi8_epi16(v)
}

/// The kernel; `input` holds whole steps of pixels and `output` exactly as many.
#[target_feature(enable = "avx2")]
unsafe fn pointwise<const CI: usize, const CO: usize>(input: &[i8], filter: &[i8], folded_bias: &[i32; CO], requant: &ChannelRequant<CO>, output: &mut [i8]) {
    let l = layer::<CI, CO>(filter, folded_bias, requant);
    let pattern = |r: usize| if CO == 16 { r % 2 } else { 0 };
    // A register's first input byte, relative to the step's: its first pixel's.
    let reg_in = |r: usize| (8 * r / CO) * CI;
    let step_in = STEP / CO * CI;
    for (x, out) in input.chunks_exact(step_in).zip(output.chunks_exact_mut(STEP)) {
        let mut acc = [_mm256_setzero_si256(); 4];
        for (r, a) in acc.iter_mut().enumerate() {
            // SAFETY: the register's pixels lie inside the step (`reg_in(r) + reg_in_bytes <= step_in`).
            let xv = match reg_in_bytes(CI, CO) {
                16 => unsafe { widened::<16>(x.as_ptr().add(reg_in(r))) },
                8 => unsafe { widened::<8>(x.as_ptr().add(reg_in(r))) },
                _ => unsafe { widened::<4>(x.as_ptr().add(reg_in(r))) },
            };
            let p = pattern(r);
            let mut sum = l.bias[p];
            for g in 0..CI / 2 {
                sum = _mm256_add_epi32(sum, _mm256_madd_epi16(_mm256_permutevar8x32_epi32(xv, l.gather[g]), l.weights[p][g]));
            }
            *a = l.requant[p].apply(sum);
        }
        // SAFETY: `out` is 32 bytes.
        unsafe { _mm256_storeu_si256(out.as_mut_ptr().cast(), pack32(acc[0], acc[1], acc[2], acc[3])) };
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use std::vec::Vec;

    use super::*;
    use crate::quant::{ActivationRange, FixedMultiplier, FusedActivation, QuantParams, multiply_by_quantized_multiplier};
    use crate::test_bytes::bytes;

    /// Every pixel of the whole steps equals TFLite's reference `bias + Σ (x + input_offset)·w`,
    /// requantized with `MultiplyByQuantizedMultiplier`, zero point -128 and ReLU's clamp;
    /// the pixels after the last whole step are left alone.
    fn check<const CI: usize, const CO: usize>(pixels: usize, seed: u32) {
        let x = bytes(seed, pixels * CI);
        let filter = bytes(seed ^ 0x3c, CO * CI);
        let input_offset = -7;
        let bias: Vec<i32> = (0..CO).map(|c| c as i32 * 211 - 1500).collect();
        let m: Vec<FixedMultiplier> = (0..CO).map(|c| FixedMultiplier::from_real(0.0009 + c as f64 * 2.3e-4)).collect();
        let act = ActivationRange::int8(FusedActivation::Relu, QuantParams { scale: 0.1, zero_point: -128 });
        let requant = ChannelRequant::<CO>::new(&m, -128, act);
        let folded: [i32; CO] = core::array::from_fn(|oc| bias[oc] + input_offset * filter[oc * CI..][..CI].iter().map(|&w| w as i32).sum::<i32>());
        let mut got = std::vec![0x55_i8; pixels * CO];
        let done = try_pointwise::<CI, CO>(&x, &filter, &folded, &requant, true, &mut got);
        assert_eq!(done, pixels / (STEP / CO) * (STEP / CO), "{CI}→{CO}: the whole steps");
        for px in 0..pixels {
            for oc in 0..CO {
                let g = got[px * CO + oc] as i32;
                if px >= done {
                    assert_eq!(g, 0x55, "{CI}→{CO} pixel {px} past the steps untouched");
                    continue;
                }
                let acc: i32 = bias[oc] + (0..CI).map(|i| (x[px * CI + i] as i32 + input_offset) * filter[oc * CI + i] as i32).sum::<i32>();
                let v = multiply_by_quantized_multiplier(acc, m[oc].multiplier, m[oc].shift) - 128;
                assert_eq!(g, v.clamp(act.min, act.max), "{CI}→{CO} pixel {px} channel {oc}");
            }
        }
    }

    #[test]
    fn steps_equal_the_reference_sum() {
        let _level = crate::cpu::test_lock::LEVEL.lock().unwrap_or_else(|e| e.into_inner());
        if crate::cpu::set_simd_level(SimdLevel::Avx2).is_err() {
            return; // no AVX2: nothing to run
        }
        check::<4, 4>(37, 1);
        check::<8, 4>(40, 2);
        check::<4, 8>(13, 3);
        check::<8, 8>(9, 4);
        check::<16, 8>(11, 5);
        check::<8, 16>(5, 6);
        check::<16, 16>(7, 7);
        check::<2, 2>(50, 8);
        check::<4, 2>(33, 9);
        crate::cpu::set_simd_level(crate::cpu::best_simd_level()).unwrap();
    }

    #[test]
    fn shapes_outside_the_kernel_are_declined() {
        assert!(!fits(3, 4), "odd input depth");
        assert!(!fits(16, 4), "two 16-channel pixels exceed one register's 8 dwords");
        assert!(!fits(4, 1), "one output channel: 8 pixels per register");
        assert!(fits(16, 16) && fits(4, 4) && fits(8, 16));
    }
}
