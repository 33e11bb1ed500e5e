//! Runs one step over the arena.
//!
//! Steps read and write disjoint byte ranges of one arena, which Rust's borrow checker cannot
//! see through; [`check_disjoint`] proves it once per plan, and [`run_step`] then hands out
//! the slices.

use crate::error::{EngineError, Result};
use crate::ops::concat::MAX_INPUTS;
use crate::plan::ArenaPlan;
use crate::program::{Program, Step, StepKind};

/// Verifies that every step's output either shares no byte with its inputs, or exactly covers
/// one input of an in-place-capable step while sharing nothing with the others.
pub fn check_disjoint(program: &Program, plan: &ArenaPlan) -> Result<()> {
    for s in &program.steps {
        let out = plan.range(s.output);
        let in_place_ok = !s.in_place_inputs().is_empty();
        let mut shared = 0;
        for &i in &s.inputs {
            let r = plan.range(i);
            if r == out && in_place_ok {
                shared += 1;
            } else if r.start < out.end && out.start < r.end && !r.is_empty() && !out.is_empty() {
                return Err(EngineError::Graph(format!(
                    "plan overlaps the output of op {} with an input",
                    s.op_index
                )));
            }
        }
        // The same input read twice (x + x) and written in place would be fine, but
        // the in-place kernels assume a single aliased operand.
        if shared > 1 {
            return Err(EngineError::Graph(format!(
                "op {} aliases its output with two inputs",
                s.op_index
            )));
        }
    }
    Ok(())
}

fn as_i8(b: &[u8]) -> &[i8] {
    // SAFETY: i8 and u8 have the same size, alignment and validity.
    unsafe { std::slice::from_raw_parts(b.as_ptr().cast(), b.len()) }
}

fn as_i8_mut(b: &mut [u8]) -> &mut [i8] {
    // SAFETY: as above.
    unsafe { std::slice::from_raw_parts_mut(b.as_mut_ptr().cast(), b.len()) }
}

/// Runs `step` through its `nanou_kernels` kernel. `arena` must be laid out by a plan accepted
/// by [`check_disjoint`]. The kernels pick their own fast paths (and AVX2 build) at run time.
pub fn run_step(step: &Step, plan: &ArenaPlan, arena: &mut [u8]) -> Result<()> {
    let out_r = plan.range(step.output);
    let in_place = step
        .inputs
        .iter()
        .position(|&i| plan.range(i) == out_r && !out_r.is_empty());
    let base = arena.as_mut_ptr();
    assert!(out_r.end <= arena.len(), "arena smaller than its plan");
    // SAFETY: check_disjoint proved the ranges below are disjoint from `out` (except the one
    // aliased in-place input, which is only accessed through `out`), and in bounds of the plan
    // whose peak sized the arena (asserted above for the output; inputs are checked the same way).
    let input = |k: usize| -> &[u8] {
        let r = plan.range(step.inputs[k]);
        assert!(r.end <= arena.len());
        unsafe { std::slice::from_raw_parts(base.add(r.start), r.len()) }
    };
    let out: &mut [u8] =
        unsafe { std::slice::from_raw_parts_mut(base.add(out_r.start), out_r.len()) };
    let done = match (&step.kind, in_place) {
        (StepKind::Logistic(l), Some(_)) => l.run_in_place(as_i8_mut(out)),
        (StepKind::Requantize(r), Some(_)) => r.run_in_place(as_i8_mut(out)),
        (StepKind::Add(a), Some(k)) => a.run_in_place(as_i8_mut(out), as_i8(input(1 - k)), k),
        (_, Some(_)) => unreachable!("check_disjoint rejects in-place plans for this op"),
        (StepKind::Conv2D(c), None) => c.run(as_i8(input(0)), as_i8_mut(out)),
        (StepKind::DepthwiseConv2D(d), None) => d.run(as_i8(input(0)), as_i8_mut(out)),
        (StepKind::MaxPool2D(p), None) => p.run_max(as_i8(input(0)), as_i8_mut(out)),
        (StepKind::AveragePool2D(p), None) => p.run_average(as_i8(input(0)), as_i8_mut(out)),
        (StepKind::ResizeNearest(r), None) => r.run(as_i8(input(0)), as_i8_mut(out)),
        (StepKind::Logistic(l), None) => l.run(as_i8(input(0)), as_i8_mut(out)),
        (StepKind::FullyConnected(f), None) => f.run(as_i8(input(0)), as_i8_mut(out)),
        (StepKind::Softmax(s), None) => s.run(as_i8(input(0)), as_i8_mut(out)),
        (StepKind::Add(a), None) => a.run(as_i8(input(0)), as_i8(input(1)), as_i8_mut(out)),
        (StepKind::Concatenation(c), None) => {
            let mut xs: [&[i8]; MAX_INPUTS] = [&[]; MAX_INPUTS];
            for (k, x) in xs.iter_mut().enumerate().take(step.inputs.len()) {
                *x = as_i8(input(k));
            }
            c.run(&xs[..step.inputs.len()], as_i8_mut(out))
        }
        (StepKind::Pad(p), None) => p.run(as_i8(input(0)), as_i8_mut(out)),
        (StepKind::Quantize(q), None) => q.run(input(0), as_i8_mut(out)),
        (StepKind::Requantize(r), None) => r.run(as_i8(input(0)), as_i8_mut(out)),
        (StepKind::Dequantize(d), None) => d.run(as_i8(input(0)), out),
    };
    // Lowering checked every size, so a kernel error here means the plan and the step
    // disagree: report it with the op rather than panic.
    done.map_err(|e| EngineError::Unsupported {
        index: step.op_index,
        op: step.op_name,
        reason: format!("kernel rejected the step: {e}"),
    })
}
