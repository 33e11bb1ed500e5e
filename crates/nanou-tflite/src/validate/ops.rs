//! Per-operator rules: arity, element types, quantization and output shapes, following what
//! TFLite's int8 kernels (`Prepare` functions) require.

use nanou_kernels::shape::output_size;

use super::shape::broadcast;
use super::site::OpSite;
use crate::error::ValidateError;
use crate::{DType, OpKind, Padding};

/// LOGISTIC and SOFTMAX int8 outputs are fixed by TFLite to scale 1/256, zero point −128.
const PROBABILITY_SCALE: f32 = 1.0 / 256.0;
const PROBABILITY_ZERO_POINT: i64 = -128;

/// TFLite's tolerance between a bias scale and input scale × weight scale
/// (`GetQuantizedConvolutionMultipler`'s check, relative 1e-6 here).
const BIAS_SCALE_TOLERANCE: f64 = 1e-6;

/// Checks one operator.
pub(super) fn check_operator(site: &OpSite<'_>) -> Result<(), ValidateError> {
    match &site.op.kind {
        OpKind::Conv2D(o) => conv_like(
            site,
            Conv {
                axis: 0,
                stride: (o.stride_h, o.stride_w),
                dilation: (o.dilation_h, o.dilation_w),
                padding: o.padding,
                depthwise: false,
            },
        ),
        OpKind::DepthwiseConv2D(o) => conv_like(
            site,
            Conv {
                axis: 3,
                stride: (o.stride_h, o.stride_w),
                dilation: (o.dilation_h, o.dilation_w),
                padding: o.padding,
                depthwise: true,
            },
        ),
        OpKind::MaxPool2D(o) | OpKind::AveragePool2D(o) => pool(
            site,
            (o.filter_h, o.filter_w),
            (o.stride_h, o.stride_w),
            o.padding,
        ),
        OpKind::ResizeNearestNeighbor(_) => resize_nearest(site),
        OpKind::Logistic => probability_output(site, 1..=1),
        OpKind::Softmax { beta } => {
            if !(beta.is_finite() && *beta > 0.0) {
                return Err(site.op_error(format!("beta {beta} must be finite and positive")));
            }
            probability_output(site, 1..=1)
        }
        OpKind::FullyConnected { .. } => fully_connected(site),
        OpKind::Add { .. } => add(site),
        OpKind::Concatenation { axis, .. } => concatenation(site, *axis),
        OpKind::Reshape { .. } => reshape(site),
        OpKind::Pad => pad(site),
        OpKind::Quantize | OpKind::Dequantize => {
            // Under LiteRT int8 → int8 requantization only: a float side means a float model.
            site.arity(1..=1, 1)?;
            for t in [site.input(0)?, site.output(0)] {
                if site.litert() || site.tensor(t).dtype != DType::Float32 {
                    site.activation(t)?;
                }
            }
            Ok(())
        }
    }
}

/// Geometry and filter layout of CONV_2D / DEPTHWISE_CONV_2D.
struct Conv {
    /// Per-channel quantization axis of the filter (TFLite: 0 for conv, 3 for depthwise).
    axis: usize,
    stride: (usize, usize),
    dilation: (usize, usize),
    padding: Padding,
    depthwise: bool,
}

/// CONV_2D: input [N,H,W,C], filter [O,KH,KW,C], bias [O], output [N,OH,OW,O].
/// DEPTHWISE_CONV_2D: filter [1,KH,KW,O] with O a multiple of C, bias [O].
fn conv_like(site: &OpSite<'_>, conv: Conv) -> Result<(), ValidateError> {
    site.arity(2..=3, 1)?;
    let (input, filter, output) = (site.input(0)?, site.input(1)?, site.output(0));
    let in_q = site.activation(input)?;
    site.activation(output)?;
    let in_shape = site.shape(input, 4, "input")?;
    let f_shape = site.shape(filter, 4, "filter")?;
    site.shape(output, 4, "output")?;
    let out_channels = if conv.depthwise {
        f_shape[3]
    } else {
        f_shape[0]
    };
    if conv.depthwise {
        if f_shape[0] != 1 {
            return Err(site.tensor_error(
                filter,
                format!("filter shape {f_shape:?} must start with 1"),
            ));
        }
        // TFLite derives the depth multiplier from the shapes and ignores the option.
        if in_shape[3] == 0 || out_channels % in_shape[3] != 0 {
            return Err(site.tensor_error(
                filter,
                format!(
                    "{out_channels} filter channels are not a multiple of the {} input channels",
                    in_shape[3]
                ),
            ));
        }
    } else if f_shape[3] != in_shape[3] {
        return Err(site.tensor_error(
            filter,
            format!(
                "filter has {} input channels, input has {}",
                f_shape[3], in_shape[3]
            ),
        ));
    }
    let w_scales = weights(site, filter, conv.axis, out_channels)?;
    // LiteRT's int8 CONV_2D demands a bias (conv.cc `has_bias`); both ops reject a listed but
    // omitted (-1) bias ("Tensor at index 2 was optional but was expected"). Measured with
    // ai-edge-litert 2.3.0 BUILTIN_REF.
    let bias_required = site.litert() && (!conv.depthwise || site.op.inputs.len() == 3);
    match site.optional_input(2) {
        Some(bias) => check_bias(site, bias, out_channels, in_q.scale[0], &w_scales)?,
        None if bias_required => {
            return Err(site.op_error(if conv.depthwise {
                "input 2 (bias) is listed as omitted (-1); LiteRT rejects that: give a zero bias or list only 2 inputs"
            } else {
                "int8 CONV_2D needs a bias input (LiteRT rejects it without one): give a zero bias"
            }));
        }
        None => {}
    }
    let expected = [
        in_shape[0],
        window(
            site,
            output,
            in_shape[1],
            f_shape[1],
            conv.stride.0,
            conv.dilation.0,
            conv.padding,
        )?,
        window(
            site,
            output,
            in_shape[2],
            f_shape[2],
            conv.stride.1,
            conv.dilation.1,
            conv.padding,
        )?,
        out_channels,
    ];
    site.expect_shape(output, &expected)
}

/// Constant int8 weights, symmetric (zero points 0), per-tensor or per-channel along `axis`
/// with one scale per output channel. Returns the scale of each output channel.
fn weights(
    site: &OpSite<'_>,
    t: usize,
    axis: usize,
    channels: usize,
) -> Result<Vec<f32>, ValidateError> {
    site.dtype(t, DType::Int8, "filter")?;
    site.constant(t, "filter")?;
    let q = site.quantized(t)?;
    if q.zero_point.iter().any(|&z| z != 0) {
        return Err(site.tensor_error(t, "int8 weights must be symmetric (all zero points 0)"));
    }
    if q.is_per_tensor() {
        return Ok(vec![q.scale[0]; channels]);
    }
    if q.axis != axis {
        return Err(site.tensor_error(
            t,
            format!(
                "per-channel quantization along dimension {}, {} needs dimension {axis}",
                q.axis,
                site.name()
            ),
        ));
    }
    if q.scale.len() != channels {
        return Err(site.tensor_error(
            t,
            format!("{} scales for {channels} output channels", q.scale.len()),
        ));
    }
    Ok(q.scale.clone())
}

/// int32 constant bias [O]; under LiteRT with zero point 0 and scale input_scale ×
/// weight_scale[c] (the engine adds the integers as they are).
fn check_bias(
    site: &OpSite<'_>,
    bias: usize,
    channels: usize,
    input_scale: f32,
    weight_scales: &[f32],
) -> Result<(), ValidateError> {
    site.dtype(bias, DType::Int32, "bias")?;
    site.constant(bias, "bias")?;
    site.expect_shape(bias, &[channels])?;
    if !site.litert() {
        return Ok(());
    }
    let q = site.quantized(bias)?;
    if q.zero_point.iter().any(|&z| z != 0) {
        return Err(site.tensor_error(bias, "bias zero point must be 0"));
    }
    for (c, &w) in weight_scales.iter().enumerate() {
        let b = if q.is_per_tensor() {
            q.scale[0]
        } else {
            *q.scale.get(c).unwrap_or(&f32::NAN)
        };
        let expected = f64::from(input_scale) * f64::from(w);
        let b = f64::from(b);
        // Written so that a NaN scale fails too.
        let close = (expected - b).abs() <= BIAS_SCALE_TOLERANCE * expected.min(b);
        if !close {
            return Err(site.tensor_error(
                bias,
                format!(
                    "channel {c} scale {b:e}, expected input scale × weight scale = {expected:e}"
                ),
            ));
        }
    }
    Ok(())
}

fn window(
    site: &OpSite<'_>,
    output: usize,
    input: usize,
    kernel: usize,
    stride: usize,
    dilation: usize,
    padding: Padding,
) -> Result<usize, ValidateError> {
    if stride == 0 || dilation == 0 {
        return Err(site.op_error(format!(
            "stride {stride} and dilation {dilation} must be positive"
        )));
    }
    output_size(padding.into(), input, kernel, stride, dilation).ok_or_else(|| {
        site.tensor_error(output, format!(
            "a {kernel}-wide window (dilation {dilation}) does not fit the {input}-wide input with VALID padding"
        ))
    })
}

/// MAX_POOL_2D / AVERAGE_POOL_2D: [N,H,W,C] → [N,OH,OW,C], quantization unchanged.
fn pool(
    site: &OpSite<'_>,
    filter: (usize, usize),
    stride: (usize, usize),
    padding: Padding,
) -> Result<(), ValidateError> {
    site.arity(1..=1, 1)?;
    let (input, output) = (site.input(0)?, site.output(0));
    site.same_quant(input, output)?;
    let s = site.shape(input, 4, "input")?;
    let expected = [
        s[0],
        window(site, output, s[1], filter.0, stride.0, 1, padding)?,
        window(site, output, s[2], filter.1, stride.1, 1, padding)?,
        s[3],
    ];
    site.expect_shape(output, &expected)
}

/// RESIZE_NEAREST_NEIGHBOR: input [N,H,W,C], constant int32 size [2] → [N,size0,size1,C].
fn resize_nearest(site: &OpSite<'_>) -> Result<(), ValidateError> {
    site.arity(2..=2, 1)?;
    let (input, size, output) = (site.input(0)?, site.input(1)?, site.output(0));
    site.same_quant(input, output)?;
    let s = site.shape(input, 4, "input")?;
    site.dtype(size, DType::Int32, "size")?;
    site.constant(size, "size")?;
    let hw = site.tensor(size).data_as_i32().unwrap_or_default();
    let [h, w] = hw[..] else {
        return Err(site.tensor_error(size, format!("size has {} values, expected 2", hw.len())));
    };
    let (Ok(h), Ok(w)) = (usize::try_from(h), usize::try_from(w)) else {
        return Err(site.tensor_error(size, format!("size [{h}, {w}] is negative")));
    };
    site.expect_shape(output, &[s[0], h, w, s[3]])
}

/// LOGISTIC / SOFTMAX: same shape; under LiteRT output scale 1/256 and zero point −128.
fn probability_output(
    site: &OpSite<'_>,
    inputs: std::ops::RangeInclusive<usize>,
) -> Result<(), ValidateError> {
    site.arity(inputs, 1)?;
    let (input, output) = (site.input(0)?, site.output(0));
    site.activation(input)?;
    let q = site.activation(output)?;
    if site.litert() && (q.scale[0] != PROBABILITY_SCALE || q.zero_point[0] != PROBABILITY_ZERO_POINT) {
        return Err(site.tensor_error(
            output,
            format!(
                "int8 output must have scale 1/256 and zero point -128, has {} and {}",
                q.scale[0], q.zero_point[0]
            ),
        ));
    }
    site.expect_shape(output, &site.tensor(input).shape)
}

/// FULLY_CONNECTED: weights [O, I] (per-channel axis 0), optional bias [O]; the input is
/// flattened to rows of I; output [rows, O] (or the input's leading dims with keep_num_dims).
fn fully_connected(site: &OpSite<'_>) -> Result<(), ValidateError> {
    site.arity(2..=3, 1)?;
    let (input, filter, output) = (site.input(0)?, site.input(1)?, site.output(0));
    let in_q = site.activation(input)?;
    site.activation(output)?;
    let f = site.shape(filter, 2, "weights")?;
    let (channels, depth) = (f[0], f[1]);
    let w_scales = weights(site, filter, 0, channels)?;
    if let Some(bias) = site.optional_input(2) {
        check_bias(site, bias, channels, in_q.scale[0], &w_scales)?;
    }
    let elements = site.tensor(input).len();
    if depth == 0 || !elements.is_multiple_of(depth) {
        return Err(site.tensor_error(
            input,
            format!("{elements} elements do not split into rows of {depth}"),
        ));
    }
    let out = &site.tensor(output).shape;
    if out.last() != Some(&channels)
        || site.tensor(output).len() != (elements / depth).saturating_mul(channels)
    {
        return Err(site.tensor_error(
            output,
            format!(
                "shape {out:?}, expected {} rows of {channels}",
                elements / depth
            ),
        ));
    }
    Ok(())
}

/// ADD: two int8 operands whose shapes broadcast to the output's.
fn add(site: &OpSite<'_>) -> Result<(), ValidateError> {
    site.arity(2..=2, 1)?;
    let (a, b, output) = (site.input(0)?, site.input(1)?, site.output(0));
    site.activation(a)?;
    site.activation(b)?;
    site.activation(output)?;
    let (sa, sb) = (&site.tensor(a).shape, &site.tensor(b).shape);
    let expected = broadcast(sa, sb)
        .ok_or_else(|| site.op_error(format!("input shapes {sa:?} and {sb:?} do not broadcast")))?;
    site.expect_shape(output, &expected)
}

/// CONCATENATION: inputs of one rank, equal except along `axis` (negative counts from the
/// end), output the sum along it. Quantization may differ (TFLite requantizes).
fn concatenation(site: &OpSite<'_>, axis: i32) -> Result<(), ValidateError> {
    if site.op.inputs.is_empty() || site.op.outputs.len() != 1 {
        return Err(site.op_error(format!(
            "has {} inputs and {} outputs, expected at least 1 and 1",
            site.op.inputs.len(),
            site.op.outputs.len()
        )));
    }
    let output = site.output(0);
    site.activation(output)?;
    let out_shape = &site.tensor(output).shape;
    let rank = out_shape.len() as i64;
    let a = if axis < 0 {
        i64::from(axis) + rank
    } else {
        i64::from(axis)
    };
    if !(0..rank).contains(&a) {
        return Err(site.op_error(format!("axis {axis} outside rank {rank}")));
    }
    let a = a as usize;
    let mut expected = out_shape.clone();
    expected[a] = 0;
    for j in 0..site.op.inputs.len() {
        let t = site.input(j)?;
        site.activation(t)?;
        let s = site.shape(t, out_shape.len(), "input")?;
        for (d, (&x, &y)) in s.iter().zip(out_shape).enumerate() {
            if d != a && x != y {
                return Err(site.tensor_error(
                    t,
                    format!("shape {s:?} differs from output {out_shape:?} outside axis {a}"),
                ));
            }
        }
        expected[a] += s[a];
    }
    site.expect_shape(output, &expected)
}

/// RESHAPE: same element count, quantization unchanged.
fn reshape(site: &OpSite<'_>) -> Result<(), ValidateError> {
    site.arity(1..=2, 1)?;
    let (input, output) = (site.input(0)?, site.output(0));
    site.same_quant(input, output)?;
    let (n_in, n_out) = (site.tensor(input).len(), site.tensor(output).len());
    if n_in != n_out {
        return Err(site.tensor_error(output, format!("{n_out} elements, input has {n_in}")));
    }
    Ok(())
}

/// PAD: constant int32 paddings [rank, 2] of non-negative values; output = input + pads.
fn pad(site: &OpSite<'_>) -> Result<(), ValidateError> {
    site.arity(2..=2, 1)?;
    let (input, pads, output) = (site.input(0)?, site.input(1)?, site.output(0));
    site.same_quant(input, output)?;
    let s = &site.tensor(input).shape;
    site.dtype(pads, DType::Int32, "paddings")?;
    site.constant(pads, "paddings")?;
    site.expect_shape(pads, &[s.len(), 2])?;
    let values = site.tensor(pads).data_as_i32().unwrap_or_default();
    let mut expected = Vec::with_capacity(s.len());
    for (d, &n) in s.iter().enumerate() {
        let (Some(&before), Some(&after)) = (values.get(2 * d), values.get(2 * d + 1)) else {
            return Err(site.tensor_error(pads, "paddings data does not match its shape"));
        };
        let (Ok(b), Ok(a)) = (usize::try_from(before), usize::try_from(after)) else {
            return Err(site.tensor_error(
                pads,
                format!("negative padding ({before}, {after}) on dimension {d}"),
            ));
        };
        expected.push(n.saturating_add(b).saturating_add(a));
    }
    site.expect_shape(output, &expected)
}
