//! nanou measurement firmware for QEMU `mps2-an386` (Cortex-M4F): [`nanou_fw::measure`] over
//! semihosting. cortex-m-rt's `paint-stack` painted the stack before `main`, so the high-water
//! mark covers start-up, the workload and everything between.
#![no_std]
#![no_main]

use nanou_fw::{board::Board, measure::measure};

// Default inference count (build-time `NANOU_INFERENCES`); a semihosting `inferences=N`
// argument overrides it at run time.
include!(concat!(env!("OUT_DIR"), "/inferences.rs"));

// cortex-m-rt: lowest (`_stack_end`) and highest (`_stack_start`) stack addresses.
nanou_fw::semihosting_board!(
    unsafe Mps2, cortex_m_semihosting, cortex_m::asm::wfi, stack = _stack_end.._stack_start
);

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
