//! Board-independent parts of the nanou measurement firmware.
//!
//! Each board crate (QEMU Cortex-M4F, QEMU RV32IMC, ESP32-C3/S3) owns only its start-up and a
//! [`board::Board`] (console, exit, command line, stack region, clock); the measurement run,
//! the workload, the output checksum, the stack high-water scan and the `nanou-report` line
//! are defined once here so every board reports the same thing.
#![no_std]

// Host unit tests use std (Box, Vec, the host runtime).
#[cfg(test)]
extern crate std;

pub mod arena;
pub mod board;
pub mod cmdline;
pub mod fnv1a;
pub mod mask;
pub mod measure;
pub mod report;
pub mod semihosting;
pub mod stack;
pub mod workload;
