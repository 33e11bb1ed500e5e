//! Code generation for the compile-time engine (`nanou-macros`): a lowered, planned program
//! becomes the Rust source of a `no_std`, heap-free, fully unrolled inference function.
//!
//! Two forms, chosen per model:
//! - **row pipeline** ([`rows`]) when the whole program is one streamable chain
//!   ([`crate::stream_plan::row_pipeline`], e.g. Nano-U): every tensor lives only as a line
//!   buffer and the arena is their sum;
//! - **whole tensors** otherwise (skips, joins, ops without a row stage): one kernel call per
//!   step over the static arena plan ([`crate::plan`]).
//!
//! Both expose the same items (`ARENA_BYTES`, `predict`, `predict_rows`, `predict_rgb8`, …);
//! the whole-tensor form adds `predict_in_arena`, since only there the output exists whole in
//! the arena.
//!
//! The emitted code calls the `nanou_kernels` functions (the one INT8 semantics) with constant
//! parameter structs; weights, biases and multipliers become `static` arrays (flash). The
//! activation arena is passed in by the caller as an `Arena` value whose size is the plan's
//! peak: no `static mut`, and the firmware decides where the arena lives (`.bss`, stack,
//! a specific RAM bank).
//!
//! The output is a `String` of Rust source so this crate needs no proc-macro dependencies;
//! the macro parses it into tokens. Anything the generator cannot express becomes a
//! `compile_error!` naming the op and its index, so a bad model fails the build, not the MCU.

use std::fmt::Write as _;

mod literal;
mod optimize;
mod rows;

pub use optimize::Optimize;

use crate::exec::check_disjoint;
use crate::lower::lower;
use crate::plan::{ArenaPlan, plan};
use crate::program::{Program, Step, StepKind};
use crate::stream_plan::{PipelineOptions, RowPipeline, row_pipeline_with};
use literal::{array, multipliers, nhwc, quant_src, range_src, shape_src, window_src};
use nanou_tflite::{DType, Graph, OpKind};

/// What the caller of [`generate`] wants in the generated module.
#[derive(Clone, Debug)]
pub struct CodegenOptions {
    /// Absolute path of the model, for `include_bytes!` (a changed file triggers a rebuild).
    /// `None` leaves the dependency out (used by snapshot tests, whose paths vary).
    pub model_path: Option<String>,
    /// How the row pipeline trades speed and flash for RAM.
    pub pipeline: PipelineOptions,
    /// How the row pipeline trades instructions for flash.
    pub optimize: Optimize,
}

/// Generates the inference module's items (no surrounding `mod`) for `graph`.
///
/// Never fails: problems become a `compile_error!` in the returned source.
pub fn generate(graph: &Graph, options: &CodegenOptions) -> String {
    let program = match lower(graph) {
        Ok(p) => p,
        Err(e) => return compile_error(&e.to_string()),
    };
    let plan = plan(&program);
    if let Err(e) = check_disjoint(&program, &plan) {
        return compile_error(&e.to_string());
    }
    let pipeline = row_pipeline_with(&program, options.pipeline);
    match emit(graph, &program, &plan, pipeline.as_ref(), options) {
        Ok(src) => src,
        Err(msg) => compile_error(&msg),
    }
}

/// `compile_error!("nanou: …")` as source.
fn compile_error(msg: &str) -> String {
    format!("::core::compile_error!({:?});", format!("nanou: {msg}"))
}

/// The single int8 input and output buffers, or a message naming what is wrong.
fn io_buffers(program: &Program) -> Result<(usize, usize), String> {
    let ([input], [output]) = (&program.inputs[..], &program.outputs[..]) else {
        return Err(format!(
            "the compile-time engine needs one input and one output, the model has {} and {}",
            program.inputs.len(),
            program.outputs.len()
        ));
    };
    for (what, id) in [("input", *input), ("output", *output)] {
        let b = &program.buffers[id];
        if b.dtype != DType::Int8 || b.quant.is_none() {
            return Err(format!("model {what} `{}` must be quantized int8", b.name));
        }
    }
    Ok((*input, *output))
}

fn emit(
    graph: &Graph,
    program: &Program,
    plan: &ArenaPlan,
    pipeline: Option<&RowPipeline>,
    options: &CodegenOptions,
) -> Result<String, String> {
    let (input, output) = io_buffers(program)?;
    let mut s = String::new();
    let arena = pipeline.map_or(plan.peak_bytes, |p| p.arena_bytes);
    header(&mut s, program, arena, pipeline.is_some(), input, output, options);
    for (k, step) in program.steps.iter().enumerate() {
        constants(&mut s, graph, k, step)?;
    }
    match pipeline {
        Some(rp) => {
            rows::pipeline(&mut s, program, rp, options.optimize);
            entry_points_streamed(&mut s);
        }
        None => predict(&mut s, program, plan, input, output),
    }
    Ok(s)
}

fn header(
    s: &mut String,
    program: &Program,
    arena_bytes: usize,
    streamed: bool,
    input: usize,
    output: usize,
    options: &CodegenOptions,
) {
    let (bi, bo) = (&program.buffers[input], &program.buffers[output]);
    let what = if streamed {
        "the line buffers of the row pipeline"
    } else {
        "peak of the static whole-tensor plan"
    };
    let _ = writeln!(s, "/// Bytes of activation memory the model needs ({what}).");
    let _ = writeln!(s, "pub const ARENA_BYTES: usize = {};", arena_bytes.max(1));
    let _ = writeln!(
        s,
        "/// Whether the model runs as one row pipeline (no tensor stored whole)."
    );
    let _ = writeln!(s, "pub const STREAMED: bool = {streamed};");
    let _ = writeln!(s, "/// Input values (NHWC {:?}).", bi.shape);
    let _ = writeln!(s, "pub const INPUT_LEN: usize = {};", bi.len());
    let _ = writeln!(s, "/// Output values (NHWC {:?}).", bo.shape);
    let _ = writeln!(s, "pub const OUTPUT_LEN: usize = {};", bo.len());
    let row = nhwc(&bo.shape);
    let _ = writeln!(s, "/// Bytes of one output row (`w · c`), as `predict_rows` hands it out.");
    let _ = writeln!(s, "pub const OUTPUT_ROW_LEN: usize = {};", (row[2] * row[3]).max(1));
    let _ = writeln!(s, "/// Output rows (`n · h`).");
    let _ = writeln!(s, "pub const OUTPUT_ROWS: usize = {};", bo.len() / (row[2] * row[3]).max(1));
    let _ = writeln!(s, "/// Quantization of the int8 input.");
    let _ = writeln!(
        s,
        "pub const INPUT_QUANT: ::nanou_kernels::quant::QuantParams = {};",
        quant_src(bi.quant.unwrap())
    );
    let _ = writeln!(
        s,
        "/// Quantization of the int8 output (logit 0 is `zero_point`)."
    );
    let _ = writeln!(
        s,
        "pub const OUTPUT_QUANT: ::nanou_kernels::quant::QuantParams = {};",
        quant_src(bo.quant.unwrap())
    );
    let _ = writeln!(s, "/// Number of kernel calls per inference.");
    let _ = writeln!(s, "pub const STEPS: usize = {};", program.steps.len());
    if let Some(path) = &options.model_path {
        let _ = writeln!(
            s,
            "/// The model file: `include_bytes!` makes cargo rebuild when it changes."
        );
        let _ = writeln!(
            s,
            "pub static MODEL_TFLITE: &[u8] = ::core::include_bytes!({path:?});"
        );
    }
    s.push_str(
        "/// The activation arena. The caller owns it, so it can live in `.bss`, on a stack or in a\n\
         /// chosen RAM bank; 16-byte alignment matches the planner's buffer alignment.\n\
         #[repr(C, align(16))]\n\
         pub struct Arena(pub [i8; ARENA_BYTES]);\n\
         impl Arena {\n\
         \x20   /// A zeroed arena (usable in a `static` initializer).\n\
         \x20   pub const fn new() -> Self { Self([0; ARENA_BYTES]) }\n\
         }\n\
         impl ::core::default::Default for Arena {\n\
         \x20   fn default() -> Self { Self::new() }\n\
         }\n",
    );
    if streamed {
        return;
    }
    s.push_str(
        "/// Splits the arena into a read-only input range and a disjoint writable output range.\n\
         #[inline(always)]\n\
         fn io(arena: &mut [i8], input: (usize, usize), output: (usize, usize)) -> (&[i8], &mut [i8]) {\n\
         \x20   // The plan was proven disjoint at build time; split_at_mut keeps it safe code.\n\
         \x20   if input.0 + input.1 <= output.0 {\n\
         \x20       let (lo, hi) = arena.split_at_mut(output.0);\n\
         \x20       (&lo[input.0..input.0 + input.1], &mut hi[..output.1])\n\
         \x20   } else {\n\
         \x20       let (lo, hi) = arena.split_at_mut(input.0);\n\
         \x20       (&hi[..input.1], &mut lo[output.0..output.0 + output.1])\n\
         \x20   }\n\
         }\n",
    );
}

/// Emits the constants of step `k` (weights, biases, multipliers, params).
fn constants(s: &mut String, graph: &Graph, k: usize, step: &Step) -> Result<(), String> {
    let unsupported = || {
        format!(
            "op {} ({}) is not supported by the compile-time engine yet",
            step.op_index, step.op_name
        )
    };
    match &step.kind {
        StepKind::Conv2D(c) => {
            array(s, &format!("W{k}"), "i8", &c.filter.weights);
            array(s, &format!("B{k}"), "i32", &c.filter.bias);
            multipliers(s, &format!("M{k}"), &c.filter.multipliers);
            let _ = writeln!(
                s,
                "const P{k}: ::nanou_kernels::conv::ConvParams<'static> = ::nanou_kernels::conv::ConvParams {{ \
                 window: {}, input_offset: {}, output_offset: {}, multipliers: &M{k}, activation: {} }};",
                window_src(&c.win),
                c.filter.input_offset,
                c.filter.output_offset,
                range_src(c.filter.range)
            );
        }
        StepKind::DepthwiseConv2D(d) => {
            array(s, &format!("W{k}"), "i8", &d.filter.weights);
            array(s, &format!("B{k}"), "i32", &d.filter.bias);
            multipliers(s, &format!("M{k}"), &d.filter.multipliers);
            let _ = writeln!(
                s,
                "const P{k}: ::nanou_kernels::depthwise_conv::DepthwiseParams<'static> = \
                 ::nanou_kernels::depthwise_conv::DepthwiseParams {{ window: {}, depth_multiplier: {}, \
                 input_offset: {}, output_offset: {}, multipliers: &M{k}, activation: {} }};",
                window_src(&d.win),
                d.depth_multiplier,
                d.filter.input_offset,
                d.filter.output_offset,
                range_src(d.filter.range)
            );
        }
        StepKind::MaxPool2D(p) | StepKind::AveragePool2D(p) => {
            let _ = writeln!(
                s,
                "const P{k}: ::nanou_kernels::pool::PoolParams = ::nanou_kernels::pool::PoolParams {{ \
                 window: {}, activation: {} }};",
                window_src(&p.win),
                range_src(p.range)
            );
        }
        StepKind::ResizeNearest(_) => {
            // The step keeps only the gathered indices; the kernel wants the op's flags.
            let OpKind::ResizeNearestNeighbor(o) = &graph.operators[step.op_index].kind else {
                return Err(unsupported());
            };
            let _ = writeln!(
                s,
                "const P{k}: ::nanou_kernels::resize_nearest::ResizeNearestParams = \
                 ::nanou_kernels::resize_nearest::ResizeNearestParams {{ align_corners: {}, half_pixel_centers: {} }};",
                o.align_corners, o.half_pixel_centers
            );
        }
        _ => return Err(unsupported()),
    }
    Ok(())
}

/// Emits `predict` and `predict_rgb8`.
fn predict(s: &mut String, program: &Program, plan: &ArenaPlan, input: usize, output: usize) {
    let span = |b: usize| {
        let r = plan.range(b);
        format!("({}, {})", r.start, r.len())
    };
    let ri = plan.range(input);
    let ro = plan.range(output);
    // `run` keeps the input in the arena, so neither entry point puts a tensor on the stack.
    s.push_str(
        "/// Runs the kernels over an arena whose input range is filled.\n\
         fn run(a: &mut [i8]) -> ::core::result::Result<(), ::nanou_kernels::KernelError> {\n",
    );
    for (k, step) in program.steps.iter().enumerate() {
        let x = step.inputs[0];
        let y = step.output;
        let xs = shape_src(nhwc(&program.buffers[x].shape));
        let ys = shape_src(nhwc(&program.buffers[y].shape));
        let _ = writeln!(s, "    // op {} {}", step.op_index, step.op_name);
        let _ = writeln!(s, "    let (x, y) = io(a, {}, {});", span(x), span(y));
        let call = match &step.kind {
            StepKind::Conv2D(c) => format!(
                "::nanou_kernels::conv::conv_2d(&P{k}, {xs}, x, {}, &W{k}, Some(&B{k}), {ys}, y)?;",
                shape_src(c.filter.shape.dims())
            ),
            StepKind::DepthwiseConv2D(d) => format!(
                "::nanou_kernels::depthwise_conv::depthwise_conv_2d(&P{k}, {xs}, x, {}, &W{k}, Some(&B{k}), {ys}, y)?;",
                shape_src(d.filter.shape.dims())
            ),
            StepKind::MaxPool2D(_) => {
                format!("::nanou_kernels::pool::max_pool_2d(&P{k}, {xs}, x, {ys}, y)?;")
            }
            StepKind::AveragePool2D(_) => {
                format!("::nanou_kernels::pool::average_pool_2d(&P{k}, {xs}, x, {ys}, y)?;")
            }
            StepKind::ResizeNearest(_) => {
                format!("::nanou_kernels::resize_nearest::resize_nearest(P{k}, {xs}, x, {ys}, y)?;")
            }
            _ => unreachable!("constants() rejected this step"),
        };
        let _ = writeln!(s, "    {call}");
    }
    s.push_str("    Ok(())\n}\n");
    let _ = write!(
        s,
        "/// Runs one inference: int8 `input` (quantized with [`INPUT_QUANT`]) to int8 `output`\n\
         /// (logits quantized with [`OUTPUT_QUANT`]). `arena` holds the activations; its previous\n\
         /// contents do not matter.\n\
         pub fn predict(arena: &mut Arena, input: &[i8; INPUT_LEN], output: &mut [i8; OUTPUT_LEN]) \
         -> ::core::result::Result<(), ::nanou_kernels::KernelError> {{\n\
         \x20   arena.0[{i0}..{i1}].copy_from_slice(input);\n\
         \x20   run(&mut arena.0)?;\n\
         \x20   output.copy_from_slice(&arena.0[{o0}..{o1}]);\n\
         \x20   Ok(())\n\
         }}\n\
         /// Runs one inference and hands the output to `sink` row by row (`OUTPUT_ROW_LEN`\n\
         /// bytes each, in order), the same interface the row-pipeline form has.\n\
         pub fn predict_rows(arena: &mut Arena, input: &[i8; INPUT_LEN], mut sink: impl FnMut(usize, &[i8])) \
         -> ::core::result::Result<(), ::nanou_kernels::KernelError> {{\n\
         \x20   arena.0[{i0}..{i1}].copy_from_slice(input);\n\
         \x20   run(&mut arena.0)?;\n\
         \x20   for (r, row) in arena.0[{o0}..{o1}].chunks_exact(OUTPUT_ROW_LEN).enumerate() {{\n\
         \x20       sink(r, row);\n\
         \x20   }}\n\
         \x20   Ok(())\n\
         }}\n\
         /// Like [`predict`], but returns the output where it lies in the arena instead of\n\
         /// copying it out: saves an output-sized buffer where RAM is tight.\n\
         pub fn predict_in_arena<'a>(arena: &'a mut Arena, input: &[i8; INPUT_LEN]) \
         -> ::core::result::Result<&'a [i8], ::nanou_kernels::KernelError> {{\n\
         \x20   arena.0[{i0}..{i1}].copy_from_slice(input);\n\
         \x20   run(&mut arena.0)?;\n\
         \x20   Ok(&arena.0[{o0}..{o1}])\n\
         }}\n\
         /// Runs one inference on an RGB8 image (HWC, the model's input size): each byte is\n\
         /// quantized by `nanou_kernels::input::quantize_rgb8` with [`INPUT_QUANT`], the model's one\n\
         /// input rule, which the host preprocessing also calls.\n\
         pub fn predict_rgb8(arena: &mut Arena, rgb: &[u8; INPUT_LEN], output: &mut [i8; OUTPUT_LEN]) \
         -> ::core::result::Result<(), ::nanou_kernels::KernelError> {{\n\
         \x20   for (q, &v) in arena.0[{i0}..{i1}].iter_mut().zip(rgb.iter()) {{\n\
         \x20       *q = ::nanou_kernels::input::quantize_rgb8(v, INPUT_QUANT);\n\
         \x20   }}\n\
         \x20   run(&mut arena.0)?;\n\
         \x20   output.copy_from_slice(&arena.0[{o0}..{o1}]);\n\
         \x20   Ok(())\n\
         }}\n",
        i0 = ri.start,
        i1 = ri.end,
        o0 = ro.start,
        o1 = ro.end
    );
}

/// The entry points of the row-pipeline form.
fn entry_points_streamed(s: &mut String) {
    s.push_str(
        "/// Runs one inference: int8 `input` (quantized with [`INPUT_QUANT`]) to int8 `output`\n\
         /// (logits quantized with [`OUTPUT_QUANT`]). `arena` holds the line buffers; its previous\n\
         /// contents do not matter. Input rows are read from `input` where it lies (flash is fine).\n\
         pub fn predict(arena: &mut Arena, input: &[i8; INPUT_LEN], output: &mut [i8; OUTPUT_LEN]) \
         -> ::core::result::Result<(), ::nanou_kernels::KernelError> {\n\
         \x20   run_rows(&mut arena.0, Source::I8(input), |r, row| {\n\
         \x20       output[r * OUTPUT_ROW_LEN..][..OUTPUT_ROW_LEN].copy_from_slice(row)\n\
         \x20   })\n\
         }\n\
         /// Runs one inference and hands the output to `sink` row by row (`OUTPUT_ROW_LEN` bytes\n\
         /// each, in order) as each row is computed: the output tensor never exists whole.\n\
         pub fn predict_rows(arena: &mut Arena, input: &[i8; INPUT_LEN], sink: impl FnMut(usize, &[i8])) \
         -> ::core::result::Result<(), ::nanou_kernels::KernelError> {\n\
         \x20   run_rows(&mut arena.0, Source::I8(input), sink)\n\
         }\n\
         /// Runs one inference on an RGB8 image (HWC, the model's input size): each byte is\n\
         /// quantized by `nanou_kernels::input::quantize_rgb8` with [`INPUT_QUANT`], the model's one\n\
         /// input rule, which the host preprocessing also calls (row by row here).\n\
         pub fn predict_rgb8(arena: &mut Arena, rgb: &[u8; INPUT_LEN], output: &mut [i8; OUTPUT_LEN]) \
         -> ::core::result::Result<(), ::nanou_kernels::KernelError> {\n\
         \x20   run_rows(&mut arena.0, Source::Rgb8(rgb), |r, row| {\n\
         \x20       output[r * OUTPUT_ROW_LEN..][..OUTPUT_ROW_LEN].copy_from_slice(row)\n\
         \x20   })\n\
         }\n",
    );
}
