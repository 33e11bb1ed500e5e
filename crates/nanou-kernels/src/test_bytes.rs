//! Seeded int8 test data for the kernels' unit tests: xorshift32, top byte.

extern crate std;
use std::vec::Vec;

/// `n` bytes of the xorshift32 stream seeded with `seed` (non-zero).
pub(crate) fn bytes(seed: u32, n: usize) -> Vec<i8> {
    let mut s = seed;
    (0..n)
        .map(|_| {
            s ^= s << 13;
            s ^= s >> 17;
            s ^= s << 5;
            (s >> 24) as i8
        })
        .collect()
}
