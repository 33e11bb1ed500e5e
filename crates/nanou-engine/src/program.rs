//! The executable form of a graph: typed buffers and a list of steps with precomputed params.

use nanou_kernels::quant::QuantParams;
use nanou_tflite::DType;

use crate::ops::{
    add::AddStep,
    concat::ConcatStep,
    conv::ConvStep,
    depthwise::DepthwiseStep,
    fully_connected::FullyConnectedStep,
    logistic::LogisticStep,
    pad::PadStep,
    pool::PoolStep,
    quantize::{DequantizeStep, QuantizeStep, RequantizeStep},
    resize::ResizeStep,
    softmax::SoftmaxStep,
};

/// Index of a [`Buffer`] in [`Program::buffers`].
pub type BufferId = usize;

/// An activation buffer (a graph tensor, or several when RESHAPE aliases them).
#[derive(Clone, Debug, PartialEq)]
pub struct Buffer {
    /// Graph tensor index this buffer was created for.
    pub tensor: usize,
    /// Tensor name from the file.
    pub name: String,
    /// Dimensions (NHWC for images).
    pub shape: Vec<usize>,
    /// Element type.
    pub dtype: DType,
    /// Per-tensor quantization, when quantized.
    pub quant: Option<QuantParams>,
}

impl Buffer {
    /// Number of elements.
    pub fn len(&self) -> usize {
        self.shape.iter().product()
    }

    /// Whether the buffer holds no elements.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Size in bytes.
    pub fn byte_len(&self) -> usize {
        self.len() * self.dtype.size()
    }
}

/// The kernel a step runs, with everything computable ahead of time already computed.
#[derive(Clone, Debug, PartialEq)]
pub enum StepKind {
    Conv2D(ConvStep),
    DepthwiseConv2D(DepthwiseStep),
    MaxPool2D(PoolStep),
    AveragePool2D(PoolStep),
    ResizeNearest(ResizeStep),
    Logistic(LogisticStep),
    FullyConnected(FullyConnectedStep),
    Softmax(SoftmaxStep),
    Add(AddStep),
    Concatenation(ConcatStep),
    Pad(PadStep),
    Quantize(QuantizeStep),
    /// int8 → int8 QUANTIZE.
    Requantize(RequantizeStep),
    Dequantize(DequantizeStep),
}

/// One step of the program.
#[derive(Clone, Debug, PartialEq)]
pub struct Step {
    /// Index of the graph operator the step comes from (for errors and reports).
    pub op_index: usize,
    /// TFLite op name, e.g. `CONV_2D`.
    pub op_name: &'static str,
    /// The kernel and its params.
    pub kind: StepKind,
    /// Activation buffers read, in kernel order.
    pub inputs: Vec<BufferId>,
    /// The buffer written.
    pub output: BufferId,
}

impl Step {
    /// Inputs whose storage the kernel may overwrite with the output: elementwise kernels that
    /// read element `i` before they write it.
    pub fn in_place_inputs(&self) -> Vec<BufferId> {
        match self.kind {
            StepKind::Logistic(_) | StepKind::Requantize(_) => self.inputs.clone(),
            StepKind::Add(ref a) if !a.broadcast => self.inputs.clone(),
            _ => Vec::new(),
        }
    }
}

/// A lowered graph, ready to plan and run.
#[derive(Clone, Debug, PartialEq)]
pub struct Program {
    /// Activation buffers (constants live inside the steps).
    pub buffers: Vec<Buffer>,
    /// Steps in execution order.
    pub steps: Vec<Step>,
    /// Graph inputs.
    pub inputs: Vec<BufferId>,
    /// Graph outputs.
    pub outputs: Vec<BufferId>,
}
