//! The measurement run every board makes: the compiled model `N` times on the test image, then
//! what the report lines need. `N` is the command line's `inferences=N`, else the board's
//! default; the stack high-water mark covers everything that ran since the board painted it.

use crate::arena::ArenaCell;
use crate::board::Board;
use crate::report::Report;
use crate::workload::{self, Outcome, Workspace};
use crate::{cmdline, stack};

/// The activation arena, in `.bss` (counted as static RAM, not stack).
static ARENA: ArenaCell<Workspace> = ArenaCell::new(Workspace::new());

/// What one run measured.
#[derive(Debug, Clone, Copy)]
pub struct Measured {
    /// The `nanou-report` line's fields.
    pub report: Report<'static>,
    /// Pixels with logit > 0 in the last inference.
    pub traversable: usize,
    /// Mean microseconds per inference, on boards with a clock ([`Board::micros`]).
    pub micros_per_inference: Option<u64>,
}

/// Runs the workload on `board` (see the module docs). A kernel error is reported as a
/// `nanou-error …` line and a failed exit.
///
/// # Panics
/// On a second call: the arena is handed out once.
pub fn measure<B: Board>(board: &mut B, default_inferences: u32) -> Measured {
    let ws = ARENA.take().expect("workspace taken once, by measure");
    let mut line = [0u8; 128];
    let inferences = cmdline::inferences(board.cmdline(&mut line)).unwrap_or(default_inferences);
    let start = board.micros();
    let mut last = Outcome {
        output_fnv1a: 0,
        traversable: 0,
    };
    for _ in 0..core::hint::black_box(inferences) {
        // black_box: the result must be computed every time, not hoisted out of the loop.
        last = match workload::infer(core::hint::black_box(&mut *ws)) {
            Ok(out) => core::hint::black_box(out),
            // Display, not Debug: the error names the op and field, and the firmware does
            // not link `Debug`'s escaping and struct formatting (kilobytes of flash).
            Err(e) => board.fail(format_args!("nanou-error {e}")),
        };
    }
    let micros_per_inference = board
        .micros()
        .zip(start)
        .map(|(end, start)| (end - start) / u64::from(inferences));
    let (bottom, top) = board.stack_bounds();
    // SAFETY: `Board`'s contract: the bounds are the painted stack.
    let stack_peak_bytes = unsafe { stack::high_water(bottom, top) };
    Measured {
        report: Report {
            model: workload::MODEL_NAME,
            output_fnv1a: last.output_fnv1a,
            arena_bytes: workload::ARENA_BYTES,
            stack_peak_bytes,
            inferences,
        },
        traversable: last.traversable,
        micros_per_inference,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::{boxed::Box, string::String, vec::Vec};

    /// A board with a fake stack (painted, then used down to word 12 of 16), a command line
    /// and a clock that advances 300 µs per reading.
    struct FakeBoard {
        stack: [u32; 16],
        cmdline: &'static [u8],
        clock: core::cell::Cell<u64>,
        printed: Vec<String>,
    }

    unsafe impl Board for FakeBoard {
        fn print_line(&mut self, line: core::fmt::Arguments<'_>) {
            self.printed.push(std::format!("{line}"));
        }
        fn exit(&mut self, success: bool) -> ! {
            panic!("exit({success}) during measure: {:?}", self.printed)
        }
        fn cmdline<'a>(&mut self, buf: &'a mut [u8]) -> &'a [u8] {
            buf[..self.cmdline.len()].copy_from_slice(self.cmdline);
            &buf[..self.cmdline.len()]
        }
        fn stack_bounds(&self) -> (*const u32, *const u32) {
            let r = self.stack.as_ptr_range();
            (r.start, r.end)
        }
        fn micros(&self) -> Option<u64> {
            self.clock.set(self.clock.get() + 300);
            Some(self.clock.get())
        }
    }

    // The only test that calls `measure`: the arena is handed out once per process.
    #[test]
    fn measures_the_workload_as_the_board_describes_it() {
        let mut stack = [stack::PAINT; 16];
        stack[12] = 0;
        let mut board = FakeBoard {
            stack,
            cmdline: b"app.elf inferences=3",
            clock: core::cell::Cell::new(1_000),
            printed: Vec::new(),
        };
        let m = measure(&mut board, 7);
        let want = workload::infer(&mut Box::new(Workspace::new())).unwrap();
        assert_eq!(m.report.output_fnv1a, want.output_fnv1a);
        assert_eq!(m.traversable, want.traversable);
        assert_eq!(
            m.report.inferences, 3,
            "the command line overrides the default"
        );
        assert_eq!(m.report.stack_peak_bytes, 4 * 4);
        assert_eq!(m.report.arena_bytes, workload::ARENA_BYTES);
        assert_eq!(m.micros_per_inference, Some(300 / 3));
        assert!(board.printed.is_empty(), "{:?}", board.printed);
    }
}
