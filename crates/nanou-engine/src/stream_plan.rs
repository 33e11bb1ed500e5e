//! Row-streaming plan: which chains of steps can run row by row over line buffers
//! (`nanou_kernels::stream`), how big those line buffers are, and the arena that results.
//!
//! A chain is a maximal run of consecutive streamable steps where each step's output is read
//! only by the next step (and is not a graph output). Streamable: RESIZE_NEAREST_NEIGHBOR with
//! integer factors (fused into its consumer's addressing), DEPTHWISE_CONV_2D, CONV_2D and
//! MAX_POOL_2D, each over a single-image NHWC buffer. Inside a chain an intermediate tensor is
//! replaced by a line buffer of as many rows as its consumer's window reads (`kernel_h`
//! dilated; 1 for a 1×1 conv or a resize); the chain's input and output stay whole tensors,
//! planned by [`plan_io`] like every other buffer.
//!
//! When the *whole* program is one such chain from the graph input to the graph output (the
//! Nano-U topology: no skips), it runs as one row pipeline ([`RowPipeline`]): the output row
//! `r` pulls the rows it needs from its producer, recursively, and every tensor, the input and
//! output included, exists only as a line buffer. The arena is then the sum of those line
//! buffers; that is what the compile-time engine emits ([`StreamPlan::compiled_arena_bytes`]).

use std::fmt;
use std::ops::Range;

use crate::plan::{ArenaPlan, StepIo, align_up, plan, plan_io};
use crate::program::{BufferId, Program, Step, StepKind};

/// One line buffer replacing an intermediate tensor of a chain.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LineBufferPlan {
    /// The tensor it stands in for (never stored whole).
    pub buffer: BufferId,
    /// Rows held (the consumer's window height).
    pub rows: usize,
    /// Bytes per row (`w · c · element size`).
    pub row_bytes: usize,
}

impl LineBufferPlan {
    /// Bytes of the line buffer.
    pub fn bytes(&self) -> usize {
        self.rows * self.row_bytes
    }
}

/// A chain of steps run row by row.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct StreamChain {
    /// Step indexes, consecutive in execution order.
    pub steps: Range<usize>,
    /// One line buffer per intermediate tensor, in chain order.
    pub line_buffers: Vec<LineBufferPlan>,
}

/// The streamed memory plan of a program.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct StreamPlan {
    /// Streamable chains (two steps or more).
    pub chains: Vec<StreamChain>,
    /// Arena over the program's buffers (stream intermediates get size 0) followed by one slot
    /// per line buffer, ids `program.buffers.len() ..` in chain order. Lifetimes are in units of
    /// *stages*: a chain counts as one stage, every other step as one.
    pub arena: ArenaPlan,
    /// Peak of the ordinary whole-tensor plan ([`plan`]), for comparison.
    pub whole_tensor_peak_bytes: usize,
    /// The whole program as one row pipeline, when it is a single streamable chain from the
    /// graph input to the graph output.
    pub pipeline: Option<RowPipeline>,
}

impl StreamPlan {
    /// Arena bytes of the code `nanou_macros::model!` generates for this program: the row
    /// pipeline's when there is one, else the whole-tensor plan's peak (at least 1, since the
    /// generated `Arena` is an array of that length).
    pub fn compiled_arena_bytes(&self) -> usize {
        self.pipeline.as_ref().map_or(self.whole_tensor_peak_bytes, |p| p.arena_bytes).max(1)
    }
}

/// A compiled model's arena does not fit the byte budget it was given.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("the compiled model needs an arena of {needed} B ({form}), over the budget of {budget} B by {} B", needed - budget)]
pub struct ArenaBudgetExceeded {
    /// Bytes the generated code's arena takes ([`StreamPlan::compiled_arena_bytes`]).
    pub needed: usize,
    /// The budget.
    pub budget: usize,
    /// "row pipeline" or "whole tensors".
    pub form: &'static str,
}

impl StreamPlan {
    /// Checks the compiled arena against `budget` bytes (`nanou inspect --arena-budget`).
    pub fn check_budget(&self, budget: usize) -> Result<(), ArenaBudgetExceeded> {
        let needed = self.compiled_arena_bytes();
        if needed <= budget {
            return Ok(());
        }
        let form = if self.pipeline.is_some() { "row pipeline" } else { "whole tensors" };
        Err(ArenaBudgetExceeded { needed, budget, form })
    }
}

/// One tensor of a [`RowPipeline`], held as a line buffer.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PipelineBuffer {
    /// The tensor it stands in for.
    pub buffer: BufferId,
    /// Rows held at once: the consumer's window height (clipped to the image), 1 for the output.
    pub rows: usize,
    /// Bytes per row (`w · c`, int8).
    pub row_bytes: usize,
    /// Rows of the whole tensor.
    pub height: usize,
    /// Byte offset in the arena (aligned to [`crate::plan::ARENA_ALIGN`]).
    pub offset: usize,
    /// Held in the shared scratch row instead of a line buffer of its own: the input of a
    /// pointwise conv, made and consumed within one step of the pull (its producer writes the
    /// row, the conv reads it at once), so all such tensors can share one row.
    pub scratch: bool,
    /// Never held at all: the output of a nearest upsampling that its consumer, a 3×3
    /// depthwise conv, reads through the upsampling from the source rows
    /// ([`fuses_upsampling`]; `rows` is 0).
    pub upsampled: bool,
}

impl PipelineBuffer {
    /// Bytes of the line buffer.
    pub fn bytes(&self) -> usize {
        self.rows * self.row_bytes
    }
}

/// The whole program streamed row by row: `buffers[k]` is the input of step `k`, the last one
/// the graph output. All line buffers are live for the whole inference, so they simply follow
/// each other in the arena; the scratch-held tensors share one row after them.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RowPipeline {
    /// One line buffer per tensor, input first, output last (`steps + 1` of them).
    pub buffers: Vec<PipelineBuffer>,
    /// The shared scratch row (as wide as the widest scratch tensor row), after the line buffers.
    pub scratch: Range<usize>,
    /// Arena bytes: the aligned sum of the line buffers plus the scratch row.
    pub arena_bytes: usize,
}

/// How the row pipeline may trade speed and flash for RAM.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PipelineOptions {
    /// Read nearest upsamplings through in their 3×3 depthwise consumers
    /// ([`fuses_upsampling`]) instead of holding 3 upsampled rows: less RAM (TinyAgri: 4 KB
    /// of 17 KB; more at wider inputs), a little more code and time. Off by default.
    pub fuse_upsampling: bool,
}

/// The row pipeline of `program` with the default [`PipelineOptions`].
pub fn row_pipeline(program: &Program) -> Option<RowPipeline> {
    row_pipeline_with(program, PipelineOptions::default())
}

/// The row pipeline of `program`, or `None` when it is not one streamable chain of int8
/// single-image tensors from its only input to its only output.
pub fn row_pipeline_with(program: &Program, options: PipelineOptions) -> Option<RowPipeline> {
    let fused = |k: usize| options.fuse_upsampling && fuses_upsampling(program, k);
    let ([input], [output], Some(last)) = (&program.inputs[..], &program.outputs[..], program.steps.last()) else {
        return None;
    };
    if last.output != *output || program.steps[0].inputs[..] != [*input] {
        return None;
    }
    let mut held = Vec::with_capacity(program.steps.len() + 1);
    for (k, step) in program.steps.iter().enumerate() {
        let x = step.inputs[0];
        let chained = k == 0 || program.steps[k - 1].output == x;
        let int8 = program.buffers[x].dtype == nanou_tflite::DType::Int8 && program.buffers[step.output].dtype == nanou_tflite::DType::Int8;
        if !streamable(program, step) || !chained || !int8 || !read_only_by(program, x, k) {
            return None;
        }
        // A pointwise conv's input row is consumed right after it is made, so it can live in
        // the shared scratch row, unless its producer itself reads from the scratch.
        let scratch = k > 0 && is_pointwise(step) && !held.last().is_some_and(|&(_, _, s)| s);
        held.push((x, window_rows(step), scratch));
    }
    held.push((*output, 1, false));
    let mut buffers = Vec::with_capacity(held.len());
    let mut offset = 0;
    for (k, &(buffer, rows, scratch)) in held.iter().enumerate() {
        let b = &program.buffers[buffer];
        // An upsampling's source holds what its fused consumer's window reads; its output
        // holds nothing.
        let upsampled = k > 0 && fused(k - 1);
        let rows = match () {
            _ if upsampled => 0,
            _ if fused(k) => upsampled_source_rows(program, k),
            _ => rows.min(b.shape[1]).max(1),
        };
        let lb = PipelineBuffer { buffer, rows, row_bytes: row_bytes(program, buffer), height: b.shape[1], offset, scratch, upsampled };
        if !scratch {
            offset += align_up(lb.bytes());
        }
        buffers.push(lb);
    }
    let scratch_bytes = align_up(buffers.iter().filter(|b| b.scratch).map(|b| b.row_bytes).max().unwrap_or(0));
    for b in buffers.iter_mut().filter(|b| b.scratch) {
        b.offset = offset;
    }
    Some(RowPipeline { buffers, scratch: offset..offset + scratch_bytes, arena_bytes: offset + scratch_bytes })
}

/// Whether step `k`, a RESIZE_NEAREST_NEIGHBOR, runs fused into step `k + 1`: a 3×3,
/// stride-1, undilated, multiplier-1 depthwise conv over exactly the upsampled tensor, which
/// then reads the source rows through the upsampling
/// (`nanou_kernels::stream::depthwise_row_3x3_upsampled`), so the upsampled rows never exist.
pub fn fuses_upsampling(program: &Program, k: usize) -> bool {
    let (Some(resize), Some(next)) = (program.steps.get(k), program.steps.get(k + 1)) else {
        return false;
    };
    let (StepKind::ResizeNearest(_), StepKind::DepthwiseConv2D(d)) = (&resize.kind, &next.kind) else {
        return false;
    };
    let w = &d.win;
    next.inputs[..] == [resize.output]
        && w.filter == [3, 3]
        && w.stride == [1, 1]
        && w.dilation == [1, 1]
        && d.depth_multiplier == 1
        && w.input == w.output
        && w.input[3] <= MAX_UPSAMPLED_DEPTH
}

/// Deepest depthwise conv that reads through an upsampling (its per-channel arrays live on
/// the stack, as the other depth-specialised stages').
pub const MAX_UPSAMPLED_DEPTH: usize = 64;

/// Source rows the fused consumer of upsampling step `k` needs at once: the most distinct
/// source rows any of its output rows' windows reads.
fn upsampled_source_rows(program: &Program, k: usize) -> usize {
    let (StepKind::ResizeNearest(rs), StepKind::DepthwiseConv2D(d)) = (&program.steps[k].kind, &program.steps[k + 1].kind) else {
        unreachable!("fuses_upsampling checked both kinds")
    };
    let (src_h, up_h, pad) = (rs.input[1], rs.output[1], d.win.pad[0]);
    let source = |y: usize| nanou_kernels::resize_nearest::nearest_index(rs.params, y, src_h, up_h);
    (0..up_h)
        .map(|r| {
            let lo = r.saturating_sub(pad);
            let hi = (r + 3).saturating_sub(pad).min(up_h);
            if lo < hi { source(hi - 1) - source(lo) + 1 } else { 0 }
        })
        .max()
        .unwrap_or(1)
        .max(1)
}

/// A 1×1, stride-1 CONV_2D: output row `r` reads exactly input row `r`.
fn is_pointwise(step: &Step) -> bool {
    matches!(&step.kind, StepKind::Conv2D(c) if c.win.filter == [1, 1] && c.win.stride == [1, 1])
}

/// Finds the streamable chains of `program` and plans its arena with them streamed.
pub fn stream_plan(program: &Program) -> StreamPlan {
    stream_plan_with(program, PipelineOptions::default())
}

/// [`stream_plan`], its row pipeline built with `options` (as `model!` does with the same).
pub fn stream_plan_with(program: &Program, options: PipelineOptions) -> StreamPlan {
    let chains = find_chains(program);
    let mut sizes: Vec<usize> = program.buffers.iter().map(|b| b.byte_len()).collect();
    let mut stages: Vec<StepIo> = Vec::new();
    let mut next = 0;
    for chain in &chains {
        stages.extend(program.steps[next..chain.steps.start].iter().map(StepIo::of));
        let first = &program.steps[chain.steps.start];
        let last = &program.steps[chain.steps.end - 1];
        let mut outputs = vec![last.output];
        for lb in &chain.line_buffers {
            sizes[lb.buffer] = 0;
            outputs.push(sizes.len());
            sizes.push(lb.bytes());
        }
        // All line buffers of a chain are live for the whole chain, with its input and output.
        stages.push(StepIo { inputs: first.inputs.clone(), outputs, in_place: Vec::new() });
        next = chain.steps.end;
    }
    stages.extend(program.steps[next..].iter().map(StepIo::of));
    let arena = plan_io(&sizes, &stages, &program.inputs, &program.outputs);
    StreamPlan { chains, arena, whole_tensor_peak_bytes: plan(program).peak_bytes, pipeline: row_pipeline_with(program, options) }
}

/// Maximal chains of two or more steps.
fn find_chains(program: &Program) -> Vec<StreamChain> {
    let mut chains = Vec::new();
    let mut i = 0;
    while i < program.steps.len() {
        let mut j = i;
        let mut line_buffers = Vec::new();
        while streamable(program, &program.steps[j]) && j + 1 < program.steps.len() {
            let (a, b) = (&program.steps[j], &program.steps[j + 1]);
            if !streamable(program, b) || b.inputs[..] != [a.output] || !read_only_by(program, a.output, j + 1) {
                break;
            }
            line_buffers.push(LineBufferPlan { buffer: a.output, rows: window_rows(b), row_bytes: row_bytes(program, a.output) });
            j += 1;
        }
        if j > i {
            chains.push(StreamChain { steps: i..j + 1, line_buffers });
            i = j + 1;
        } else {
            i += 1;
        }
    }
    chains
}

/// Whether a step can run as a row stage over a single-image NHWC buffer.
fn streamable(program: &Program, step: &Step) -> bool {
    let single_image = |b: BufferId| matches!(program.buffers[b].shape[..], [1, _, _, _]);
    if step.inputs.len() != 1 || !single_image(step.inputs[0]) || !single_image(step.output) {
        return false;
    }
    match &step.kind {
        StepKind::ResizeNearest(r) => r.output[1] % r.input[1].max(1) == 0 && r.output[2] % r.input[2].max(1) == 0 && r.input[1] > 0 && r.input[2] > 0,
        StepKind::DepthwiseConv2D(_) | StepKind::Conv2D(_) | StepKind::MaxPool2D(_) => true,
        _ => false,
    }
}

/// Whether step `reader` is the only reader of `buffer` and it is no graph output.
fn read_only_by(program: &Program, buffer: BufferId, reader: usize) -> bool {
    !program.outputs.contains(&buffer)
        && program.steps.iter().enumerate().all(|(k, s)| k == reader || !s.inputs.contains(&buffer))
}

/// Input rows a consumer keeps at once: its dilated window height (a resize reads one row).
fn window_rows(step: &Step) -> usize {
    let win = match &step.kind {
        StepKind::DepthwiseConv2D(d) => &d.win,
        StepKind::Conv2D(c) => &c.win,
        StepKind::MaxPool2D(p) => &p.win,
        _ => return 1,
    };
    (win.filter[0].max(1) - 1) * win.dilation[0].max(1) + 1
}

/// Bytes of one row of an NHWC buffer.
fn row_bytes(program: &Program, b: BufferId) -> usize {
    let buf = &program.buffers[b];
    buf.shape[2] * buf.shape[3] * buf.dtype.size()
}

impl fmt::Display for StreamPlan {
    /// The text `nanou inspect` prints: one line per chain, then the peaks.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "stream chains: {}", self.chains.len())?;
        for c in &self.chains {
            let bufs: Vec<String> = c.line_buffers.iter().map(|l| format!("b{}:{}×{}B", l.buffer, l.rows, l.row_bytes)).collect();
            let total: usize = c.line_buffers.iter().map(LineBufferPlan::bytes).sum();
            writeln!(f, "  steps {}..{}: line buffers {} = {} B", c.steps.start, c.steps.end, bufs.join(" "), total)?;
        }
        writeln!(f, "arena: {} B streamed chains, {} B whole-tensor", self.arena.peak_bytes, self.whole_tensor_peak_bytes)?;
        match &self.pipeline {
            Some(p) => {
                let bufs: Vec<String> = p
                    .buffers
                    .iter()
                    .map(|l| match () {
                        _ if l.scratch => format!("b{}:scratch", l.buffer),
                        _ if l.upsampled => format!("b{}:read-through", l.buffer),
                        _ => format!("b{}:{}×{}B", l.buffer, l.rows, l.row_bytes),
                    })
                    .collect();
                writeln!(f, "row pipeline (whole program, input and output streamed too): {}", bufs.join(" "))?;
                writeln!(f, "shared scratch row: {} B", p.scratch.len())?;
                writeln!(f, "compiled arena: {} B (row pipeline)", self.compiled_arena_bytes())
            }
            None => writeln!(f, "compiled arena: {} B (whole tensors: the program is not one streamable chain)", self.compiled_arena_bytes()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lower::lower;

    fn program(name: &str) -> Program {
        let path = format!("{}/../../tests/fixtures/models/{name}.tflite", env!("CARGO_MANIFEST_DIR"));
        lower(&nanou_tflite::read_file(&path).unwrap()).unwrap()
    }

    /// Properties every streamed plan must have, checked on both reference models.
    fn check_properties(p: &Program, sp: &StreamPlan) {
        for c in &sp.chains {
            assert!(c.steps.len() >= 2);
            assert_eq!(c.line_buffers.len(), c.steps.len() - 1);
            for (k, lb) in c.line_buffers.iter().enumerate() {
                let (producer, consumer) = (&p.steps[c.steps.start + k], &p.steps[c.steps.start + k + 1]);
                assert_eq!(producer.output, lb.buffer);
                assert_eq!(consumer.inputs, vec![lb.buffer]);
                // Only the consumer reads it, and it is not a graph output.
                assert!(!p.outputs.contains(&lb.buffer));
                assert_eq!(p.steps.iter().filter(|s| s.inputs.contains(&lb.buffer)).count(), 1);
                // A line buffer is never bigger than the tensor it replaces.
                assert!(lb.bytes() <= p.buffers[lb.buffer].byte_len());
                assert_eq!(sp.arena.sizes[lb.buffer], 0);
            }
        }
        // Buffers live at the same time never share bytes.
        let a = &sp.arena;
        for x in 0..a.sizes.len() {
            for y in x + 1..a.sizes.len() {
                if a.sizes[x] > 0 && a.sizes[y] > 0 && a.lifetimes[x].overlaps(a.lifetimes[y]) && !a.shared.contains(&(x, y)) && !a.shared.contains(&(y, x)) {
                    let (rx, ry) = (a.range(x), a.range(y));
                    assert!(rx.end <= ry.start || ry.end <= rx.start, "buffers {x} and {y} overlap");
                }
            }
            assert!(a.range(x).end <= a.peak_bytes);
        }
        assert!(a.peak_bytes <= sp.whole_tensor_peak_bytes);
    }

    #[test]
    fn tiny_agri_streams_the_decoder_below_the_whole_tensor_peak() {
        let p = program("TinyAgri");
        let sp = stream_plan(&p);
        check_properties(&p, &sp);
        assert!(!sp.chains.is_empty());
        // The whole-tensor peak is the 60×80×8 resize output plus the DW output (2 · 38,400 B,
        // see hand_computed.rs); streamed, neither exists, so the peak must drop below that.
        assert!(sp.arena.peak_bytes < 2 * 38_400, "{sp}");
        // A resize feeding a 3×3 depthwise conv keeps 3 upsampled rows.
        let fused = sp.chains.iter().flat_map(|c| c.steps.clone().zip(&c.line_buffers)).find(|(s, _)| matches!(p.steps[*s].kind, StepKind::ResizeNearest(_)));
        let (s, lb) = fused.expect("a fused resize");
        let out = &p.buffers[p.steps[s].output];
        assert_eq!((lb.rows, lb.row_bytes), (3, out.shape[2] * out.shape[3]));
    }

    /// The pipeline's line buffers follow each other without overlap, each holds its
    /// consumer's window, and the graph input and output are its ends.
    fn check_pipeline(p: &Program, rp: &RowPipeline) {
        assert_eq!(rp.buffers.len(), p.steps.len() + 1);
        assert_eq!(rp.buffers[0].buffer, p.inputs[0]);
        assert_eq!(rp.buffers.last().unwrap().buffer, p.outputs[0]);
        let mut end = 0;
        for (k, lb) in rp.buffers.iter().enumerate() {
            if lb.upsampled {
                // Read through its upsampling: never held, its source holds the rows instead.
                assert!(k > 0 && fuses_upsampling(p, k - 1) && lb.rows == 0 && !lb.scratch);
                assert!(rp.buffers[k - 1].rows >= 1 && !rp.buffers[k - 1].scratch);
                continue;
            }
            assert!(lb.rows >= 1 && lb.rows <= lb.height);
            if k < p.steps.len() {
                assert_eq!(p.steps[k].inputs, vec![lb.buffer]);
            }
            if lb.scratch {
                // Only a pointwise conv's input, never two in a row, never the graph's ends.
                assert!(k > 0 && k < p.steps.len() && !rp.buffers[k - 1].scratch);
                assert!(is_pointwise(&p.steps[k]));
                assert!(lb.offset == rp.scratch.start && lb.row_bytes <= rp.scratch.len());
                continue;
            }
            assert!(lb.offset >= end, "line buffer {k} overlaps its predecessor");
            end = lb.offset + lb.bytes();
        }
        assert!(end <= rp.scratch.start && rp.scratch.end == rp.arena_bytes);
    }

    #[test]
    fn tiny_agri_runs_as_one_row_pipeline_far_below_the_whole_tensor_peak() {
        let p = program("TinyAgri");
        let sp = stream_plan(&p);
        let rp = sp.pipeline.as_ref().expect("Nano-U is one chain");
        check_pipeline(&p, rp);
        // Hand count: the input keeps 3 rows of 80×3 B for the first 3×3 depthwise conv, the
        // output 1 row of 80 B. Nothing is whole, so the arena is under a third of the
        // whole-tensor peak (two 60×80×8 tensors).
        assert_eq!((rp.buffers[0].rows, rp.buffers[0].row_bytes), (3, 240));
        assert_eq!((rp.buffers.last().unwrap().rows, rp.buffers.last().unwrap().row_bytes), (1, 80));
        assert!(3 * rp.arena_bytes < 76_800, "{sp}");
        // Alignment costs at most 15 B per line buffer; the scratch row is the widest
        // pointwise input (the 60×80×8 → 4 conv of the last stage: 640 B).
        let raw: usize = rp.buffers.iter().filter(|b| !b.scratch).map(PipelineBuffer::bytes).sum::<usize>() + rp.scratch.len();
        assert!(rp.arena_bytes >= raw && rp.arena_bytes < raw + 16 * rp.buffers.len());
        assert_eq!(rp.scratch.len(), 640);
        // Every DW → PW pair shares the scratch row (14 of the 15 pointwise convs: the output
        // conv's input comes from a pointwise conv, which reads the scratch itself).
        assert_eq!(rp.buffers.iter().filter(|b| b.scratch).count(), 14);
        assert_eq!(sp.compiled_arena_bytes(), rp.arena_bytes);
        assert!(rp.buffers.iter().all(|b| !b.upsampled), "fusing upsampling is opt-in");
        // The budget check passes at exactly the compiled size and names both numbers above it.
        assert_eq!(sp.check_budget(rp.arena_bytes), Ok(()));
        let e = sp.check_budget(rp.arena_bytes - 1).unwrap_err();
        assert_eq!((e.needed, e.budget), (rp.arena_bytes, rp.arena_bytes - 1));
        let msg = e.to_string();
        assert!(msg.contains(&rp.arena_bytes.to_string()) && msg.contains("row pipeline") && msg.contains("by 1 B"), "{msg}");
    }

    #[test]
    fn tiny_agri_reads_its_upsamplings_through_when_asked() {
        let p = program("TinyAgri");
        let plain = row_pipeline(&p).unwrap();
        let rp = row_pipeline_with(&p, PipelineOptions { fuse_upsampling: true }).unwrap();
        check_pipeline(&p, &rp);
        // All three nearest upsamplings (×3, ×2, ×2) feed a 3×3 depthwise conv, which reads
        // them through: 3 consecutive upsampled rows come from at most 2 source rows. Hand
        // count of the saving: the 3 upsampled rows (20·16, 40·16, 80·8 B a row) become 2
        // source rows (10·16, 20·16, 40·8 B) instead of 1.
        let fused: Vec<usize> = (0..p.steps.len()).filter(|&k| fuses_upsampling(&p, k)).collect();
        assert_eq!(fused.len(), 3);
        for &k in &fused {
            assert!(rp.buffers[k + 1].upsampled && rp.buffers[k + 1].bytes() == 0);
            assert_eq!(rp.buffers[k].rows, 2, "source of upsampling step {k}");
        }
        let saved = 3 * (320 + 640 + 640) - (160 + 320 + 320);
        assert!(plain.arena_bytes - rp.arena_bytes >= saved - 16 * 6, "{} → {}", plain.arena_bytes, rp.arena_bytes);
        assert!(plain.arena_bytes - rp.arena_bytes <= saved + 16 * 6, "{} → {}", plain.arena_bytes, rp.arena_bytes);
    }

    #[test]
    fn botanic_garden_plan_is_consistent() {
        let p = program("BotanicGarden");
        let sp = stream_plan(&p);
        check_properties(&p, &sp);
        check_pipeline(&p, sp.pipeline.as_ref().expect("Nano-U is one chain"));
    }
}
