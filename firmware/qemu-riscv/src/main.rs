//! nanou measurement firmware for an RV32IMC hart under QEMU `virt`.
//!
//! Same workload and report as the Cortex-M firmware. riscv-rt has no stack painting, so
//! `main` paints the unused part of the stack itself (everything below its own stack pointer)
//! before the workload runs; what start-up used above that point counts as used.
#![no_std]
#![no_main]

use nanou_fw::{arena::ArenaCell, cmdline, report::Report, stack, workload};
use riscv_semihosting::{debug, hprintln};

// Default inference count (build-time `NANOU_INFERENCES`); a semihosting `inferences=N`
// argument overrides it at run time.
include!(concat!(env!("OUT_DIR"), "/inferences.rs"));

/// Reads the semihosting command line (SYS_GET_CMDLINE) into `buf`; empty if unavailable.
fn semihosting_cmdline(buf: &mut [u8]) -> &[u8] {
    #[repr(C)]
    struct Block {
        ptr: *mut u8,
        len: usize,
    }
    let mut block = Block {
        ptr: buf.as_mut_ptr(),
        len: buf.len(),
    };
    // SAFETY: the host writes at most `len` bytes to `ptr` and the new length to `block`,
    // both of which live for the whole call.
    let status = unsafe {
        riscv_semihosting::syscall1(
            riscv_semihosting::nr::GET_CMDLINE,
            core::ptr::addr_of_mut!(block) as usize,
        )
    };
    if status != 0 {
        return &[];
    }
    let len = block.len.min(buf.len());
    &buf[..len]
}

/// The activation arena and output tensor, in `.bss` (counted as static RAM, not stack).
static ARENA: ArenaCell<workload::Workspace> = ArenaCell::new(workload::Workspace::new());

unsafe extern "C" {
    // riscv-rt: lowest (`__estack`) and highest (`__sstack` = `_stack_start`) stack addresses.
    static __estack: u32;
    static __sstack: u32;
}

#[riscv_rt::entry]
fn main() -> ! {
    // SAFETY: `__estack` is the bottom of this (single) hart's stack, per riscv-rt's link.x.
    unsafe { stack::paint_below_sp(core::ptr::addr_of!(__estack).cast_mut()) };
    let ws = ARENA.take().expect("workspace taken once, in main");
    let mut cmdline = [0u8; 128];
    let inferences = cmdline::inferences(semihosting_cmdline(&mut cmdline)).unwrap_or(INFERENCES);
    let mut hash = 0;
    for _ in 0..core::hint::black_box(inferences) {
        // black_box: the result must be computed every time, not hoisted out of the loop.
        let out = match workload::infer(core::hint::black_box(&mut *ws)) {
            Ok(out) => out,
            // Display, not Debug: the error names the op and field, and the firmware does
            // not link `Debug`'s escaping and struct formatting (kilobytes of flash).
            Err(e) => fail(format_args!("nanou-error {e}")),
        };
        hash = core::hint::black_box(out).output_fnv1a;
    }
    // SAFETY: both symbols come from riscv-rt's linker script and bound the painted stack.
    let peak =
        unsafe { stack::high_water(core::ptr::addr_of!(__estack), core::ptr::addr_of!(__sstack)) };
    let report = Report {
        model: workload::MODEL_NAME,
        output_fnv1a: hash,
        arena_bytes: workload::ARENA_BYTES,
        stack_peak_bytes: peak,
        inferences,
    };
    hprintln!("{}", report);
    debug::exit(debug::EXIT_SUCCESS);
    loop {
        riscv::asm::wfi();
    }
}

/// Prints `line` and exits QEMU with a failure status.
fn fail(line: core::fmt::Arguments<'_>) -> ! {
    hprintln!("{}", line);
    debug::exit(debug::EXIT_FAILURE);
    loop {
        riscv::asm::wfi();
    }
}

#[panic_handler]
fn panic(info: &core::panic::PanicInfo) -> ! {
    fail(format_args!("nanou-panic {info}"))
}
