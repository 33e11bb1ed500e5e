//! The byte-floored 3×3 depthwise conv (stride 1, multiplier 1, depth 4, 8 or 16) on the
//! Arm DSP extension: a row's pixels in one assembly loop over a table that the code generator
//! builds once per layer ([`table`]) and the firmware keeps in flash.
//!
//! Against the four-channel path of `fast_3x3.rs` (the same taps, SXTB16 and SMLAxy), three
//! changes cut the instructions per pixel and per row:
//! - the loop over pixels and channel groups runs inside the assembly, so no bounds check,
//!   spilled pointer or reloaded counter runs per pixel;
//! - requantization takes SMMLAR's rounded high word on a doubled accumulator
//!   ([`crate::quant::doubled`]), so no 64-bit nudge is loaded per lane;
//! - nothing is prepared per row: the weights, biases and lanes are read as packed.
//!
//! [`table`] declines a layer whose folded bias is too large to double. Off the DSP build the
//! same loop runs in Rust, for the tests that tie the table to the general kernel.

#[cfg(any(nanou_dsp, test))]
use core::ops::Range;

#[cfg(any(nanou_dsp, test))]
use super::general::DepthwiseParams;
use crate::dual16::pack;
use crate::quant::FixedMultiplier;
use crate::quant::doubled::{doubled_bias, lane};
#[cfg(any(nanou_dsp, test))]
use crate::shape::{Shape4, valid_taps};
#[cfg(nanou_dsp)]
use crate::dual16::lane_macs;

/// Deepest layer a table holds.
pub const MAX_C: usize = 16;

/// Words per four-channel group: per tap the doubled weights as lane pairs (g, g+2) and
/// (g+1, g+3) (SXTB16's order), then the four doubled folded biases, then per channel the
/// multiplier, SMMLAR's addend `2^(rs-1)` and the shift `rs`.
pub const GROUP_WORDS: usize = 34;
const BIAS: usize = 18;
const LANES: usize = 22;

/// One four-channel group of a table.
pub type Group = [u32; GROUP_WORDS];

/// Whether the table kernel has a path for depth `c`: 4, 8 and 16, the depths Nano-U has, each
/// checked byte for byte against LiteRT under QEMU (as [`crate::conv::dsp_1x1::takes`]).
pub const fn takes(c: usize) -> bool {
    matches!(c, 4 | 8 | 16)
}

/// The table of a byte-floored 3×3 depthwise layer of depth `c` ([`takes`]), groups
/// `0..c / 4` of the result: `filter` tap-major (`9·c`), the layer's bias,
/// input offset and multipliers. `None` if a folded bias is too large to double or the depth
/// does not fit.
pub fn table(filter: &[i8], bias: Option<&[i32]>, input_offset: i32, multipliers: &[FixedMultiplier], c: usize) -> Option<[Group; MAX_C / 4]> {
    if !takes(c) || filter.len() != 9 * c || multipliers.len() != c || bias.is_some_and(|b| b.len() != c) {
        return None;
    }
    let mut groups = [[0; GROUP_WORDS]; MAX_C / 4];
    for (g, group) in groups.iter_mut().enumerate().take(c / 4) {
        let w = |t: usize, k: usize| 2 * filter[t * c + 4 * g + k] as i16;
        for t in 0..9 {
            group[2 * t] = pack(w(t, 0), w(t, 2));
            group[2 * t + 1] = pack(w(t, 1), w(t, 3));
        }
        for k in 0..4 {
            let ch = 4 * g + k;
            let sum: i32 = (0..9).map(|t| filter[t * c + ch] as i32).sum();
            let folded = bias.map_or(0, |b| b[ch]).wrapping_add(input_offset.wrapping_mul(sum));
            group[BIAS + k] = doubled_bias(folded, (0..9).map(|t| filter[t * c + ch] as i32))?;
            group[LANES + 3 * k..][..3].copy_from_slice(&lane(multipliers[ch])?);
        }
    }
    Some(groups)
}

/// Channel `c` of a table: its nine doubled weights (tap-major), its doubled folded bias and
/// its lane words `[m, 2^(rs-1), rs]`, for cores that read the table one channel at a time.
#[cfg(any(target_arch = "riscv32", test))]
pub(crate) fn channel(t: &[Group], c: usize) -> ([i32; 9], i32, [u32; 3]) {
    let (g, k) = (&t[c / 4], c % 4);
    // Channel k's weight is the low (k < 2) or high lane of pair word `2·tap + k % 2`: shifted
    // to the top, then sign-extended down.
    let up = if k < 2 { 16 } else { 0 };
    let weights = core::array::from_fn(|tap| ((g[2 * tap + k % 2] << up) as i32) >> 16);
    (weights, g[BIAS + k] as i32, [g[LANES + 3 * k], g[LANES + 3 * k + 1], g[LANES + 3 * k + 2]])
}

/// Output rows `rows` of the conv, as `fast_3x3::depthwise_3x3` computes them: each row's
/// interior in one [`pixels`] call, every other pixel from its gathered window, whose taps
/// outside the image hold the input zero point (then `x + input_offset` is 0: TFLite's
/// skipped tap, so the folded bias applies as in the interior).
#[cfg(any(nanou_dsp, test))]
pub(crate) fn rows<const C: usize>(t: &[Group], p: &DepthwiseParams<'_>, s: Shape4, input: &[i8], rows: Range<usize>, output: &mut [i8]) {
    let win = &p.window;
    let row_len = s.w * C;
    let x_lo = win.pad_left.min(win.out_w);
    let x_hi = (s.w + win.pad_left).saturating_sub(2).clamp(x_lo, win.out_w);
    let zero_point = (-p.input_offset) as i8;
    if win.out_w == 0 {
        return;
    }
    for (r, out_row) in rows.zip(output.chunks_exact_mut(win.out_w * C)) {
        let (b, oy) = (r / win.out_h, r % win.out_h);
        let iy0 = oy as isize - win.pad_top as isize;
        let (fy0, fy1) = valid_taps(iy0, 3, 1, s.h);
        let interior = if fy0 == 0 && fy1 == 3 { x_lo..x_hi } else { 0..0 };
        if !interior.is_empty() {
            let base = s.offset(b, iy0 as usize, interior.start - win.pad_left, 0);
            pixels::<C>(t, &input[base..], row_len, interior.len(), &mut out_row[interior.start * C..]);
        }
        for ox in (0..win.out_w).filter(|ox| !interior.contains(ox)) {
            let ix0 = ox as isize - win.pad_left as isize;
            let (fx0, fx1) = valid_taps(ix0, 3, 1, s.w);
            let mut taps = [[zero_point; C]; 9];
            for ty in fy0..fy1 {
                for tx in fx0..fx1 {
                    let at = s.offset(b, (iy0 + ty as isize) as usize, (ix0 + tx as isize) as usize, 0);
                    taps[ty * 3 + tx].copy_from_slice(&input[at..at + C]);
                }
            }
            pixels::<C>(t, taps.as_flattened(), 3 * C, 1, &mut out_row[ox * C..]);
        }
    }
}

/// Output pixels `0..n` into `out[..n·C]`: pixel `i`'s window starts at `taps[i·C..]`, its
/// three rows `row_len` bytes apart.
#[cfg(any(nanou_dsp, test))]
#[inline(never)]
fn pixels<const C: usize>(t: &[Group], taps: &[i8], row_len: usize, n: usize, out: &mut [i8]) {
    // Other depths are instantiated (the callers' check runs at run time) but never called.
    debug_assert!(takes(C));
    if n == 0 || !takes(C) {
        return;
    }
    let t = &t[..C / 4];
    let taps = &taps[..2 * row_len + (n + 2) * C];
    let out = &mut out[..n * C];
    #[cfg(nanou_dsp)]
    dsp_pixels::<C>(t, taps, row_len, n, out);
    #[cfg(not(nanou_dsp))]
    for (i, px) in out.chunks_exact_mut(C).enumerate() {
        for (gi, (group, q)) in t.iter().zip(px.chunks_exact_mut(4)).enumerate() {
            let g = 4 * gi;
            let mut acc: [i32; 4] = core::array::from_fn(|k| group[BIAS + k] as i32);
            for tap in 0..9 {
                let at = i * C + tap / 3 * row_len + tap % 3 * C + g;
                crate::dual16::quad_tap(&mut acc, &taps[at..], [group[2 * tap], group[2 * tap + 1]]);
            }
            for (k, o) in q.iter_mut().enumerate() {
                *o = crate::quant::doubled::apply(acc[k], [0, 1, 2].map(|j| group[LANES + 3 * k + j]));
            }
        }
    }
}

/// One channel group of [`dsp_pixels`]: group `$g`'s 9 taps and its requantized word.
#[cfg(nanou_dsp)]
macro_rules! group {
    ($g:literal) => {
        concat!(
            "ldrd {a0}, {a1}, [{w}, #", $g, "*136 + 72]\n",
            "ldrd {a2}, {a3}, [{w}, #", $g, "*136 + 80]\n",
            tap!($g, "0", "0"), tap!($g, "{c1}", "8"), tap!($g, "{c2}", "16"),
            "add {p}, {p}, {rl}\n",
            tap!($g, "0", "24"), tap!($g, "{c1}", "32"), tap!($g, "{c2}", "40"),
            "add {p}, {p}, {rl}\n",
            tap!($g, "0", "48"), tap!($g, "{c1}", "56"), tap!($g, "{c2}", "64"),
            "sub {p}, {p}, {rl}, lsl #1\n",
            lane!($g, "{a0}", "0"), lane!($g, "{a1}", "12"), lane!($g, "{a2}", "24"), lane!($g, "{a3}", "36"),
            "orr {a0}, {a0}, {a1}, lsl #8\n",
            "orr {a0}, {a0}, {a2}, lsl #16\n",
            "orr {a0}, {a0}, {a3}, lsl #24\n",
            "eor {a0}, {a0}, #0x80808080\n",
            // Unaligned word stores are allowed on ARMv7E-M.
            "str {a0}, [{q}, #", $g, "*4]\n",
        )
    };
}

/// One tap: the group's four channel bytes at column offset `$col` of the current window row,
/// times the weight pairs at byte `$wat` of the group's table.
#[cfg(nanou_dsp)]
macro_rules! tap {
    ($g:literal, $col:literal, $wat:literal) => {
        concat!(
            "ldr {x}, [{p}, #", $g, "*4 + ", $col, "]\n",
            "ldrd {wa}, {wb}, [{w}, #", $g, "*136 + ", $wat, "]\n",
            lane_macs!(),
            "\n",
        )
    };
}

/// One channel's requantization: SMMLAR of the doubled accumulator, the shift, USAT.
#[cfg(nanou_dsp)]
macro_rules! lane {
    ($g:literal, $acc:literal, $at:literal) => {
        concat!(
            "ldrd {x}, {o}, [{w}, #", $g, "*136 + 88 + ", $at, "]\n",
            "ldr {wa}, [{w}, #", $g, "*136 + 96 + ", $at, "]\n",
            "smmlar ", $acc, ", ", $acc, ", {x}, {o}\n",
            "asr ", $acc, ", ", $acc, ", {wa}\n",
            "usat ", $acc, ", #8, ", $acc, "\n",
        )
    };
}

/// [`pixels`] in assembly: 102 instructions per group and pixel (9 taps of 8, the bias,
/// 4 lanes of 5, the packed store), 5 per pixel for the loop.
#[cfg(nanou_dsp)]
#[inline(always)]
fn dsp_pixels<const C: usize>(t: &[Group], taps: &[i8], row_len: usize, n: usize, out: &mut [i8]) {
    macro_rules! run {
        ($($g:literal)*) => {
            // SAFETY: pixel `i < n` reads `taps[i·C + ty·row_len + tx·C + 4g..][..4]` for
            // ty, tx < 3 and g < C/4 (within `2·row_len + (n + 2)·C`, the length checked by
            // `pixels`), its group words of `t`, and writes `out[i·C..][..C]` (`n·C` bytes,
            // checked too). The end pointer is pushed and popped: the stack is restored.
            unsafe {
                core::arch::asm!(
                    "push {{{x}}}",
                    "2:",
                    $(group!($g),)*
                    "add {p}, {p}, #{c1}",
                    "add {q}, {q}, #{c1}",
                    "ldr {x}, [sp]",
                    "cmp {q}, {x}",
                    "bne 2b",
                    "add sp, sp, #4",
                    p = inout(reg) taps.as_ptr() => _,
                    q = inout(reg) out.as_mut_ptr() => _,
                    x = inout(reg) out.as_mut_ptr().add(n * C) => _,
                    w = in(reg) t.as_ptr(),
                    rl = in(reg) row_len,
                    c1 = const C,
                    c2 = const 2 * C,
                    o = out(reg) _,
                    wa = out(reg) _,
                    wb = out(reg) _,
                    a0 = out(reg) _,
                    a1 = out(reg) _,
                    a2 = out(reg) _,
                    a3 = out(reg) _,
                );
            }
        };
    }
    match C {
        4 => run!("0"),
        8 => run!("0" "1"),
        _ => run!("0" "1" "2" "3"),
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use std::vec;
    use std::vec::Vec;

    use super::*;
    use crate::quant::{FixedMultiplier, FusedActivation, QuantParams, requant_form};
    use crate::shape::{Padding, WindowSpec};
    use crate::test_bytes::bytes;

    /// The table's rows equal the general kernel's, border pixels included, for SAME and
    /// VALID windows, every depth the table takes, and shifts from 1 to 29.
    fn check<const C: usize>(h: usize, w: usize, padding: Padding, seed: u32) {
        let s = Shape4::new(1, h, w, C);
        let x = bytes(seed, s.len());
        let filter = bytes(seed ^ 0x5a5a, 9 * C);
        let bias: Vec<i32> = (0..C).map(|c| (c as i32 * 7919 - 40_000) * if c % 3 == 0 { 97 } else { 1 }).collect();
        // Filter scales that make the multipliers 0.75 · 2^-k: right shifts k from 1 to 29.
        let shift = |c: usize| if c == C - 1 { 29 } else { 1 + (5 * c as i32 + seed as i32) % 20 };
        let scales: Vec<f32> = (0..C).map(|c| 0.75 * 12.0 * (2.0_f32).powi(-shift(c))).collect();
        let qi = QuantParams { scale: 0.05, zero_point: -11 };
        let qo = QuantParams { scale: 0.6, zero_point: -128 };
        let mut m = vec![FixedMultiplier::default(); C];
        let p = DepthwiseParams::new(WindowSpec::new(padding, 3, 3, 1, 1), 1, s, qi, &scales, qo, FusedActivation::None, &mut m).unwrap();
        assert_eq!(requant_form::of(p.multipliers, p.output_offset, p.activation), requant_form::BYTE_FLOORED, "C={C}");
        let o = Shape4::new(1, p.window.out_h, p.window.out_w, C);
        let mut want = vec![0_i8; o.len()];
        crate::depthwise_conv::depthwise_rows_general(&p, s, &x, &filter, Some(&bias), C, 0..o.h, &mut want);
        let t = table(&filter, Some(&bias), p.input_offset, p.multipliers, C).expect("folded biases in range");
        let mut got = vec![0x55_i8; o.len()];
        rows::<C>(&t, &p, s, &x, 0..o.h, &mut got);
        assert_eq!(got, want, "C={C} {h}×{w} {padding:?}");
        // RV32 slides the same table channel by channel, one output row over the input rows
        // its window reads (as the row stages pass them).
        for oy in 0..o.h {
            let iy0 = oy as isize - p.window.pad_top as isize;
            let (lo, hi) = (iy0.max(0) as usize, ((iy0 + 3) as usize).min(h));
            let mut shifted = p;
            shifted.window.pad_top = (lo as isize - iy0) as usize;
            shifted.window.out_h = 1;
            let row_len = o.w * C;
            let mut got = vec![0x55_i8; row_len];
            assert!(crate::depthwise_conv::fast_3x3::table_row::<C>(|c| channel(&t, c), &shifted, Shape4::new(1, hi - lo, w, C), &x[lo * w * C..hi * w * C], &mut got));
            assert_eq!(got, want[oy * row_len..][..row_len], "RV32 C={C} {h}×{w} {padding:?} row {oy}");
        }
    }

    #[test]
    fn rows_equal_the_general_kernel() {
        for (i, padding) in [Padding::Same, Padding::Valid].into_iter().enumerate() {
            let seed = 1 + 10 * i as u32;
            check::<4>(5, 7, padding, seed);
            check::<8>(4, 6, padding, seed + 1);
            check::<16>(3, 5, padding, seed + 2);
            check::<16>(6, 3, padding, seed + 3);
            check::<16>(2, 2, padding, seed + 4);
        }
    }

    #[test]
    fn a_channel_whose_accumulators_could_reach_2_to_29_is_declined() {
        let s = Shape4::new(1, 3, 3, 4);
        let mut m = [FixedMultiplier::default(); 4];
        let qo = QuantParams { scale: 1.0, zero_point: -128 };
        let p = DepthwiseParams::new(WindowSpec::new(Padding::Same, 3, 3, 1, 1), 1, s, QuantParams { scale: 0.5, zero_point: 0 }, &[0.25; 4], qo, FusedActivation::None, &mut m).unwrap();
        let filter = [1_i8; 36];
        let t = |b: [i32; 4]| table(&filter, Some(&b), p.input_offset, p.multipliers, 4);
        // Nine weights of 1 reach 9·128 = 1,152: from 2^29 - 1,152 an accumulator could reach 2^29.
        assert!(t([0, (1 << 29) - 1153, 0, 0]).is_some());
        assert!(t([0, (1 << 29) - 1152, 0, 0]).is_none());
        assert!(t([0, 0, 1152 - (1 << 29), 0]).is_none());
        // Depths the kernel has no path for.
        assert!(table(&[1; 27], None, 0, &p.multipliers[..3], 3).is_none());
    }
}
