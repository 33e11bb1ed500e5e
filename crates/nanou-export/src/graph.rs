//! [`StudentExport`] → TFLite [`Graph`]: the SPEC §5 INT8 graph.

use nanou_data::{INPUT_H, INPUT_W};
use nanou_kernels::quant::QuantParams;
use nanou_tflite::build::{int8_activation, int8_const, int32_const};
use nanou_tflite::{
    Activation, Conv2DOptions, DepthwiseConv2DOptions, Graph, Metadata, OpKind, Padding, Pool2DOptions,
    Quantization, ResizeNearestOptions, Tensor,
};
use nanou_train::export::{ExportOp, StudentExport, quantize_bias, quantize_weights};
use nanou_train::quant::qconv_bn::FoldedConv;

use crate::error::{ExportError, Result};
use crate::weight_order::{depthwise_to_1hwc, oihw_to_ohwi};

pub use nanou_tflite::contract::LOGISTIC_OUTPUT;

/// Choices of the emitted graph.
#[derive(Clone, Debug, Default)]
pub struct GraphOptions {
    /// Append a LOGISTIC op (int8 probabilities, scale 1/256, zero point −128) after the logits.
    pub sigmoid: bool,
    /// Model description string.
    pub description: String,
    /// Metadata entries stored in the file.
    pub metadata: Vec<Metadata>,
}

/// The activation flowing between ops while the graph is built.
#[derive(Clone, Copy, Debug)]
struct Flow {
    tensor: usize,
    /// `[h, w, c]`.
    hwc: [usize; 3],
    q: QuantParams,
}

/// Builds the INT8 graph of `student` (batch 1, NHWC, int8 in and out).
pub fn build_graph(student: &StudentExport, opts: &GraphOptions) -> Result<Graph> {
    let mut g = Graph { description: opts.description.clone(), metadata: opts.metadata.clone(), ..Graph::default() };
    let input = student.input;
    let mut flow = Flow { tensor: 0, hwc: [INPUT_H, INPUT_W, 3], q: input };
    flow.tensor = g.push_tensor(activation("input", flow.hwc, input));
    g.inputs = vec![flow.tensor];
    for (i, op) in student.ops.iter().enumerate() {
        flow = match op {
            ExportOp::Conv { name, folded, relu, output, .. } => conv(&mut g, flow, name, folded, *relu, *output)?,
            ExportOp::MaxPool { kernel } => max_pool(&mut g, flow, i, *kernel)?,
            ExportOp::UpsampleNearest { factor } => upsample(&mut g, flow, i, *factor),
        };
    }
    if opts.sigmoid {
        let out = g.push_tensor(activation("probability", flow.hwc, LOGISTIC_OUTPUT));
        g.push_op(OpKind::Logistic, vec![Some(flow.tensor)], vec![out]);
        flow.tensor = out;
    }
    g.outputs = vec![flow.tensor];
    nanou_tflite::validate(&g)?;
    Ok(g)
}

/// A batch-1 NHWC int8 activation.
fn activation(name: &str, [h, w, c]: [usize; 3], q: QuantParams) -> Tensor {
    int8_activation(name, &[1, h, w, c], q.scale, i64::from(q.zero_point))
}

/// Checks a folded layer against the incoming activation; returns (out channels, depthwise).
fn check_conv(name: &str, folded: &FoldedConv, c_in: usize) -> Result<(usize, bool)> {
    let topo = |reason: String| ExportError::Topology { layer: name.to_string(), reason };
    let [o, i, kh, kw] = folded.weight_shape;
    let depthwise = folded.groups > 1;
    if depthwise && !(folded.groups == c_in && o == c_in && i == 1) {
        return Err(topo(format!("depthwise weight {:?} with {} groups on {c_in} channels", folded.weight_shape, folded.groups)));
    }
    if !depthwise && i != c_in {
        return Err(topo(format!("weight {:?} expects {i} input channels, activation has {c_in}", folded.weight_shape)));
    }
    // SAME padding of an odd kernel at stride 1 is symmetric, as burn's padding k/2.
    if kh % 2 == 0 || kw % 2 == 0 {
        return Err(topo(format!("even kernel {kh}×{kw}: SAME padding would differ from the trained padding")));
    }
    if folded.bias.len() != o || folded.weight.len() != o * i * kh * kw {
        return Err(topo(format!("{} weights / {} biases for shape {:?}", folded.weight.len(), folded.bias.len(), folded.weight_shape)));
    }
    if !folded.weight.iter().all(|v| v.is_finite()) {
        return Err(ExportError::NonFinite { layer: name.to_string(), field: "weight" });
    }
    if !folded.bias.iter().all(|v| v.is_finite()) {
        return Err(ExportError::NonFinite { layer: name.to_string(), field: "bias" });
    }
    Ok((o, depthwise))
}

/// Int32 bias with scale `s_in·s_w[c]`, zero point 0; overflow is an error, not a clamp.
fn bias_tensor(name: &str, folded: &FoldedConv, s_in: f32, scales: &[f32]) -> Result<Tensor> {
    let q = quantize_bias(&folded.bias, s_in, scales);
    for ((&b, &s), &v) in folded.bias.iter().zip(scales).zip(&q) {
        if v == i32::MAX || v == i32::MIN {
            return Err(ExportError::BiasOverflow { layer: name.to_string(), value: b, scale: s * s_in });
        }
    }
    let n = q.len();
    let quant = Quantization { scale: scales.iter().map(|&s| s_in * s).collect(), zero_point: vec![0; n], axis: 0 };
    Ok(int32_const(&format!("{name}/bias"), &[n], &q, Some(quant)))
}

fn conv(g: &mut Graph, x: Flow, name: &str, folded: &FoldedConv, relu: bool, out_q: QuantParams) -> Result<Flow> {
    let [h, w, c_in] = x.hwc;
    let (c_out, depthwise) = check_conv(name, folded, c_in)?;
    if !(out_q.scale.is_finite() && out_q.scale > 0.0) {
        return Err(ExportError::NonFinite { layer: name.to_string(), field: "output scale" });
    }
    let [_, _, kh, kw] = folded.weight_shape;
    let (q, scales) = quantize_weights(folded);
    let (data, shape, axis) = if depthwise {
        (depthwise_to_1hwc(&q, folded.weight_shape), vec![1, kh, kw, c_out], 3)
    } else {
        (oihw_to_ohwi(&q, folded.weight_shape), vec![c_out, kh, kw, c_in], 0)
    };
    let quant = Quantization { scale: scales.clone(), zero_point: vec![0; c_out], axis };
    let weight = g.push_tensor(int8_const(&format!("{name}/weight"), &shape, &data, quant));
    let bias_t = bias_tensor(name, folded, x.q.scale, &scales)?;
    let bias = g.push_tensor(bias_t);
    let out = g.push_tensor(activation(name, [h, w, c_out], out_q));
    let activation = if relu { Activation::Relu } else { Activation::None };
    let kind = if depthwise {
        OpKind::DepthwiseConv2D(DepthwiseConv2DOptions::unit_stride(Padding::Same, activation))
    } else {
        OpKind::Conv2D(Conv2DOptions::unit_stride(Padding::Same, activation))
    };
    g.push_op(kind, vec![Some(x.tensor), Some(weight), Some(bias)], vec![out]);
    Ok(Flow { tensor: out, hwc: [h, w, c_out], q: out_q })
}

fn max_pool(g: &mut Graph, x: Flow, index: usize, [kh, kw]: [usize; 2]) -> Result<Flow> {
    let [h, w, c] = x.hwc;
    if kh == 0 || kw == 0 || h % kh != 0 || w % kw != 0 {
        return Err(ExportError::Topology {
            layer: format!("op {index} (MAX_POOL_2D)"),
            reason: format!("{kh}×{kw} pool does not tile {h}×{w}"),
        });
    }
    let hwc = [h / kh, w / kw, c];
    // MAX_POOL keeps its input's quantization.
    let out = g.push_tensor(activation(&format!("pool{index}"), hwc, x.q));
    let kind = OpKind::MaxPool2D(Pool2DOptions::tiling(kh, kw, Activation::None));
    g.push_op(kind, vec![Some(x.tensor)], vec![out]);
    Ok(Flow { tensor: out, hwc, q: x.q })
}

fn upsample(g: &mut Graph, x: Flow, index: usize, [fh, fw]: [usize; 2]) -> Flow {
    let [h, w, c] = x.hwc;
    let hwc = [h * fh, w * fw, c];
    let size = g.push_tensor(int32_const(&format!("resize{index}/size"), &[2], &[hwc[0] as i32, hwc[1] as i32], None));
    let out = g.push_tensor(activation(&format!("resize{index}"), hwc, x.q));
    // Integer factors: half-pixel nearest picks source dst / factor, as burn's nearest did
    // in training; RESIZE keeps its input's quantization.
    let kind = OpKind::ResizeNearestNeighbor(ResizeNearestOptions::HALF_PIXEL);
    g.push_op(kind, vec![Some(x.tensor), Some(size)], vec![out]);
    Flow { tensor: out, hwc, q: x.q }
}
