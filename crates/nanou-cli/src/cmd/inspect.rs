//! `nanou inspect`: ops, tensors, quantization, parameter counts, the static memory plan, the
//! row-streaming plan and the arena the compile-time engine (`nanou_macros::model!`) emits.

use std::path::PathBuf;

use anyhow::{Context, bail};
use nanou_engine::stream_plan::{PipelineOptions, StreamPlan, stream_plan_with};
use nanou_engine::{ArenaPlan, Program, lower, plan};
use nanou_tflite::{Graph, OpKind, Tensor};
use serde_json::{Value, json};

/// Arguments of `nanou inspect`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The `.tflite` model.
    pub model: PathBuf,
    /// Machine-readable output.
    #[arg(long)]
    pub json: bool,
    /// Fail (non-zero exit) when the compiled model's arena (`ARENA_BYTES` of
    /// `nanou_macros::model!`, what the firmware allocates) needs more than this many bytes.
    #[arg(long)]
    pub arena_budget: Option<usize>,
    /// Plan as `model!(…, fuse_upsampling = true)` compiles: 3×3 depthwise convs read nearest
    /// upsamplings through, so no upsampled rows are held (less RAM, a little more flash).
    #[arg(long)]
    pub fuse_upsampling: bool,
}

/// Weight and bias elements (inputs 1 and 2 of CONV_2D, DEPTHWISE_CONV_2D, FULLY_CONNECTED):
/// the model's trainable parameters after BN folding.
fn parameter_count(g: &Graph) -> usize {
    let mut seen = std::collections::BTreeSet::new();
    for op in &g.operators {
        if matches!(
            op.kind,
            OpKind::Conv2D(_) | OpKind::DepthwiseConv2D(_) | OpKind::FullyConnected { .. }
        ) {
            seen.extend(op.inputs.iter().skip(1).take(2).flatten().copied());
        }
    }
    seen.iter()
        .filter(|&&t| g.tensors[t].data.is_some())
        .map(|&t| g.tensors[t].len())
        .sum()
}

fn quant_json(t: &Tensor) -> Value {
    match &t.quant {
        None => Value::Null,
        Some(q) if q.is_per_tensor() => {
            json!({ "scale": q.scale[0], "zero_point": q.zero_point[0] })
        }
        Some(q) => {
            let (lo, hi) = q
                .scale
                .iter()
                .fold((f32::MAX, f32::MIN), |(a, b), &s| (a.min(s), b.max(s)));
            json!({ "per_channel_axis": q.axis, "channels": q.scale.len(), "scale_min": lo, "scale_max": hi })
        }
    }
}

fn quant_text(t: &Tensor) -> String {
    match &t.quant {
        None => "-".into(),
        Some(q) if q.is_per_tensor() => format!("s={:.6e} zp={}", q.scale[0], q.zero_point[0]),
        Some(q) => format!("per-channel[{}] axis {}", q.scale.len(), q.axis),
    }
}

/// The streaming plan as JSON: chains with their line buffers, the whole-program row
/// pipeline (if any) and the compiled arena.
fn stream_json(sp: &StreamPlan) -> Value {
    let chains: Vec<Value> = sp
        .chains
        .iter()
        .map(|c| {
            let lbs: Vec<Value> = c.line_buffers.iter().map(|l| json!({ "buffer": l.buffer, "rows": l.rows, "row_bytes": l.row_bytes })).collect();
            json!({ "steps": [c.steps.start, c.steps.end], "line_buffers": lbs })
        })
        .collect();
    let pipeline = sp.pipeline.as_ref().map(|p| {
        let lbs: Vec<Value> = p
            .buffers
            .iter()
            .map(|l| json!({ "buffer": l.buffer, "rows": l.rows, "row_bytes": l.row_bytes, "offset": l.offset, "scratch": l.scratch, "read_through": l.upsampled }))
            .collect();
        json!({ "line_buffers": lbs, "arena_bytes": p.arena_bytes })
    });
    json!({
        "chains": chains, "chains_arena_bytes": sp.arena.peak_bytes, "row_pipeline": pipeline,
        "whole_tensor_arena_bytes": sp.whole_tensor_peak_bytes, "compiled_arena_bytes": sp.compiled_arena_bytes(),
    })
}

fn report(path: &std::path::Path, g: &Graph, program: &Program, arena: &ArenaPlan) -> Value {
    let ops: Vec<Value> = g
        .operators
        .iter()
        .enumerate()
        .map(|(i, op)| {
            let shapes = |ts: &mut dyn Iterator<Item = usize>| -> Vec<Value> {
                ts.map(|t| json!({ "tensor": t, "shape": g.tensors[t].shape, "const": g.tensors[t].data.is_some() })).collect()
            };
            json!({
                "index": i, "op": op.kind.name(), "options": format!("{:?}", op.kind),
                "inputs": shapes(&mut op.inputs.iter().flatten().copied()),
                "outputs": shapes(&mut op.outputs.iter().copied()),
                "output_quant": op.outputs.first().map(|&t| quant_json(&g.tensors[t])),
            })
        })
        .collect();
    let buffer_of: std::collections::HashMap<usize, usize> = program
        .buffers
        .iter()
        .enumerate()
        .map(|(b, buf)| (buf.tensor, b))
        .collect();
    let tensors: Vec<Value> = g
        .tensors
        .iter()
        .enumerate()
        .map(|(i, t)| {
            let place = buffer_of.get(&i).map(|&b| json!({ "offset": arena.offsets[b], "bytes": arena.sizes[b],
                "live": [arena.lifetimes[b].start, arena.lifetimes[b].end] }));
            json!({ "index": i, "name": t.name, "shape": t.shape, "dtype": format!("{:?}", t.dtype),
                    "quant": quant_json(t), "const_bytes": t.data.as_ref().map(Vec::len), "arena": place })
        })
        .collect();
    let const_bytes: usize = g
        .tensors
        .iter()
        .filter_map(|t| t.data.as_ref())
        .map(Vec::len)
        .sum();
    let constants: usize = g
        .tensors
        .iter()
        .filter(|t| t.data.is_some())
        .map(Tensor::len)
        .sum();
    json!({
        "model": path, "ops": ops, "tensors": tensors,
        "op_count": g.operators.len(), "steps": program.steps.len(),
        "parameters": parameter_count(g), "constant_elements": constants, "constant_bytes": const_bytes,
        "activation_bytes_total": arena.sizes.iter().sum::<usize>(),
        "peak_arena_bytes": arena.peak_bytes,
    })
}

fn print_text(r: &Value) -> anyhow::Result<()> {
    outln!("ops:")?;
    for op in r["ops"].as_array().unwrap() {
        let shapes = |k: &str| {
            op[k]
                .as_array()
                .unwrap()
                .iter()
                .filter(|t| !t["const"].as_bool().unwrap())
                .map(|t| t["shape"].to_string())
                .collect::<Vec<_>>()
                .join(" ")
        };
        outln!(
            "  {:>3} {:<24} {} → {}  out {}",
            op["index"],
            op["op"].as_str().unwrap(),
            shapes("inputs"),
            shapes("outputs"),
            op["output_quant"]
        )?;
    }
    outln!("tensors:")?;
    for t in r["tensors"].as_array().unwrap() {
        let place = if let Some(b) = t["const_bytes"].as_u64() {
            format!("const {b} B")
        } else if t["arena"].is_null() {
            "unused".into()
        } else {
            format!(
                "arena @{} {} B live {}",
                t["arena"]["offset"], t["arena"]["bytes"], t["arena"]["live"]
            )
        };
        outln!(
            "  {:>3} {:<40} {:<18} {:<8} {:<32} {place}",
            t["index"],
            t["name"].as_str().unwrap(),
            t["shape"].to_string(),
            t["dtype"].as_str().unwrap(),
            t["quant_text"].as_str().unwrap_or("")
        )?;
    }
    Ok(())
}

/// Runs the verb.
pub fn run(args: Args) -> anyhow::Result<()> {
    let g = nanou_tflite::read_file(&args.model)
        .with_context(|| format!("reading {}", args.model.display()))?;
    let program = lower(&g).with_context(|| format!("lowering {}", args.model.display()))?;
    let arena = plan(&program);
    let sp = stream_plan_with(&program, PipelineOptions { fuse_upsampling: args.fuse_upsampling });
    let compiled = sp.compiled_arena_bytes();
    let mut r = report(&args.model, &g, &program, &arena);
    r["stream_plan"] = stream_json(&sp);
    r["compiled_arena_bytes"] = json!(compiled);
    for (t, v) in g.tensors.iter().zip(r["tensors"].as_array_mut().unwrap()) {
        v["quant_text"] = json!(quant_text(t));
    }
    if args.json {
        outln!("{}", serde_json::to_string_pretty(&r)?)?;
    } else {
        print_text(&r)?;
        outln!("{}", sp.to_string().trim_end_matches('\n'))?;
        outln!(
            "nanou inspect: {}: {} ops ({} steps), {} parameters, {} constant elements ({} B), \
             peak arena {} B compiled ({}), {} B whole-tensor",
            args.model.display(),
            r["op_count"],
            r["steps"],
            r["parameters"],
            r["constant_elements"],
            r["constant_bytes"],
            compiled,
            if sp.pipeline.is_some() { "row pipeline" } else { "whole tensors" },
            r["peak_arena_bytes"]
        )?;
    }
    if let Some(budget) = args.arena_budget
        && let Err(e) = sp.check_budget(budget)
    {
        bail!("{}: {e} (whole-tensor plan: {} B)", args.model.display(), arena.peak_bytes);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tinyagri() -> PathBuf {
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/fixtures/models/TinyAgri.tflite")
    }

    #[test]
    fn arena_budget_sees_the_fused_upsampling_plan() {
        // TinyAgri's row pipeline needs 17,280 B, 13,280 B with its upsamplings read through
        // (stream_plan's tests count both): 14,000 B fits only the second.
        let args = |fuse_upsampling| Args { model: tinyagri(), json: true, arena_budget: Some(14_000), fuse_upsampling };
        assert!(run(args(true)).is_ok());
        let e = run(args(false)).unwrap_err().to_string();
        assert!(e.contains("TinyAgri.tflite") && e.contains("17280") && e.contains("14000"), "{e}");
    }
}
