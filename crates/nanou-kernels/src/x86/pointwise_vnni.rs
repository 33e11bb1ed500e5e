//! x86-64 AVX-512 VNNI: the pointwise (1×1) conv as 4-byte dot products (VPDPBUSD).
//!
//! One 512-bit register holds 16 i32 accumulators: `P = 16 / CO` pixels × `CO` output channels,
//! i.e. 16 consecutive output bytes. For each group `g` of 4 input channels, a permute puts
//! pixel `l / CO`'s input bytes `4g..4g + 4` in lane `l`, and VPDPBUSD adds their dot product
//! with output channel `l % CO`'s 4 weights. VPDPBUSD multiplies unsigned by signed bytes, so
//! the input goes in as `x + 128` (a sign-bit flip) and `128 · Σ w` comes off the bias: the
//! sum is the portable kernel's `Σ x·w` exactly (no intermediate saturates: 4 products of
//! at most 255 · 128 fit i32). The requantization is the byte-floored form on 16 lanes
//! ([`Floored16`]); partial blocks use masked loads and stores.

use core::arch::x86_64::*;

use super::floored16::Floored16;
use crate::cpu::SimdLevel;
use crate::quant::ChannelRequant;

/// Whether the shape has this kernel: whole groups of 4 input channels, `CO` dividing 16, and
/// one block's input dwords (`P · CI / 4`) within one register.
const fn fits(ci: usize, co: usize) -> bool {
    ci > 0 && ci.is_multiple_of(4) && co > 0 && 16 % co == 0 && (16 / co) * (ci / 4) <= 16
}

/// Runs the pointwise conv `CI → CO` over `input` (pixels × `CI`, offset folded into
/// `folded_bias`) when the chosen level is [`SimdLevel::Avx512Vnni`], the layer is
/// byte-floored and the shape [`fits`]; returns `false` (nothing written) otherwise.
#[inline(always)]
pub(crate) fn try_pointwise<const CI: usize, const CO: usize>(input: &[i8], filter: &[i8], folded_bias: &[i32; CO], requant: &ChannelRequant<CO>, byte_floored: bool, output: &mut [i8]) -> bool {
    let pixels = input.len() / CI;
    if !byte_floored || !fits(CI, CO) || crate::cpu::simd_level() != SimdLevel::Avx512Vnni || filter.len() < CI * CO || output.len() < pixels * CO {
        return false;
    }
    // SAFETY: the level is only selectable when the CPU has AVX-512 F/BW/VL and VNNI; the
    // sizes the kernel reads and writes were checked just above.
    unsafe { pointwise::<CI, CO>(&input[..pixels * CI], filter, folded_bias, requant, &mut output[..pixels * CO]) };
    true
}

/// Lane patterns of one layer: per input group the weight dwords and the input permutation,
/// and the bias and requantization per lane.
struct Layer {
    weights: [__m512i; 16],
    gather: [__m512i; 16],
    bias: __m512i,
    requant: Floored16,
}

#[target_feature(enable = "avx512f,avx512bw,avx512vl,avx512vnni")]
fn layer<const CI: usize, const CO: usize>(filter: &[i8], folded_bias: &[i32; CO], requant: &ChannelRequant<CO>) -> Layer {
    let groups = CI / 4;
    let load = |v: [i32; 16]| unsafe { _mm512_loadu_si512(v.as_ptr().cast()) };
    let mut weights = [_mm512_setzero_si512(); 16];
    let mut gather = [_mm512_setzero_si512(); 16];
    for g in 0..groups {
        weights[g] = load(core::array::from_fn(|l| {
            let w = &filter[(l % CO) * CI + 4 * g..][..4];
            i32::from_le_bytes([w[0] as u8, w[1] as u8, w[2] as u8, w[3] as u8])
        }));
        gather[g] = load(core::array::from_fn(|l| ((l / CO) * groups + g) as i32));
    }
    Layer {
        weights,
        gather,
        bias: load(core::array::from_fn(|l| {
            let oc = l % CO;
            let sum: i32 = filter[oc * CI..][..CI].iter().map(|&w| w as i32).sum();
            folded_bias[oc].wrapping_sub(128 * sum)
        })),
        requant: Floored16::new(requant, |l| l % CO),
    }
}

/// The kernel; `input` holds whole pixels and `output` exactly as many.
#[target_feature(enable = "avx512f,avx512bw,avx512vl,avx512vnni")]
unsafe fn pointwise<const CI: usize, const CO: usize>(input: &[i8], filter: &[i8], folded_bias: &[i32; CO], requant: &ChannelRequant<CO>, output: &mut [i8]) {
    let l = layer::<CI, CO>(filter, folded_bias, requant);
    let per_block = 16 / CO;
    let pixels = input.len() / CI;
    let flip = _mm512_set1_epi8(-128);
    let mut px = 0;
    while px < pixels {
        let n = per_block.min(pixels - px);
        let (in_bytes, out_bytes) = (n * CI, n * CO);
        let in_mask: __mmask64 = if in_bytes >= 64 { !0 } else { (1 << in_bytes) - 1 };
        // SAFETY: the mask covers `in_bytes` bytes from pixel `px`, all inside `input`.
        let x = unsafe { _mm512_maskz_loadu_epi8(in_mask, input.as_ptr().add(px * CI)) };
        let x = _mm512_xor_si512(x, flip);
        let mut acc = l.bias;
        for g in 0..CI / 4 {
            acc = _mm512_dpbusd_epi32(acc, _mm512_permutexvar_epi32(l.gather[g], x), l.weights[g]);
        }
        let bytes = l.requant.apply(acc);
        // SAFETY: the mask covers `out_bytes` (<= 16) bytes from pixel `px`, inside `output`.
        unsafe { _mm_mask_storeu_epi8(output.as_mut_ptr().add(px * CO), ((1_u32 << out_bytes) - 1) as __mmask16, bytes) };
        px += n;
    }
}
