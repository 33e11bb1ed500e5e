//! The byte-floored requantization in 32-bit arithmetic, for cores whose 64-bit
//! multiply-accumulate is several instructions (RV32IMC: MUL, MULH, then a carry by hand).
//! With the accumulator scaled by 4, the floored form
//! `⌊(acc·m + 2^30 + 2^(30+rs)) / 2^(31+rs)⌋` is `(mulh(4·acc, m) + 1 + 2^rs) >> (rs + 1)`:
//! four times the nudge is `2^32·(1 + 2^rs)`, a whole number in the high word, so the low word
//! of the product is never needed. Exact while `4·acc` fits i32 (`|acc| < 2^29`, which the
//! kernels check from the weights and the bias: [`super::doubled::bounded`]) and for
//! `rs ≤ 29`, where the sum cannot overflow.

use super::ChannelRequant;

/// One channel's parameters of the quadrupled form.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Quadrupled {
    multiplier: i32,
    add: i32,
    shift: u32,
}

impl Quadrupled {
    /// The form of a table's lane words `[m, _, rs]` ([`super::doubled::lane`]: `rs ≤ 29`).
    #[cfg(any(target_arch = "riscv32", test))]
    #[inline(always)]
    pub(crate) fn of_lane(m: u32, rs: u32) -> Self {
        debug_assert!((1..=29).contains(&rs));
        Self { multiplier: m as i32, add: 1 + (1 << rs), shift: rs + 1 }
    }

    /// The multiplier, the addend `1 + 2^rs` and the shift `rs + 1`, for assembly.
    #[cfg(target_arch = "riscv32")]
    #[inline(always)]
    pub(crate) fn parts(self) -> (i32, i32, u32) {
        (self.multiplier, self.add, self.shift)
    }

    /// The output byte of accumulator `acc` (`|acc| < 2^29`), as the floored form gives it.
    #[inline(always)]
    pub(crate) fn apply(self, acc: i32) -> i8 {
        debug_assert!(acc.unsigned_abs() < 1 << 29, "acc {acc} past the bound");
        let high = ((acc.wrapping_shl(2) as i64 * self.multiplier as i64) >> 32) as i32;
        ((high.wrapping_add(self.add) >> self.shift).clamp(0, 255) - 128) as i8
    }
}

impl<const C: usize> ChannelRequant<C> {
    /// Lane `c` in the quadrupled form, if the layer is byte-floored and the lane's right
    /// shift is at most 29.
    #[inline(always)]
    pub(crate) fn quadrupled(&self, c: usize) -> Option<Quadrupled> {
        let s = &self.scales[c];
        let rs = s.right_shift;
        (self.byte_floored && (1..=29).contains(&rs)).then(|| Quadrupled { multiplier: s.multiplier, add: 1 + (1 << rs), shift: rs + 1 })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quant::{ActivationRange, FixedMultiplier};

    /// Against the floored form (`ChannelRequant::apply_lane_as::<true>`), over accumulators
    /// and multipliers from a xorshift stream, the edges of the range, and every shift from 1
    /// to 29; shifts of 30 and 31 are declined.
    #[test]
    fn equals_the_byte_floored_form() {
        let full = ActivationRange { min: -128, max: 127 };
        let mut next = crate::test_bytes::xorshift32(0x2545_f491);
        let edge = (1 << 29) - 1;
        for rs in 1..=31 {
            for i in 0..3000 {
                let m = FixedMultiplier { multiplier: (1 << 30) | (next() >> 2) as i32, shift: -rs };
                let r = ChannelRequant::<1>::new(&[m], -128, full);
                assert!(r.byte_floored());
                let Some(q) = r.quadrupled(0) else {
                    assert!(rs >= 30, "shift {rs} declined");
                    break;
                };
                let acc = match i {
                    0 => edge,
                    1 => -edge,
                    _ => (next() as i32) >> (3 + next() % 24),
                };
                assert_eq!(q.apply(acc), r.apply_lane_as::<true>(0, acc), "acc {acc} m {m:?}");
            }
        }
        // A layer that is not byte-floored has no quadrupled lanes.
        let m = FixedMultiplier { multiplier: 1 << 30, shift: -3 };
        assert!(ChannelRequant::<1>::new(&[m], 0, full).quadrupled(0).is_none());
    }

}
