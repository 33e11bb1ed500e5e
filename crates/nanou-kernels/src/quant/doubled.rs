//! The byte-floored requantization as the Cortex-M4 table kernels (`dsp_3x3`, `dsp_1x1`) run
//! it: the tables double the weights and the folded bias, so the accumulator holds `2·acc`, and
//! `smmlar(2·acc, m, 2^(rs-1)) >> rs` (SMMLAR: the high word of `ra·2^32 + a·b`, rounded by
//! `2^31`) equals the floored form `((acc·m + 2^30 + 2^(30+rs)) >> 32) >> (rs-1)`: both are
//! `⌊(acc·m + 2^30 + 2^(30+rs)) / 2^(31+rs)⌋`. Three instructions a value, and no 64-bit
//! nudge to load.

use super::FixedMultiplier;

/// A folded bias beyond this could carry `2·acc` past i32: a table kernel's products add less
/// than 16·128·128 = 2^18 to it.
const MAX_FOLDED_BIAS: u32 = 1 << 29;

/// `2·folded` as the table stores it, or `None` if doubling the accumulator could overflow.
pub(crate) fn doubled_bias(folded: i32) -> Option<u32> {
    (folded.unsigned_abs() <= MAX_FOLDED_BIAS).then_some((2 * folded) as u32)
}

/// A byte-floored channel's table words: its multiplier, SMMLAR's addend `2^(rs-1)` and the
/// shift `rs` (1 to 31, as `LaneScale::new` clamps it).
pub(crate) fn lane(m: FixedMultiplier) -> [u32; 3] {
    let rs = (-m.shift).clamp(1, 31) as u32;
    [m.multiplier as u32, 1 << (rs - 1), rs]
}

/// The output byte of doubled accumulator `acc2` for [`lane`] words `[m, ra, rs]`: the
/// assembly's SMMLAR, ASR, USAT and `^ 0x80`, spelled out (for the portable twins).
#[cfg(test)]
pub(crate) fn apply(acc2: i32, [m, ra, rs]: [u32; 3]) -> i8 {
    let high = (((ra as i64) << 32) + acc2 as i64 * m as i32 as i64 + (1 << 31)) >> 32;
    ((high as i32 >> rs).clamp(0, 255) - 128) as i8
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quant::{ActivationRange, ChannelRequant};

    /// Against the floored form (`ChannelRequant::apply_lane_as::<true>`), over accumulators
    /// and multipliers from a xorshift stream and every shift from 1 to 31.
    #[test]
    fn equals_the_byte_floored_form() {
        let full = ActivationRange { min: -128, max: 127 };
        let mut next = crate::test_bytes::xorshift32(0x9e37_79b9);
        for rs in 1..=31 {
            for _ in 0..2000 {
                let m = FixedMultiplier { multiplier: (1 << 30) | (next() >> 2) as i32, shift: -rs };
                let r = ChannelRequant::<1>::new(&[m], -128, full);
                assert!(r.byte_floored());
                // |acc| < 2^30 (what `doubled_bias` keeps), biased toward the output range.
                let acc = (next() as i32) >> (1 + next() % 24);
                assert_eq!(apply(2 * acc, lane(m)), r.apply_lane_as::<true>(0, acc), "acc {acc} m {m:?}");
            }
        }
    }

    #[test]
    fn doubling_stops_where_it_could_overflow() {
        assert_eq!(doubled_bias(-(1 << 29)), Some((-(1_i32 << 30)) as u32));
        assert_eq!(doubled_bias((1 << 29) + 1), None);
    }
}
