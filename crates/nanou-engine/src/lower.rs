//! Lowering: IR [`Graph`] → executable [`Program`].
//!
//! Every multiplier, padding amount, index map and decoded constant is computed here, once, so
//! a run does nothing but integer arithmetic over the arena.

use std::collections::HashMap;

use nanou_tflite::{Graph, OpKind, Rules, validate_with};

use crate::error::{EngineError, Result};
use crate::ops;
use crate::ops::ctx::{OpCtx, per_tensor};
use crate::ops::quantize::Quantize;
use crate::program::{Buffer, BufferId, Program, Step, StepKind};

/// Lowers a graph. It must pass the op rules ([`Rules::Ops`]: the validator is where they are
/// written); then lowering fails only on what the engine does not run. Errors name the op index
/// and TFLite op name.
pub fn lower(graph: &Graph) -> Result<Program> {
    validate_with(graph, Rules::Ops)?;
    let mut b = Builder {
        graph,
        buffers: Vec::new(),
        by_tensor: HashMap::new(),
    };
    let mut inputs = Vec::new();
    for &t in &graph.inputs {
        inputs.push(b.graph_buffer(t, "input")?);
    }
    let mut steps = Vec::new();
    for (index, op) in graph.operators.iter().enumerate() {
        let ctx = OpCtx { graph, index, op };
        if let OpKind::Reshape { .. } = op.kind {
            b.alias_reshape(&ctx)?;
            continue;
        }
        let kind = lower_op(&ctx)?;
        let data_inputs = ctx.data_inputs();
        let mut ins = Vec::with_capacity(data_inputs.len());
        for t in data_inputs {
            ins.push(b.existing(&ctx, t)?);
        }
        let out_t = ctx.output_index(0)?;
        let output = b.new_buffer(&ctx, out_t)?;
        steps.push(Step {
            op_index: index,
            op_name: op.kind.name(),
            kind,
            inputs: ins,
            output,
        });
    }
    let mut outputs = Vec::new();
    for &t in &graph.outputs {
        let id = *b
            .by_tensor
            .get(&t)
            .ok_or_else(|| EngineError::Graph(format!("output tensor {t} is never produced")))?;
        outputs.push(id);
    }
    Ok(Program {
        buffers: b.buffers,
        steps,
        inputs,
        outputs,
    })
}

fn lower_op(ctx: &OpCtx) -> Result<StepKind> {
    Ok(match &ctx.op.kind {
        OpKind::Conv2D(o) => StepKind::Conv2D(ops::conv::lower(ctx, o)?),
        OpKind::DepthwiseConv2D(o) => StepKind::DepthwiseConv2D(ops::depthwise::lower(ctx, o)?),
        OpKind::MaxPool2D(o) => StepKind::MaxPool2D(ops::pool::lower(ctx, o)?),
        OpKind::AveragePool2D(o) => StepKind::AveragePool2D(ops::pool::lower(ctx, o)?),
        OpKind::ResizeNearestNeighbor(o) => StepKind::ResizeNearest(ops::resize::lower(ctx, o)?),
        OpKind::FullyConnected {
            activation,
            keep_num_dims: _,
        } => StepKind::FullyConnected(ops::fully_connected::lower(ctx, *activation)?),
        OpKind::Add { activation } => StepKind::Add(ops::add::lower(ctx, *activation)?),
        OpKind::Concatenation { axis, activation } => {
            StepKind::Concatenation(ops::concat::lower(ctx, *axis, *activation)?)
        }
        OpKind::Pad => StepKind::Pad(ops::pad::lower(ctx)?),
        OpKind::Quantize => match ops::quantize::lower_quantize(ctx)? {
            Quantize::FromFloat(q) => StepKind::Quantize(q),
            Quantize::Requantize(r) => StepKind::Requantize(r),
        },
        OpKind::Dequantize => StepKind::Dequantize(ops::quantize::lower_dequantize(ctx)?),
        OpKind::Logistic => StepKind::Logistic(ops::logistic::lower(ctx)?),
        OpKind::Softmax { beta } => StepKind::Softmax(ops::softmax::lower(ctx, *beta)?),
        OpKind::Reshape { .. } => unreachable!("RESHAPE is aliased before lowering"),
    })
}

/// Allocates buffers for activation tensors; RESHAPE outputs share their input's buffer.
struct Builder<'g> {
    graph: &'g Graph,
    buffers: Vec<Buffer>,
    by_tensor: HashMap<usize, BufferId>,
}

impl Builder<'_> {
    fn make(&mut self, t: usize) -> std::result::Result<BufferId, String> {
        let tensor = self
            .graph
            .tensors
            .get(t)
            .ok_or_else(|| format!("tensor {t} does not exist"))?;
        if tensor.data.is_some() {
            return Err(format!(
                "tensor {t} `{}` is a constant, expected an activation",
                tensor.name
            ));
        }
        let quant = match &tensor.quant {
            Some(q) if q.is_per_tensor() => Some(per_tensor(q.scale[0], q.zero_point[0])),
            Some(_) => {
                return Err(format!(
                    "activation tensor {t} `{}` is per-channel quantized",
                    tensor.name
                ));
            }
            None => None,
        };
        let id = self.buffers.len();
        self.buffers.push(Buffer {
            tensor: t,
            name: tensor.name.clone(),
            shape: tensor.shape.clone(),
            dtype: tensor.dtype,
            quant,
        });
        self.by_tensor.insert(t, id);
        Ok(id)
    }

    fn graph_buffer(&mut self, t: usize, what: &str) -> Result<BufferId> {
        if let Some(&id) = self.by_tensor.get(&t) {
            return Ok(id);
        }
        self.make(t)
            .map_err(|e| EngineError::Graph(format!("{what}: {e}")))
    }

    fn new_buffer(&mut self, ctx: &OpCtx, t: usize) -> Result<BufferId> {
        if self.by_tensor.contains_key(&t) {
            return Err(ctx.unsupported(&format!("output tensor {t} is written twice")));
        }
        self.make(t).map_err(|e| ctx.unsupported(&e))
    }

    fn existing(&self, ctx: &OpCtx, t: usize) -> Result<BufferId> {
        self.by_tensor.get(&t).copied().ok_or_else(|| {
            ctx.unsupported(&format!("input tensor {t} is read before any op writes it"))
        })
    }

    /// RESHAPE only reinterprets bytes (the op rules keep the dtype and element count), so its
    /// output names the input's buffer and no step runs.
    fn alias_reshape(&mut self, ctx: &OpCtx) -> Result<()> {
        let in_t = ctx.input_index(0)?;
        let out_t = ctx.output_index(0)?;
        if self.by_tensor.contains_key(&out_t) {
            return Err(ctx.unsupported(&format!("output tensor {out_t} is written twice")));
        }
        let src = self.existing(ctx, in_t)?;
        self.by_tensor.insert(out_t, src);
        Ok(())
    }
}

