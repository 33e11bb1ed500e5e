//! Building a [`Graph`] in code: the tensors and operator options an int8 graph is made of,
//! and pushing them in order (each tensor push returns its index). The exporter builds its
//! graphs with these, and so do the tests that need a small hand-built graph.

use crate::{
    Activation, Conv2DOptions, DType, DepthwiseConv2DOptions, Graph, OpKind, Operator, Padding,
    Pool2DOptions, Quantization, ResizeNearestOptions, Tensor,
};

/// An int8 activation (no data) with per-tensor quantization.
pub fn int8_activation(name: &str, shape: &[usize], scale: f32, zero_point: i64) -> Tensor {
    Tensor {
        name: name.into(),
        shape: shape.to_vec(),
        dtype: DType::Int8,
        quant: Some(Quantization::per_tensor(scale, zero_point)),
        data: None,
    }
}

/// An int8 constant (weights).
pub fn int8_const(name: &str, shape: &[usize], values: &[i8], quant: Quantization) -> Tensor {
    Tensor {
        name: name.into(),
        shape: shape.to_vec(),
        dtype: DType::Int8,
        quant: Some(quant),
        data: Some(values.iter().map(|&v| v as u8).collect()),
    }
}

/// An int32 constant (a bias with its quantization, or a size/shape operand without).
pub fn int32_const(
    name: &str,
    shape: &[usize],
    values: &[i32],
    quant: Option<Quantization>,
) -> Tensor {
    Tensor {
        name: name.into(),
        shape: shape.to_vec(),
        dtype: DType::Int32,
        quant,
        data: Some(values.iter().flat_map(|v| v.to_le_bytes()).collect()),
    }
}

impl Graph {
    /// Appends `tensor`; returns its index.
    pub fn push_tensor(&mut self, tensor: Tensor) -> usize {
        self.tensors.push(tensor);
        self.tensors.len() - 1
    }

    /// Appends an operator (`None` inputs are omitted optional ones).
    pub fn push_op(&mut self, kind: OpKind, inputs: Vec<Option<usize>>, outputs: Vec<usize>) {
        self.operators.push(Operator {
            kind,
            inputs,
            outputs,
        });
    }
}

impl Conv2DOptions {
    /// Stride 1, dilation 1.
    pub fn unit_stride(padding: Padding, activation: Activation) -> Self {
        Self {
            padding,
            stride_h: 1,
            stride_w: 1,
            dilation_h: 1,
            dilation_w: 1,
            activation,
        }
    }
}

impl DepthwiseConv2DOptions {
    /// Stride 1, dilation 1, depth multiplier 1.
    pub fn unit_stride(padding: Padding, activation: Activation) -> Self {
        Self {
            padding,
            stride_h: 1,
            stride_w: 1,
            dilation_h: 1,
            dilation_w: 1,
            depth_multiplier: 1,
            activation,
        }
    }
}

impl Pool2DOptions {
    /// A `filter_h`×`filter_w` window that tiles its input: VALID, stride = window.
    pub fn tiling(filter_h: usize, filter_w: usize, activation: Activation) -> Self {
        Self {
            padding: Padding::Valid,
            stride_h: filter_h,
            stride_w: filter_w,
            filter_h,
            filter_w,
            activation,
        }
    }
}

impl ResizeNearestOptions {
    /// Half-pixel centres, no corner alignment: what the exporter writes (source pixel
    /// `dst / factor` for integer factors).
    pub const HALF_PIXEL: Self = Self {
        align_corners: false,
        half_pixel_centers: true,
    };
}
