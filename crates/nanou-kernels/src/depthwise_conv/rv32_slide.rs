//! RV32IMC: the sliding 3×3 depthwise window of one byte-floored channel ([`super::fast_3x3`]'s
//! `slide_channel`) in assembly, four or two outputs a pass.
//!
//! The window needs 25 values in registers at once (nine weights, the bias, two partial
//! sums, three requantization words, four pointers, the end and five temporaries); compiled
//! from Rust, LLVM spilled the row pointers and walked an index and a counter besides them,
//! 41–43 instructions an output. Here an output costs 3 loads, 9 MUL, 9 ADD, 4 of
//! requantization, 2–5 of clamping, the XOR and the store, plus a quarter of the pointer steps.

use crate::quant::quadrupled::Quadrupled;

/// One output at byte offset `$at` of the pointers: window column 2's sums finish output
/// `pend1 + q2`, column 1's and 0's carry into the next two (`slide_channel`'s recurrence),
/// then the quadrupled requantization, the clamp to 0..=255 and the byte store.
macro_rules! output {
    ($at:literal) => {
        concat!(
            "lb {a}, ", $at, "({p0})\n",
            "lb {b}, ", $at, "({p1})\n",
            "lb {d}, ", $at, "({p2})\n",
            "mul {t0}, {a}, {w2}\n",
            "mul {t1}, {b}, {w5}\n",
            "add {t0}, {t0}, {t1}\n",
            "mul {t1}, {d}, {w8}\n",
            "add {t0}, {t0}, {t1}\n",
            "add {t0}, {t0}, {pend1}\n",
            "mul {t1}, {a}, {w1}\n",
            "mul {pend1}, {b}, {w4}\n",
            "add {pend1}, {pend1}, {t1}\n",
            "mul {t1}, {d}, {w7}\n",
            "add {pend1}, {pend1}, {t1}\n",
            "add {pend1}, {pend1}, {pend0}\n",
            "mul {t1}, {a}, {w0}\n",
            "mul {pend0}, {b}, {w3}\n",
            "add {pend0}, {pend0}, {t1}\n",
            "mul {t1}, {d}, {w6}\n",
            "add {pend0}, {pend0}, {t1}\n",
            "add {pend0}, {pend0}, {bias}\n",
            "slli {t0}, {t0}, {scale}\n",
            "mulh {t0}, {t0}, {m}\n",
            "add {t0}, {t0}, {add}\n",
            "sra {t0}, {t0}, {sh}\n",
            // In range (unsigned below 256) is the common case: one compare and a branch.
            "sltiu {t1}, {t0}, 256\n",
            "bnez {t1}, 3f\n",
            "slti {t1}, {t0}, 0\n",
            "addi {t1}, {t1}, -1\n",
            "andi {t0}, {t1}, 255\n",
            "3:\n",
            "xori {t0}, {t0}, 128\n",
            "sb {t0}, ", $at, "({q})\n",
        )
    };
}

/// `K · passes` outputs of one channel (`passes ≥ 1`, `K` 2 or 4 outputs a pass): output `o`
/// reads window column 2 at `rows[t] + o·C` and is written to `out + o·C`; `pend` is the
/// recurrence's state before the first and is left as it stands after the last. The sums are
/// scaled by `SCALE` bits into the quadrupled form: 2, or 1 where the weights and bias are
/// twice the layer's.
///
/// # Safety
/// For every `o < K · passes`, `rows[t].add(o · C)` must be readable (t < 3) and
/// `out.add(o · C)` writable; every accumulator must stay below 2^29 in magnitude (the
/// quadrupled form's bound, which the caller checks from the weights and bias; doubled, 2^30).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(super) unsafe fn slide<const C: usize, const SCALE: u32, const K: usize>(rows: [*const i8; 3], out: *mut i8, passes: usize, wc: &[i32; 9], bias: i32, pend: &mut [i32; 2], q: Quadrupled) {
    debug_assert!(passes >= 1 && matches!(K, 2 | 4));
    let (m, add, sh) = q.parts();
    macro_rules! run {
        ($($at:literal)*) => {
            // SAFETY: the loads and stores are those the caller vouches for; the loop runs
            // `passes` times (the output pointer ends it); everything else is registers.
            unsafe {
                core::arch::asm!(
                    "/* {c1} {c2} {c3} */",
                    "2:",
                    $(output!($at),)*
                    "addi {p0}, {p0}, {step}",
                    "addi {p1}, {p1}, {step}",
                    "addi {p2}, {p2}, {step}",
                    "addi {q}, {q}, {step}",
                    "bne {q}, {end}, 2b",
                    p0 = inout(reg) rows[0] => _,
                    p1 = inout(reg) rows[1] => _,
                    p2 = inout(reg) rows[2] => _,
                    q = inout(reg) out => _,
                    // Up to `C - 1` bytes past the output row (the pointer walks channel `c`'s
                    // bytes): compared, never dereferenced.
                    end = in(reg) out.wrapping_add(K * passes * C),
                    pend1 = inout(reg) pend[0],
                    pend0 = inout(reg) pend[1],
                    bias = in(reg) bias,
                    w0 = in(reg) wc[0],
                    w1 = in(reg) wc[1],
                    w2 = in(reg) wc[2],
                    w3 = in(reg) wc[3],
                    w4 = in(reg) wc[4],
                    w5 = in(reg) wc[5],
                    w6 = in(reg) wc[6],
                    w7 = in(reg) wc[7],
                    w8 = in(reg) wc[8],
                    m = in(reg) m,
                    add = in(reg) add,
                    sh = in(reg) sh,
                    a = out(reg) _,
                    b = out(reg) _,
                    d = out(reg) _,
                    t0 = out(reg) _,
                    t1 = out(reg) _,
                    c1 = const C,
                    c2 = const 2 * C,
                    c3 = const 3 * C,
                    step = const K * C,
                    scale = const SCALE,
                    options(nostack),
                );
            }
        };
    }
    match K {
        2 => run!("0" "{c1}"),
        _ => run!("0" "{c1}" "{c2}" "{c3}"),
    }
}
