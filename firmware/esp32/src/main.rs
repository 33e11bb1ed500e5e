//! nanou firmware for real ESP32 boards: ESP32-C3 (RISC-V, builds with the stock toolchain)
//! and ESP32-S3 (Xtensa, feature `esp32s3`, Espressif toolchain via espup).
//!
//! Runs [`nanou_fw::measure`] `INFERENCES` times on one core, timing the calls with the esp-hal
//! system timer, and prints over the serial console:
//! - `nanou-latency us_per_inference=<n> inferences=<n>` (wall time on silicon, unlike QEMU),
//! - `nanou-mask traversable=<n> outputs=<n>` (threshold `logit > 0`, i.e. p > 0.5),
//! - the same `nanou-report …` line as the QEMU firmware (stack peak by painting).
#![no_std]
#![no_main]

use esp_hal::time::Instant;
use esp_println::println;
use nanou_fw::{board::Board, measure::measure, report, stack, workload};

esp_bootloader_esp_idf::esp_app_desc!();

/// Inferences timed per run: enough to average out timer granularity.
const INFERENCES: u32 = 10;

struct Esp32;

unsafe extern "C" {
    // esp-hal's stack.x: the main stack spans `_stack_end` (low) .. `_stack_start` (high); a
    // guard word (checked by esp-hal) lives at `__stack_chk_guard` just above `_stack_end`.
    static __stack_chk_guard: u32;
    static _stack_start: u32;
}

impl Esp32 {
    /// The lowest painted word: above the guard word, never over it (esp-hal treats a changed
    /// guard as overflow).
    fn stack_bottom() -> *const u32 {
        core::ptr::addr_of!(__stack_chk_guard).wrapping_add(1)
    }
}

// SAFETY: `stack_bottom()` and `_stack_start` bound the part of the main stack `main` paints.
unsafe impl Board for Esp32 {
    fn print_line(&mut self, line: core::fmt::Arguments<'_>) {
        println!("{}", line);
    }
    /// No host to tell: idle.
    fn exit(&mut self, _success: bool) -> ! {
        loop {
            core::hint::spin_loop();
        }
    }
    fn stack_bounds(&self) -> (*const u32, *const u32) {
        (Esp32::stack_bottom(), core::ptr::addr_of!(_stack_start))
    }
    fn micros(&self) -> Option<u64> {
        Some(Instant::now().duration_since_epoch().as_micros())
    }
}

#[esp_hal::main]
fn main() -> ! {
    let _peripherals = esp_hal::init(esp_hal::Config::default());
    // SAFETY: the bottom is word-aligned inside this core's main stack, below the current SP.
    unsafe { stack::paint_below_sp(Esp32::stack_bottom().cast_mut()) };
    let m = measure(&mut Esp32, INFERENCES);
    if let Some(micros_per_inference) = m.micros_per_inference {
        let latency = report::Latency {
            micros_per_inference,
            inferences: m.report.inferences,
        };
        Esp32.print_line(format_args!("{latency}"));
    }
    let outputs = workload::OUTPUT_VALUES;
    Esp32.print_line(format_args!(
        "nanou-mask traversable={} outputs={outputs}",
        m.traversable
    ));
    Esp32.print_line(format_args!("{}", m.report));
    Esp32.exit(true)
}

#[panic_handler]
fn panic(info: &core::panic::PanicInfo) -> ! {
    Esp32.fail(format_args!("nanou-panic {info}"))
}
