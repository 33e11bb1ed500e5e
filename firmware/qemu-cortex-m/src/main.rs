//! nanou measurement firmware for QEMU `mps2-an386` (Cortex-M4F).
//!
//! Runs the workload `INFERENCES` times (fixed at build time), then prints the `nanou-report`
//! line over semihosting and exits QEMU. The stack was painted by cortex-m-rt's `paint-stack`
//! before `main`, so the high-water mark covers start-up, the workload and everything between.
#![no_std]
#![no_main]

use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hprintln};
use nanou_fw::{arena::ArenaCell, cmdline, report::Report, stack, workload};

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
        cortex_m_semihosting::syscall1(
            cortex_m_semihosting::nr::GET_CMDLINE,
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
    // cortex-m-rt: lowest (`_stack_end`) and highest (`_stack_start`) stack addresses.
    static _stack_end: u32;
    static _stack_start: u32;
}

#[entry]
fn main() -> ! {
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
    // SAFETY: both symbols come from cortex-m-rt's linker script and bound the painted stack.
    let peak = unsafe {
        stack::high_water(
            core::ptr::addr_of!(_stack_end),
            core::ptr::addr_of!(_stack_start),
        )
    };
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
        cortex_m::asm::wfi();
    }
}

/// Prints `line` and exits QEMU with a failure status.
fn fail(line: core::fmt::Arguments<'_>) -> ! {
    hprintln!("{}", line);
    debug::exit(debug::EXIT_FAILURE);
    loop {
        cortex_m::asm::wfi();
    }
}

#[panic_handler]
fn panic(info: &core::panic::PanicInfo) -> ! {
    fail(format_args!("nanou-panic {info}"))
}
