//! Run-time CPU feature detection for the fast paths, without `std`.
//!
//! The kernels are portable Rust; on x86-64 the baseline target only has SSE2, which lacks
//! the 32-bit lane multiplies and per-lane shifts that the requantization needs. So the fast
//! paths also get an AVX2 build, chosen at run time (as XNNPACK does). Builds that enable
//! AVX2 at compile time (`-C target-cpu=...`) use it everywhere and skip the check; other
//! architectures only have the portable build.

#[cfg(all(target_arch = "x86_64", not(target_feature = "avx2")))]
mod detect {
    use core::sync::atomic::{AtomicU8, Ordering};

    /// 0: not checked yet, 1: no AVX2, 2: AVX2.
    static STATE: AtomicU8 = AtomicU8::new(0);

    /// Reads XCR0, the register in which the OS declares which vector state it saves.
    #[target_feature(enable = "xsave")]
    fn xcr0() -> u64 {
        // SAFETY: only called after CPUID reported OSXSAVE, so XGETBV exists and is enabled.
        unsafe { core::arch::x86_64::_xgetbv(0) }
    }

    /// CPUID says AVX + AVX2 and the OS saves the YMM registers (XCR0 bits 1 and 2).
    #[allow(unused_unsafe)] // `__cpuid` is a safe fn in newer toolchains
    fn probe() -> bool {
        use core::arch::x86_64::{__cpuid, __cpuid_count};
        // SAFETY: CPUID exists on every x86-64 CPU.
        let leaf1 = unsafe { __cpuid(1) };
        let (osxsave, avx) = (leaf1.ecx & (1 << 27) != 0, leaf1.ecx & (1 << 28) != 0);
        if !osxsave || !avx {
            return false;
        }
        // SAFETY: OSXSAVE is set, so the xsave feature (XGETBV) is available.
        if unsafe { xcr0() } & 0b110 != 0b110 {
            return false;
        }
        // SAFETY: as above.
        let max_leaf = unsafe { __cpuid(0) }.eax;
        // SAFETY: leaf 7 exists when the maximum leaf is at least 7.
        max_leaf >= 7 && unsafe { __cpuid_count(7, 0) }.ebx & (1 << 5) != 0
    }

    /// Forces the portable builds (`false`) or returns to detection (`true`).
    pub(crate) fn set_enabled(enabled: bool) {
        STATE.store(if enabled { 0 } else { 1 }, Ordering::Relaxed);
    }

    /// Cached result of [`probe`].
    #[inline]
    pub(crate) fn has_avx2() -> bool {
        match STATE.load(Ordering::Relaxed) {
            2 => true,
            1 => false,
            _ => {
                let yes = probe();
                STATE.store(if yes { 2 } else { 1 }, Ordering::Relaxed);
                yes
            }
        }
    }
}

/// True when the separately compiled AVX2 builds exist and the running CPU supports them.
#[inline]
pub(crate) fn has_avx2() -> bool {
    #[cfg(all(target_arch = "x86_64", not(target_feature = "avx2")))]
    {
        detect::has_avx2()
    }
    #[cfg(not(all(target_arch = "x86_64", not(target_feature = "avx2"))))]
    {
        false
    }
}

/// Test hook: `false` makes the fast paths use their portable build even on AVX2 CPUs, so
/// both builds can be checked on one machine; `true` restores detection. Not for production.
#[doc(hidden)]
pub fn set_avx2_enabled(enabled: bool) {
    #[cfg(all(target_arch = "x86_64", not(target_feature = "avx2")))]
    detect::set_enabled(enabled);
    let _ = enabled;
}

/// Which build of the fast paths runs on this CPU: `"avx2"`, `"portable"`, or `"general"`
/// when the `fast-paths` feature is off.
pub fn fast_path_isa() -> &'static str {
    if !cfg!(feature = "fast-paths") {
        "general"
    } else if cfg!(all(target_arch = "x86_64", target_feature = "avx2")) || has_avx2() {
        "avx2"
    } else {
        "portable"
    }
}

/// Defines `$name` dispatching to an AVX2 build of the `#[inline(always)]` function `$imp`
/// when the CPU has it, else to the portable build.
#[cfg(feature = "fast-paths")]
macro_rules! dispatch_avx2 {
    ($(#[$m:meta])* $vis:vis fn $name:ident<$(const $n:ident: $t:ty),+>($($arg:ident: $ty:ty),* $(,)?) => $imp:ident;) => {
        $(#[$m])*
        $vis fn $name<$(const $n: $t),+>($($arg: $ty),*) {
            #[cfg(all(target_arch = "x86_64", not(target_feature = "avx2")))]
            {
                #[target_feature(enable = "avx2")]
                fn avx2<$(const $n: $t),+>($($arg: $ty),*) {
                    $imp::<$($n),+>($($arg),*)
                }
                if crate::cpu::has_avx2() {
                    // SAFETY: the CPU supports AVX2 (checked just above).
                    unsafe { avx2::<$($n),+>($($arg),*) };
                    return;
                }
            }
            $imp::<$($n),+>($($arg),*)
        }
    };
}
#[cfg(feature = "fast-paths")]
pub(crate) use dispatch_avx2;
