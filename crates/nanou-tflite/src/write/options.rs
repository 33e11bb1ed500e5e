//! Operators and their builtin options, IR → schema.

use super::checked::tensor_ref;
use super::opcodes::OpCodes;
use crate::error::WriteError;
use crate::schema::{self, BuiltinOptions};
use crate::{Activation, OpKind, Operator, Padding};

/// Encodes operator `index`, registering its operator code.
pub(super) fn operator(
    index: usize,
    op: &Operator,
    tensor_count: usize,
    codes: &mut OpCodes,
) -> Result<schema::Operator, WriteError> {
    let name = op.kind.name();
    let inputs = op
        .inputs
        .iter()
        .enumerate()
        .map(|(j, t)| match t {
            // TFLite marks an omitted optional input with -1.
            None => Ok(-1),
            Some(t) => tensor_ref(*t, tensor_count, || {
                format!("operator {index} ({name}) input {j}")
            }),
        })
        .collect::<Result<Vec<_>, _>>()?;
    let outputs = op
        .outputs
        .iter()
        .enumerate()
        .map(|(j, &t)| {
            tensor_ref(t, tensor_count, || {
                format!("operator {index} ({name}) output {j}")
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(schema::Operator {
        opcode_index: codes.index_of(op),
        inputs: Some(inputs),
        outputs: Some(outputs),
        builtin_options: builtin_options(index, &op.kind)?,
        ..Default::default()
    })
}

/// The options table of an op; ops without options get none, as the TFLite converter writes.
fn builtin_options(index: usize, kind: &OpKind) -> Result<Option<BuiltinOptions>, WriteError> {
    let int = |value: usize, field: &str| {
        i32::try_from(value).map_err(|_| WriteError::OutOfRange {
            what: format!("operator {index} ({}) {field}", kind.name()),
            value: value.to_string(),
        })
    };
    Ok(Some(match kind {
        OpKind::Conv2D(o) => BuiltinOptions::Conv2DOptions(Box::new(schema::Conv2DOptions {
            padding: padding(o.padding),
            stride_w: int(o.stride_w, "stride_w")?,
            stride_h: int(o.stride_h, "stride_h")?,
            fused_activation_function: activation(o.activation),
            dilation_w_factor: int(o.dilation_w, "dilation_w")?,
            dilation_h_factor: int(o.dilation_h, "dilation_h")?,
            ..Default::default()
        })),
        OpKind::DepthwiseConv2D(o) => {
            BuiltinOptions::DepthwiseConv2DOptions(Box::new(schema::DepthwiseConv2DOptions {
                padding: padding(o.padding),
                stride_w: int(o.stride_w, "stride_w")?,
                stride_h: int(o.stride_h, "stride_h")?,
                depth_multiplier: int(o.depth_multiplier, "depth_multiplier")?,
                fused_activation_function: activation(o.activation),
                dilation_w_factor: int(o.dilation_w, "dilation_w")?,
                dilation_h_factor: int(o.dilation_h, "dilation_h")?,
            }))
        }
        OpKind::MaxPool2D(o) | OpKind::AveragePool2D(o) => {
            BuiltinOptions::Pool2DOptions(Box::new(schema::Pool2DOptions {
                padding: padding(o.padding),
                stride_w: int(o.stride_w, "stride_w")?,
                stride_h: int(o.stride_h, "stride_h")?,
                filter_width: int(o.filter_w, "filter_w")?,
                filter_height: int(o.filter_h, "filter_h")?,
                fused_activation_function: activation(o.activation),
            }))
        }
        OpKind::ResizeNearestNeighbor(o) => BuiltinOptions::ResizeNearestNeighborOptions(Box::new(
            schema::ResizeNearestNeighborOptions {
                align_corners: o.align_corners,
                half_pixel_centers: o.half_pixel_centers,
            },
        )),
        OpKind::FullyConnected {
            activation: a,
            keep_num_dims,
        } => BuiltinOptions::FullyConnectedOptions(Box::new(schema::FullyConnectedOptions {
            fused_activation_function: activation(*a),
            keep_num_dims: *keep_num_dims,
            ..Default::default()
        })),
        OpKind::Softmax { beta } => {
            BuiltinOptions::SoftmaxOptions(Box::new(schema::SoftmaxOptions { beta: *beta }))
        }
        OpKind::Add { activation: a } => BuiltinOptions::AddOptions(Box::new(schema::AddOptions {
            fused_activation_function: activation(*a),
            ..Default::default()
        })),
        OpKind::Concatenation {
            axis,
            activation: a,
        } => BuiltinOptions::ConcatenationOptions(Box::new(schema::ConcatenationOptions {
            axis: *axis,
            fused_activation_function: activation(*a),
        })),
        OpKind::Reshape { new_shape } => {
            BuiltinOptions::ReshapeOptions(Box::new(schema::ReshapeOptions {
                new_shape: new_shape.clone(),
            }))
        }
        OpKind::Logistic | OpKind::Pad | OpKind::Quantize | OpKind::Dequantize => return Ok(None),
    }))
}

fn padding(p: Padding) -> schema::Padding {
    match p {
        Padding::Same => schema::Padding::Same,
        Padding::Valid => schema::Padding::Valid,
    }
}

fn activation(a: Activation) -> schema::ActivationFunctionType {
    match a {
        Activation::None => schema::ActivationFunctionType::None,
        Activation::Relu => schema::ActivationFunctionType::Relu,
        Activation::ReluN1To1 => schema::ActivationFunctionType::ReluN1To1,
        Activation::Relu6 => schema::ActivationFunctionType::Relu6,
    }
}
