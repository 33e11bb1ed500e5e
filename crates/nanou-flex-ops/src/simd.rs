//! Runtime selection of AVX2+FMA and AVX-512 builds for the kernels' hot loops.
//!
//! The crate is compiled for the baseline x86-64 (SSE2), so a user's binary runs on any CPU; the
//! loops that dominate a training step are compiled twice more, with AVX2 and FMA and with
//! AVX-512 (F, BW, VL) enabled, and the widest the CPU has is picked per call (`std` caches the
//! detection). Rust never fuses a multiply and an add on its own and vectorizes only in the order
//! the code sums, so every build computes the same bits: these kernels' results do not depend on
//! the machine. (The `gemm` crate's GEMM picks its own microkernels per CPU, AVX-512 included,
//! and is not covered by this.)

use std::sync::atomic::{AtomicU8, Ordering};

/// The widest build allowed to run: 0 baseline, 1 AVX2+FMA, 2 AVX-512 (the default).
static CAP: AtomicU8 = AtomicU8::new(2);

/// Limits the builds that run to the baseline (0), AVX2+FMA (1) or AVX-512 (2, the default),
/// so tests can run each build on one machine and compare their bits.
pub fn cap_width(level: u8) {
    CAP.store(level.min(2), Ordering::Relaxed);
}

/// Whether this CPU runs the AVX2+FMA builds.
#[inline]
pub fn wide() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        CAP.load(Ordering::Relaxed) >= 1 && std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Whether this CPU runs the AVX-512 builds (F, BW and VL, with AVX2 and FMA).
#[inline]
pub fn wide512() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        CAP.load(Ordering::Relaxed) >= 2
            && wide()
            && std::is_x86_feature_detected!("avx512f")
            && std::is_x86_feature_detected!("avx512bw")
            && std::is_x86_feature_detected!("avx512vl")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Defines a function whose body is compiled three times, for the baseline, for AVX2+FMA and for
/// AVX-512, and runs the widest build that [`wide512`] and [`wide`] say the CPU has.
#[macro_export]
macro_rules! wide_fn {
    ($(#[$meta:meta])* $vis:vis fn $name:ident($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)? $body:block) => {
        $(#[$meta])*
        $vis fn $name($($arg: $ty),*) $(-> $ret)? {
            #[inline(always)]
            fn body($($arg: $ty),*) $(-> $ret)? $body
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx512f,avx512bw,avx512vl,avx2,fma")]
                fn avx512($($arg: $ty),*) $(-> $ret)? {
                    body($($arg),*)
                }
                #[target_feature(enable = "avx2,fma")]
                fn avx2($($arg: $ty),*) $(-> $ret)? {
                    body($($arg),*)
                }
                if $crate::simd::wide512() {
                    // SAFETY: the CPU supports the enabled features (checked just above).
                    return unsafe { avx512($($arg),*) };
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

    /// Every build the CPU has agrees bit for bit with the plain loop (the test machines have
    /// AVX2, and AVX-512 on some).
    #[test]
    fn every_build_computes_the_same_bits() {
        let values: Vec<f32> = (0..4096).map(|i| (i as f32).sin() * 1e3).collect();
        let mut lanes = [0.0f32; 8];
        for chunk in values.chunks_exact(8) {
            for l in 0..8 {
                lanes[l] += chunk[l] * 0.37;
            }
        }
        let want = lanes.iter().sum::<f32>().to_bits();
        for level in [0, 1, 2] {
            super::cap_width(level);
            assert_eq!(scaled_sum(&values, 0.37).to_bits(), want, "build {level}");
        }
        super::cap_width(2);
    }
}
