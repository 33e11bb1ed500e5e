//! The inference workload every board runs: the model compiled in by `nanou_macros::model!`
//! (TinyAgri by default; `NANOU_MODEL=/path/x.tflite` at build time picks another) on a
//! fixed test image stored in flash.

/// The compiled model: constants in flash, code unrolled per op, arena owned by the caller.
pub mod compiled {
    /// `model!` for the firmware's model with the options the features pick.
    macro_rules! compiled_model {
        ($($option:tt)*) => {
            nanou_macros::model!(env = "NANOU_MODEL", "../../tests/fixtures/models/TinyAgri.tflite" $($option)*);
        };
    }
    #[cfg(all(not(feature = "fuse-upsampling"), not(feature = "optimize-size")))]
    compiled_model!();
    #[cfg(all(feature = "fuse-upsampling", not(feature = "optimize-size")))]
    compiled_model!(, fuse_upsampling = true);
    #[cfg(all(not(feature = "fuse-upsampling"), feature = "optimize-size"))]
    compiled_model!(, optimize = size);
    #[cfg(all(feature = "fuse-upsampling", feature = "optimize-size"))]
    compiled_model!(, fuse_upsampling = true, optimize = size);
}

/// Name printed in the report line (file stem of the model).
pub const MODEL_NAME: &str = env!("NANOU_MODEL_NAME");

/// Bytes of the activation arena: the row pipeline's line buffers for a model that is one
/// streamable chain (Nano-U), else the static whole-tensor plan's peak.
pub const ARENA_BYTES: usize = compiled::ARENA_BYTES;

/// Output values per inference.
pub const OUTPUT_VALUES: usize = compiled::OUTPUT_LEN;

/// Output zero point: the quantized value of logit 0 (for the `logit > 0` mask).
pub const OUTPUT_ZERO_POINT: i32 = compiled::OUTPUT_QUANT.zero_point;

/// Seed of the test image; `scripts/mcu-measure.sh` regenerates the same image for LiteRT.
pub const INPUT_SEED: u32 = 0x6e61_6e6f; // "nano"

/// The test image: xorshift32 bytes (top 8 bits of each state), all int8 values covered.
/// Kept in flash, as the deployment keeps its input frames (SPEC §6).
pub static INPUT: [i8; compiled::INPUT_LEN] = test_image(INPUT_SEED);

/// `N` int8 values from xorshift32 seeded with `seed` (value = state >> 24 after each step).
pub const fn test_image<const N: usize>(seed: u32) -> [i8; N] {
    let mut out = [0i8; N];
    let mut s = seed;
    let mut i = 0;
    while i < N {
        s ^= s << 13;
        s ^= s >> 17;
        s ^= s << 5;
        out[i] = (s >> 24) as u8 as i8;
        i += 1;
    }
    out
}

/// Everything one inference writes: the arena. The output is consumed row by row as the
/// model produces it, so no output tensor is stored (on a row-pipeline model it never exists
/// whole anywhere).
pub struct Workspace {
    arena: compiled::Arena,
}

impl Workspace {
    /// A zeroed workspace (usable in a `static` initializer).
    pub const fn new() -> Self {
        Self {
            arena: compiled::Arena::new(),
        }
    }
}

impl Default for Workspace {
    fn default() -> Self {
        Self::new()
    }
}

/// What the firmware reports of one inference.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Outcome {
    /// FNV-1a 32 of the int8 output bytes (NHWC order).
    pub output_fnv1a: u32,
    /// Pixels with logit > 0 ([`crate::mask::traversable_pixels`]).
    pub traversable: usize,
}

/// Runs one inference on [`INPUT`], hashing the int8 logits and counting traversable pixels
/// row by row as they come out.
///
/// # Errors
/// A kernel size error; impossible for a model the macro accepted, but reported, not panicked.
pub fn infer(ws: &mut Workspace) -> Result<Outcome, nanou_kernels::KernelError> {
    let mut hash = crate::fnv1a::Fnv1a32::new();
    let mut traversable = 0;
    compiled::predict_rows(&mut ws.arena, &INPUT, |_, row| {
        hash.update_i8(row);
        traversable += crate::mask::traversable_pixels(row, OUTPUT_ZERO_POINT);
    })?;
    Ok(Outcome {
        output_fnv1a: hash.finish(),
        traversable,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::{boxed::Box, vec, vec::Vec};

    // Published xorshift32 sequence for seed 1: 270369, 67634689, 2647435461, ...
    #[test]
    fn test_image_follows_xorshift32() {
        let img: [i8; 3] = test_image(1);
        assert_eq!(
            img,
            [
                (270369u32 >> 24) as u8 as i8,
                (67634689u32 >> 24) as u8 as i8,
                (2647435461u32 >> 24) as u8 as i8
            ]
        );
    }

    #[test]
    fn compiled_model_matches_host_runtime() {
        let mut ws = Box::new(Workspace::new());
        let got = infer(&mut ws).unwrap();
        let mut host = nanou_engine::Model::from_bytes(compiled::MODEL_TFLITE).unwrap();
        let mut want = vec![0i8; OUTPUT_VALUES];
        host.run(&INPUT, &mut want).unwrap();
        assert!(want.iter().any(|&v| v != want[0]), "output is constant");
        let want_bytes: Vec<u8> = want.iter().map(|&v| v as u8).collect();
        assert_eq!(got.output_fnv1a, crate::fnv1a::fnv1a32(&want_bytes));
        assert_eq!(got.traversable, want.iter().filter(|&&q| i32::from(q) > OUTPUT_ZERO_POINT).count());
        // A second inference on the same workspace starts from row 0 again.
        assert_eq!(infer(&mut ws).unwrap(), got);
    }
}
