//! The host runtime: a lowered, planned model with its arena allocated once.

use nanou_kernels::quant::QuantParams;
use nanou_tflite::{DType, Graph};

use crate::error::{EngineError, Result};
use crate::exec::{check_disjoint, run_step};
use crate::lower::lower;
use crate::ops::ctx::per_tensor;
use crate::plan::{ArenaPlan, plan};
use crate::program::{BufferId, Program};

/// Shape, type and quantization of a model input or output.
#[derive(Clone, Debug, PartialEq)]
pub struct TensorInfo {
    /// Tensor name from the file.
    pub name: String,
    /// Dimensions (NHWC for images; the leading 1 is the batch).
    pub shape: Vec<usize>,
    /// Element type.
    pub dtype: DType,
    /// Per-tensor quantization, if quantized.
    pub quant: Option<QuantParams>,
}

impl TensorInfo {
    /// Size in bytes of one sample.
    pub fn byte_len(&self) -> usize {
        self.shape.iter().product::<usize>() * self.dtype.size()
    }
}

/// Largest activation tensor, and arena, a model may ask for: far beyond any model this engine
/// is for (Nano-U at 120×160 needs 35 KB), so that a crafted file gets an error at load instead
/// of an allocation abort or sizes that wrap.
pub const MAX_ARENA_BYTES: usize = 1 << 30;

/// Every buffer's byte size, computed without overflow and within [`MAX_ARENA_BYTES`] (the
/// planner adds them unchecked).
fn check_sizes(program: &Program) -> Result<()> {
    for b in &program.buffers {
        let bytes = b.shape.iter().try_fold(b.dtype.size(), |acc, &d| acc.checked_mul(d));
        if bytes.is_none_or(|n| n > MAX_ARENA_BYTES) {
            return Err(EngineError::Graph(format!("tensor `{}` of shape {:?} is over the {MAX_ARENA_BYTES} bytes this runtime allows", b.name, b.shape)));
        }
    }
    Ok(())
}

/// A model ready to run: program, plan and arena, all sized at load.
#[derive(Clone, Debug)]
pub struct Model {
    program: Program,
    plan: ArenaPlan,
    /// `u64` storage keeps the base 8-byte aligned so f32 buffers (16-aligned offsets) are too.
    arena: Vec<u64>,
    input: TensorInfo,
    output: TensorInfo,
}

impl Model {
    /// Lowers and plans a graph. The graph must have one input and one output.
    pub fn from_graph(graph: &Graph) -> Result<Self> {
        let program = lower(graph)?;
        check_sizes(&program)?;
        let plan = plan(&program);
        check_disjoint(&program, &plan)?;
        let [input_id] = program.inputs[..] else {
            return Err(EngineError::Graph(format!(
                "{} inputs; the runtime runs single-input models",
                program.inputs.len()
            )));
        };
        let [output_id] = program.outputs[..] else {
            return Err(EngineError::Graph(format!(
                "{} outputs; the runtime runs single-output models",
                program.outputs.len()
            )));
        };
        let info = |id: BufferId, t: usize| {
            let tensor = &graph.tensors[t];
            let _ = id;
            TensorInfo {
                name: tensor.name.clone(),
                shape: tensor.shape.clone(),
                dtype: tensor.dtype,
                quant: tensor
                    .quant
                    .as_ref()
                    .filter(|q| q.is_per_tensor())
                    .map(|q| per_tensor(q.scale[0], q.zero_point[0])),
            }
        };
        let input = info(input_id, graph.inputs[0]);
        let output = info(output_id, graph.outputs[0]);
        for (what, t) in [("input", &input), ("output", &output)] {
            if t.byte_len() == 0 {
                return Err(EngineError::Graph(format!("the model's {what} `{}` has no elements (shape {:?})", t.name, t.shape)));
            }
        }
        if plan.peak_bytes > MAX_ARENA_BYTES {
            return Err(EngineError::Graph(format!("its activations need {} bytes at once, over the {MAX_ARENA_BYTES} this runtime allows", plan.peak_bytes)));
        }
        let arena = vec![0u64; plan.peak_bytes.div_ceil(8)];
        Ok(Model {
            program,
            plan,
            arena,
            input,
            output,
        })
    }

    /// Parses, validates, lowers and plans a `.tflite` image.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self> {
        let graph = nanou_tflite::read(bytes).map_err(|e| EngineError::Load {
            path: "<bytes>".into(),
            reason: e.to_string(),
        })?;
        Self::from_graph(&graph)
    }

    /// Loads a `.tflite` file.
    pub fn load(path: impl AsRef<std::path::Path>) -> Result<Self> {
        let path = path.as_ref();
        let load = |reason: String| EngineError::Load {
            path: path.display().to_string(),
            reason,
        };
        let bytes = std::fs::read(path).map_err(|e| load(e.to_string()))?;
        let graph = nanou_tflite::read(&bytes).map_err(|e| load(e.to_string()))?;
        Self::from_graph(&graph).map_err(|e| load(e.to_string()))
    }

    /// The model input.
    pub fn input(&self) -> &TensorInfo {
        &self.input
    }

    /// The model output.
    pub fn output(&self) -> &TensorInfo {
        &self.output
    }

    /// The lowered program.
    pub fn program(&self) -> &Program {
        &self.program
    }

    /// The memory plan.
    pub fn plan(&self) -> &ArenaPlan {
        &self.plan
    }

    /// Runs one sample given as raw little-endian bytes of the input dtype.
    pub fn run_bytes(&mut self, input: &[u8], output: &mut [u8]) -> Result<()> {
        let (inr, outr) = (
            self.plan.range(self.program.inputs[0]),
            self.plan.range(self.program.outputs[0]),
        );
        if input.len() != inr.len() {
            return Err(EngineError::Size {
                what: "input",
                expected: inr.len(),
                got: input.len(),
            });
        }
        if output.len() != outr.len() {
            return Err(EngineError::Size {
                what: "output",
                expected: outr.len(),
                got: output.len(),
            });
        }
        let len = self.plan.peak_bytes;
        // SAFETY: the Vec<u64> holds at least `len` initialised bytes; u8 has no invalid values.
        let arena: &mut [u8] =
            unsafe { std::slice::from_raw_parts_mut(self.arena.as_mut_ptr().cast(), len) };
        arena[inr].copy_from_slice(input);
        for step in &self.program.steps {
            run_step(step, &self.plan, arena)?;
        }
        output.copy_from_slice(&arena[outr]);
        Ok(())
    }

    /// Wall time of every step, summed over `iters` runs of one sample: where a run spends
    /// its time, as `(op index, op name, total)`.
    pub fn profile(
        &mut self,
        input: &[u8],
        iters: usize,
    ) -> Result<Vec<(usize, &'static str, std::time::Duration)>> {
        let inr = self.plan.range(self.program.inputs[0]);
        if input.len() != inr.len() {
            return Err(EngineError::Size {
                what: "input",
                expected: inr.len(),
                got: input.len(),
            });
        }
        let mut times = vec![std::time::Duration::ZERO; self.program.steps.len()];
        let len = self.plan.peak_bytes;
        // SAFETY: as in `run_bytes`.
        let arena: &mut [u8] =
            unsafe { std::slice::from_raw_parts_mut(self.arena.as_mut_ptr().cast(), len) };
        for _ in 0..iters {
            arena[inr.clone()].copy_from_slice(input);
            for (t, step) in times.iter_mut().zip(&self.program.steps) {
                let start = std::time::Instant::now();
                run_step(step, &self.plan, arena)?;
                *t += start.elapsed();
            }
        }
        Ok(self
            .program
            .steps
            .iter()
            .zip(times)
            .map(|(s, t)| (s.op_index, s.op_name, t))
            .collect())
    }

    /// Runs one int8 sample.
    pub fn run(&mut self, input: &[i8], output: &mut [i8]) -> Result<()> {
        // SAFETY: i8 and u8 share layout.
        let i = unsafe { std::slice::from_raw_parts(input.as_ptr().cast(), input.len()) };
        let o = unsafe { std::slice::from_raw_parts_mut(output.as_mut_ptr().cast(), output.len()) };
        self.run_bytes(i, o)
    }

    /// Runs a batch: `input` holds N samples back to back, `output` receives N outputs.
    pub fn run_batch(&mut self, input: &[i8], output: &mut [i8]) -> Result<usize> {
        let n = self.batch_len(input, output)?;
        let (isz, osz) = (self.input.byte_len(), self.output.byte_len());
        for (x, y) in input.chunks_exact(isz).zip(output.chunks_exact_mut(osz)) {
            self.run(x, y)?;
        }
        Ok(n)
    }

    /// The number of samples in a batch, after checking that `output` fits `input`.
    pub(crate) fn batch_len(&self, input: &[i8], output: &[i8]) -> Result<usize> {
        let (isz, osz) = (self.input.byte_len(), self.output.byte_len());
        if osz == 0 {
            return Err(EngineError::Graph("the model's output has no elements: nothing to run a batch into".into()));
        }
        if isz == 0 || !input.len().is_multiple_of(isz) {
            return Err(EngineError::Size {
                what: "input batch (multiple of one sample)",
                expected: isz,
                got: input.len(),
            });
        }
        let n = input.len() / isz;
        if output.len() != n * osz {
            return Err(EngineError::Size {
                what: "output batch",
                expected: n * osz,
                got: output.len(),
            });
        }
        Ok(n)
    }
}
