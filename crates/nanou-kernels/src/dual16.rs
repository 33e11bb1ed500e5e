//! Two signed 16-bit lanes in one 32-bit word, as the Arm DSP extension (Cortex-M4/M7) computes
//! them: SXTB16 splits a word of four int8 values into its even and odd bytes, and SMLABB /
//! SMLATT multiply-accumulate one lane into an `i32` in one instruction.
//!
//! Elsewhere the same functions are plain shifts and casts with identical results, so the code
//! that uses them is tested on the host.

/// The four bytes at `b[0..4]` as one little-endian word (one unaligned load on Cortex-M4).
#[inline(always)]
pub(crate) fn word(b: &[i8]) -> u32 {
    u32::from_le_bytes([b[0] as u8, b[1] as u8, b[2] as u8, b[3] as u8])
}

/// Bytes 0 and 2 of `x`, sign-extended into the low and high 16-bit lanes (SXTB16).
#[inline(always)]
pub(crate) fn even_bytes(x: u32) -> u32 {
    #[cfg(nanou_dsp)]
    {
        let r: u32;
        // SAFETY: SXTB16 only reads and writes registers.
        unsafe { core::arch::asm!("sxtb16 {r}, {x}", r = lateout(reg) r, x = in(reg) x, options(pure, nomem, nostack, preserves_flags)) };
        r
    }
    #[cfg(not(nanou_dsp))]
    {
        pack(x as i8 as i16, (x >> 16) as i8 as i16)
    }
}

/// Bytes 1 and 3 of `x`, sign-extended into the low and high 16-bit lanes (SXTB16, ROR #8).
#[inline(always)]
pub(crate) fn odd_bytes(x: u32) -> u32 {
    #[cfg(nanou_dsp)]
    {
        let r: u32;
        // SAFETY: SXTB16 only reads and writes registers.
        unsafe { core::arch::asm!("sxtb16 {r}, {x}, ror #8", r = lateout(reg) r, x = in(reg) x, options(pure, nomem, nostack, preserves_flags)) };
        r
    }
    #[cfg(not(nanou_dsp))]
    {
        even_bytes(x >> 8)
    }
}

/// Two 16-bit lanes, `lo` in the low half.
#[inline(always)]
pub(crate) fn pack(lo: i16, hi: i16) -> u32 {
    lo as u16 as u32 | (hi as u16 as u32) << 16
}

/// `acc + low(a) · low(b)` (LLVM selects SMLABB for this form). The DSP build spells the
/// instruction out in [`quad_window_3x3`] and [`dot2`] instead, so it only uses this in tests.
#[cfg_attr(nanou_dsp, allow(dead_code))]
#[inline(always)]
pub(crate) fn mac_low(acc: i32, a: u32, b: u32) -> i32 {
    acc.wrapping_add(a as i16 as i32 * b as i16 as i32)
}

/// `acc + high(a) · high(b)` (SMLATT; as [`mac_low`], a test helper on the DSP build).
#[cfg_attr(nanou_dsp, allow(dead_code))]
#[inline(always)]
pub(crate) fn mac_high(acc: i32, a: u32, b: u32) -> i32 {
    acc.wrapping_add((a as i32 >> 16) * (b as i32 >> 16))
}

/// `acc + low(a)·low(b) + high(a)·high(b)`: a two-term dot product (SMLAD).
#[inline(always)]
pub(crate) fn dot2(acc: i32, a: u32, b: u32) -> i32 {
    #[cfg(nanou_dsp)]
    {
        let r: i32;
        // SAFETY: SMLAD only reads and writes registers (it may set the Q flag, which nothing reads).
        unsafe { core::arch::asm!("smlad {r}, {a}, {b}, {acc}", r = lateout(reg) r, a = in(reg) a, b = in(reg) b, acc = in(reg) acc, options(pure, nomem, nostack)) };
        r
    }
    #[cfg(not(nanou_dsp))]
    {
        mac_high(mac_low(acc, a, b), a, b)
    }
}

/// The SXTB16 split of `{x}` into its even (back into `{x}`) and odd (`{o}`) bytes, and the
/// four lane multiply-accumulates against the weight pairs `{wa}` (even) and `{wb}` (odd): the
/// body of every four-channel tap in assembly.
#[cfg(nanou_dsp)]
macro_rules! lane_macs {
    () => {
        "sxtb16 {o}, {x}, ror #8\nsxtb16 {x}, {x}\nsmlabb {a0}, {x}, {wa}, {a0}\nsmlatt {a2}, {x}, {wa}, {a2}\nsmlabb {a1}, {o}, {wb}, {a1}\nsmlatt {a3}, {o}, {wb}, {a3}"
    };
}
#[cfg(nanou_dsp)]
pub(crate) use lane_macs;

/// A whole 3×3 depthwise window over four channels: adds to `acc[k]` the products of the
/// channel-`k` bytes of the nine pixels `taps[at + ty · row_len + tx · C..]` with their weights,
/// after one bounds check. `w[ty]` holds, per tap `tx`, the (0, 2) and (1, 3) channel weight
/// pairs ([`pack`]).
///
/// On the DSP extension this is one `asm!` block, 74 instructions for 36 multiply-accumulates
/// with every operand in a register: as one block per row, LLVM re-derived the row pointers and
/// reloaded spilled values between them; left to itself, it spills the accumulators and
/// reloads weights.
#[inline(always)]
pub(crate) fn quad_window_3x3<const C: usize>(acc: &mut [i32; 4], taps: &[i8], at: usize, row_len: usize, w: &[[u32; 6]; 3]) {
    let window = &taps[at..at + 2 * row_len + 2 * C + 4];
    #[cfg(nanou_dsp)]
    // SAFETY: the loads read `window[ty · row_len + tx · C..][..4]` for ty, tx in 0..3 (in
    // bounds, checked just above) and the 18 words of `w`; everything else is registers.
    unsafe {
        core::arch::asm!(
            "ldr {x}, [{p}]",
            "ldrd {wa}, {wb}, [{w}]",
            lane_macs!(),
            "ldr {x}, [{p}, #{c1}]",
            "ldrd {wa}, {wb}, [{w}, #8]",
            lane_macs!(),
            "ldr {x}, [{p}, #{c2}]",
            "ldrd {wa}, {wb}, [{w}, #16]",
            lane_macs!(),
            "add {p}, {p}, {rl}",
            "ldr {x}, [{p}]",
            "ldrd {wa}, {wb}, [{w}, #24]",
            lane_macs!(),
            "ldr {x}, [{p}, #{c1}]",
            "ldrd {wa}, {wb}, [{w}, #32]",
            lane_macs!(),
            "ldr {x}, [{p}, #{c2}]",
            "ldrd {wa}, {wb}, [{w}, #40]",
            lane_macs!(),
            "add {p}, {p}, {rl}",
            "ldr {x}, [{p}]",
            "ldrd {wa}, {wb}, [{w}, #48]",
            lane_macs!(),
            "ldr {x}, [{p}, #{c1}]",
            "ldrd {wa}, {wb}, [{w}, #56]",
            lane_macs!(),
            "ldr {x}, [{p}, #{c2}]",
            "ldrd {wa}, {wb}, [{w}, #64]",
            lane_macs!(),
            p = inout(reg) window.as_ptr() => _,
            w = in(reg) w.as_ptr(),
            rl = in(reg) row_len,
            c1 = const C,
            c2 = const 2 * C,
            x = out(reg) _,
            o = out(reg) _,
            wa = out(reg) _,
            wb = out(reg) _,
            a0 = inout(reg) acc[0],
            a1 = inout(reg) acc[1],
            a2 = inout(reg) acc[2],
            a3 = inout(reg) acc[3],
            options(pure, readonly, nostack, preserves_flags),
        );
    }
    #[cfg(not(nanou_dsp))]
    for (ty, wr) in w.iter().enumerate() {
        for tx in 0..3 {
            quad_tap(acc, &window[ty * row_len + tx * C..], [wr[2 * tx], wr[2 * tx + 1]]);
        }
    }
}

/// One tap of [`quad_window_3x3`]: adds to `acc[k]` the product of channel byte `px[k]` with its
/// weight, `w` being the tap's (0, 2) and (1, 3) weight pairs. For windows whose taps are not
/// evenly spaced (an upsampled source read through its column map).
#[inline(always)]
pub(crate) fn quad_tap(acc: &mut [i32; 4], px: &[i8], w: [u32; 2]) {
    let px = &px[..4];
    #[cfg(nanou_dsp)]
    // SAFETY: the load reads `px[0..4]` (in bounds, checked just above); the rest is registers.
    unsafe {
        core::arch::asm!(
            "ldr {x}, [{p}]",
            lane_macs!(),
            p = in(reg) px.as_ptr(),
            wa = in(reg) w[0],
            wb = in(reg) w[1],
            x = out(reg) _,
            o = out(reg) _,
            a0 = inout(reg) acc[0],
            a1 = inout(reg) acc[1],
            a2 = inout(reg) acc[2],
            a3 = inout(reg) acc[3],
            options(pure, readonly, nostack, preserves_flags),
        );
    }
    #[cfg(not(nanou_dsp))]
    {
        let x = word(px);
        let (even, odd) = (even_bytes(x), odd_bytes(x));
        acc[0] = mac_low(acc[0], even, w[0]);
        acc[2] = mac_high(acc[2], even, w[0]);
        acc[1] = mac_low(acc[1], odd, w[1]);
        acc[3] = mac_high(acc[3], odd, w[1]);
    }
}

/// The dot-product lines of [`pointwise_pixel_byte_floored`] for two lane pairs at each listed
/// byte offset of the pixel's pairs `{xp}` and the channel's weight pairs `{wp}`.
#[cfg(nanou_dsp)]
macro_rules! dot_pairs {
    ($($at:literal)*) => {
        concat!($(
            "ldrd {x0}, {x1}, [{xp}, #", $at, "]\n",
            "ldrd {w0}, {w1}, [{wp}, #", $at, "]\n",
            "smlad {acc}, {x0}, {w0}, {acc}\n",
            "smlad {acc}, {x1}, {w1}, {acc}\n",
        )*)
    };
}

/// One pixel of a pointwise conv on the DSP extension, every output channel in one `asm!`
/// loop: `out[oc]` is the byte-floored requantization (`requant.byte_floored()` must hold) of
/// `bias[oc]` plus the dot product of the pixel's `CI / 2` lane pairs `xp` with `wp[oc]`
/// (`CI` in 4, 8, 12, 16). 12 + CI instructions a channel; as Rust, LLVM spilled the pairs and
/// requantization parameters and reloaded them per channel (30 instructions at `CI = 8`).
#[cfg(nanou_dsp)]
#[inline(always)]
pub(crate) fn pointwise_pixel_byte_floored<const CI: usize, const CO: usize>(xp: &[u32; 8], wp: &[[u32; 8]; CO], bias: &[i32; CO], requant: &crate::quant::ChannelRequant<CO>, out: &mut [i8]) {
    use crate::quant::lane_layout as lane;
    let out = &mut out[..CO];
    macro_rules! pixel {
        ($($at:literal)*) => {
            // SAFETY: reads at most `xp[..8]`, `wp[oc][..8]`, `bias[oc]` and lane `oc` of the
            // requantization table for oc in 0..CO, and writes `out[..CO]` (in bounds, checked
            // above; CO >= 1, so the count-down loop runs CO times).
            unsafe {
                core::arch::asm!(
                    "2:",
                    "ldr {acc}, [{b}], #4",
                    dot_pairs!($($at)*),
                    "add {wp}, {wp}, #32",
                    "ldrd {x0}, {x1}, [{s}, #{nudge}]",
                    "ldr {w0}, [{s}, #{mult}]",
                    "ldr {w1}, [{s}, #{shift}]",
                    "add {s}, {s}, #{size}",
                    "smlal {x0}, {x1}, {acc}, {w0}",
                    "asr {x1}, {x1}, {w1}",
                    "usat {x1}, #8, {x1}",
                    "eor {x1}, {x1}, #128",
                    "strb {x1}, [{o}], #1",
                    "subs {n}, {n}, #1",
                    "bne 2b",
                    xp = in(reg) xp.as_ptr(),
                    wp = inout(reg) wp.as_ptr() => _,
                    b = inout(reg) bias.as_ptr() => _,
                    s = inout(reg) requant.lanes_ptr() => _,
                    o = inout(reg) out.as_mut_ptr() => _,
                    n = inout(reg) CO => _,
                    nudge = const lane::NUDGE,
                    mult = const lane::MULTIPLIER,
                    shift = const lane::HIGH_SHIFT,
                    size = const lane::SIZE,
                    acc = out(reg) _,
                    x0 = out(reg) _,
                    x1 = out(reg) _,
                    w0 = out(reg) _,
                    w1 = out(reg) _,
                    options(nostack),
                );
            }
        };
    }
    if CO == 0 {
        return;
    }
    // Any other depth reads all eight pairs: in bounds, and the unused ones are zero in `xp`.
    match CI {
        4 => pixel!(0),
        8 => pixel!(0 8),
        12 => pixel!(0 8 16),
        _ => pixel!(0 8 16 24),
    }
}

/// The lane-wise maximum of the four signed bytes of `a` and `b` (SSUB8 sets one GE flag per
/// byte, SEL picks by them: two instructions).
#[inline(always)]
pub(crate) fn max_bytes(a: u32, b: u32) -> u32 {
    #[cfg(nanou_dsp)]
    {
        let r: u32;
        // SAFETY: SSUB8 and SEL only read and write registers (and the GE flags, which nothing
        // else reads; flags are not preserved).
        unsafe { core::arch::asm!("ssub8 {r}, {a}, {b}", "sel {r}, {a}, {b}", r = out(reg) r, a = in(reg) a, b = in(reg) b, options(pure, nomem, nostack)) };
        r
    }
    #[cfg(not(nanou_dsp))]
    {
        let (a, b) = (a.to_le_bytes(), b.to_le_bytes());
        u32::from_le_bytes(core::array::from_fn(|k| (a[k] as i8).max(b[k] as i8) as u8))
    }
}

/// The lane-wise minimum of the four signed bytes of `a` and `b` ([`max_bytes`] with the
/// selection reversed).
#[inline(always)]
pub(crate) fn min_bytes(a: u32, b: u32) -> u32 {
    #[cfg(nanou_dsp)]
    {
        let r: u32;
        // SAFETY: as `max_bytes`.
        unsafe { core::arch::asm!("ssub8 {r}, {a}, {b}", "sel {r}, {b}, {a}", r = out(reg) r, a = in(reg) a, b = in(reg) b, options(pure, nomem, nostack)) };
        r
    }
    #[cfg(not(nanou_dsp))]
    {
        let (a, b) = (a.to_le_bytes(), b.to_le_bytes());
        u32::from_le_bytes(core::array::from_fn(|k| (a[k] as i8).min(b[k] as i8) as u8))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lanes_are_the_sign_extended_bytes() {
        let x = word(&[-128, 127, -1, 5]);
        assert_eq!(even_bytes(x), pack(-128, -1));
        assert_eq!(odd_bytes(x), pack(127, 5));
        assert_eq!(mac_low(10, pack(-128, 3), pack(-127, 9)), 10 + 128 * 127);
        assert_eq!(mac_high(10, pack(-128, -3), pack(-127, 9)), 10 - 27);
        assert_eq!(dot2(-5, pack(-128, -128), pack(-128, -128)), -5 + 2 * 16384);
        let (a, b) = (word(&[-128, 127, -1, 5]), word(&[127, -128, 0, 5]));
        assert_eq!(max_bytes(a, b), word(&[127, 127, 0, 5]));
        assert_eq!(min_bytes(a, b), word(&[-128, -128, -1, 5]));
    }
}
