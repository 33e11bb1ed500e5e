//! CPUID + XGETBV probe for the SIMD levels the fast paths have builds for, without `std`.

use crate::simd_level::SimdLevel;

/// XCR0 bits the OS sets when it saves a register file: SSE (1) and AVX (2) for YMM; opmask
/// (5), ZMM upper halves (6) and ZMM16–31 (7) for AVX-512.
const XCR0_YMM: u64 = 0b110;
const XCR0_ZMM: u64 = 0b1110_0110;

/// Reads XCR0, the register in which the OS declares which vector state it saves.
#[target_feature(enable = "xsave")]
fn xcr0() -> u64 {
    // SAFETY: only called after CPUID reported OSXSAVE, so XGETBV exists and is enabled.
    unsafe { core::arch::x86_64::_xgetbv(0) }
}

/// The best level both the CPU and the OS support.
#[allow(unused_unsafe)] // `__cpuid` is a safe fn in newer toolchains
pub(crate) fn best_level() -> SimdLevel {
    use core::arch::x86_64::{__cpuid, __cpuid_count};
    // SAFETY: CPUID exists on every x86-64 CPU.
    let leaf1 = unsafe { __cpuid(1) };
    let (osxsave, avx) = (leaf1.ecx & (1 << 27) != 0, leaf1.ecx & (1 << 28) != 0);
    // SAFETY: as above.
    if !osxsave || !avx || unsafe { __cpuid(0) }.eax < 7 {
        return SimdLevel::Portable;
    }
    // SAFETY: OSXSAVE is set, so the xsave feature (XGETBV) is available.
    let xcr0 = unsafe { xcr0() };
    // SAFETY: leaf 7 exists (maximum leaf checked above).
    let leaf7 = unsafe { __cpuid_count(7, 0) };
    let bit = |b: u32| leaf7.ebx & (1 << b) != 0;
    // AVX-512 F (16), DQ (17), BW (30), VL (31): what the AVX-512 build is compiled for.
    if xcr0 & XCR0_ZMM == XCR0_ZMM && bit(16) && bit(17) && bit(30) && bit(31) {
        // AVX512_VNNI: leaf 7 ECX bit 11.
        if leaf7.ecx & (1 << 11) != 0 { SimdLevel::Avx512Vnni } else { SimdLevel::Avx512 }
    } else if xcr0 & XCR0_YMM == XCR0_YMM && bit(5) {
        SimdLevel::Avx2
    } else {
        SimdLevel::Portable
    }
}
