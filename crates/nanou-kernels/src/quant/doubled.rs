//! The byte-floored requantization as the Cortex-M4 table kernels (`dsp_3x3`, `dsp_1x1`) run
//! it: the tables double the weights and the folded bias, so the accumulator holds `2·acc`, and
//! `smmlar(2·acc, m, 2^(rs-1)) >> rs` (SMMLAR: the high word of `ra·2^32 + a·b`, rounded by
//! `2^31`) equals the floored form `((acc·m + 2^30 + 2^(30+rs)) >> 32) >> (rs-1)`: both are
//! `⌊(acc·m + 2^30 + 2^(30+rs)) / 2^(31+rs)⌋`. Three instructions a value, and no 64-bit
//! nudge to load. A table also promises RV32's 32-bit form ([`super::quadrupled`]) what it
//! needs, so that RV32 can take its biases and lanes as they are.

use super::FixedMultiplier;

/// A channel whose folded bias and products could reach this magnitude gets no table: below
/// it `2·acc` (the Cortex-M4 kernels) and `4·acc` (RV32's 32-bit requantization,
/// [`super::quadrupled`]) both fit i32.
const ACC_LIMIT: u64 = 1 << 29;

/// Whether every accumulator of a channel with folded bias `folded` and weights `weights`,
/// `folded + Σ x·w` for int8 inputs (`|x| ≤ 128`), stays below 2^29 in magnitude.
pub(crate) fn bounded(folded: i32, weights: impl Iterator<Item = i32>) -> bool {
    let reach: u64 = weights.map(|w| 128 * w.unsigned_abs() as u64).sum();
    folded.unsigned_abs() as u64 + reach < ACC_LIMIT
}

/// `2·folded` as the table stores it, or `None` if the channel's accumulators are not
/// [`bounded`].
pub(crate) fn doubled_bias(folded: i32, weights: impl Iterator<Item = i32>) -> Option<u32> {
    bounded(folded, weights).then_some((2 * folded) as u32)
}

/// A byte-floored channel's table words: its multiplier, SMMLAR's addend `2^(rs-1)` and the
/// shift `rs`; `None` for shifts beyond 29, which the 32-bit form does not take (no real
/// layer's multiplier is below 2^-29).
pub(crate) fn lane(m: FixedMultiplier) -> Option<[u32; 3]> {
    let rs = (-m.shift).clamp(1, 31) as u32;
    (rs <= 29).then_some([m.multiplier as u32, 1 << (rs - 1), rs])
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
    /// and multipliers from a xorshift stream and every shift from 1 to 29.
    #[test]
    fn equals_the_byte_floored_form() {
        let full = ActivationRange { min: -128, max: 127 };
        let mut next = crate::test_bytes::xorshift32(0x9e37_79b9);
        for rs in 1..=29 {
            for _ in 0..2000 {
                let m = FixedMultiplier { multiplier: (1 << 30) | (next() >> 2) as i32, shift: -rs };
                let r = ChannelRequant::<1>::new(&[m], -128, full);
                assert!(r.byte_floored());
                // |acc| < 2^29 (what `doubled_bias` keeps), biased toward the output range.
                let acc = (next() as i32) >> (3 + next() % 24);
                assert_eq!(apply(2 * acc, lane(m).unwrap()), r.apply_lane_as::<true>(0, acc), "acc {acc} m {m:?}");
            }
        }
    }

    #[test]
    fn tables_stop_where_an_accumulator_could_reach_2_to_29() {
        // 9 taps of weight 127 reach 9·128·127 = 146,304.
        assert_eq!(doubled_bias((1 << 29) - 146_305, [127; 9].into_iter()), Some(((1_u32 << 29) - 146_305) * 2));
        assert_eq!(doubled_bias((1 << 29) - 146_304, [127; 9].into_iter()), None);
        assert_eq!(doubled_bias(-(1 << 29) + 146_304, [-127; 9].into_iter()), None);
        let m = |shift| FixedMultiplier { multiplier: 1 << 30, shift };
        assert_eq!(lane(m(-29)), Some([1 << 30, 1 << 28, 29]));
        assert_eq!(lane(m(-30)), None);
    }
}
