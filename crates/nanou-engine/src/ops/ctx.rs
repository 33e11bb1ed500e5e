//! The lowering context of one operator: its tensors, decoded, and errors that name it.
//!
//! [`crate::lower()`] validates the graph with the op rules ([`nanou_tflite::Rules::Ops`])
//! first, so the accessors here only decode; their errors guard graphs that skip that step.

use nanou_kernels::quant::QuantParams;
use nanou_kernels::{KernelError, Shape4};
use nanou_tflite::{DType, Graph, Operator, Tensor};

use crate::error::{EngineError, Result};

/// Builds [`QuantParams`] from the IR's per-tensor entry.
pub(crate) fn per_tensor(scale: f32, zero_point: i64) -> QuantParams {
    QuantParams {
        scale,
        zero_point: zero_point as i32,
    }
}

/// One operator being lowered, with accessors that turn malformed input into errors naming
/// the op and tensor.
pub struct OpCtx<'g> {
    /// The whole graph (tensors are looked up here).
    pub graph: &'g Graph,
    /// Operator index in the graph.
    pub index: usize,
    /// The operator.
    pub op: &'g Operator,
}

impl<'g> OpCtx<'g> {
    /// TFLite op name.
    pub fn name(&self) -> &'static str {
        self.op.kind.name()
    }

    /// Error naming this op.
    pub fn unsupported(&self, reason: &str) -> EngineError {
        EngineError::Unsupported {
            index: self.index,
            op: self.name(),
            reason: reason.to_string(),
        }
    }

    /// A kernel's parameter or size error, naming this op.
    pub fn kernel_error(&self, e: KernelError) -> EngineError {
        self.unsupported(&e.to_string())
    }

    /// Error naming this op and a tensor.
    pub fn bad_tensor(&self, t: usize, reason: &str) -> EngineError {
        let name = self
            .graph
            .tensors
            .get(t)
            .map(|x| x.name.clone())
            .unwrap_or_default();
        EngineError::BadTensor {
            index: self.index,
            op: self.name(),
            tensor: t,
            name,
            reason: reason.to_string(),
        }
    }

    /// The tensor at graph index `t`.
    pub fn tensor(&self, t: usize) -> Result<&'g Tensor> {
        self.graph
            .tensors
            .get(t)
            .ok_or_else(|| self.unsupported(&format!("tensor {t} does not exist")))
    }

    /// Graph index of required input `i`.
    pub fn input_index(&self, i: usize) -> Result<usize> {
        self.op
            .inputs
            .get(i)
            .copied()
            .flatten()
            .ok_or_else(|| self.unsupported(&format!("missing input {i}")))
    }

    /// Graph index of output `i`.
    pub fn output_index(&self, i: usize) -> Result<usize> {
        self.op
            .outputs
            .get(i)
            .copied()
            .ok_or_else(|| self.unsupported(&format!("missing output {i}")))
    }

    /// Required input `i`.
    pub fn input(&self, i: usize) -> Result<&'g Tensor> {
        self.tensor(self.input_index(i)?)
    }

    /// Output `i`.
    pub fn output(&self, i: usize) -> Result<&'g Tensor> {
        self.tensor(self.output_index(i)?)
    }

    /// Inputs that are activations (not constants), in order: what the step reads at run time.
    pub fn data_inputs(&self) -> Vec<usize> {
        self.op
            .inputs
            .iter()
            .flatten()
            .copied()
            .filter(|&t| self.graph.tensors.get(t).is_some_and(|x| x.data.is_none()))
            .collect()
    }

    /// Checks a tensor's dtype (for the type pairs the engine runs of those the rules allow).
    pub fn expect_dtype(&self, t: usize, want: DType) -> Result<()> {
        let got = self.tensor(t)?.dtype;
        if got != want {
            return Err(self.bad_tensor(t, &format!("dtype {got:?}, expected {want:?}")));
        }
        Ok(())
    }

    /// Per-tensor quantization of tensor `t`.
    pub fn quant(&self, t: usize) -> Result<QuantParams> {
        match &self.tensor(t)?.quant {
            Some(q) if q.is_per_tensor() => Ok(per_tensor(q.scale[0], q.zero_point[0])),
            _ => Err(self.bad_tensor(t, "expected per-tensor quantization")),
        }
    }

    /// Shape of tensor `t` as NHWC; other ranks are rejected.
    pub fn nhwc(&self, t: usize) -> Result<[usize; 4]> {
        self.dims(t)
    }

    /// Shape of tensor `t` as exactly `N` dimensions.
    pub fn dims<const N: usize>(&self, t: usize) -> Result<[usize; N]> {
        let s = &self.tensor(t)?.shape;
        <[usize; N]>::try_from(s.as_slice())
            .map_err(|_| self.bad_tensor(t, &format!("shape {s:?} is not {N}-D")))
    }

    /// Shape of tensor `t` with leading 1s to 4-D (TFLite's `ExtendedShape`); higher ranks are
    /// beyond the engine's kernels.
    pub fn shape4(&self, t: usize) -> Result<Shape4> {
        let s = &self.tensor(t)?.shape;
        if s.len() > 4 {
            return Err(self.bad_tensor(t, &format!("{}-D; the engine runs up to 4-D", s.len())));
        }
        let mut d = [1; 4];
        d[4 - s.len()..].copy_from_slice(s);
        Ok(Shape4::from_dims(d))
    }

    /// Decoded int8 constant.
    pub fn const_i8(&self, t: usize) -> Result<Vec<i8>> {
        self.tensor(t)?
            .data_as_i8()
            .ok_or_else(|| self.bad_tensor(t, "expected an int8 constant"))
    }

    /// Decoded int32 constant (little-endian).
    pub fn const_i32(&self, t: usize) -> Result<Vec<i32>> {
        self.tensor(t)?
            .data_as_i32()
            .ok_or_else(|| self.bad_tensor(t, "expected an int32 constant"))
    }

    /// Scale of each of `channels` output channels of weight tensor `t` (a per-tensor scale
    /// repeated).
    pub fn weight_scales(&self, t: usize, channels: usize) -> Result<Vec<f32>> {
        match &self.tensor(t)?.quant {
            Some(q) if q.is_per_tensor() => Ok(vec![q.scale[0]; channels]),
            Some(q) => Ok(q.scale.clone()),
            None => Err(self.bad_tensor(t, "weights are not quantized")),
        }
    }

    /// Optional int32 bias, input `i`, of `channels` entries (zeros when absent).
    pub fn bias(&self, i: usize, channels: usize) -> Result<Vec<i32>> {
        match self.op.inputs.get(i).copied().flatten() {
            None => Ok(vec![0; channels]),
            Some(t) => self.const_i32(t),
        }
    }
}
