//! x86-64 AVX-512 BW: MAX_POOL_2D with a 2×2 window, stride 2 and no padding (Nano-U's
//! encoder pools), over the flattened rows: 32 output bytes from 64 input bytes of each of the
//! two window rows per step. The vertical maximum is one byte-wise max; the horizontal one
//! picks the even and the odd pixels with word permutes (`C` even, so pixels are whole words)
//! and takes their max. Then the activation clamp, as the portable kernel. The AVX2 build does
//! the same 16 output bytes at a time with byte shuffles.

use core::arch::x86_64::*;

use crate::cpu::SimdLevel;
use crate::shape::{Shape4, Window};

/// Runs the pool (`window`, outputs clamped to `lo..=hi`) when the level is AVX-512 (or AVX2,
/// `C <= 16` and output rows of 16 bytes or more), the window is 2×2 / stride 2 without
/// padding inside the input, and `C` is even and divides 32; returns `false` (nothing
/// written) otherwise.
#[inline(always)]
pub(crate) fn try_max_pool<const C: usize>(window: &Window, lo: i8, hi: i8, s: Shape4, input: &[i8], output: &mut [i8]) -> bool {
    let w = window;
    let shape_fits = C.is_multiple_of(2) && C > 0 && 32 % C == 0;
    let window_fits = (w.kernel_h, w.kernel_w, w.stride_h, w.stride_w, w.pad_top, w.pad_left) == (2, 2, 2, 2, 0, 0);
    let level = crate::cpu::simd_level();
    if !shape_fits || !window_fits || w.out_w == 0 || 2 * w.out_h > s.h || 2 * w.out_w > s.w || level < SimdLevel::Avx2 {
        return false;
    }
    if input.len() < s.len() || output.len() < s.n * w.out_h * w.out_w * C {
        return false;
    }
    if level >= SimdLevel::Avx512 {
        // SAFETY: the level is only selectable on CPUs with AVX-512 F/BW/VL; sizes checked above.
        unsafe { max_pool::<C>(s, w.out_h, w.out_w, lo, hi, input, output) };
        return true;
    }
    if C > 16 || w.out_w * C < 16 {
        return false;
    }
    // SAFETY: AVX2 level: the CPU has AVX2; sizes checked above.
    unsafe { max_pool_avx2::<C>(s, w.out_h, w.out_w, lo, hi, input, output) };
    true
}

/// Per output row of the pool: its two window rows (`2 · out_w · C` bytes each, from column 0)
/// and the output row (`out_w · C` bytes; `out_w` and `C` are not 0).
fn window_rows<'a, const C: usize>(s: Shape4, out_h: usize, out_w: usize, input: &'a [i8], output: &'a mut [i8]) -> impl Iterator<Item = (&'a [i8], &'a [i8], &'a mut [i8])> {
    let out_row = out_w * C;
    output.chunks_exact_mut(out_row).take(s.n * out_h).enumerate().map(move |(r, out)| {
        let (b, oy) = (r / out_h, r % out_h);
        (&input[s.offset(b, 2 * oy, 0, 0)..][..2 * out_row], &input[s.offset(b, 2 * oy + 1, 0, 0)..][..2 * out_row], out)
    })
}

/// The AVX2 pool (`C` in 2..=16, output rows of at least 16 bytes): 16 output bytes from 32
/// input bytes of each window row per step, the last step overlapping the one before. Below
/// 16 channels, byte shuffles pick each 128-bit half's even and odd pixels; at 16, the halves
/// are the two pixels.
#[target_feature(enable = "avx2")]
fn max_pool_avx2<const C: usize>(s: Shape4, out_h: usize, out_w: usize, lo: i8, hi: i8, input: &[i8], output: &mut [i8]) {
    // Byte i < 8 of a half: channel i % C of output pixel i / C, from input pixels 2(i / C)
    // and 2(i / C) + 1 of the half.
    let pick = |odd: usize| -> [i8; 32] { core::array::from_fn(|k| if k % 16 < 8 { (k % 16 / C * 2 * C + k % C + odd * C) as i8 } else { -1 }) };
    let (even, odd) = (pick(0), pick(1));
    // SAFETY: 32-byte arrays, read unaligned.
    let (even, odd) = unsafe { (_mm256_loadu_si256(even.as_ptr().cast()), _mm256_loadu_si256(odd.as_ptr().cast())) };
    let (lo, hi) = (_mm_set1_epi8(lo), _mm_set1_epi8(hi));
    let out_row = out_w * C;
    for (r0, r1, out) in window_rows::<C>(s, out_h, out_w, input, output) {
        let mut j = 0;
        while j < out_row {
            let j0 = j.min(out_row - 16);
            // SAFETY: 32 bytes of each input row from `2 · j0` and 16 of the output row
            // from `j0`, inside the slices (`j0 + 16 <= out_row`).
            unsafe {
                let v = _mm256_max_epi8(_mm256_loadu_si256(r0.as_ptr().add(2 * j0).cast()), _mm256_loadu_si256(r1.as_ptr().add(2 * j0).cast()));
                let m = if C == 16 {
                    _mm256_castsi256_si128(_mm256_max_epi8(v, _mm256_permute2x128_si256::<0x01>(v, v)))
                } else {
                    let m = _mm256_max_epi8(_mm256_shuffle_epi8(v, even), _mm256_shuffle_epi8(v, odd));
                    _mm256_castsi256_si128(_mm256_permute4x64_epi64::<0b00_00_10_00>(m))
                };
                _mm_storeu_si128(out.as_mut_ptr().add(j0).cast(), _mm_min_epi8(_mm_max_epi8(m, lo), hi));
            }
            j = j0 + 16;
        }
    }
}

#[target_feature(enable = "avx512f,avx512bw,avx512vl")]
fn max_pool<const C: usize>(s: Shape4, out_h: usize, out_w: usize, lo: i8, hi: i8, input: &[i8], output: &mut [i8]) {
    // Output word k of a step is word `within` of output pixel `pixel`; its two inputs are the
    // same word of input pixels 2·pixel and 2·pixel + 1.
    let pw = C / 2;
    let even: [i16; 32] = core::array::from_fn(|k| if k < 16 { (2 * (k / pw) * pw + k % pw) as i16 } else { 0 });
    let odd: [i16; 32] = core::array::from_fn(|k| if k < 16 { (2 * (k / pw) * pw + k % pw + pw) as i16 } else { 0 });
    // SAFETY: 64-byte arrays, read unaligned.
    let (even, odd) = unsafe { (_mm512_loadu_si512(even.as_ptr().cast()), _mm512_loadu_si512(odd.as_ptr().cast())) };
    let (lo, hi) = (_mm256_set1_epi8(lo), _mm256_set1_epi8(hi));
    let out_row = out_w * C;
    for (r0, r1, out) in window_rows::<C>(s, out_h, out_w, input, output) {
        let mut j = 0;
        while j < out_row {
            let n = 32.min(out_row - j);
            let in_mask: __mmask64 = if n == 32 { !0 } else { (1 << (2 * n)) - 1 };
            // SAFETY: the masks cover `2n` bytes of each input row from `2j` and `n` bytes of
            // the output row from `j`, all inside the slices.
            unsafe {
                let v = _mm512_max_epi8(_mm512_maskz_loadu_epi8(in_mask, r0.as_ptr().add(2 * j)), _mm512_maskz_loadu_epi8(in_mask, r1.as_ptr().add(2 * j)));
                let m = _mm512_max_epi8(_mm512_permutexvar_epi16(even, v), _mm512_permutexvar_epi16(odd, v));
                let m = _mm256_min_epi8(_mm256_max_epi8(_mm512_castsi512_si256(m), lo), hi);
                let out_mask: __mmask32 = if n == 32 { !0 } else { (1 << n) - 1 };
                _mm256_mask_storeu_epi8(out.as_mut_ptr().add(j), out_mask, m);
            }
            j += n;
        }
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use std::vec;

    use super::*;
    use crate::shape::{Padding, WindowSpec};
    use crate::test_bytes::bytes;

    /// Every output equals the clamped maximum of its 2×2 window, computed directly; odd input
    /// sizes (VALID drops the last row and column) and rows whose last step is partial.
    /// `taken`: whether the current level's kernel takes the shape (else it must decline).
    fn check<const C: usize>(n: usize, h: usize, w: usize, seed: u32, taken: bool) {
        let s = Shape4::new(n, h, w, C);
        let x = bytes(seed, s.len());
        let window = Window::plan("MAX_POOL_2D", WindowSpec::new(Padding::Valid, 2, 2, 2, 2), h, w).unwrap();
        let (oh, ow) = (h / 2, w / 2);
        let mut got = vec![0x55_i8; n * oh * ow * C];
        let level = crate::cpu::simd_level();
        assert_eq!(try_max_pool::<C>(&window, -100, 90, s, &x, &mut got), taken, "{level:?} C={C} {h}×{w}");
        if !taken {
            return;
        }
        for (i, &g) in got.iter().enumerate() {
            let (b, oy, ox, c) = (i / (oh * ow * C), i / (ow * C) % oh, i / C % ow, i % C);
            let m = (0..4).map(|t| x[s.offset(b, 2 * oy + t / 2, 2 * ox + t % 2, c)]).max().unwrap();
            assert_eq!(g, m.clamp(-100, 90), "C={C} {h}×{w} output {i}");
        }
    }

    #[test]
    fn pools_equal_the_window_maximum() {
        // Every level from AVX2 up this CPU has (below it the portable kernel runs, covered by
        // pool.rs and the oracle tests); the level is process-global, so hold the lock.
        let _level = crate::cpu::test_lock::LEVEL.lock().unwrap_or_else(|e| e.into_inner());
        for level in crate::cpu::simd_levels().filter(|&l| l >= SimdLevel::Avx2) {
            crate::cpu::set_simd_level(level).unwrap();
            let avx512 = level >= SimdLevel::Avx512;
            check::<2>(1, 4, 70, 1, true);
            check::<4>(2, 6, 80, 2, true);
            check::<4>(1, 5, 9, 3, true);
            check::<4>(1, 4, 8, 7, true); // 16-byte output rows: one AVX2 step
            check::<4>(1, 4, 6, 8, avx512); // 12-byte output rows: AVX2 declines
            check::<8>(1, 4, 40, 4, true);
            check::<8>(1, 4, 7, 9, true); // 24 bytes: the last AVX2 step overlaps
            check::<16>(1, 3, 21, 5, true);
            check::<32>(1, 2, 6, 6, avx512);
        }
        crate::cpu::set_simd_level(crate::cpu::best_simd_level()).unwrap();
    }
}
