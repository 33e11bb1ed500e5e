//! What differs between the boards the firmware runs on: console, exit, run-time arguments,
//! stack region and clock. Everything else is [`crate::measure`], the same on every board.

use core::fmt;

/// One board. Each board crate implements it on a unit struct for its start-up run-time.
///
/// # Safety
/// [`Board::stack_bounds`] must return word-aligned, readable RAM: the board's stack, painted
/// with [`crate::stack::PAINT`] before [`crate::measure::measure`] runs.
pub unsafe trait Board {
    /// Writes `line` and a newline to the board's console.
    fn print_line(&mut self, line: fmt::Arguments<'_>);

    /// Ends the run with `success`; a board with no host to tell idles forever.
    fn exit(&mut self, success: bool) -> !;

    /// The run-time command line, read into `buf` (semihosting boards, see
    /// [`crate::semihosting::cmdline`]); empty where the board has none.
    fn cmdline<'a>(&mut self, buf: &'a mut [u8]) -> &'a [u8] {
        let _ = buf;
        &[]
    }

    /// Lowest and highest address of the painted stack region (stacks grow down from the top).
    fn stack_bounds(&self) -> (*const u32, *const u32);

    /// A microsecond clock, on boards where time means something (real silicon, not QEMU).
    fn micros(&self) -> Option<u64> {
        None
    }

    /// Prints `line` and exits with failure.
    fn fail(&mut self, line: fmt::Arguments<'_>) -> ! {
        self.print_line(line);
        self.exit(false)
    }
}
