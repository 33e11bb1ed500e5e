//! x86-64 AVX-512: the byte-floored requantization ([`ChannelRequant::floored_params`]) of 16
//! i32 lanes at once, each lane with its own channel's parameters.

use core::arch::x86_64::*;

use crate::quant::ChannelRequant;

/// Per-lane parameters: lane `l` requantizes as channel `channel(l)`.
pub(crate) struct Floored16 {
    mult: __m512i,
    nudge_even: __m512i,
    nudge_odd: __m512i,
    shift: __m512i,
}

impl Floored16 {
    /// The lanes of channels `channel(0..16)` of a byte-floored layer (the caller checks).
    #[target_feature(enable = "avx512f")]
    pub(crate) fn new<const C: usize>(requant: &ChannelRequant<C>, channel: impl Fn(usize) -> usize) -> Self {
        let (mut mult, mut nudge, mut shift) = ([0; 16], [0; 16], [0; 16]);
        for l in 0..16 {
            (mult[l], nudge[l], shift[l]) = requant.floored_params(channel(l));
        }
        Self::from_lanes(&mult, &nudge, &shift)
    }

    /// Lane `l` from `(mult[l], nudge[l], shift[l])` ([`ChannelRequant::floored_params`]).
    /// Plain loops and loads: per output row of the depthwise kernel, it must stay cheap.
    #[target_feature(enable = "avx512f")]
    #[inline]
    pub(crate) fn from_lanes(mult: &[i32; 16], nudge: &[i64; 16], shift: &[u32; 16]) -> Self {
        let (mut nudge_even, mut nudge_odd) = ([0_i64; 8], [0_i64; 8]);
        for k in 0..8 {
            (nudge_even[k], nudge_odd[k]) = (nudge[2 * k], nudge[2 * k + 1]);
        }
        // SAFETY: each array is 64 bytes, read unaligned.
        unsafe {
            Self {
                mult: _mm512_loadu_si512(mult.as_ptr().cast()),
                nudge_even: _mm512_loadu_si512(nudge_even.as_ptr().cast()),
                nudge_odd: _mm512_loadu_si512(nudge_odd.as_ptr().cast()),
                shift: _mm512_loadu_si512(shift.as_ptr().cast()),
            }
        }
    }

    /// `((((acc · m + nudge) >> 32) as i32 >> shift).clamp(0, 255) - 128` per lane, as bytes.
    #[target_feature(enable = "avx512f")]
    #[inline]
    pub(crate) fn apply(&self, acc: __m512i) -> __m128i {
        // VPMULDQ multiplies the low (even) dword of each qword: even lanes directly, odd lanes
        // after a shift down; the high dword of each 64-bit sum is the result.
        let even = _mm512_add_epi64(_mm512_mul_epi32(acc, self.mult), self.nudge_even);
        let odd = _mm512_add_epi64(_mm512_mul_epi32(_mm512_srli_epi64::<32>(acc), _mm512_srli_epi64::<32>(self.mult)), self.nudge_odd);
        let high = _mm512_mask_blend_epi32(0xAAAA, _mm512_srli_epi64::<32>(even), odd);
        let v = _mm512_srav_epi32(high, self.shift);
        let v = _mm512_min_epi32(_mm512_max_epi32(v, _mm512_setzero_si512()), _mm512_set1_epi32(255));
        _mm512_cvtepi32_epi8(_mm512_sub_epi32(v, _mm512_set1_epi32(128)))
    }
}
