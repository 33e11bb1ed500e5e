//! One operator under validation: the rules it is held to, access to its tensors and errors
//! that name it.

use std::ops::RangeInclusive;

use crate::error::ValidateError;
use crate::{DType, Graph, Operator, Quantization, Tensor};

/// Which rules [`validate_with`](crate::validate_with) applies.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Rules {
    /// Everything [`validate`](crate::validate) checks: the op rules of [`Rules::Ops`] plus what
    /// LiteRT's int8 kernels and nanou's int8-only models add: int8 graph inputs and outputs (so
    /// no float side on QUANTIZE or DEQUANTIZE), a bias on every CONV_2D with scale
    /// `s_in · s_w[c]`, the 1/256 output of LOGISTIC and SOFTMAX, and unchanged quantization
    /// through pools, PAD, RESIZE and RESHAPE.
    LiteRt,
    /// The op rules alone: arity, element types, layouts, per-tensor int8 activations and
    /// output shapes, which any implementation of the ops needs. The engine checks these before
    /// lowering; it also runs float QUANTIZE inputs and DEQUANTIZE outputs.
    Ops,
}

/// Operator `index` of `graph`, with checked access to its inputs and outputs.
pub(super) struct OpSite<'g> {
    pub graph: &'g Graph,
    pub index: usize,
    pub op: &'g Operator,
    rules: Rules,
}

impl<'g> OpSite<'g> {
    pub fn new(graph: &'g Graph, index: usize, rules: Rules) -> Self {
        Self {
            graph,
            index,
            op: &graph.operators[index],
            rules,
        }
    }

    /// Whether LiteRT's additions to the op rules apply ([`Rules::LiteRt`]).
    pub fn litert(&self) -> bool {
        self.rules == Rules::LiteRt
    }

    pub fn name(&self) -> &'static str {
        self.op.kind.name()
    }

    pub fn op_error(&self, problem: impl Into<String>) -> ValidateError {
        ValidateError::Operator {
            operator: self.index,
            op: self.name(),
            problem: problem.into(),
        }
    }

    pub fn tensor_error(&self, t: usize, problem: impl Into<String>) -> ValidateError {
        ValidateError::Tensor {
            operator: self.index,
            op: self.name(),
            tensor: t,
            name: self.graph.tensors[t].name.clone(),
            problem: problem.into(),
        }
    }

    pub fn tensor(&self, t: usize) -> &'g Tensor {
        &self.graph.tensors[t]
    }

    /// Checks the number of inputs (including omitted optional ones) and outputs.
    pub fn arity(
        &self,
        inputs: RangeInclusive<usize>,
        outputs: usize,
    ) -> Result<(), ValidateError> {
        if !inputs.contains(&self.op.inputs.len()) {
            let expected = if inputs.start() == inputs.end() {
                inputs.start().to_string()
            } else {
                format!("{} to {}", inputs.start(), inputs.end())
            };
            return Err(self.op_error(format!(
                "has {} inputs, expected {expected}",
                self.op.inputs.len()
            )));
        }
        if self.op.outputs.len() != outputs {
            return Err(self.op_error(format!(
                "has {} outputs, expected {outputs}",
                self.op.outputs.len()
            )));
        }
        Ok(())
    }

    /// Input `j`, which must be present.
    pub fn input(&self, j: usize) -> Result<usize, ValidateError> {
        match self.op.inputs.get(j) {
            Some(Some(t)) => Ok(*t),
            _ => Err(self.op_error(format!("input {j} is missing"))),
        }
    }

    /// Input `j` if present (`None` when absent or omitted with TFLite's -1).
    pub fn optional_input(&self, j: usize) -> Option<usize> {
        self.op.inputs.get(j).copied().flatten()
    }

    pub fn output(&self, j: usize) -> usize {
        self.op.outputs[j]
    }

    /// An int8 activation with valid per-tensor quantization.
    pub fn activation(&self, t: usize) -> Result<&'g Quantization, ValidateError> {
        let tensor = self.tensor(t);
        if tensor.dtype != DType::Int8 {
            return Err(ValidateError::NotInt8 {
                operator: self.index,
                op: self.name(),
                tensor: t,
                name: tensor.name.clone(),
                dtype: tensor.dtype,
            });
        }
        let q = self.quantized(t)?;
        if !q.is_per_tensor() {
            return Err(
                self.tensor_error(t, format!("{} scales; activations need one", q.scale.len()))
            );
        }
        if !(-128..=127).contains(&q.zero_point[0]) {
            return Err(
                self.tensor_error(t, format!("zero point {} outside int8", q.zero_point[0]))
            );
        }
        Ok(q)
    }

    /// Quantization that must be present, with finite positive scales.
    pub fn quantized(&self, t: usize) -> Result<&'g Quantization, ValidateError> {
        let q = self
            .tensor(t)
            .quant
            .as_ref()
            .ok_or_else(|| self.tensor_error(t, "is not quantized"))?;
        if let Some(s) = q.scale.iter().find(|s| !(s.is_finite() && **s > 0.0)) {
            return Err(self.tensor_error(t, format!("scale {s} is not finite and positive")));
        }
        Ok(q)
    }

    /// A tensor of the given type.
    pub fn dtype(&self, t: usize, dtype: DType, role: &str) -> Result<(), ValidateError> {
        let found = self.tensor(t).dtype;
        if found != dtype {
            return Err(self.tensor_error(t, format!("{role} is {found:?}, expected {dtype:?}")));
        }
        Ok(())
    }

    /// A tensor with constant data.
    pub fn constant(&self, t: usize, role: &str) -> Result<&'g [u8], ValidateError> {
        self.tensor(t)
            .data
            .as_deref()
            .ok_or_else(|| self.tensor_error(t, format!("{role} must be a constant")))
    }

    /// The shape, which must have `rank` dimensions.
    pub fn shape(&self, t: usize, rank: usize, role: &str) -> Result<&'g [usize], ValidateError> {
        let shape = &self.tensor(t).shape;
        if shape.len() != rank {
            return Err(self.tensor_error(
                t,
                format!("{role} has shape {shape:?}, expected rank {rank}"),
            ));
        }
        Ok(shape)
    }

    /// The output must have exactly `expected` as shape.
    pub fn expect_shape(&self, t: usize, expected: &[usize]) -> Result<(), ValidateError> {
        let shape = &self.tensor(t).shape;
        if shape != expected {
            return Err(self.tensor_error(t, format!("shape {shape:?}, expected {expected:?}")));
        }
        Ok(())
    }

    /// Two activations, under LiteRT also of equal quantization (ops that move values without
    /// rescaling).
    pub fn same_quant(&self, input: usize, output: usize) -> Result<(), ValidateError> {
        let (a, b) = (self.activation(input)?, self.activation(output)?);
        if self.litert() && a != b {
            return Err(self.tensor_error(
                output,
                format!(
                    "quantization (scale {}, zero point {}) differs from input's (scale {}, zero point {}); {} keeps input quantization",
                    b.scale[0], b.zero_point[0], a.scale[0], a.zero_point[0], self.name()
                ),
            ));
        }
        Ok(())
    }
}
