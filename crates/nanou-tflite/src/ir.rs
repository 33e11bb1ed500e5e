//! Typed graph IR of a single-subgraph TFLite model.
//!
//! The IR is what the rest of the project reasons about; the flatbuffer schema types never leak
//! past the reader and writer. Tensor and operator references are plain indexes into
//! [`Graph::tensors`], exactly as in the file, so a read → write → read round trip is lossless.

/// Element type of a tensor (the subset of TFLite's `TensorType` the project meets).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum DType {
    Float32,
    Int32,
    Int8,
    UInt8,
    Int16,
    Int64,
    Bool,
}

impl DType {
    /// Bytes per element.
    pub fn size(self) -> usize {
        match self {
            DType::Int8 | DType::UInt8 | DType::Bool => 1,
            DType::Int16 => 2,
            DType::Float32 | DType::Int32 => 4,
            DType::Int64 => 8,
        }
    }
}

/// Affine quantization of a tensor: per-tensor when `scale` has one entry, otherwise
/// per-channel along `axis`.
#[derive(Clone, Debug, PartialEq)]
pub struct Quantization {
    /// One scale per tensor or per channel.
    pub scale: Vec<f32>,
    /// Zero points, same length as `scale`.
    pub zero_point: Vec<i64>,
    /// Channel axis for per-channel quantization (TFLite's `quantized_dimension`).
    pub axis: usize,
}

impl Quantization {
    /// Per-tensor quantization with one scale and zero point.
    pub fn per_tensor(scale: f32, zero_point: i64) -> Self {
        Self {
            scale: vec![scale],
            zero_point: vec![zero_point],
            axis: 0,
        }
    }

    /// Whether there is a single scale for the whole tensor.
    pub fn is_per_tensor(&self) -> bool {
        self.scale.len() == 1
    }
}

/// A tensor: an activation, or a constant when `data` is present.
#[derive(Clone, Debug, PartialEq)]
pub struct Tensor {
    /// Name stored in the file (may be empty).
    pub name: String,
    /// Dimensions, outermost first (NHWC for images).
    pub shape: Vec<usize>,
    /// Element type.
    pub dtype: DType,
    /// Quantization parameters, if the tensor is quantized.
    pub quant: Option<Quantization>,
    /// Raw little-endian contents of a constant tensor.
    pub data: Option<Vec<u8>>,
}

impl Tensor {
    /// Number of elements (saturating, so absurd shapes from a hostile file cannot overflow).
    pub fn len(&self) -> usize {
        self.shape
            .iter()
            .fold(1usize, |acc, &d| acc.saturating_mul(d))
    }

    /// Whether the tensor has no elements.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Size in bytes.
    pub fn byte_len(&self) -> usize {
        self.len().saturating_mul(self.dtype.size())
    }

    /// Constant data as int8 values, if this is an int8 constant.
    pub fn data_as_i8(&self) -> Option<Vec<i8>> {
        match (&self.data, self.dtype) {
            (Some(d), DType::Int8) => Some(d.iter().map(|&b| b as i8).collect()),
            _ => None,
        }
    }

    /// Constant data as little-endian int32 values, if this is an int32 constant.
    pub fn data_as_i32(&self) -> Option<Vec<i32>> {
        match (&self.data, self.dtype) {
            (Some(d), DType::Int32) if d.len() % 4 == 0 => Some(
                d.chunks_exact(4)
                    .map(|c| i32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                    .collect(),
            ),
            _ => None,
        }
    }

    /// Whether the tensor is a constant (has data).
    pub fn is_constant(&self) -> bool {
        self.data.is_some()
    }
}

/// Padding scheme of convolutions and pools.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Padding {
    Same,
    Valid,
}

/// Fused activation function (TFLite's `ActivationFunctionType`). TANH and SIGN_BIT are
/// rejected by the reader.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Activation {
    #[default]
    None,
    Relu,
    ReluN1To1,
    Relu6,
}

impl From<Padding> for nanou_kernels::Padding {
    fn from(p: Padding) -> Self {
        match p {
            Padding::Same => Self::Same,
            Padding::Valid => Self::Valid,
        }
    }
}

impl From<Activation> for nanou_kernels::quant::FusedActivation {
    fn from(a: Activation) -> Self {
        match a {
            Activation::None => Self::None,
            Activation::Relu => Self::Relu,
            Activation::ReluN1To1 => Self::ReluN1To1,
            Activation::Relu6 => Self::Relu6,
        }
    }
}

/// Options of CONV_2D.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Conv2DOptions {
    /// SAME (extra row/column at the bottom/right, as TFLite) or VALID.
    pub padding: Padding,
    /// Vertical stride (≥ 1).
    pub stride_h: usize,
    /// Horizontal stride (≥ 1).
    pub stride_w: usize,
    /// Vertical dilation factor (≥ 1).
    pub dilation_h: usize,
    /// Horizontal dilation factor (≥ 1).
    pub dilation_w: usize,
    /// Fused activation, applied as a clamp in the quantized domain.
    pub activation: Activation,
}

/// Options of DEPTHWISE_CONV_2D.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DepthwiseConv2DOptions {
    /// SAME (extra row/column at the bottom/right, as TFLite) or VALID.
    pub padding: Padding,
    /// Vertical stride (≥ 1).
    pub stride_h: usize,
    /// Horizontal stride (≥ 1).
    pub stride_w: usize,
    /// Vertical dilation factor (≥ 1).
    pub dilation_h: usize,
    /// Horizontal dilation factor (≥ 1).
    pub dilation_w: usize,
    /// Output channels per input channel as stored; TFLite derives it from the shapes.
    pub depth_multiplier: usize,
    /// Fused activation, applied as a clamp in the quantized domain.
    pub activation: Activation,
}

/// Options of MAX_POOL_2D and AVERAGE_POOL_2D.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Pool2DOptions {
    /// SAME (extra row/column at the bottom/right, as TFLite) or VALID.
    pub padding: Padding,
    /// Vertical stride (≥ 1).
    pub stride_h: usize,
    /// Horizontal stride (≥ 1).
    pub stride_w: usize,
    /// Window height.
    pub filter_h: usize,
    /// Window width.
    pub filter_w: usize,
    /// Fused activation, applied as a clamp in the quantized domain.
    pub activation: Activation,
}

/// Options of RESIZE_NEAREST_NEIGHBOR.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct ResizeNearestOptions {
    /// TFLite's `align_corners`.
    pub align_corners: bool,
    /// TFLite's `half_pixel_centers` (true in the reference models).
    pub half_pixel_centers: bool,
}

/// An operator with its options. Only the ops the kernels implement exist here; the reader
/// rejects anything else with an error naming the op and its index.
#[derive(Clone, Debug, PartialEq)]
pub enum OpKind {
    Conv2D(Conv2DOptions),
    DepthwiseConv2D(DepthwiseConv2DOptions),
    MaxPool2D(Pool2DOptions),
    AveragePool2D(Pool2DOptions),
    ResizeNearestNeighbor(ResizeNearestOptions),
    Logistic,
    FullyConnected {
        activation: Activation,
        keep_num_dims: bool,
    },
    Softmax {
        beta: f32,
    },
    Add {
        activation: Activation,
    },
    Concatenation {
        axis: i32,
        activation: Activation,
    },
    /// `new_shape` mirrors the optional ReshapeOptions; the shape input tensor wins if present.
    Reshape {
        new_shape: Option<Vec<i32>>,
    },
    Pad,
    Quantize,
    Dequantize,
}

impl OpKind {
    /// TFLite's builtin operator name, e.g. `CONV_2D`.
    pub fn name(&self) -> &'static str {
        match self {
            OpKind::Conv2D(_) => "CONV_2D",
            OpKind::DepthwiseConv2D(_) => "DEPTHWISE_CONV_2D",
            OpKind::MaxPool2D(_) => "MAX_POOL_2D",
            OpKind::AveragePool2D(_) => "AVERAGE_POOL_2D",
            OpKind::ResizeNearestNeighbor(_) => "RESIZE_NEAREST_NEIGHBOR",
            OpKind::Logistic => "LOGISTIC",
            OpKind::FullyConnected { .. } => "FULLY_CONNECTED",
            OpKind::Softmax { .. } => "SOFTMAX",
            OpKind::Add { .. } => "ADD",
            OpKind::Concatenation { .. } => "CONCATENATION",
            OpKind::Reshape { .. } => "RESHAPE",
            OpKind::Pad => "PAD",
            OpKind::Quantize => "QUANTIZE",
            OpKind::Dequantize => "DEQUANTIZE",
        }
    }
}

/// One node of the graph. `inputs` entries are `None` for TFLite's optional `-1` inputs
/// (e.g. a convolution without bias).
#[derive(Clone, Debug, PartialEq)]
pub struct Operator {
    /// What the operator computes, with its options.
    pub kind: OpKind,
    /// Input tensor indexes in TFLite's order (e.g. input, filter, bias).
    pub inputs: Vec<Option<usize>>,
    /// Output tensor indexes.
    pub outputs: Vec<usize>,
}

/// A named metadata entry (TFLite's `Metadata` table pointing at a buffer).
#[derive(Clone, Debug, PartialEq)]
pub struct Metadata {
    /// Entry name, e.g. `min_runtime_version`.
    pub name: String,
    /// Raw contents of its buffer.
    pub data: Vec<u8>,
}

/// A whole model: one subgraph in topological operator order.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Graph {
    /// All tensors; operators and graph inputs/outputs index into this.
    pub tensors: Vec<Tensor>,
    /// Operators in execution (topological) order.
    pub operators: Vec<Operator>,
    /// Graph input tensor indexes.
    pub inputs: Vec<usize>,
    /// Graph output tensor indexes.
    pub outputs: Vec<usize>,
    /// Model description string.
    pub description: String,
    /// Metadata entries (e.g. `min_runtime_version`, the nanou run manifest).
    pub metadata: Vec<Metadata>,
}
