//! Tensors, their constant data and quantization; graph input/output lists.

use super::buffers::Buffers;
use crate::error::ReadError;
use crate::schema::{QuantizationParametersRef, SubGraphRef, TensorRef, TensorType};
use crate::{DType, Quantization, Tensor};

/// Reads every tensor of the subgraph.
pub(super) fn read_tensors(
    subgraph: &SubGraphRef<'_>,
    buffers: &Buffers<'_>,
) -> Result<Vec<Tensor>, ReadError> {
    let Some(tensors) = subgraph
        .tensors()
        .map_err(|e| ReadError::flatbuffer("SubGraph.tensors", e))?
    else {
        return Ok(Vec::new());
    };
    let mut out = Vec::with_capacity(tensors.len());
    for (index, tensor) in tensors.iter().enumerate() {
        let tensor = tensor.map_err(|e| ReadError::flatbuffer(format!("tensor {index}"), e))?;
        out.push(read_tensor(index, &tensor, buffers)?);
    }
    Ok(out)
}

fn read_tensor(
    index: usize,
    tensor: &TensorRef<'_>,
    buffers: &Buffers<'_>,
) -> Result<Tensor, ReadError> {
    let fb = |e| ReadError::flatbuffer(format!("tensor {index}"), e);
    let name = tensor.name().map_err(fb)?.unwrap_or("").to_string();
    let unsupported = |what: String| ReadError::UnsupportedTensor {
        tensor: index,
        name: name.clone(),
        what,
    };
    if tensor.sparsity().map_err(fb)?.is_some() {
        return Err(unsupported("sparse encoding".into()));
    }
    if tensor.external_buffer().map_err(fb)? != 0 {
        return Err(unsupported("external buffer".into()));
    }
    let raw_type = tensor.type_().map_err(fb)?;
    let dtype = dtype(raw_type).ok_or_else(|| unsupported(format!("element type {raw_type:?}")))?;
    let shape = read_shape(index, &name, tensor)?;
    let quant = match tensor.quantization().map_err(fb)? {
        Some(q) => read_quantization(index, &name, &shape, &q)?,
        None => None,
    };
    let data = read_data(
        index,
        &name,
        &shape,
        dtype,
        tensor.buffer().map_err(fb)?,
        buffers,
    )?;
    Ok(Tensor {
        name,
        shape,
        dtype,
        quant,
        data,
    })
}

fn dtype(t: TensorType) -> Option<DType> {
    Some(match t {
        TensorType::Float32 => DType::Float32,
        TensorType::Int32 => DType::Int32,
        TensorType::Int8 => DType::Int8,
        TensorType::Uint8 => DType::UInt8,
        TensorType::Int16 => DType::Int16,
        TensorType::Int64 => DType::Int64,
        TensorType::Bool => DType::Bool,
        _ => return None,
    })
}

fn read_shape(index: usize, name: &str, tensor: &TensorRef<'_>) -> Result<Vec<usize>, ReadError> {
    let raw: Vec<i32> = tensor
        .shape()
        .map_err(|e| ReadError::flatbuffer(format!("tensor {index} shape"), e))?
        .map(|v| v.iter().collect())
        .unwrap_or_default();
    if raw.iter().any(|&d| d < 0) {
        return Err(ReadError::NegativeDim {
            tensor: index,
            name: name.to_string(),
            shape: raw,
        });
    }
    Ok(raw.into_iter().map(|d| d as usize).collect())
}

/// A tensor is quantized when it has at least one scale; TFLite writes empty parameter tables
/// (or min/max only) on float and int32 tensors, which mean "not quantized".
fn read_quantization(
    index: usize,
    name: &str,
    shape: &[usize],
    q: &QuantizationParametersRef<'_>,
) -> Result<Option<Quantization>, ReadError> {
    let fb = |e| ReadError::flatbuffer(format!("tensor {index} quantization"), e);
    let bad = |problem: String| ReadError::Quantization {
        tensor: index,
        name: name.to_string(),
        problem,
    };
    if q.details().map_err(fb)?.is_some() {
        return Err(bad("custom quantization details unsupported".into()));
    }
    let scale: Vec<f32> = q
        .scale()
        .map_err(fb)?
        .map(|v| v.iter().collect())
        .unwrap_or_default();
    let zero_point: Vec<i64> = q
        .zero_point()
        .map_err(fb)?
        .map(|v| v.iter().collect())
        .unwrap_or_default();
    if scale.is_empty() {
        return Ok(None);
    }
    if zero_point.len() != scale.len() {
        return Err(bad(format!(
            "{} scales but {} zero points",
            scale.len(),
            zero_point.len()
        )));
    }
    let dim = q.quantized_dimension().map_err(fb)?;
    let axis = usize::try_from(dim).map_err(|_| bad(format!("quantized_dimension {dim} < 0")))?;
    if scale.len() > 1 {
        let Some(&channels) = shape.get(axis) else {
            return Err(bad(format!(
                "quantized_dimension {axis} outside shape {shape:?}"
            )));
        };
        if channels != scale.len() {
            return Err(bad(format!(
                "{} per-channel scales, but dimension {axis} of shape {shape:?} is {channels}",
                scale.len()
            )));
        }
    }
    Ok(Some(Quantization {
        scale,
        zero_point,
        axis,
    }))
}

/// Buffer 0 is TFLite's empty sentinel and an empty buffer marks an activation, so both give
/// `None`; anything else must hold exactly shape × element size bytes.
fn read_data(
    index: usize,
    name: &str,
    shape: &[usize],
    dtype: DType,
    buffer: u32,
    buffers: &Buffers<'_>,
) -> Result<Option<Vec<u8>>, ReadError> {
    let bytes = buffers
        .data(buffer)?
        .ok_or_else(|| ReadError::BufferIndex {
            tensor: index,
            name: name.to_string(),
            buffer,
            count: buffers.len(),
        })?;
    if buffer == 0 || bytes.is_empty() {
        return Ok(None);
    }
    let expected = shape
        .iter()
        .try_fold(dtype.size(), |acc, &d| acc.checked_mul(d))
        .unwrap_or(usize::MAX);
    if bytes.len() != expected {
        return Err(ReadError::DataLength {
            tensor: index,
            name: name.to_string(),
            shape: shape.to_vec(),
            dtype,
            expected,
            actual: bytes.len(),
        });
    }
    Ok(Some(bytes.to_vec()))
}

/// Reads a graph input or output list, checking each index against the tensor table.
pub(super) fn read_io(
    list: planus::Result<Option<planus::Vector<'_, i32>>>,
    what: &str,
    count: usize,
) -> Result<Vec<usize>, ReadError> {
    let list = list.map_err(|e| ReadError::flatbuffer(what, e))?;
    list.map(|v| v.iter().collect::<Vec<i32>>())
        .unwrap_or_default()
        .into_iter()
        .enumerate()
        .map(|(i, t)| tensor_index(t, count, || format!("{what}[{i}]")))
        .collect()
}

/// Checks one tensor index (non-negative, below `count`).
pub(super) fn tensor_index(
    raw: i32,
    count: usize,
    context: impl FnOnce() -> String,
) -> Result<usize, ReadError> {
    match usize::try_from(raw) {
        Ok(i) if i < count => Ok(i),
        _ => Err(ReadError::TensorIndex {
            context: context(),
            index: raw.into(),
            count,
        }),
    }
}
