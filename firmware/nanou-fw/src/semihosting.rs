//! Semihosting boards (QEMU): the command line, read the same way on Arm and RISC-V (only the
//! trap instruction differs, so the board passes its `syscall1`), and [`semihosting_board!`],
//! the whole [`Board`](crate::board::Board) of such a host.

/// `SYS_GET_CMDLINE`, the same operation number in the Arm and RISC-V semihosting specs.
const SYS_GET_CMDLINE: usize = 0x15;

/// The parameter block of `SYS_GET_CMDLINE`: the host writes the line to `ptr` and its length
/// to `len`.
#[repr(C)]
struct Block {
    ptr: *mut u8,
    len: usize,
}

/// Reads the host's command line into `buf` with `syscall1(operation, block address)`;
/// empty if the host reports an error.
///
/// # Safety
/// `syscall1` must be the board's semihosting call (or, in tests, something that writes at
/// most `len` bytes to `ptr` and a length to the block).
pub unsafe fn cmdline(buf: &mut [u8], syscall1: impl FnOnce(usize, usize) -> usize) -> &[u8] {
    let mut block = Block {
        ptr: buf.as_mut_ptr(),
        len: buf.len(),
    };
    // The host writes at most `len` bytes to `ptr` and the new length to `block`, both of
    // which live for the whole call.
    let status = syscall1(SYS_GET_CMDLINE, core::ptr::addr_of_mut!(block) as usize);
    if status != 0 {
        return &[];
    }
    let len = block.len.min(buf.len());
    &buf[..len]
}

/// Defines `$board`, the [`Board`](crate::board::Board) of a semihosting host (QEMU): console
/// and exit through the semihosting crate `$sh` (`cortex_m_semihosting` and `riscv_semihosting`
/// have the same API), the command line through [`cmdline`], idling with `$wait`, and the stack
/// between the linker symbols `$bottom` (lowest address) and `$top`.
///
/// `unsafe` in the call: the caller vouches that the two symbols bound the painted stack.
#[macro_export]
macro_rules! semihosting_board {
    (unsafe $board:ident, $sh:ident, $wait:path, stack = $bottom:ident..$top:ident) => {
        struct $board;

        unsafe extern "C" {
            static $bottom: u32;
            static $top: u32;
        }

        // SAFETY: the `unsafe` caller names the symbols that bound the painted stack.
        unsafe impl $crate::board::Board for $board {
            fn print_line(&mut self, line: ::core::fmt::Arguments<'_>) {
                $sh::hprintln!("{}", line);
            }
            fn exit(&mut self, success: bool) -> ! {
                let status = if success {
                    $sh::debug::EXIT_SUCCESS
                } else {
                    $sh::debug::EXIT_FAILURE
                };
                $sh::debug::exit(status);
                loop {
                    $wait();
                }
            }
            fn cmdline<'a>(&mut self, buf: &'a mut [u8]) -> &'a [u8] {
                // SAFETY: this is the board's semihosting call.
                unsafe { $crate::semihosting::cmdline(buf, |op, arg| $sh::syscall1(op, arg)) }
            }
            fn stack_bounds(&self) -> (*const u32, *const u32) {
                (::core::ptr::addr_of!($bottom), ::core::ptr::addr_of!($top))
            }
        }
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A host that answers `SYS_GET_CMDLINE` with `line` and `status`, as the spec says.
    fn host(line: &'static [u8], status: usize) -> impl FnOnce(usize, usize) -> usize {
        move |op, addr| {
            assert_eq!(op, SYS_GET_CMDLINE);
            // SAFETY: `addr` is the block `cmdline` passed; its buffer holds `len` bytes.
            let block = unsafe { &mut *(addr as *mut Block) };
            let n = line.len().min(block.len);
            unsafe { core::ptr::copy_nonoverlapping(line.as_ptr(), block.ptr, n) };
            block.len = n;
            status
        }
    }

    #[test]
    fn returns_what_the_host_wrote() {
        let mut buf = [0u8; 32];
        let got = unsafe { cmdline(&mut buf, host(b"app inferences=4", 0)) };
        assert_eq!(got, b"app inferences=4");
    }

    #[test]
    fn an_error_status_gives_an_empty_line() {
        let mut buf = [0u8; 32];
        assert_eq!(
            unsafe { cmdline(&mut buf, host(b"inferences=4", usize::MAX)) },
            b""
        );
    }
}
