//! Moving a line buffer's newer rows down over its oldest one.

/// Copies `buf[from..]` to the start of `buf` (`from > 0`: a forward copy onto a lower address).
///
/// On Cortex-M4 this is four-word LDM/STM pairs when both ends are word-aligned and the length
/// is a multiple of 16 (line buffers of Nano-U are): 4 instructions per 16 bytes, where the
/// `memmove` of `copy_within` takes 17 (measured: 3.3 % of a TinyAgri inference), and for
/// other lengths a byte loop. RV32 takes the same four-word steps as 11 instructions (its
/// `memmove`: about 1.5 a byte); elsewhere, `copy_within`. Out of line: every line
/// buffer's push calls it, and inlined copies cost 1.8 KB of flash.
#[inline(never)]
pub(super) fn shift_down(buf: &mut [i8], from: usize) {
    let len = buf.len().saturating_sub(from);
    #[cfg(nanou_dsp)]
    if in_word_steps(buf, from, len) {
        // SAFETY: reads `buf[from..from + len]` and writes `buf[..len]` (in bounds: `len =
        // buf.len() - from`), word-aligned as LDM/STM need (checked just above), 16 bytes a step
        // for `len / 16 > 0` steps. Each step reads its whole source block before writing, and
        // writes only below the next source block (`from > 0`, ascending), so no byte is
        // overwritten before it is read.
        unsafe {
            let dst = buf.as_mut_ptr();
            core::arch::asm!(
                "2:",
                "ldm {src}!, {{r2, r3, r4, r5}}",
                "stm {dst}!, {{r2, r3, r4, r5}}",
                "cmp {dst}, {end}",
                "bne 2b",
                src = inout(reg) dst.add(from) => _,
                dst = inout(reg) dst => _,
                end = in(reg) dst.add(len),
                out("r2") _,
                out("r3") _,
                out("r4") _,
                out("r5") _,
                options(nostack),
            );
        }
        return;
    }
    #[cfg(nanou_dsp)]
    // SAFETY: reads `buf[from + i]` and writes `buf[i]` for `i < len` (in bounds), ascending,
    // so no byte is overwritten before it is read (`from > 0`).
    unsafe {
        // Lengths Nano-U's line buffers never have: a byte loop, which spares the 1.5 KB of
        // `memmove` that `copy_within` links.
        if len > 0 {
            let dst = buf.as_mut_ptr();
            core::arch::asm!(
                "2:",
                "ldrb {b}, [{src}], #1",
                "strb {b}, [{dst}], #1",
                "cmp {dst}, {end}",
                "bne 2b",
                src = inout(reg) dst.add(from) => _,
                dst = inout(reg) dst => _,
                end = in(reg) dst.add(len),
                b = out(reg) _,
                options(nostack),
            );
        }
    }
    #[cfg(target_arch = "riscv32")]
    if in_word_steps(buf, from, len) {
        // SAFETY: as the Cortex-M4 loop above: word-aligned, 16 bytes a step, each block read
        // whole before any of it is written, and written only below the next source block.
        unsafe {
            let dst = buf.as_mut_ptr();
            core::arch::asm!(
                "2:",
                "lw {a}, 0({src})",
                "lw {b}, 4({src})",
                "lw {c}, 8({src})",
                "lw {d}, 12({src})",
                "addi {src}, {src}, 16",
                "sw {a}, 0({dst})",
                "sw {b}, 4({dst})",
                "sw {c}, 8({dst})",
                "sw {d}, 12({dst})",
                "addi {dst}, {dst}, 16",
                "bne {dst}, {end}, 2b",
                src = inout(reg) dst.add(from) => _,
                dst = inout(reg) dst => _,
                end = in(reg) dst.add(len),
                a = out(reg) _,
                b = out(reg) _,
                c = out(reg) _,
                d = out(reg) _,
                options(nostack),
            );
        }
        return;
    }
    #[cfg(not(nanou_dsp))]
    buf.copy_within(from..from + len, 0);
}

/// Whether the copy can move four words a step: `len` a non-zero multiple of 16, and both
/// ends word-aligned.
#[cfg(any(nanou_dsp, target_arch = "riscv32"))]
fn in_word_steps(buf: &[i8], from: usize, len: usize) -> bool {
    len > 0 && len.is_multiple_of(16) && (buf.as_ptr() as usize).is_multiple_of(4) && from.is_multiple_of(4)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moves_the_tail_to_the_front() {
        let mut buf: [i8; 48] = core::array::from_fn(|i| i as i8);
        shift_down(&mut buf, 16);
        assert_eq!(buf[..32], core::array::from_fn::<i8, 32, _>(|i| i as i8 + 16));
        assert_eq!(buf[32..], core::array::from_fn::<i8, 16, _>(|i| i as i8 + 32));
        let mut odd: [i8; 7] = core::array::from_fn(|i| i as i8);
        shift_down(&mut odd, 3);
        assert_eq!(odd, [3, 4, 5, 6, 4, 5, 6]);
    }
}
