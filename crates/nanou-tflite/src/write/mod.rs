//! Writer: [`Graph`] → `.tflite` bytes that LiteRT and TFLM load.
//!
//! The graph is encoded faithfully, without semantic checks (call [`crate::validate`] first
//! when the result must run): this is what lets tests build malformed files with it.

mod checked;
mod opcodes;
mod options;

use planus::Builder;

use checked::{fits_i32, tensor_ref};
use opcodes::OpCodes;

use crate::error::WriteError;
use crate::schema;
use crate::{DType, Graph, Tensor};

/// A flatbuffer addresses at most 2 GiB with its 32-bit offsets.
const FLATBUFFER_LIMIT: usize = i32::MAX as usize;

/// Encodes a graph as a version-3 `.tflite` with one subgraph named `main`, deduplicated
/// operator codes, the empty sentinel buffer 0, one buffer per constant and per metadata entry,
/// and a `serving_default` signature.
pub fn write(graph: &Graph) -> Result<Vec<u8>, WriteError> {
    let model = to_schema(graph)?;
    let bytes = encode(&model);
    if bytes.len() > FLATBUFFER_LIMIT {
        return Err(WriteError::TooLarge { bytes: bytes.len() });
    }
    Ok(bytes)
}

/// Serializes a raw schema model with the `TFL3` identifier in the place TFLite expects.
///
/// planus 1.3.0's `finish` emits `[identifier][root offset]`, but the flatbuffer layout (and
/// LiteRT's verifier) wants `[root offset][identifier]`. The offset it wrote is relative to its
/// own (wrong) position 4, so moving it to position 0 adds 4.
pub fn encode(model: &schema::Model) -> Vec<u8> {
    let mut builder = Builder::new();
    let mut bytes = builder.finish(model, Some(*b"TFL3")).to_vec();
    let mut root = [0u8; 4];
    root.copy_from_slice(&bytes[4..8]);
    let root = u32::from_le_bytes(root) + 4;
    bytes[0..4].copy_from_slice(&root.to_le_bytes());
    bytes[4..8].copy_from_slice(b"TFL3");
    bytes
}

/// Builds the raw schema model of a graph.
pub fn to_schema(graph: &Graph) -> Result<schema::Model, WriteError> {
    let mut buffers = vec![schema::Buffer::default()];
    let tensors = graph
        .tensors
        .iter()
        .enumerate()
        .map(|(i, t)| tensor(i, t, &mut buffers))
        .collect::<Result<Vec<_>, _>>()?;
    let mut codes = OpCodes::default();
    let operators = graph
        .operators
        .iter()
        .enumerate()
        .map(|(i, op)| options::operator(i, op, graph.tensors.len(), &mut codes))
        .collect::<Result<Vec<_>, _>>()?;
    let metadata = graph
        .metadata
        .iter()
        .map(|m| schema::Metadata {
            name: Some(m.name.clone()),
            buffer: push_buffer(&mut buffers, m.data.clone()),
        })
        .collect();
    let inputs = io_list(&graph.inputs, "graph input", graph.tensors.len())?;
    let outputs = io_list(&graph.outputs, "graph output", graph.tensors.len())?;
    let signature = signature(graph, &inputs, &outputs);
    let subgraph = schema::SubGraph {
        tensors: Some(tensors),
        inputs: Some(inputs),
        outputs: Some(outputs),
        operators: Some(operators),
        name: Some("main".into()),
        ..Default::default()
    };
    Ok(schema::Model {
        version: 3,
        operator_codes: Some(codes.table),
        subgraphs: Some(vec![subgraph]),
        description: Some(graph.description.clone()),
        buffers: Some(buffers),
        metadata: (!graph.metadata.is_empty()).then_some(metadata),
        signature_defs: Some(vec![signature]),
        ..Default::default()
    })
}

/// The `serving_default` signature the TFLite converter also writes, so that LiteRT's
/// signature runners work; the IR keeps no aliases, so tensor names serve as aliases.
fn signature(graph: &Graph, inputs: &[i32], outputs: &[i32]) -> schema::SignatureDef {
    let map = |list: &[i32]| {
        list.iter()
            .map(|&t| schema::TensorMap {
                name: Some(graph.tensors[t as usize].name.clone()),
                tensor_index: t as u32,
            })
            .collect()
    };
    schema::SignatureDef {
        inputs: Some(map(inputs)),
        outputs: Some(map(outputs)),
        signature_key: Some("serving_default".into()),
        subgraph_index: 0,
    }
}

/// Appends a buffer and returns its index.
fn push_buffer(buffers: &mut Vec<schema::Buffer>, data: Vec<u8>) -> u32 {
    buffers.push(schema::Buffer {
        data: Some(data),
        ..Default::default()
    });
    // The 2 GiB file limit bounds the buffer count far below u32::MAX.
    (buffers.len() - 1) as u32
}

fn tensor(
    index: usize,
    t: &Tensor,
    buffers: &mut Vec<schema::Buffer>,
) -> Result<schema::Tensor, WriteError> {
    let shape = t
        .shape
        .iter()
        .enumerate()
        .map(|(d, &n)| fits_i32(n, || format!("tensor {index} '{}' shape[{d}]", t.name)))
        .collect::<Result<Vec<_>, _>>()?;
    let buffer = match &t.data {
        Some(data) => push_buffer(buffers, data.clone()),
        None => 0,
    };
    let quantization = match &t.quant {
        Some(q) => Some(Box::new(schema::QuantizationParameters {
            scale: Some(q.scale.clone()),
            zero_point: Some(q.zero_point.clone()),
            quantized_dimension: fits_i32(q.axis, || {
                format!("tensor {index} '{}' quantized_dimension", t.name)
            })?,
            ..Default::default()
        })),
        None => None,
    };
    Ok(schema::Tensor {
        shape: Some(shape),
        type_: tensor_type(t.dtype),
        buffer,
        name: Some(t.name.clone()),
        quantization,
        ..Default::default()
    })
}

fn tensor_type(d: DType) -> schema::TensorType {
    match d {
        DType::Float32 => schema::TensorType::Float32,
        DType::Int32 => schema::TensorType::Int32,
        DType::Int8 => schema::TensorType::Int8,
        DType::UInt8 => schema::TensorType::Uint8,
        DType::Int16 => schema::TensorType::Int16,
        DType::Int64 => schema::TensorType::Int64,
        DType::Bool => schema::TensorType::Bool,
    }
}

fn io_list(list: &[usize], what: &str, count: usize) -> Result<Vec<i32>, WriteError> {
    list.iter()
        .enumerate()
        .map(|(i, &t)| tensor_ref(t, count, || format!("{what} {i}")))
        .collect()
}
