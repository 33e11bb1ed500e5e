//! nanou measurement firmware for an RV32IMC hart under QEMU `virt`: [`nanou_fw::measure`] over
//! semihosting. riscv-rt has no stack painting, so `main` paints the unused part of the stack
//! itself (everything below its own stack pointer) before the workload runs; what start-up used
//! above that point counts as used.
#![no_std]
#![no_main]

use nanou_fw::{board::Board, measure::measure, stack};

// Default inference count (build-time `NANOU_INFERENCES`); a semihosting `inferences=N`
// argument overrides it at run time.
include!(concat!(env!("OUT_DIR"), "/inferences.rs"));

// riscv-rt: lowest (`__estack`) and highest (`__sstack` = `_stack_start`) stack addresses.
nanou_fw::semihosting_board!(
    unsafe Virt, riscv_semihosting, riscv::asm::wfi, stack = __estack..__sstack
);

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
