//! Keeps freed tensor memory in the process instead of handing it back to the kernel.
//!
//! A training step allocates and frees many multi-megabyte tensors. With glibc's defaults each
//! of them is a fresh `mmap`: the kernel zeroes every page on first touch and, on `munmap`,
//! interrupts the other cores to flush their TLBs. Measured on the 12.85 M teacher's forward
//! (2 cores), that overhead was about a quarter of the time. Turning mmap off for allocations
//! (glibc caps the mmap threshold at 32 MiB, below the largest activations) and raising the
//! trim threshold makes glibc reuse its heap instead; the process keeps its peak footprint.

/// Applies the settings (glibc only; elsewhere a no-op). Call once, early in `main`, before
/// worker threads start. Returns whether glibc accepted both settings.
pub fn keep_freed_memory() -> bool {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        // SAFETY: mallopt only changes allocator tunables; it is sound to call at any time.
        unsafe {
            libc::mallopt(libc::M_MMAP_MAX, 0) == 1 && libc::mallopt(libc::M_TRIM_THRESHOLD, i32::MAX) == 1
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
    fn glibc_accepts_the_settings() {
        assert!(super::keep_freed_memory());
    }
}
