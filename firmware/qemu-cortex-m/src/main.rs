//! nanou measurement firmware for QEMU `mps2-an386` (Cortex-M4F): [`nanou_fw::measure`] over
//! semihosting. cortex-m-rt's `paint-stack` painted the stack before `main`, so the high-water
//! mark covers start-up, the workload and everything between.
#![no_std]
#![no_main]

use cortex_m_semihosting::{debug, hprintln};
use nanou_fw::{board::Board, measure::measure, semihosting};

// Default inference count (build-time `NANOU_INFERENCES`); a semihosting `inferences=N`
// argument overrides it at run time.
include!(concat!(env!("OUT_DIR"), "/inferences.rs"));

struct Mps2;

unsafe extern "C" {
    // cortex-m-rt: lowest (`_stack_end`) and highest (`_stack_start`) stack addresses.
    static _stack_end: u32;
    static _stack_start: u32;
}

// SAFETY: both symbols come from cortex-m-rt's linker script and bound the painted stack.
unsafe impl Board for Mps2 {
    fn print_line(&mut self, line: core::fmt::Arguments<'_>) {
        hprintln!("{}", line);
    }
    fn exit(&mut self, success: bool) -> ! {
        debug::exit(if success {
            debug::EXIT_SUCCESS
        } else {
            debug::EXIT_FAILURE
        });
        loop {
            cortex_m::asm::wfi();
        }
    }
    fn cmdline<'a>(&mut self, buf: &'a mut [u8]) -> &'a [u8] {
        // SAFETY: this is the board's semihosting call.
        unsafe { semihosting::cmdline(buf, |op, arg| cortex_m_semihosting::syscall1(op, arg)) }
    }
    fn stack_bounds(&self) -> (*const u32, *const u32) {
        (
            core::ptr::addr_of!(_stack_end),
            core::ptr::addr_of!(_stack_start),
        )
    }
}

#[cortex_m_rt::entry]
fn main() -> ! {
    let measured = measure(&mut Mps2, INFERENCES);
    Mps2.print_line(format_args!("{}", measured.report));
    Mps2.exit(true)
}

#[panic_handler]
fn panic(info: &core::panic::PanicInfo) -> ! {
    Mps2.fail(format_args!("nanou-panic {info}"))
}
