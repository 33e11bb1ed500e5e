//! The row-pipeline form of the generated code: the whole program runs row by row over line
//! buffers (`nanou_kernels::stream`), so no tensor, the input and output included, is ever
//! stored whole.
//!
//! Pull model: output row `r` asks the last step for it; each step `k` asks its producer for
//! the rows its window needs (`fill{k}`), recursively down to the input, and caches them in
//! its input's line buffer (the last `rows` rows, [`PipelineBuffer::rows`]). A nearest
//! upsampling read through by its 3×3 depthwise consumer ([`PipelineBuffer::upsampled`]) has
//! neither a fill nor a line buffer: the consumer pulls the source rows itself. Each `fill`
//! function is emitted once and is not generic, so the code exists once however many entry
//! points use it; only the input source (int8 or RGB8) and the output sink vary.
//!
//! The arithmetic is the row stages', which run the whole-tensor kernels' own row code: the
//! result equals the host runtime's byte for byte (tested in `nanou-macros`).

use std::fmt::Write as _;

use nanou_kernels::conv::dsp_1x1;
use nanou_kernels::depthwise_conv::dsp_3x3;
use nanou_kernels::quant::{ActivationRange, FixedMultiplier, requant_form};
use nanou_kernels::resize_nearest::nearest_index;

use super::optimize::Optimize;
use super::literal::{nhwc, shape_src};
use crate::ops::conv::ConvStep;
use crate::ops::depthwise::DepthwiseStep;
use crate::program::{Program, Step, StepKind};
use crate::stream_plan::{PipelineBuffer, RowPipeline};

const K: &str = "::nanou_kernels";

/// Deepest layer that gets a depth-specialised stage (its per-channel arrays live on the stack).
const MAX_FIXED_DEPTH: usize = 64;
/// Largest `in_c · out_c` of a specialised pointwise stage (it transposes the filter onto the
/// stack as i16: 2 KB at this bound).
const MAX_FIXED_FILTER: usize = 1024;

/// 3×3, stride 1, no dilation (filter, stride, dilation as H, W): the window of the
/// specialised depthwise stage.
fn plain_3x3(filter: [usize; 2], stride: [usize; 2], dilation: [usize; 2]) -> bool {
    filter == [3, 3] && stride == [1, 1] && dilation == [1, 1]
}

/// 1×1, stride 1: a pointwise conv (reads exactly its own row).
fn is_pointwise(filter: [usize; 2], stride: [usize; 2]) -> bool {
    filter == [1, 1] && stride == [1, 1]
}

/// Emits `Source`, `Pipe`, one `fill` function per tensor and `run_rows`.
pub(super) fn pipeline(s: &mut String, program: &Program, rp: &RowPipeline, optimize: Optimize) {
    let (first, last) = (&rp.buffers[0], &rp.buffers[rp.buffers.len() - 1]);
    let _ = write!(
        s,
        "/// Where input rows come from: the caller's int8 tensor, or RGB8 quantized row by row.\n\
         #[derive(Clone, Copy)]\n\
         enum Source<'s> {{ I8(&'s [i8]), Rgb8(&'s [u8]) }}\n\
         impl Source<'_> {{\n\
         \x20   /// Writes input row `r` ({len} bytes) into `slot`.\n\
         \x20   #[inline(always)]\n\
         \x20   fn row(self, r: usize, slot: &mut [i8]) {{\n\
         \x20       match self {{\n\
         \x20           Source::I8(x) => slot.copy_from_slice(&x[r * {len}..][..{len}]),\n\
         \x20           Source::Rgb8(x) => {{\n\
         \x20               for (q, &v) in slot.iter_mut().zip(&x[r * {len}..][..{len}]) {{\n\
         \x20                   *q = {K}::input::quantize_rgb8(v, INPUT_QUANT);\n\
         \x20               }}\n\
         \x20           }}\n\
         \x20       }}\n\
         \x20   }}\n\
         }}\n",
        len = first.row_bytes
    );
    s.push_str("/// The line buffer of every tensor, in pipeline order (input first), and the scratch row\n/// shared by the inputs of the pointwise convs (empty when there are none).\n#[allow(dead_code)]\nstruct Pipe<'a, 's> {\n    src: Source<'s>,\n    scratch: &'a mut [i8],\n");
    for (k, _) in held(rp) {
        let _ = writeln!(s, "    l{k}: {K}::stream::LineBuffer<'a>,");
    }
    s.push_str("}\n");
    carve(s, rp);
    column_maps(s, program);
    fill_input(s);
    for k in 0..program.steps.len() {
        // A step whose output lives in the scratch row runs inside its consumer's fill; an
        // upsampling fused into its consumer has no fill at all.
        let out = &rp.buffers[k + 1];
        if !out.scratch && !out.upsampled {
            fill_step(s, program, rp, k, optimize);
        }
    }
    let n = rp.buffers.len() - 1;
    let _ = write!(
        s,
        "/// Runs one inference row by row: `sink(r, row)` receives output row `r` ({row} bytes)\n\
         /// as soon as it exists.\n\
         fn run_rows(a: &mut [i8], src: Source<'_>, mut sink: impl FnMut(usize, &[i8])) \
         -> ::core::result::Result<(), {K}::KernelError> {{\n\
         \x20   let mut p = pipe(a, src)?;\n\
         \x20   for r in 0..{h} {{\n\
         \x20       fill{n}(&mut p, r + 1)?;\n\
         \x20       sink(r, p.l{n}.rows(\"OUTPUT\", r..r + 1)?);\n\
         \x20   }}\n\
         \x20   Ok(())\n\
         }}\n",
        row = last.row_bytes,
        h = last.height
    );
}

/// `pipe`: cuts the arena into the line buffers at the planned offsets (all empty: a new
/// inference starts at row 0).
fn carve(s: &mut String, rp: &RowPipeline) {
    let _ = writeln!(
        s,
        "fn pipe<'a, 's>(a: &'a mut [i8], src: Source<'s>) -> ::core::result::Result<Pipe<'a, 's>, {K}::KernelError> {{"
    );
    let mut at = 0;
    for (k, lb) in held(rp) {
        // Skip alignment padding, then take this buffer's bytes.
        let _ = writeln!(
            s,
            "    let (_, a) = a.split_at_mut({});\n    let (s{k}, a) = a.split_at_mut({});",
            lb.offset - at,
            lb.bytes()
        );
        at = lb.offset + lb.bytes();
    }
    let _ = writeln!(
        s,
        "    let (_, a) = a.split_at_mut({});\n    let (scratch, _) = a.split_at_mut({});",
        rp.scratch.start - at,
        rp.scratch.len()
    );
    s.push_str("    Ok(Pipe { src, scratch,");
    for (k, lb) in held(rp) {
        let _ = write!(
            s,
            "\n        l{k}: {K}::stream::LineBuffer::new(s{k}, {}, {})?,",
            lb.row_bytes, lb.rows
        );
    }
    s.push_str("\n    })\n}\n");
}

/// The buffers with a line buffer of their own (not in the scratch row, not read through an
/// upsampling).
fn held(rp: &RowPipeline) -> impl Iterator<Item = (usize, &PipelineBuffer)> {
    rp.buffers.iter().enumerate().filter(|(_, lb)| !lb.scratch && !lb.upsampled)
}

/// `U{k}`: for each upsampling `k`, the source column of every upsampled column (TFLite's
/// nearest rule, evaluated here once), read by its row stage or, where the upsampling is
/// fused into its consumer, by the consumer.
fn column_maps(s: &mut String, program: &Program) {
    for (k, step) in program.steps.iter().enumerate() {
        let StepKind::ResizeNearest(rs) = &step.kind else { continue };
        let cols: Vec<String> = (0..rs.output[2]).map(|ix| nearest_index(rs.params, ix, rs.input[2], rs.output[2]).to_string()).collect();
        let _ = writeln!(s, "static U{k}: [u16; {}] = [{}];", cols.len(), cols.join(","));
    }
}

/// The line buffer step `k` reads: its input's, or, when that input is an upsampling read
/// through ([`PipelineBuffer::upsampled`]), the upsampling's source.
fn source_of(rp: &RowPipeline, k: usize) -> usize {
    if rp.buffers[k].upsampled { k - 1 } else { k }
}

fn fill_input(s: &mut String) {
    s.push_str(
        "/// Pulls input rows until row `end - 1` is held.\n\
         fn fill0(p: &mut Pipe<'_, '_>, end: usize) -> ::core::result::Result<(), ::nanou_kernels::KernelError> {\n\
         \x20   while p.l0.end() < end {\n\
         \x20       let (r, src) = (p.l0.end(), p.src);\n\
         \x20       p.l0.push_with(|slot| src.row(r, slot));\n\
         \x20   }\n\
         \x20   Ok(())\n\
         }\n",
    );
}

/// `fill{k+1}`: computes rows of step `k`'s output until row `end - 1` is held, pulling the
/// input rows each needs through `fill{k}` first.
fn fill_step(s: &mut String, program: &Program, rp: &RowPipeline, k: usize, optimize: Optimize) {
    let step = &program.steps[k];
    let o = k + 1;
    if rp.buffers[k].scratch {
        return fill_from_scratch(s, program, rp, k, optimize);
    }
    let (need, call) = stage(s, program, rp, k, optimize);
    let call = stage_fn(s, step, &call);
    let x = source_of(rp, k);
    let _ = write!(
        s,
        "/// op {op} {name}: computes its output rows until row `end - 1` is held.\n\
         fn fill{o}(p: &mut Pipe<'_, '_>, end: usize) -> ::core::result::Result<(), {K}::KernelError> {{\n\
         \x20   while p.l{o}.end() < end {{\n\
         \x20       let r = p.l{o}.end();\n\
         \x20       let need = {need};\n\
         \x20       fill{x}(p, need.end)?;\n\
         \x20       let x = &p.l{x};\n\
         \x20       let mut done = Ok(());\n\
         \x20       p.l{o}.push_with(|y| done = {call});\n\
         \x20       done?;\n\
         \x20   }}\n\
         \x20   Ok(())\n\
         }}\n",
        op = step.op_index,
        name = step.op_name,
    );
}

/// `fill{k+1}` for a pointwise conv `k` whose input lives in the scratch row: each output row
/// first runs the producer (step `k - 1`, reading its own line buffer) into the scratch row,
/// then the conv from it.
fn fill_from_scratch(s: &mut String, program: &Program, rp: &RowPipeline, k: usize, optimize: Optimize) {
    let (producer, step) = (&program.steps[k - 1], &program.steps[k]);
    let StepKind::Conv2D(c) = &step.kind else {
        unreachable!("row_pipeline puts only pointwise conv inputs in the scratch row")
    };
    let conv = pointwise_row(s, k, c, optimize);
    let conv = op_fn(s, step, "row: &[i8], y: &mut [i8]", "row, y", &conv);
    let (need, call) = stage(s, program, rp, k - 1, optimize);
    let call = stage_fn(s, producer, &call);
    let (o, q) = (k + 1, source_of(rp, k - 1));
    let _ = write!(
        s,
        "/// op {pop} {pname} → op {op} {name} (its input row in the scratch row): computes the\n\
         /// conv's output rows until row `end - 1` is held.\n\
         fn fill{o}(p: &mut Pipe<'_, '_>, end: usize) -> ::core::result::Result<(), {K}::KernelError> {{\n\
         \x20   while p.l{o}.end() < end {{\n\
         \x20       let r = p.l{o}.end();\n\
         \x20       let need = {need};\n\
         \x20       fill{q}(p, need.end)?;\n\
         \x20       let x = &p.l{q};\n\
         \x20       let y = &mut p.scratch[..{len}];\n\
         \x20       {call}?;\n\
         \x20       let row = &p.scratch[..{len}];\n\
         \x20       let mut done = Ok(());\n\
         \x20       p.l{o}.push_with(|y| done = {conv});\n\
         \x20       done?;\n\
         \x20   }}\n\
         \x20   Ok(())\n\
         }}\n",
        pop = producer.op_index,
        pname = producer.op_name,
        op = step.op_index,
        name = step.op_name,
        len = rp.buffers[k].row_bytes,
    );
}

/// [`op_fn`] for a [`stage`] call, which reads line buffer `x`, the rows `need` and output row `r`
/// and writes `y`.
fn stage_fn(s: &mut String, step: &Step, call: &str) -> String {
    let params = format!("x: &{K}::stream::LineBuffer<'_>, need: ::core::ops::Range<usize>, r: usize, y: &mut [i8]");
    op_fn(s, step, &params, "x, need.clone(), r, y", call)
}

/// Emits `call` as the body of its own function `op{index}_{name}` taking `params`, and returns
/// the call of that function with `args`. `op_fn!` inlines it, except under the kernels'
/// `cfg(nanou_per_op)` (`scripts/mcu-measure.sh --per-op`), where each op keeps a symbol of its
/// own so executed instructions can be attributed to it by address.
fn op_fn(s: &mut String, step: &Step, params: &str, args: &str, call: &str) -> String {
    let name = format!("op{}_{}", step.op_index, step.op_name.to_ascii_lowercase());
    let _ = writeln!(
        s,
        "{K}::op_fn! {{ #[allow(unused_variables)] fn {name}({params}) -> ::core::result::Result<(), {K}::KernelError> {{ {call} }} }}"
    );
    format!("{name}({args})")
}

/// The row stage call of pointwise conv `k` (`c`), reading `row` and writing `y`: the compact
/// stage for `Size`, else the table stage where the layer takes one (its table emitted as
/// `T{k}`), the depth-specialised stage up to [`MAX_FIXED_FILTER`], the general one beyond.
fn pointwise_row(s: &mut String, k: usize, c: &ConvStep, optimize: Optimize) -> String {
    let (ci, co) = (c.win.input[3], c.win.output[3]);
    let f = &c.filter;
    if optimize == Optimize::Size {
        return format!("{K}::stream::pointwise_row_compact(&P{k}, {ci}, {co}, row, &W{k}, Some(&B{k}), y)");
    }
    if ci * co > MAX_FIXED_FILTER {
        return format!("{K}::stream::pointwise_row(&P{k}, {ci}, {co}, row, &W{k}, Some(&B{k}), y)");
    }
    let floored = requant_form::of(&f.multipliers, f.output_offset, f.range) == requant_form::BYTE_FLOORED;
    let mut table = vec![0; co * dsp_1x1::channel_words(ci)];
    if floored && dsp_1x1::table(&f.weights, Some(&f.bias), f.input_offset, &f.multipliers, ci, &mut table).is_some() {
        // Cortex-M4/M7 read the layer from this table alone (other targets drop it).
        super::literal::array(s, &format!("T{k}"), "u32", &table);
        return format!("{K}::stream::pointwise_row_table::<{ci}, {co}>(&P{k}, row, &W{k}, Some(&B{k}), &T{k}, y)");
    }
    let form = form_src(&f.multipliers, f.output_offset, f.range);
    format!("{K}::stream::pointwise_row_fixed::<{ci}, {co}, {form}>(&P{k}, row, &W{k}, Some(&B{k}), y)")
}

/// The packed table of a 3×3 depthwise layer that the DSP-extension kernel takes
/// (`nanou_kernels::depthwise_conv::dsp_3x3`): byte-floored, a depth it has a path for, folded
/// biases small enough to double. `None` for every other layer.
fn dsp_table(d: &DepthwiseStep) -> Option<Vec<u32>> {
    let c = d.win.input[3];
    let plain = plain_3x3(d.win.filter, d.win.stride, d.win.dilation) && d.depth_multiplier == 1;
    if !plain || requant_form::of(&d.filter.multipliers, d.filter.output_offset, d.filter.range) != requant_form::BYTE_FLOORED {
        return None;
    }
    let f = &d.filter;
    let groups = dsp_3x3::table(&f.weights, Some(&f.bias), f.input_offset, &f.multipliers, c)?;
    Some(groups[..c / 4].as_flattened().to_vec())
}

/// The requantization variant a fixed stage compiles in for these parameters (the one
/// [`requant_form::of`] picks, so the stage's own check always passes), as a path.
fn form_src(multipliers: &[FixedMultiplier], output_offset: i32, range: ActivationRange) -> String {
    let name = if requant_form::of(multipliers, output_offset, range) == requant_form::BYTE_FLOORED { "BYTE_FLOORED" } else { "GENERAL" };
    format!("{{ {K}::quant::requant_form::{name} }}")
}

/// Step `k`'s row computation as source: the input rows output row `r` needs (`need`), and
/// the call that writes that row into `y` reading line buffer `x`.
fn stage(s: &mut String, program: &Program, rp: &RowPipeline, k: usize, optimize: Optimize) -> (String, String) {
    // `Size`: each kernel kind's one run-time-parametrised instance; the depthwise conv that
    // reads an upsampling through keeps its const-generic form (the only one it has).
    let size = optimize == Optimize::Size;
    let kind = &program.steps[k].kind;
    let (x, y): (&PipelineBuffer, &PipelineBuffer) = (&rp.buffers[k], &rp.buffers[k + 1]);
    let xs = shape_src(nhwc(&program.buffers[x.buffer].shape));
    let (need, call) = match kind {
        StepKind::DepthwiseConv2D(d) if x.upsampled => {
            let StepKind::ResizeNearest(rs) = &program.steps[k - 1].kind else {
                unreachable!("an upsampled buffer is a resize's output")
            };
            let (src_h, up_h) = (rs.input[1], rs.output[1]);
            (
                format!("{K}::stream::upsampled_depthwise_input_rows(&P{k}, P{u}, r, {src_h}, {up_h})", u = k - 1),
                format!(
                    "{K}::stream::depthwise_row_3x3_upsampled::<{c}, {form}>(&P{k}, P{u}, {src}, {xs}, x, &U{u}, &W{k}, Some(&B{k}), r, y)",
                    c = d.win.input[3],
                    form = form_src(&d.filter.multipliers, d.filter.output_offset, d.filter.range),
                    u = k - 1,
                    src = shape_src(rs.input),
                ),
            )
        }
        StepKind::DepthwiseConv2D(d) => (
            format!("{K}::stream::depthwise_input_rows(&P{k}, r, {})", x.height),
            if size {
                let plain = plain_3x3(d.win.filter, d.win.stride, d.win.dilation) && d.depth_multiplier == 1;
                let f = if plain { "depthwise_row_3x3_compact" } else { "depthwise_row_compact" };
                format!("{K}::stream::{f}(&P{k}, {xs}, x, &W{k}, Some(&B{k}), r, y)")
            } else if let Some(table) = dsp_table(d) {
                // Cortex-M4/M7 read the layer from this table alone (other targets drop it).
                let name = format!("T{k}");
                super::literal::array(s, &name, "u32", &table);
                format!("{K}::stream::depthwise_row_3x3_table::<{}>(&P{k}, {xs}, x, &W{k}, Some(&B{k}), &{name}, r, y)", d.win.input[3])
            } else if plain_3x3(d.win.filter, d.win.stride, d.win.dilation) && d.depth_multiplier == 1 && d.win.input[3] <= MAX_FIXED_DEPTH {
                format!(
                    "{K}::stream::depthwise_row_3x3::<{}, {}>(&P{k}, {xs}, x, &W{k}, Some(&B{k}), r, y)",
                    d.win.input[3],
                    form_src(&d.filter.multipliers, d.filter.output_offset, d.filter.range)
                )
            } else {
                format!("{K}::stream::depthwise_row(&P{k}, {xs}, x, &W{k}, Some(&B{k}), r, y)")
            },
        ),
        StepKind::Conv2D(c) => {
            let (ci, co) = (c.win.input[3], c.win.output[3]);
            let need = format!("{K}::stream::conv_input_rows(&P{k}, r, {})", x.height);
            if is_pointwise(c.win.filter, c.win.stride) && (size || ci * co <= MAX_FIXED_FILTER) {
                let row = pointwise_row(s, k, c, optimize);
                (need, format!("match x.rows(\"CONV_2D\", need.clone()) {{ Ok(row) => {row}, Err(e) => Err(e) }}"))
            } else {
                (
                    need,
                    format!(
                        "{K}::stream::conv_row(&P{k}, {xs}, x, {}, &W{k}, Some(&B{k}), r, y)",
                        shape_src(c.filter.shape.dims())
                    ),
                )
            }
        }
        StepKind::MaxPool2D(p) => (
            format!("{K}::stream::pool_input_rows(&P{k}, r, {})", x.height),
            if size {
                format!("{K}::stream::max_pool_row_compact(&P{k}, {xs}, x, r, y)")
            } else if p.win.input[3] <= MAX_FIXED_DEPTH {
                format!("{K}::stream::max_pool_row_fixed::<{}>(&P{k}, {xs}, x, r, y)", p.win.input[3])
            } else {
                format!("{K}::stream::max_pool_row(&P{k}, {xs}, x, r, y)")
            },
        ),
        StepKind::ResizeNearest(rs) => (
            format!(
                "{{ let sr = {K}::stream::upsampled_source_row(P{k}, r, {}, {}); sr..sr + 1 }}",
                x.height, y.height
            ),
            {
                let c = rs.input[3];
                let row = if size { format!("{K}::stream::upsample_row_compact(&U{k}, {c}, row, y)") } else { format!("{K}::stream::upsample_row_fixed::<{c}>(&U{k}, row, y)") };
                format!("match x.rows(\"RESIZE_NEAREST_NEIGHBOR\", need.clone()) {{ Ok(row) => {row}, Err(e) => Err(e) }}")
            },
        ),
        _ => unreachable!("row_pipeline accepts only streamable steps"),
    };
    (need, call)
}

