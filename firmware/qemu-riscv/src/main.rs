//! nanou measurement firmware for an RV32IMC hart under QEMU `virt`: [`nanou_fw::measure`] over
//! semihosting. riscv-rt has no stack painting, so `main` paints the unused part of the stack
//! itself (everything below its own stack pointer) before the workload runs; what start-up used
//! above that point counts as used.
#![no_std]
#![no_main]

use nanou_fw::{board::Board, measure::measure, semihosting, stack};
use riscv_semihosting::{debug, hprintln};

// Default inference count (build-time `NANOU_INFERENCES`); a semihosting `inferences=N`
// argument overrides it at run time.
include!(concat!(env!("OUT_DIR"), "/inferences.rs"));

struct Virt;

unsafe extern "C" {
    // riscv-rt: lowest (`__estack`) and highest (`__sstack` = `_stack_start`) stack addresses.
    static __estack: u32;
    static __sstack: u32;
}

// SAFETY: both symbols come from riscv-rt's linker script and bound the stack `main` paints.
unsafe impl Board for Virt {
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
            riscv::asm::wfi();
        }
    }
    fn cmdline<'a>(&mut self, buf: &'a mut [u8]) -> &'a [u8] {
        // SAFETY: this is the board's semihosting call.
        unsafe { semihosting::cmdline(buf, |op, arg| riscv_semihosting::syscall1(op, arg)) }
    }
    fn stack_bounds(&self) -> (*const u32, *const u32) {
        (core::ptr::addr_of!(__estack), core::ptr::addr_of!(__sstack))
    }
}

#[riscv_rt::entry]
fn main() -> ! {
    // SAFETY: `__estack` is the bottom of this (single) hart's stack, per riscv-rt's link.x.
    unsafe { stack::paint_below_sp(core::ptr::addr_of!(__estack).cast_mut()) };
    let measured = measure(&mut Virt, INFERENCES);
    Virt.print_line(format_args!("{}", measured.report));
    Virt.exit(true)
}

#[panic_handler]
fn panic(info: &core::panic::PanicInfo) -> ! {
    Virt.fail(format_args!("nanou-panic {info}"))
}
