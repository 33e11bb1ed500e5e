//! RV32IMC: the pixel loop of a tabled 16 → 16 pointwise layer in assembly.
//!
//! The sixteen input bytes of a pixel stay in registers while every output channel takes its
//! dot product, as in [`super::fast_1x1`]'s `dots`; compiled from Rust, LLVM spilled part of
//! them and its loop state (about 75 instructions an output at 16 → 16; at 16 → 8 its unrolled
//! loop is as short as this one, so it keeps that). Here an output costs
//! 16 × (load, MUL, ADD), the bias and three requantization loads, 4 of requantization, 2–5 of
//! clamping, the store and the loop: about 65.

/// One output channel as the loop reads it: the folded bias, then the quadrupled form's
/// multiplier, addend and shift ([`crate::quant::quadrupled::Quadrupled`]).
pub(super) type Channel = [i32; 4];

/// `{acc} += {x} · w`, `w` the byte at offset `$at` of the channel's weights.
macro_rules! mac {
    ($x:literal, $at:literal) => {
        concat!("lb {w}, ", $at, "({wp})\n", "mul {w}, {w}, {", $x, "}\n", "add {acc}, {acc}, {w}\n")
    };
}

/// `n ≥ 1` pixels: output `o·CO + oc` is the requantized dot product of `input[o·16..][..16]`
/// with `filter[oc·16..][..16]` plus `chans[oc]`'s bias.
///
/// # Safety
/// `filter` must hold `16·CO` readable bytes, `input` `16·n`, `output` `CO·n` writable ones,
/// and every
/// accumulator must stay below 2^29 in magnitude (a tabled layer's bound).
#[inline(always)]
pub(super) unsafe fn row16<const CO: usize>(chans: &[Channel; CO], filter: *const i8, input: *const i8, output: *mut i8, n: usize) {
    debug_assert!(n >= 1 && CO >= 1);
    // SAFETY: pixel `o < n` reads `input[16·o..][..16]` and writes `output[CO·o..][..CO]`,
    // and reads the CO records of `chans` and rows of `filter` (the caller vouches); the
    // table pointers are rewound after each pixel; the output pointer ends both loops.
    unsafe {
        core::arch::asm!(
            "2:",
            "lb {x0}, 0({p})", "lb {x1}, 1({p})", "lb {x2}, 2({p})", "lb {x3}, 3({p})",
            "lb {x4}, 4({p})", "lb {x5}, 5({p})", "lb {x6}, 6({p})", "lb {x7}, 7({p})",
            "lb {x8}, 8({p})", "lb {x9}, 9({p})", "lb {x10}, 10({p})", "lb {x11}, 11({p})",
            "lb {x12}, 12({p})", "lb {x13}, 13({p})", "lb {x14}, 14({p})", "lb {x15}, 15({p})",
            "addi {oe}, {q}, {co}",
            "3:",
            "lw {acc}, 0({cp})",
            mac!("x0", "0"), mac!("x1", "1"), mac!("x2", "2"), mac!("x3", "3"),
            mac!("x4", "4"), mac!("x5", "5"), mac!("x6", "6"), mac!("x7", "7"),
            mac!("x8", "8"), mac!("x9", "9"), mac!("x10", "10"), mac!("x11", "11"),
            mac!("x12", "12"), mac!("x13", "13"), mac!("x14", "14"), mac!("x15", "15"),
            "slli {acc}, {acc}, 2",
            "lw {w}, 4({cp})",
            "mulh {acc}, {acc}, {w}",
            "lw {w}, 8({cp})",
            "add {acc}, {acc}, {w}",
            "lw {w}, 12({cp})",
            "sra {acc}, {acc}, {w}",
            // In range (unsigned below 256) is the common case: one compare and a branch.
            "sltiu {w}, {acc}, 256",
            "bnez {w}, 4f",
            "slti {w}, {acc}, 0",
            "addi {w}, {w}, -1",
            "andi {acc}, {w}, 255",
            "4:",
            "xori {acc}, {acc}, 128",
            "sb {acc}, 0({q})",
            "addi {wp}, {wp}, 16",
            "addi {cp}, {cp}, 16",
            "addi {q}, {q}, 1",
            "bne {q}, {oe}, 3b",
            "addi {wp}, {wp}, -{rewind}",
            "addi {cp}, {cp}, -{rewind}",
            "addi {p}, {p}, 16",
            "bne {q}, {end}, 2b",
            p = inout(reg) input => _,
            q = inout(reg) output => _,
            end = in(reg) output.add(n * CO),
            wp = inout(reg) filter => _,
            cp = inout(reg) chans.as_ptr() => _,
            oe = out(reg) _,
            acc = out(reg) _,
            w = out(reg) _,
            x0 = out(reg) _, x1 = out(reg) _, x2 = out(reg) _, x3 = out(reg) _,
            x4 = out(reg) _, x5 = out(reg) _, x6 = out(reg) _, x7 = out(reg) _,
            x8 = out(reg) _, x9 = out(reg) _, x10 = out(reg) _, x11 = out(reg) _,
            x12 = out(reg) _, x13 = out(reg) _, x14 = out(reg) _, x15 = out(reg) _,
            co = const CO,
            rewind = const 16 * CO,
            options(nostack),
        );
    }
}
