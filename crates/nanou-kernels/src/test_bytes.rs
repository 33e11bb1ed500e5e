//! Seeded int8 test data for the kernels' unit tests: xorshift32, top byte.

extern crate std;
use std::vec::Vec;

/// The xorshift32 stream seeded with `seed` (non-zero).
pub(crate) fn xorshift32(seed: u32) -> impl FnMut() -> u32 {
    let mut s = seed;
    move || {
        s ^= s << 13;
        s ^= s >> 17;
        s ^= s << 5;
        s
    }
}

/// `n` bytes of the xorshift32 stream seeded with `seed` (non-zero): each word's top byte.
pub(crate) fn bytes(seed: u32, n: usize) -> Vec<i8> {
    let mut next = xorshift32(seed);
    (0..n).map(|_| (next() >> 24) as i8).collect()
}
