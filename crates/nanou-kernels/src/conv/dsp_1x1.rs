//! The byte-floored pointwise conv (1×1, stride 1) on the Arm DSP extension: a row's pixels
//! and every output channel in one assembly loop over a table that the code generator builds
//! once per layer ([`table`]) and the firmware keeps in flash.
//!
//! Each output channel's record holds its doubled folded bias, its requantization lane
//! ([`crate::quant::doubled`]) and its doubled weights as 16-bit lane pairs (input channels
//! (4k, 4k+2) and (4k+1, 4k+3), SXTB16's order), so a channel costs one SMLAD per two inputs,
//! three loads and five instructions of requantization and store, with no loop: the channels
//! are unrolled and the table pointer walks the records. A pixel's input pairs stay in
//! registers up to 8 input channels, and go to the stack for 16. Input depth 3 (an RGB image)
//! reads as 4 with a zero fourth weight.

use crate::quant::FixedMultiplier;
use crate::quant::doubled::{doubled_bias, lane};
#[cfg(all(feature = "fast-paths", any(target_arch = "riscv32", test)))]
use crate::quant::quadrupled::Quadrupled;

/// Deepest input a table holds.
pub const MAX_CI: usize = 16;

/// Words of one output channel's record for input depth `ci`: the doubled folded bias, the
/// three lane words, then `ci` rounded up to 4, halved, in lane pairs.
pub const fn channel_words(ci: usize) -> usize {
    4 + ci.div_ceil(4) * 2
}

/// Whether the table kernel has a path for `ci → co`: the depths Nano-U has, each checked
/// byte for byte against LiteRT under QEMU (`scripts/mcu-measure.sh` on the published models
/// and random-weight Nano-U at 60×80 and 120×160).
pub const fn takes(ci: usize, co: usize) -> bool {
    matches!(ci, 3 | 4 | 8 | 16) && matches!(co, 4 | 8 | 16)
}

/// Fills `out` (`co · channel_words(ci)` words) with the table of a byte-floored pointwise
/// layer: `filter` `co × ci`, its bias, input offset and multipliers. `None` if the depths have
/// no path ([`takes`]), a size is off, or a folded bias is too large to double.
pub fn table(filter: &[i8], bias: Option<&[i32]>, input_offset: i32, multipliers: &[FixedMultiplier], ci: usize, out: &mut [u32]) -> Option<()> {
    let co = multipliers.len();
    let words = channel_words(ci);
    if !takes(ci, co) || filter.len() != ci * co || bias.is_some_and(|b| b.len() != co) || out.len() != co * words {
        return None;
    }
    for (oc, (rec, w)) in out.chunks_exact_mut(words).zip(filter.chunks_exact(ci)).enumerate() {
        let sum: i32 = w.iter().map(|&v| v as i32).sum();
        rec[0] = doubled_bias(bias.map_or(0, |b| b[oc]).wrapping_add(input_offset.wrapping_mul(sum)), w.iter().map(|&v| v as i32))?;
        rec[1..4].copy_from_slice(&lane(multipliers[oc])?);
        let w2 = |i: usize| w.get(i).map_or(0, |&v| 2 * v as i16);
        for (k, pair) in rec[4..].chunks_exact_mut(2).enumerate() {
            pair[0] = crate::dual16::pack(w2(4 * k), w2(4 * k + 2));
            pair[1] = crate::dual16::pack(w2(4 * k + 1), w2(4 * k + 3));
        }
    }
    Some(())
}

/// [`row`] on RV32, from the table's folded biases and 32-bit requantization lanes
/// ([`Quadrupled`]: every tabled channel is bounded and shifts at most 29) and the layer's
/// `filter` (the table's doubled weight pairs would cost shifts to unpack): one dot product
/// per output channel with the pixel in registers, and no set-up per row.
#[cfg(all(feature = "fast-paths", any(target_arch = "riscv32", test)))]
#[inline(always)]
pub(crate) fn rv32_row<const CI: usize, const CO: usize>(t: &[u32], filter: &[i8], input: &[i8], output: &mut [i8]) {
    let words = channel_words(CI);
    let rec = |oc: usize| &t[oc * words..][..4];
    let folded_bias: [i32; CO] = core::array::from_fn(|oc| rec(oc)[0] as i32 >> 1);
    let quads: [Quadrupled; CO] = core::array::from_fn(|oc| Quadrupled::of_lane(rec(oc)[1], rec(oc)[3]));
    // 16 → 16 in assembly (LLVM spills there; at 16 → 8 its unrolled loop is as short).
    #[cfg(target_arch = "riscv32")]
    if CI == 16 && CO == 16 {
        let n = output.len() / CO.max(1);
        let filter = &filter[..16 * CO];
        // The row stage has checked that both rows hold `n` whole pixels; n = 0 writes nothing.
        // (Falling through to the loop below instead cost 384 B more stack.)
        debug_assert_eq!(input.len(), 16 * n);
        if n == 0 || input.len() < 16 * n {
            return;
        }
        let chans: [super::rv32_1x1::Channel; CO] = core::array::from_fn(|oc| {
            let (m, add, shift) = quads[oc].parts();
            [folded_bias[oc], m, add, shift as i32]
        });
        // SAFETY: the filter's 16·CO bytes and `n` whole pixels of input and output (checked
        // just above); a tabled layer's accumulators stay below 2^29.
        unsafe { super::rv32_1x1::row16::<CO>(&chans, filter.as_ptr(), input.as_ptr(), output.as_mut_ptr(), n) };
        return;
    }
    crate::conv::fast_1x1::dots::<CI, CO>(input, &filter[..CI * CO], &folded_bias, output, |oc, acc| quads[oc].apply(acc));
}

/// One row: `output` (`n · CO` bytes) from `input` (`n · CI`) and the layer's table `t`. The
/// callers check the sizes and that [`takes`] holds. Out of line: one copy per depth pair,
/// however many layers share it (7 KB less flash for TinyAgri than one per layer).
#[cfg(any(nanou_dsp, test))]
#[inline(never)]
pub(crate) fn row<const CI: usize, const CO: usize>(t: &[u32], input: &[i8], output: &mut [i8]) {
    let n = output.len() / CO.max(1);
    if n == 0 || !takes(CI, CO) {
        return;
    }
    let (t, input, output) = (&t[..CO * channel_words(CI)], &input[..n * CI], &mut output[..n * CO]);
    #[cfg(nanou_dsp)]
    dsp_row::<CI, CO>(t, input, output);
    #[cfg(not(nanou_dsp))]
    for (x, out) in input.chunks_exact(CI).zip(output.chunks_exact_mut(CO)) {
        let xs = |i: usize| x.get(i).map_or(0, |&v| v as i16);
        for (rec, o) in t.chunks_exact(channel_words(CI)).zip(out.iter_mut()) {
            let mut acc = rec[0] as i32;
            for (k, pair) in rec[4..].chunks_exact(2).enumerate() {
                let (even, odd) = (crate::dual16::pack(xs(4 * k), xs(4 * k + 2)), crate::dual16::pack(xs(4 * k + 1), xs(4 * k + 3)));
                acc = crate::dual16::dot2(crate::dual16::dot2(acc, even, pair[0]), odd, pair[1]);
            }
            *o = crate::quant::doubled::apply(acc, [rec[1], rec[2], rec[3]]);
        }
    }
}

/// Channel `oc`'s record, with the pixel's input pairs in `{x0}`–`{x3}`: the bias and
/// multiplier (advancing `{t}` past the record), the dot product, the requantized byte.
#[cfg(nanou_dsp)]
macro_rules! channel_in_registers {
    ($s:literal, $dots:expr) => {
        concat!(
            "ldrd {acc}, {w2}, [{t}], #", $s, "\n",
            $dots,
            "ldrd {w0}, {w1}, [{t}, #8 - ", $s, "]\n",
            "smmlar {acc}, {acc}, {w2}, {w0}\n",
            "asr {acc}, {acc}, {w1}\n",
            "usat {acc}, #8, {acc}\n",
            "eor {acc}, {acc}, #128\n",
            "strb {acc}, [{q}], #1\n",
        )
    };
}

/// The dot product of register pairs `{xa}`, `{xb}` with the record's pairs at byte `$at`.
#[cfg(nanou_dsp)]
macro_rules! dot {
    ($s:literal, $at:literal, $xa:literal, $xb:literal) => {
        concat!(
            "ldrd {w0}, {w1}, [{t}, #", $at, " - ", $s, "]\n",
            "smlad {acc}, ", $xa, ", {w0}, {acc}\n",
            "smlad {acc}, ", $xb, ", {w1}, {acc}\n",
        )
    };
}

/// The dot product of the stacked pairs at `[sp, #$sp]` with the record's pairs at `$at`.
#[cfg(nanou_dsp)]
macro_rules! dot_stacked {
    ($s:literal, $at:literal, $sp:literal) => {
        concat!("ldrd {x0}, {x1}, [sp, #", $sp, "]\n", dot!($s, $at, "{x0}", "{x1}"))
    };
}

/// `$c` repeated for `CO` output channels (the arms of [`takes`]).
#[cfg(nanou_dsp)]
macro_rules! channels {
    ($co:expr, $run:ident, $c:expr) => {
        match $co {
            4 => $run!(concat!($c, $c, $c, $c)),
            8 => $run!(concat!($c, $c, $c, $c, $c, $c, $c, $c)),
            _ => $run!(concat!($c, $c, $c, $c, $c, $c, $c, $c, $c, $c, $c, $c, $c, $c, $c, $c)),
        }
    };
}

/// [`row`] in assembly. Per pixel: the input words, SXTB16 into lane pairs, every channel's
/// record ([`channel_in_registers`]), the table pointer reset, the loop test against the end
/// pointer pushed at the start.
#[cfg(nanou_dsp)]
#[inline(always)]
fn dsp_row<const CI: usize, const CO: usize>(t: &[u32], input: &[i8], output: &mut [i8]) {
    let end = output.as_mut_ptr_range().end;
    // SAFETY (every arm): pixel `i` reads `input[i·CI..][..CI]` (3 bytes as a halfword and a
    // byte for CI = 3; whole words otherwise, unaligned loads being allowed on ARMv7E-M),
    // the `CO` records of `t` (word-aligned, `CO · channel_words(CI)` words: `row` checked
    // the length) and writes `output[i·CO..][..CO]`; `row` checked both slices hold `n`
    // pixels. The stack is restored before the block ends.
    // One pixel loop for every depth: `$frame` bytes of stack for the lane pairs (0 when they
    // stay in registers), `$load` reads the pixel and splits it, `$body` is the channels.
    macro_rules! pixel_loop {
        ($frame:literal, $load:expr, $body:expr) => {
            unsafe {
                core::arch::asm!(
                    "push {{{w0}}}",
                    concat!("sub sp, sp, #", $frame),
                    // Depths up to 4 and the stacked depth leave some pair registers unused.
                    "/* {x2} {x3} */",
                    "2:",
                    $load,
                    $body,
                    "sub {t}, {t}, #{rewind}",
                    concat!("ldr {w0}, [sp, #", $frame, "]"),
                    "cmp {q}, {w0}",
                    "bne 2b",
                    concat!("add sp, sp, #", $frame, " + 4"),
                    p = inout(reg) input.as_ptr() => _,
                    q = inout(reg) output.as_mut_ptr() => _,
                    t = inout(reg) t.as_ptr() => _,
                    w0 = inout(reg) end => _,
                    rewind = const CO * 4 * channel_words(CI),
                    w1 = out(reg) _,
                    w2 = out(reg) _,
                    acc = out(reg) _,
                    x0 = out(reg) _,
                    x1 = out(reg) _,
                    x2 = out(reg) _,
                    x3 = out(reg) _,
                );
            }
        };
    }
    macro_rules! in_registers {
        ($load:expr, $body:expr) => {
            pixel_loop!("0", $load, $body)
        };
    }
    // Depth 16: the four words' lane pairs to `[sp, #0..32)`.
    macro_rules! stacked {
        ($body:expr) => {
            pixel_loop!(
                "32",
                concat!(
                    "ldr {w0}, [{p}]\nldr {w1}, [{p}, #4]\n",
                    "sxtb16 {x1}, {w0}, ror #8\nsxtb16 {x0}, {w0}\nstrd {x0}, {x1}, [sp]\n",
                    "sxtb16 {x1}, {w1}, ror #8\nsxtb16 {x0}, {w1}\nstrd {x0}, {x1}, [sp, #8]\n",
                    "ldr {w0}, [{p}, #8]\nldr {w1}, [{p}, #12]\nadd {p}, {p}, #16\n",
                    "sxtb16 {x1}, {w0}, ror #8\nsxtb16 {x0}, {w0}\nstrd {x0}, {x1}, [sp, #16]\n",
                    "sxtb16 {x1}, {w1}, ror #8\nsxtb16 {x0}, {w1}\nstrd {x0}, {x1}, [sp, #24]\n",
                ),
                $body
            )
        };
    }
    // The pixel's input words, split into lane pairs: channels (0, 2) in x0, (1, 3) in x1,
    // (4, 6) in x2, (5, 7) in x3.
    macro_rules! pairs_0 {
        () => {
            "sxtb16 {x1}, {w0}, ror #8\nsxtb16 {x0}, {w0}\n"
        };
    }
    macro_rules! ci3 {
        ($body:expr) => {
            in_registers!(concat!("ldrh {w0}, [{p}]\nldrb {w1}, [{p}, #2]\norr {w0}, {w0}, {w1}, lsl #16\nadd {p}, {p}, #3\n", pairs_0!()), $body)
        };
    }
    macro_rules! ci4 {
        ($body:expr) => {
            in_registers!(concat!("ldr {w0}, [{p}], #4\n", pairs_0!()), $body)
        };
    }
    macro_rules! ci8 {
        ($body:expr) => {
            in_registers!(concat!("ldr {w0}, [{p}]\nldr {w1}, [{p}, #4]\nadd {p}, {p}, #8\n", pairs_0!(), "sxtb16 {x3}, {w1}, ror #8\nsxtb16 {x2}, {w1}\n"), $body)
        };
    }
    macro_rules! ci16 {
        ($body:expr) => {
            stacked!($body)
        };
    }
    match CI {
        3 => channels!(CO, ci3, channel_in_registers!("24", dot!("24", "16", "{x0}", "{x1}"))),
        4 => channels!(CO, ci4, channel_in_registers!("24", dot!("24", "16", "{x0}", "{x1}"))),
        8 => channels!(CO, ci8, channel_in_registers!("32", concat!(dot!("32", "16", "{x0}", "{x1}"), dot!("32", "24", "{x2}", "{x3}")))),
        _ => channels!(CO, ci16, channel_in_registers!("48", concat!(dot_stacked!("48", "16", "0"), dot_stacked!("48", "24", "8"), dot_stacked!("48", "32", "16"), dot_stacked!("48", "40", "24")))),
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use std::vec;
    use std::vec::Vec;

    use super::*;
    use crate::conv::ConvParams;
    use crate::quant::{FusedActivation, QuantParams, requant_form};
    use crate::shape::{Padding, Shape4, WindowSpec};
    use crate::test_bytes::bytes;

    /// The table's rows (the Cortex-M4 kernel's twin and RV32's) equal the general pointwise
    /// kernel's for every depth pair it takes, with shifts from 1 to 29 and biases of both signs.
    fn check<const CI: usize, const CO: usize>(seed: u32) {
        let px = 7;
        let s = Shape4::new(1, 1, px, CI);
        let x = bytes(seed, px * CI);
        let filter = bytes(seed ^ 0x3c3c, CI * CO);
        let bias: Vec<i32> = (0..CO).map(|c| (c as i32 * 7919 - 30_000) * if c % 3 == 0 { 61 } else { 1 }).collect();
        let shift = |c: usize| if c == CO - 1 { 29 } else { 1 + (7 * c as i32 + seed as i32) % 18 };
        // Filter scales that make the multipliers 0.75 · 2^-k: right shifts k.
        let scales: Vec<f32> = (0..CO).map(|c| 0.75 * 12.0 * (2.0_f32).powi(-shift(c))).collect();
        let (qi, qo) = (QuantParams { scale: 0.05, zero_point: 9 }, QuantParams { scale: 0.6, zero_point: -128 });
        let mut m = vec![FixedMultiplier::default(); CO];
        let p = ConvParams::new(WindowSpec::new(Padding::Valid, 1, 1, 1, 1), s, qi, &scales, qo, FusedActivation::None, &mut m).unwrap();
        assert_eq!(requant_form::of(p.multipliers, p.output_offset, p.activation), requant_form::BYTE_FLOORED);
        let mut want = vec![0_i8; px * CO];
        crate::conv::fast_1x1::pointwise_general(&p, CI, CO, &x, &filter, Some(&bias), &mut want);
        let mut t = vec![0_u32; CO * channel_words(CI)];
        table(&filter, Some(&bias), p.input_offset, p.multipliers, CI, &mut t).expect("a table");
        let mut got = vec![0x55_i8; px * CO];
        row::<CI, CO>(&t, &x, &mut got);
        assert_eq!(got, want, "{CI} → {CO}");
        got.fill(0x55);
        rv32_row::<CI, CO>(&t, &filter, &x, &mut got);
        assert_eq!(got, want, "RV32's from the table: {CI} → {CO}");
    }

    #[test]
    fn rows_equal_the_general_kernel() {
        check::<3, 4>(1);
        check::<4, 4>(2);
        check::<4, 8>(4);
        check::<8, 8>(5);
        check::<8, 16>(6);
        check::<16, 16>(9);
        check::<16, 8>(10);
        check::<3, 16>(11);
    }

    #[test]
    fn depths_without_a_path_large_biases_and_shifts_past_29_are_declined() {
        let m = [FixedMultiplier { multiplier: 1 << 30, shift: -3 }; 4];
        let mut t = vec![0_u32; 4 * channel_words(4)];
        // Four weights of 1 reach 4·128 = 512: an accumulator could reach 2^29 from 2^29 - 512.
        assert!(table(&[1; 16], Some(&[0, (1 << 29) - 513, 0, 0]), 0, &m, 4, &mut t).is_some());
        assert!(table(&[1; 16], Some(&[0, (1 << 29) - 512, 0, 0]), 0, &m, 4, &mut t).is_none());
        assert!(table(&[1; 16], Some(&[0, 0, 512 - (1 << 29), 0]), 0, &m, 4, &mut t).is_none());
        let tiny = [m[0], m[1], FixedMultiplier { multiplier: 1 << 30, shift: -30 }, m[3]];
        assert!(table(&[1; 16], None, 0, &tiny, 4, &mut t).is_none(), "a shift of 30");
        let mut t5 = vec![0_u32; 4 * channel_words(5)];
        assert!(table(&[1; 20], None, 0, &m, 5, &mut t5).is_none());
        let mut t1 = vec![0_u32; channel_words(4)];
        assert!(table(&[1; 4], None, 0, &m[..1], 4, &mut t1).is_none(), "4 → 1 has no path");
        assert!(table(&[1; 12], None, 0, &m, 4, &mut t).is_none(), "a short filter");
    }
}
