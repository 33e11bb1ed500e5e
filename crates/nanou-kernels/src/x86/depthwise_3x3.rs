//! x86-64: one output row of the 3×3 stride-1 depthwise conv (its interior; with AVX2 the
//! border pixels too), vectorized over the row's bytes instead of pixel by pixel.
//!
//! Lane `j` of a flattened NHWC row is channel `j % C` of pixel `j / C`. A block of [`LANES`]
//! consecutive output bytes that starts at a multiple of `C` (and `C` divides [`LANES`]) has
//! channel `l % C` in lane `l`, so the weights, bias and requantization become fixed lane
//! patterns and every tap is one contiguous load: 32 int8 lanes per tap, whatever `C` is
//! (Nano-U's 4 and 8 channels fill only a quarter of a vector in the per-pixel form). The sums
//! and the byte-floored requantization are the portable kernel's, lane for lane.

use core::arch::x86_64::*;
use core::ops::Range;

use super::floored8::{Floored8, bytes_of_words};
use super::floored16::Floored16;
use crate::cpu::SimdLevel;
use crate::quant::ChannelRequant;

/// Output bytes computed together: two 512-bit vectors of i32 accumulators.
const LANES: usize = 32;

/// The per-lane weights (per tap), folded bias and floored-form requantization parameters
/// ([`ChannelRequant::floored_params`]) of one layer, repeated every `C` lanes.
pub(crate) struct RowPattern {
    w: [[i16; LANES]; 9],
    bias: [i32; LANES],
    /// Requantization of lanes `0..16` and `16..32`.
    mult: [[i32; 16]; 2],
    nudge: [[i64; 16]; 2],
    shift: [[u32; 16]; 2],
    /// The AVX2 blocks' vectors, built once here rather than once a row (they were 12 % of
    /// `nanou run`'s time on an AVX2-only host); `None` at other levels.
    avx2: Option<Avx2Kernel>,
}

impl RowPattern {
    /// The pattern of a layer whose requantization is byte-floored (the caller checks), or
    /// `None` when no build takes `C`: the portable blocks need `C` to divide [`LANES`], the
    /// AVX2 and AVX-512 ones store the first [`step`] lanes of each block (`C <= LANES`).
    #[inline(always)]
    pub(crate) fn new<const C: usize>(w: &[[i16; C]; 9], folded_bias: &[i32; C], requant: &ChannelRequant<C>) -> Option<Self> {
        let simd = crate::cpu::simd_level() >= SimdLevel::Avx2;
        if C == 0 || C > LANES || !(simd || LANES.is_multiple_of(C)) {
            return None;
        }
        let params: [(i32, i64, u32); LANES] = core::array::from_fn(|l| requant.floored_params(l % C));
        let mut pat = Self {
            w: core::array::from_fn(|t| core::array::from_fn(|l| w[t][l % C])),
            bias: core::array::from_fn(|l| folded_bias[l % C]),
            mult: core::array::from_fn(|h| core::array::from_fn(|l| params[16 * h + l].0)),
            nudge: core::array::from_fn(|h| core::array::from_fn(|l| params[16 * h + l].1)),
            shift: core::array::from_fn(|h| core::array::from_fn(|l| params[16 * h + l].2)),
            avx2: None,
        };
        if crate::cpu::simd_level() == SimdLevel::Avx2 {
            // SAFETY: the level is only selectable on CPUs with AVX2.
            pat.avx2 = Some(unsafe { Avx2Kernel::new(&pat) });
        }
        Some(pat)
    }
}

/// Output bytes a block stores: the most whole pixels in [`LANES`] lanes, so that every block
/// starts at a multiple of `C` and lane `l` holds channel `l % C`.
const fn step(c: usize) -> usize {
    LANES - LANES % c
}

/// Largest row (`w · C` bytes) for which [`row`] stands a stack row of zero points in for a
/// window row outside the image.
const MAX_ROW: usize = 4096;

/// Output row `oy` of image `b` (`s` the input shape, `pad_top` the window's): window rows
/// outside the image read a row of the input zero point, for which `x + input_offset` is 0,
/// exactly TFLite's skipped tap (the bias has the offset folded in for all 9 taps). Writes the
/// pixels `interior`, whose taps lie inside the image horizontally, or with AVX2 all `out_w`
/// pixels (the border ones read zero-point columns the same way), and returns the pixels it
/// wrote: `None` when no build takes the row.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(crate) fn row<const C: usize>(pat: &RowPattern, input: &[i8], s: crate::shape::Shape4, b: usize, iy0: isize, zero_point: i8, interior: Range<usize>, out_w: usize, pad_left: usize, out_row: &mut [i8]) -> Option<Range<usize>> {
    let row_len = s.w * C;
    let inside = |iy: isize| (0..s.h as isize).contains(&iy);
    let write = |rows: &[&[i8]; 3], out_row: &mut [i8]| {
        if let Some(k) = &pat.avx2
            && crate::cpu::simd_level() == SimdLevel::Avx2
            // SAFETY: the level is only selectable on CPUs with AVX2.
            && unsafe { row_avx2::<C>(k, rows, 0..out_w, pad_left, zero_point, out_row) }
        {
            return Some(0..out_w);
        }
        interior_row::<C>(pat, rows, interior.clone(), pad_left, out_row).then_some(interior.clone())
    };
    if inside(iy0) && inside(iy0 + 2) {
        let at = s.offset(b, iy0 as usize, 0, 0);
        let rows = [&input[at..at + row_len], &input[at + row_len..at + 2 * row_len], &input[at + 2 * row_len..at + 3 * row_len]];
        return write(&rows, out_row);
    }
    // The first and last rows only.
    let zeros = [zero_point; MAX_ROW];
    let rows: [&[i8]; 3] = core::array::from_fn(|ty| {
        let iy = iy0 + ty as isize;
        if inside(iy) {
            let at = s.offset(b, iy as usize, 0, 0);
            &input[at..at + row_len]
        } else {
            &zeros[..row_len.min(MAX_ROW)]
        }
    });
    if row_len > MAX_ROW && rows.iter().any(|r| r.len() != row_len) {
        return None;
    }
    write(&rows, out_row)
}

/// Output pixels `cols` of one row from the three window rows `rows` (`w · C` bytes each),
/// all of whose taps lie inside them: input pixel `ox - pad_left + tx` feeds tap `tx` of
/// output pixel `ox`. Returns `false` (nothing written) when `cols` holds less than one block;
/// the last block overlaps the one before instead of running short.
#[inline(always)]
pub(crate) fn interior_row<const C: usize>(pat: &RowPattern, rows: &[&[i8]; 3], cols: Range<usize>, pad_left: usize, out_row: &mut [i8]) -> bool {
    let (lo, hi) = (cols.start * C, cols.end * C);
    if hi < lo + LANES || cols.start < pad_left {
        return false;
    }
    if crate::cpu::simd_level() >= SimdLevel::Avx512 {
        // SAFETY: the level is only selectable on CPUs with AVX-512 F/BW/VL.
        unsafe { interior_row_avx512::<C>(pat, rows, lo, hi, pad_left, out_row) };
        return true;
    }
    if crate::cpu::simd_level() == SimdLevel::Avx2 {
        let Some(k) = &pat.avx2 else { return false };
        // SAFETY: the level is only selectable on CPUs with AVX2. The interior's taps lie
        // inside the rows, so the fill value only reaches lanes that are not stored.
        return unsafe { row_avx2::<C>(k, rows, cols, pad_left, 0, out_row) };
    }
    if !LANES.is_multiple_of(C) {
        return false;
    }
    let mut j = lo;
    while j < hi {
        // Every block start is a multiple of C (lo, hi and LANES are).
        let j0 = j.min(hi - LANES);
        let out: &mut [i8; LANES] = match (&mut out_row[j0..j0 + LANES]).try_into() {
            Ok(o) => o,
            Err(_) => return false,
        };
        block::<C>(pat, rows, j0 - pad_left * C, out);
        j = j0 + LANES;
    }
    true
}

/// [`interior_row`]'s blocks with AVX-512 BW: per tap, one sign-extending load of 32 bytes to
/// i16, one 16-bit multiply by the tap's weight pattern and two widening adds; then
/// [`Floored16`] on each half. Blocks advance by [`step`] bytes and store that many; loads
/// are masked at the row's end (the lanes past `step` are never stored). The same integers as
/// [`block`], lane for lane.
#[target_feature(enable = "avx512f,avx512bw,avx512vl")]
fn interior_row_avx512<const C: usize>(pat: &RowPattern, rows: &[&[i8]; 3], lo: usize, hi: usize, pad_left: usize, out_row: &mut [i8]) {
    let step = step(C);
    // Plain loops, no closures: a closure would not inherit the target features, and its
    // vectors would go through memory once per row.
    let mut w = [_mm512_setzero_si512(); 9];
    for (v, wt) in w.iter_mut().zip(&pat.w) {
        // SAFETY: 32 i16 = 64 bytes, read unaligned.
        *v = unsafe { _mm512_loadu_si512(wt.as_ptr().cast()) };
    }
    // SAFETY: 16 i32 = 64 bytes from lanes 0 and 16 of the 32.
    let bias = unsafe { [_mm512_loadu_si512(pat.bias.as_ptr().cast()), _mm512_loadu_si512(pat.bias[16..].as_ptr().cast())] };
    let requant = [Floored16::from_lanes(&pat.mult[0], &pat.nudge[0], &pat.shift[0]), Floored16::from_lanes(&pat.mult[1], &pat.nudge[1], &pat.shift[1])];
    let store_mask: __mmask32 = if step == 32 { !0 } else { (1 << step) - 1 };
    let mut j = lo;
    while j < hi {
        let j0 = j.min(hi - step);
        let at = j0 - pad_left * C;
        let (mut acc0, mut acc1) = (bias[0], bias[1]);
        for (ty, row) in rows.iter().enumerate() {
            for tx in 0..3 {
                let x = &row[at + tx * C..];
                let mask: __mmask32 = if x.len() >= LANES { !0 } else { (1 << x.len()) - 1 };
                // SAFETY: the mask covers only bytes of `x`.
                let x = _mm512_cvtepi8_epi16(unsafe { _mm256_maskz_loadu_epi8(mask, x.as_ptr()) });
                // |x · w| <= 128 · 127 fits i16 (the input offset is folded into the bias).
                let p = _mm512_mullo_epi16(x, w[ty * 3 + tx]);
                acc0 = _mm512_add_epi32(acc0, _mm512_cvtepi16_epi32(_mm512_castsi512_si256(p)));
                acc1 = _mm512_add_epi32(acc1, _mm512_cvtepi16_epi32(_mm512_extracti64x4_epi64::<1>(p)));
            }
        }
        let bytes = _mm256_inserti128_si256::<1>(_mm256_castsi128_si256(requant[0].apply(acc0)), requant[1].apply(acc1));
        let out = &mut out_row[j0..j0 + step];
        // SAFETY: the mask covers the `step` bytes of `out`.
        unsafe { _mm256_mask_storeu_epi8(out.as_mut_ptr(), store_mask, bytes) };
        j = j0 + step;
    }
}

/// Output pixels `cols` of one row with AVX2 blocks, [`step`] bytes apart (as the AVX-512
/// ones): input pixel `ox - pad_left + tx` feeds tap `tx` of output pixel `ox`. A block whose
/// 32 lanes end inside `cols` and whose taps lie inside the row loads and stores in place (the
/// lanes past `step` are rewritten by the blocks after it); the others (the border pixels, the
/// last block) run on copies padded with `zero_point`, the input zero point, for which a tap
/// outside the row is a skipped tap as for the rows outside the image, and store `step`
/// bytes. Nothing outside the rows is read or outside `cols` written. Returns `false`
/// (nothing written) when `cols` holds less than one block. The same integers as [`block`].
#[target_feature(enable = "avx2")]
fn row_avx2<const C: usize>(k: &Avx2Kernel, rows: &[&[i8]; 3], cols: Range<usize>, pad_left: usize, zero_point: i8, out_row: &mut [i8]) -> bool {
    let (step, lo, hi, row_len, span) = (step(C), cols.start * C, cols.end * C, rows[0].len(), 2 * C + LANES);
    if hi < lo + step || out_row.len() < hi || rows.iter().any(|r| r.len() != row_len) {
        return false;
    }
    let mut j = lo;
    while j < hi {
        // Every block start is a multiple of C (lo, hi and step are).
        let j0 = j.min(hi - step);
        let at = j0 as isize - (pad_left * C) as isize;
        if at >= 0 && at as usize + span <= row_len && j0 + LANES <= hi {
            let at = at as usize;
            let runs = [&rows[0][at..at + span], &rows[1][at..at + span], &rows[2][at..at + span]];
            // SAFETY: `out_row[j0..j0 + LANES]` exists (j0 + LANES <= hi <= its length).
            unsafe { _mm256_storeu_si256(out_row[j0..j0 + LANES].as_mut_ptr().cast(), k.block::<C>(&runs)) };
        } else {
            let mut padded = [[zero_point; 3 * LANES]; 3];
            let (from, to) = (at.clamp(0, row_len as isize), (at + span as isize).clamp(0, row_len as isize));
            // A block wholly outside the row (only with a wider padding than 3×3 SAME) reads
            // zero points alone: its outputs are the bias, as TFLite's with every tap skipped.
            if to > from {
                let dst = (from - at) as usize;
                for (p, row) in padded.iter_mut().zip(rows) {
                    p[dst..dst + (to - from) as usize].copy_from_slice(&row[from as usize..to as usize]);
                }
            }
            let runs = [&padded[0][..span], &padded[1][..span], &padded[2][..span]];
            let mut bytes = [0_i8; LANES];
            // SAFETY: `bytes` is LANES = 32 bytes.
            unsafe { _mm256_storeu_si256(bytes.as_mut_ptr().cast(), k.block::<C>(&runs)) };
            out_row[j0..j0 + step].copy_from_slice(&bytes[..step]);
        }
        j = j0 + step;
    }
    true
}

/// A layer's lane patterns for the AVX2 blocks: taps in pairs, each pair's two 16-bit widened
/// inputs interleaved so that one VPMADDWD adds both products per lane (tap 8 pairs with
/// zeros). The interleave works per 128-bit half, so accumulator `k`'s lane `i` is output
/// byte [`unpacked_lane`]`(k, i)`; bias and requantization come in that order, and the
/// saturating packs into bytes restore the row's.
struct Avx2Kernel {
    /// Weight pairs (2k, 2k + 1) per accumulator, interleaved as the inputs will be.
    w: [[__m256i; 4]; 5],
    bias: [__m256i; 4],
    requant: [Floored8; 4],
}

impl Avx2Kernel {
    #[target_feature(enable = "avx2")]
    #[inline]
    fn new(pat: &RowPattern) -> Self {
        // Plain loops, no closures: a closure would not inherit the target features.
        let mut w = [[_mm256_setzero_si256(); 4]; 5];
        for (k, wk) in w.iter_mut().enumerate() {
            for h in 0..2 {
                // SAFETY: 16 i16 = 32 bytes from lane 16h of the tap's 32.
                let a = unsafe { _mm256_loadu_si256(pat.w[2 * k][16 * h..].as_ptr().cast()) };
                // SAFETY: as above.
                let b = if 2 * k + 1 < 9 { unsafe { _mm256_loadu_si256(pat.w[2 * k + 1][16 * h..].as_ptr().cast()) } } else { _mm256_setzero_si256() };
                (wk[2 * h], wk[2 * h + 1]) = (_mm256_unpacklo_epi16(a, b), _mm256_unpackhi_epi16(a, b));
            }
        }
        let (mut bias, mut mult, mut nudge, mut shift) = ([[0_i32; 8]; 4], [[0_i32; 8]; 4], [[0_i64; 8]; 4], [[0_u32; 8]; 4]);
        for k in 0..4 {
            for i in 0..8 {
                let o = unpacked_lane(k, i);
                (bias[k][i], mult[k][i], nudge[k][i], shift[k][i]) = (pat.bias[o], pat.mult[o / 16][o % 16], pat.nudge[o / 16][o % 16], pat.shift[o / 16][o % 16]);
            }
        }
        let [r0, r1, r2, r3] = [0, 1, 2, 3].map(|k| Floored8::from_lanes(&mult[k], &nudge[k], &shift[k]));
        let mut bias_v = [_mm256_setzero_si256(); 4];
        for (v, b) in bias_v.iter_mut().zip(&bias) {
            // SAFETY: 8 i32 = 32 bytes.
            *v = unsafe { _mm256_loadu_si256(b.as_ptr().cast()) };
        }
        Self { w, bias: bias_v, requant: [r0, r1, r2, r3] }
    }

    /// The 32 output bytes of the block whose window rows from tap column 0 are `runs`
    /// (`2C + LANES` bytes each).
    #[target_feature(enable = "avx2")]
    #[inline]
    fn block<const C: usize>(&self, runs: &[&[i8]; 3]) -> __m256i {
        let mut acc = self.bias;
        for k in 0..5 {
            for h in 0..2 {
                let (a, b) = (tap_half::<C>(runs, 2 * k, h), if k < 4 { tap_half::<C>(runs, 2 * k + 1, h) } else { _mm256_setzero_si256() });
                // |x · w| <= 128 · 127: each pair's sum fits i32 exactly.
                acc[2 * h] = _mm256_add_epi32(acc[2 * h], _mm256_madd_epi16(_mm256_unpacklo_epi16(a, b), self.w[k][2 * h]));
                acc[2 * h + 1] = _mm256_add_epi32(acc[2 * h + 1], _mm256_madd_epi16(_mm256_unpackhi_epi16(a, b), self.w[k][2 * h + 1]));
            }
        }
        let r = &self.requant;
        let lo16 = _mm256_packs_epi32(r[0].apply(acc[0]), r[1].apply(acc[1]));
        let hi16 = _mm256_packs_epi32(r[2].apply(acc[2]), r[3].apply(acc[3]));
        bytes_of_words(lo16, hi16)
    }
}

/// Tap `t`'s input bytes `16h..16h + 16` of a block, widened to i16; `runs` are the block's
/// three window rows from tap column 0 (`2C + LANES` bytes each).
#[target_feature(enable = "avx2")]
#[inline]
fn tap_half<const C: usize>(runs: &[&[i8]; 3], t: usize, h: usize) -> __m256i {
    let x = &runs[t / 3][(t % 3) * C + 16 * h..][..16];
    // SAFETY: `x` is 16 bytes.
    _mm256_cvtepi8_epi16(unsafe { _mm_loadu_si128(x.as_ptr().cast()) })
}

/// The output byte of a block in lane `i` of [`row_avx2`]'s accumulator `k`: `k / 2`
/// picks bytes 0..16 or 16..32, `k % 2` the low or high interleave (VPUNPCKLWD / VPUNPCKHWD:
/// words 0..4 and 8..12, or 4..8 and 12..16, of the 16).
const fn unpacked_lane(k: usize, i: usize) -> usize {
    16 * (k / 2) + 8 * (i / 4) + 4 * (k % 2) + i % 4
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
        let (h, k) = (l / 16, l % 16);
        let high = ((acc[l] as i64 * pat.mult[h][k] as i64 + pat.nudge[h][k]) >> 32) as i32;
        out[l] = ((high >> pat.shift[h][k]).clamp(0, 255) - 128) as i8;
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
        let Some(pat) = RowPattern::new::<C>(&wt, &folded, &requant) else {
            let simd = crate::cpu::simd_level() >= SimdLevel::Avx2;
            assert!(!simd && !LANES.is_multiple_of(C), "C={C}: a pattern at every level from AVX2 up, and at all when C divides LANES");
            return;
        };
        let mut got = std::vec![0x55_i8; row_len];
        let rows = [&x[..row_len], &x[row_len..2 * row_len], &x[2 * row_len..]];
        assert!(interior_row::<C>(&pat, &rows, 1..w - 1, 1, &mut got));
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
        // Every level this CPU has: the portable, AVX2 and AVX-512 blocks. (The level is
        // process-global: tests that need a given one hold the lock.)
        let _level = crate::cpu::test_lock::LEVEL.lock().unwrap_or_else(|e| e.into_inner());
        for level in crate::cpu::simd_levels() {
            crate::cpu::set_simd_level(level).unwrap();
            widths();
        }
        crate::cpu::set_simd_level(crate::cpu::best_simd_level()).unwrap();
    }

    fn widths() {
        // Widths whose interiors are a multiple of 32 bytes and ones that need an overlapping last block.
        check::<1>(34, 1);
        check::<3>(13, 10);
        check::<3>(40, 11);
        check::<1>(45, 2);
        check::<2>(19, 3);
        check::<4>(10, 4);
        check::<4>(23, 5);
        check::<8>(6, 6);
        check::<8>(13, 7);
        check::<16>(4, 8);
        check::<32>(3, 9);
    }

    /// [`row`] on a 3-row image, for the top, middle and bottom output rows, with SAME
    /// (`pad_left` 1, `out_w = w`) or VALID (0, `w - 2`) columns: every pixel it reports written
    /// (with AVX2 all of them) equals TFLite's reference sum over the taps inside the image,
    /// and it writes nothing else.
    fn check_row<const C: usize>(w: usize, pad_left: usize, seed: u32) {
        let row_len = w * C;
        let x = bytes(seed, 3 * row_len);
        let filter = bytes(seed ^ 0x5a, 9 * C);
        let input_offset = 11; // input zero point -11
        let bias: Vec<i32> = (0..C).map(|c| 500 - c as i32 * 97).collect();
        let m: Vec<FixedMultiplier> = (0..C).map(|c| FixedMultiplier::from_real(0.0009 + c as f64 * 2.3e-4)).collect();
        let act = ActivationRange::int8(FusedActivation::Relu, QuantParams { scale: 0.1, zero_point: -128 });
        let requant = ChannelRequant::<C>::new(&m, -128, act);
        let wt: [[i16; C]; 9] = core::array::from_fn(|t| core::array::from_fn(|c| filter[t * C + c] as i16));
        let folded: [i32; C] = core::array::from_fn(|c| bias[c] + input_offset * (0..9).map(|t| filter[t * C + c] as i32).sum::<i32>());
        let Some(pat) = RowPattern::new::<C>(&wt, &folded, &requant) else { return };
        let s = crate::shape::Shape4::new(1, 3, w, C);
        let out_w = if pad_left == 1 { w } else { w - 2 };
        let interior = pad_left..w + pad_left - 2;
        for oy in 0..3 {
            let mut got = std::vec![0x55_i8; out_w * C];
            let done = row::<C>(&pat, &x, s, 0, oy as isize - 1, -input_offset as i8, interior.clone(), out_w, pad_left, &mut got);
            let avx2 = crate::cpu::simd_level() == SimdLevel::Avx2 && out_w * C >= step(C);
            if avx2 {
                assert_eq!(done, Some(0..out_w), "C={C} w={w} pad_left={pad_left}: AVX2 writes whole rows");
            }
            let Some(done) = done else { continue };
            assert_eq!(done, if avx2 { 0..out_w } else { interior.clone() }, "C={C} w={w} pad_left={pad_left}");
            for ox in 0..out_w {
                for c in 0..C {
                    let mut acc = bias[c];
                    for t in 0..9 {
                        let (iy, ix) = ((oy + t / 3) as isize - 1, (ox + t % 3) as isize - pad_left as isize);
                        if (0..3).contains(&iy) && (0..w as isize).contains(&ix) {
                            acc += (x[iy as usize * row_len + ix as usize * C + c] as i32 + input_offset) * filter[t * C + c] as i32;
                        }
                    }
                    let v = (multiply_by_quantized_multiplier(acc, m[c].multiplier, m[c].shift) - 128).clamp(act.min, act.max);
                    let want = if done.contains(&ox) { v } else { 0x55 };
                    assert_eq!(got[ox * C + c] as i32, want, "C={C} w={w} pad_left={pad_left} row {oy} pixel {ox} channel {c}");
                }
            }
        }
    }

    #[test]
    fn rows_with_their_border_pixels_equal_the_reference_sum() {
        let _level = crate::cpu::test_lock::LEVEL.lock().unwrap_or_else(|e| e.into_inner());
        for level in crate::cpu::simd_levels() {
            crate::cpu::set_simd_level(level).unwrap();
            // Rows of exactly one block, of blocks that overlap at the end, and wide ones, with
            // SAME and VALID columns.
            for pad_left in [1, 0] {
                check_row::<3>(11, pad_left, 21);
                check_row::<3>(80, pad_left, 22);
                check_row::<4>(8, pad_left, 23);
                check_row::<4>(23, pad_left, 24);
                check_row::<5>(9, pad_left, 30);
                check_row::<5>(17, pad_left, 31);
                check_row::<8>(5, pad_left, 25);
                check_row::<8>(40, pad_left, 26);
                check_row::<16>(3, pad_left, 27);
                check_row::<16>(20, pad_left, 28);
                check_row::<32>(4, pad_left, 29);
            }
        }
        crate::cpu::set_simd_level(crate::cpu::best_simd_level()).unwrap();
    }

    #[test]
    fn narrow_rows_are_declined() {
        let requant = ChannelRequant::<4>::new(&[FixedMultiplier::from_real(0.01); 4], -128, ActivationRange { min: -128, max: 127 });
        let pat = RowPattern::new::<4>(&[[0; 4]; 9], &[0; 4], &requant).unwrap();
        let x = [0_i8; 9 * 4];
        let mut out = [0_i8; 9 * 4];
        assert!(!interior_row::<4>(&pat, &[&x, &x, &x], 1..8, 1, &mut out), "7 pixels × 4 channels < 32 bytes");
    }
}
