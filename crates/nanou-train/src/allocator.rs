//! Keeps freed tensor memory in the process instead of handing it back to the kernel.
//!
//! A training step allocates and frees many multi-megabyte tensors. With glibc's defaults each
//! of them is a fresh `mmap`: the kernel zeroes every page on first touch and, on `munmap`,
//! interrupts the other cores to flush their TLBs. Measured on the 12.85 M teacher's forward
//! (2 cores), that overhead was about a quarter of the time. Raising the mmap and trim
//! thresholds makes glibc reuse its heap instead; the process keeps its peak footprint.

/// Largest mmap threshold glibc accepts on 64-bit targets (`DEFAULT_MMAP_THRESHOLD_MAX`).
#[cfg(all(target_os = "linux", target_env = "gnu"))]
const MMAP_THRESHOLD_MAX: i32 = 32 << 20;

/// Applies the thresholds (glibc only; elsewhere a no-op). Call once, early in `main`, before
/// worker threads start. Returns whether glibc accepted both settings.
pub fn keep_freed_memory() -> bool {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        // SAFETY: mallopt only changes allocator tunables; it is sound to call at any time.
        unsafe {
            libc::mallopt(libc::M_MMAP_THRESHOLD, MMAP_THRESHOLD_MAX) == 1
                && libc::mallopt(libc::M_TRIM_THRESHOLD, i32::MAX) == 1
        }
    }
    #[cfg(not(all(target_os = "linux", target_env = "gnu")))]
    {
        false
    }
}

#[cfg(test)]
mod tests {
    #[test]
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    fn glibc_accepts_the_thresholds() {
        assert!(super::keep_freed_memory());
    }
}
