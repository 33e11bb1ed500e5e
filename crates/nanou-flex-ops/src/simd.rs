//! Runtime selection of an AVX2+FMA build for the kernels' hot loops.
//!
//! The crate is compiled for the baseline x86-64 (SSE2), so a user's binary runs on any CPU; the
//! loops that dominate a training step are compiled a second time with AVX2 and FMA enabled and
//! picked per call when the CPU has them (`std` caches the detection). Rust never fuses a
//! multiply and an add on its own and vectorizes only in the order the code sums, so both
//! builds compute the same bits: these kernels' results do not depend on the machine. (The `gemm`
//! crate's GEMM picks its own microkernels per CPU, AVX-512 included, and is not covered by this.)

/// Whether this CPU runs the AVX2+FMA builds.
#[inline]
pub fn wide() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Defines a function whose body is compiled twice, for the baseline and for AVX2+FMA, and
/// runs the wide one where [`wide`] says the CPU has it.
#[macro_export]
macro_rules! wide_fn {
    ($(#[$meta:meta])* $vis:vis fn $name:ident($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)? $body:block) => {
        $(#[$meta])*
        $vis fn $name($($arg: $ty),*) $(-> $ret)? {
            #[inline(always)]
            fn body($($arg: $ty),*) $(-> $ret)? $body
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx2,fma")]
                fn avx2($($arg: $ty),*) $(-> $ret)? {
                    body($($arg),*)
                }
                if $crate::simd::wide() {
                    // SAFETY: the CPU supports the enabled features (checked just above).
                    return unsafe { avx2($($arg),*) };
                }
            }
            body($($arg),*)
        }
    };
}

pub use crate::wide_fn;

#[cfg(test)]
mod tests {
    wide_fn! {
        /// A loop that vectorizes.
        fn scaled_sum(values: &[f32], scale: f32) -> f32 {
            let mut lanes = [0.0f32; 8];
            for chunk in values.chunks_exact(8) {
                for l in 0..8 {
                    lanes[l] += chunk[l] * scale;
                }
            }
            lanes.iter().sum()
        }
    }

    /// Both builds agree bit for bit with the plain loop (the wide one runs here when the CPU
    /// has AVX2, which the test machines do).
    #[test]
    fn the_wide_build_computes_the_same_bits() {
        let values: Vec<f32> = (0..64).map(|i| (i as f32).sin() * 1e3).collect();
        let mut lanes = [0.0f32; 8];
        for chunk in values.chunks_exact(8) {
            for l in 0..8 {
                lanes[l] += chunk[l] * 0.37;
            }
        }
        assert_eq!(scaled_sum(&values, 0.37).to_bits(), lanes.iter().sum::<f32>().to_bits());
    }
}
