//! nanou firmware for real ESP32 boards: ESP32-C3 (RISC-V, builds with the stock toolchain)
//! and ESP32-S3 (Xtensa, feature `esp32s3`, Espressif toolchain via espup).
//!
//! Runs the workload `INFERENCES` times on one core, timing the calls with the esp-hal system
//! timer, and prints over the serial console:
//! - `nanou-latency us_per_inference=<n> inferences=<n>` (wall time on silicon, unlike QEMU),
//! - `nanou-mask traversable=<n> outputs=<n>` (threshold `logit > 0`, i.e. p > 0.5),
//! - the same `nanou-report …` line as the QEMU firmware (stack peak by painting).
#![no_std]
#![no_main]

use esp_hal::time::Instant;
use esp_println::println;
use nanou_fw::{arena::ArenaCell, report, stack, workload};

esp_bootloader_esp_idf::esp_app_desc!();

/// Inferences timed per run: enough to average out timer granularity.
const INFERENCES: u32 = 10;

/// The activation arena and output tensor, in `.bss` (counted as static RAM, not stack).
static ARENA: ArenaCell<workload::Workspace> = ArenaCell::new(workload::Workspace::new());

unsafe extern "C" {
    // esp-hal's stack.x: the main stack spans `_stack_end` (low) .. `_stack_start` (high); a
    // guard word (checked by esp-hal) lives at `__stack_chk_guard` just above `_stack_end`.
    static __stack_chk_guard: u32;
    static _stack_start: u32;
}

#[esp_hal::main]
fn main() -> ! {
    let _peripherals = esp_hal::init(esp_hal::Config::default());
    // Paint above the guard word, never over it: esp-hal treats a changed guard as overflow.
    let bottom = core::ptr::addr_of!(__stack_chk_guard).wrapping_add(1);
    // SAFETY: `bottom` is word-aligned inside this core's main stack, below the current SP.
    unsafe { stack::paint_below_sp(bottom.cast_mut()) };

    let ws = ARENA.take().expect("workspace taken once, in main");
    let start = Instant::now();
    let mut out_hash = 0;
    let mut traversable = 0;
    for _ in 0..INFERENCES {
        let out = workload::infer(core::hint::black_box(&mut *ws)).expect("compiled model runs");
        let out = core::hint::black_box(out);
        out_hash = out.output_fnv1a;
        traversable = out.traversable;
    }
    let micros = start.elapsed().as_micros();

    // SAFETY: `bottom` and `_stack_start` bound the painted part of the main stack.
    let peak = unsafe { stack::high_water(bottom, core::ptr::addr_of!(_stack_start)) };
    println!(
        "{}",
        report::Latency {
            micros_per_inference: micros / u64::from(INFERENCES),
            inferences: INFERENCES
        }
    );
    println!(
        "nanou-mask traversable={} outputs={}",
        traversable,
        workload::OUTPUT_VALUES
    );
    println!(
        "{}",
        report::Report {
            model: workload::MODEL_NAME,
            output_fnv1a: out_hash,
            arena_bytes: workload::ARENA_BYTES,
            stack_peak_bytes: peak,
            inferences: INFERENCES,
        }
    );
    loop {
        core::hint::spin_loop();
    }
}

#[panic_handler]
fn panic(info: &core::panic::PanicInfo) -> ! {
    println!("nanou-panic {}", info);
    loop {
        core::hint::spin_loop();
    }
}
