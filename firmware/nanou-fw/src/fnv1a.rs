//! 32-bit FNV-1a, the checksum of the firmware's output tensor.
//!
//! Chosen because it is trivial to recompute on the host (Python: a five-line loop) so a device
//! output can be compared with LiteRT's byte for byte without shipping the whole tensor back.

const OFFSET_BASIS: u32 = 0x811c_9dc5;
const PRIME: u32 = 0x0100_0193;

/// FNV-1a (32-bit) of `bytes`.
pub fn fnv1a32(bytes: &[u8]) -> u32 {
    bytes
        .iter()
        .fold(OFFSET_BASIS, |h, &b| (h ^ u32::from(b)).wrapping_mul(PRIME))
}

/// FNV-1a (32-bit) of an int8 tensor, hashing each value's two's-complement byte.
pub fn fnv1a32_i8(values: &[i8]) -> u32 {
    let mut h = Fnv1a32::new();
    h.update_i8(values);
    h.finish()
}

/// Incremental FNV-1a (32-bit): hashing a tensor piece by piece (row by row, as the row
/// pipeline produces it) gives the hash of the whole tensor, so the output never needs to be
/// stored to be checked.
#[derive(Clone, Copy, Debug)]
pub struct Fnv1a32(u32);

impl Fnv1a32 {
    /// The hash of nothing yet.
    pub const fn new() -> Self {
        Self(OFFSET_BASIS)
    }

    /// Appends int8 values (their two's-complement bytes).
    pub fn update_i8(&mut self, values: &[i8]) {
        self.0 = values.iter().fold(self.0, |h, &v| (h ^ u32::from(v as u8)).wrapping_mul(PRIME));
    }

    /// The hash of everything appended.
    pub const fn finish(self) -> u32 {
        self.0
    }
}

impl Default for Fnv1a32 {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // Published FNV-1a 32-bit test vectors (Landon Curt Noll's reference list).
    #[test]
    fn matches_published_vectors() {
        assert_eq!(fnv1a32(b""), 0x811c_9dc5);
        assert_eq!(fnv1a32(b"a"), 0xe40c_292c);
        assert_eq!(fnv1a32(b"foobar"), 0xbf9c_f968);
    }

    #[test]
    fn hashing_in_pieces_equals_hashing_the_whole() {
        let v: [i8; 7] = [5, -3, 0, 127, -128, 9, 1];
        let mut h = Fnv1a32::new();
        h.update_i8(&v[..3]);
        h.update_i8(&[]);
        h.update_i8(&v[3..]);
        let bytes: [u8; 7] = v.map(|x| x as u8);
        assert_eq!(h.finish(), fnv1a32(&bytes));
    }

    #[test]
    fn i8_hash_equals_byte_hash() {
        let v = [-128i8, -1, 0, 1, 127];
        let b: [u8; 5] = [0x80, 0xff, 0x00, 0x01, 0x7f];
        assert_eq!(fnv1a32_i8(&v), fnv1a32(&b));
    }
}
