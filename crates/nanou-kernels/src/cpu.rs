//! Run-time choice of the SIMD build the fast paths run, without `std`.
//!
//! The kernels are portable Rust; on x86-64 the baseline target only has SSE2, which lacks
//! the 32-bit lane multiplies and per-lane shifts that the requantization needs. So the fast
//! paths also get an AVX2 and an AVX-512 (F/DQ/BW/VL) build of the same code, chosen at run
//! time by CPUID (as XNNPACK does); from AVX2 up, hand-written kernels (`crate::x86`) take the
//! depthwise 3×3 rows and 2×2 max pools, and the pointwise convs (AVX2: 16-bit pairs; AVX-512
//! with VNNI: 4-byte dot products). They compute the same integers as the portable build.
//! Other architectures only have the portable build.

#[cfg(target_arch = "x86_64")]
use core::sync::atomic::{AtomicU8, Ordering};

pub use crate::simd_level::SimdLevel;

/// The best level this CPU supports (cached after the first probe).
pub fn best_simd_level() -> SimdLevel {
    #[cfg(target_arch = "x86_64")]
    {
        static BEST: AtomicU8 = AtomicU8::new(UNSET);
        match BEST.load(Ordering::Relaxed) {
            UNSET => {
                let best = crate::x86::detect::best_level();
                BEST.store(best as u8, Ordering::Relaxed);
                best
            }
            v => from_u8(v),
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    SimdLevel::Portable
}

/// The levels this CPU supports, lowest first (always at least [`SimdLevel::Portable`]).
pub fn simd_levels() -> impl Iterator<Item = SimdLevel> {
    let best = best_simd_level();
    SimdLevel::ALL.into_iter().filter(move |&l| l <= best)
}

/// Error of [`set_simd_level`]: the CPU lacks the level.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct UnsupportedSimd {
    /// The level asked for.
    pub wanted: SimdLevel,
    /// The best the CPU has.
    pub best: SimdLevel,
}

impl core::fmt::Display for UnsupportedSimd {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "SIMD level {} is not supported by this CPU (best: {})", self.wanted.name(), self.best.name())
    }
}

#[cfg(target_arch = "x86_64")]
const UNSET: u8 = u8::MAX;

/// The level chosen with [`set_simd_level`], or `UNSET` for the best one. Process-global.
#[cfg(target_arch = "x86_64")]
static CHOSEN: AtomicU8 = AtomicU8::new(UNSET);

#[cfg(target_arch = "x86_64")]
fn from_u8(v: u8) -> SimdLevel {
    SimdLevel::ALL[(v as usize).min(SimdLevel::ALL.len() - 1)]
}

/// Makes every later kernel call (all threads) run the `level` build; the default is
/// [`best_simd_level`]. Errors when the CPU lacks `level`, so it never runs an unsupported
/// instruction.
pub fn set_simd_level(level: SimdLevel) -> Result<(), UnsupportedSimd> {
    let best = best_simd_level();
    if level > best {
        return Err(UnsupportedSimd { wanted: level, best });
    }
    #[cfg(target_arch = "x86_64")]
    CHOSEN.store(level as u8, Ordering::Relaxed);
    Ok(())
}

/// The level the fast paths run now.
#[inline]
pub fn simd_level() -> SimdLevel {
    #[cfg(target_arch = "x86_64")]
    match CHOSEN.load(Ordering::Relaxed) {
        UNSET => best_simd_level(),
        v => from_u8(v),
    }
    #[cfg(not(target_arch = "x86_64"))]
    SimdLevel::Portable
}

/// Test hook kept for older callers: `false` is `set_simd_level(Portable)`, `true` returns to
/// the best level.
#[doc(hidden)]
pub fn set_avx2_enabled(enabled: bool) {
    let level = if enabled { best_simd_level() } else { SimdLevel::Portable };
    set_simd_level(level).expect("levels up to the best are supported");
}

/// Which build of the fast paths runs on this CPU: [`SimdLevel::name`] of [`simd_level`], or
/// `"general"` when the `fast-paths` feature is off.
pub fn fast_path_isa() -> &'static str {
    if !cfg!(feature = "fast-paths") { "general" } else { simd_level().name() }
}

/// Defines `$name` dispatching to the AVX-512 or AVX2 build of the `#[inline(always)]`
/// function `$imp` (the level [`simd_level`] says), else to the portable build.
#[cfg(feature = "fast-paths")]
macro_rules! dispatch_simd {
    ($(#[$m:meta])* $vis:vis fn $name:ident<$(const $n:ident: $t:ty),+>($($arg:ident: $ty:ty),* $(,)?) => $imp:ident;) => {
        $(#[$m])*
        $vis fn $name<$(const $n: $t),+>($($arg: $ty),*) {
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx2")]
                fn avx2<$(const $n: $t),+>($($arg: $ty),*) {
                    $imp::<$($n),+>($($arg),*)
                }
                #[target_feature(enable = "avx2,avx512f,avx512dq,avx512bw,avx512vl")]
                fn avx512<$(const $n: $t),+>($($arg: $ty),*) {
                    $imp::<$($n),+>($($arg),*)
                }
                match crate::cpu::simd_level() {
                    // SAFETY: `simd_level` only returns levels the CPU supports.
                    crate::cpu::SimdLevel::Avx512 | crate::cpu::SimdLevel::Avx512Vnni => return unsafe { avx512::<$($n),+>($($arg),*) },
                    // SAFETY: as above.
                    crate::cpu::SimdLevel::Avx2 => return unsafe { avx2::<$($n),+>($($arg),*) },
                    crate::cpu::SimdLevel::Portable => {}
                }
            }
            $imp::<$($n),+>($($arg),*)
        }
    };
}
#[cfg(feature = "fast-paths")]
pub(crate) use dispatch_simd;

/// Unit tests that change or rely on the process-global level hold this lock.
#[cfg(all(test, target_arch = "x86_64", feature = "fast-paths"))]
pub(crate) mod test_lock {
    extern crate std;
    /// The lock ([`std::sync::Mutex`] poisoning ignored by the holders).
    pub(crate) static LEVEL: std::sync::Mutex<()> = std::sync::Mutex::new(());
}
