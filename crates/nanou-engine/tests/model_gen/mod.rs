//! Seeded generator of small INT8 TFLite graphs over the IR, written with `nanou_tflite::write`:
//! one-op models across each op's option space, and small multi-op DAGs with skips.
#![allow(dead_code)]

use nanou_tflite::{
    Activation, Conv2DOptions, DType, DepthwiseConv2DOptions, Graph, OpKind, Operator, Padding,
    Pool2DOptions, Quantization, ResizeNearestOptions, Tensor,
};

use crate::oracle_harness::Rng;

/// Quantization of an int8 activation.
#[derive(Clone, Copy, Debug)]
pub struct Q {
    pub scale: f32,
    pub zp: i64,
}

/// Graph under construction plus a description for failure messages.
pub struct Builder {
    pub g: Graph,
    pub desc: Vec<String>,
}

/// An activation handle: tensor index, shape, quantization.
#[derive(Clone, Debug)]
pub struct Act {
    pub t: usize,
    pub shape: Vec<usize>,
    pub q: Q,
}

const ACTIVATIONS: [Activation; 4] = [
    Activation::None,
    Activation::Relu,
    Activation::ReluN1To1,
    Activation::Relu6,
];

impl Builder {
    pub fn new() -> Self {
        Builder {
            g: Graph::default(),
            desc: Vec::new(),
        }
    }

    fn push(&mut self, t: Tensor) -> usize {
        self.g.tensors.push(t);
        self.g.tensors.len() - 1
    }

    /// A new int8 activation tensor.
    pub fn act(&mut self, shape: &[usize], q: Q) -> Act {
        let name = format!("t{}", self.g.tensors.len());
        let t = self.push(Tensor {
            name,
            shape: shape.to_vec(),
            dtype: DType::Int8,
            quant: Some(Quantization::per_tensor(q.scale, q.zp)),
            data: None,
        });
        Act {
            t,
            shape: shape.to_vec(),
            q,
        }
    }

    /// An int8 constant with (per-channel) quantization.
    pub fn const_i8(
        &mut self,
        shape: &[usize],
        data: &[i8],
        scales: Vec<f32>,
        axis: usize,
    ) -> usize {
        let n = scales.len();
        let name = format!("w{}", self.g.tensors.len());
        self.push(Tensor {
            name,
            shape: shape.to_vec(),
            dtype: DType::Int8,
            quant: Some(Quantization {
                scale: scales,
                zero_point: vec![0; n],
                axis,
            }),
            data: Some(data.iter().map(|&v| v as u8).collect()),
        })
    }

    /// An int32 constant, optionally quantized.
    pub fn const_i32(
        &mut self,
        shape: &[usize],
        data: &[i32],
        quant: Option<Quantization>,
    ) -> usize {
        let name = format!("c{}", self.g.tensors.len());
        self.push(Tensor {
            name,
            shape: shape.to_vec(),
            dtype: DType::Int32,
            quant,
            data: Some(data.iter().flat_map(|v| v.to_le_bytes()).collect()),
        })
    }

    pub fn op(&mut self, kind: OpKind, inputs: Vec<Option<usize>>, outputs: Vec<usize>) {
        self.g.operators.push(Operator {
            kind,
            inputs,
            outputs,
        });
    }

    /// Finishes with one input and one output.
    pub fn finish(mut self, input: usize, output: usize) -> (Graph, String) {
        self.g.inputs = vec![input];
        self.g.outputs = vec![output];
        (self.g, self.desc.join(" → "))
    }
}

/// A random activation quantization: scale log-uniform, zero point across the int8 range.
pub fn rand_q(rng: &mut Rng) -> Q {
    Q {
        scale: rng.log_uniform(1e-3, 1.0) as f32,
        zp: rng.range(-128, 127),
    }
}

fn rand_act_fn(rng: &mut Rng) -> Activation {
    rng.pick(&ACTIVATIONS)
}

fn rand_padding(rng: &mut Rng) -> Padding {
    if rng.range(0, 1) == 0 {
        Padding::Same
    } else {
        Padding::Valid
    }
}

/// TFLite's output size of a window (the kernels' rule); 0 where a VALID window does not fit.
fn out_size(p: Padding, input: usize, k: usize, s: usize, d: usize) -> usize {
    nanou_kernels::shape::output_size(p.into(), input, k, s, d).unwrap_or(0)
}

/// Per-channel weight scales: a per-case base in [1e-5, 10], spread ×[1/4, 4] per channel.
fn weight_scales(rng: &mut Rng, n: usize, per_channel: bool) -> (Vec<f32>, f64) {
    let base = rng.log_uniform(1e-5, 10.0);
    let s: Vec<f32> = if per_channel {
        (0..n)
            .map(|_| (base * rng.log_uniform(0.25, 4.0)) as f32)
            .collect()
    } else {
        vec![base as f32]
    };
    (s, base)
}

/// Output quantization that keeps a typical accumulator of `taps` products inside the int8
/// range most of the time (so outputs are neither all saturated nor all zero).
fn conv_out_q(rng: &mut Rng, s_in: f32, s_w: f64, taps: usize) -> Q {
    let typical = (taps as f64).sqrt() * s_in as f64 * s_w * 74.0 * 74.0 / 40.0;
    Q {
        scale: (typical * rng.log_uniform(0.2, 5.0)) as f32,
        zp: rng.range(-128, 127),
    }
}

/// An int32 bias (a quarter of the cases all zero). Always present: LiteRT 2.3 rejects int8
/// conv/depthwise without bias and TFLM crashes on them.
fn bias(
    b: &mut Builder,
    rng: &mut Rng,
    s_in: f32,
    scales: &[f32],
    n: usize,
    taps: usize,
) -> Option<usize> {
    let lim = if rng.range(0, 3) == 0 {
        0
    } else {
        (3000.0 * (taps as f64).sqrt()) as i64
    };
    let data: Vec<i32> = (0..n).map(|_| rng.range(-lim, lim) as i32).collect();
    let bs: Vec<f32> = (0..n)
        .map(|c| s_in * scales[if scales.len() == 1 { 0 } else { c }])
        .collect();
    let q = Quantization {
        scale: bs,
        zero_point: vec![0; n],
        axis: 0,
    };
    Some(b.const_i32(&[n], &data, Some(q)))
}

/// CONV_2D on `x`; returns its output.
pub fn conv(b: &mut Builder, rng: &mut Rng, x: &Act) -> Act {
    let [_, h, w, ic] = x.shape[..] else {
        unreachable!()
    };
    let oc = rng.range(1, 8) as usize;
    let (kh, kw) = (rng.range(1, 5) as usize, rng.range(1, 5) as usize);
    let (sh, sw) = (rng.range(1, 3) as usize, rng.range(1, 3) as usize);
    let (dh, dw) = if rng.range(0, 3) == 0 {
        (rng.range(1, 3) as usize, rng.range(1, 3) as usize)
    } else {
        (1, 1)
    };
    let mut padding = rand_padding(rng);
    if out_size(padding, h, kh, sh, dh) == 0 || out_size(padding, w, kw, sw, dw) == 0 {
        padding = Padding::Same;
    }
    let per_channel = rng.range(0, 4) != 0;
    let (scales, base) = weight_scales(rng, oc, per_channel);
    let taps = kh * kw * ic;
    let wt = b.const_i8(&[oc, kh, kw, ic], &rng.i8s(oc * taps), scales.clone(), 0);
    let bias = bias(b, rng, x.q.scale, &scales, oc, taps);
    let q = conv_out_q(rng, x.q.scale, base, taps);
    let y = b.act(
        &[
            1,
            out_size(padding, h, kh, sh, dh),
            out_size(padding, w, kw, sw, dw),
            oc,
        ],
        q,
    );
    let activation = rand_act_fn(rng);
    let o = Conv2DOptions {
        padding,
        stride_h: sh,
        stride_w: sw,
        dilation_h: dh,
        dilation_w: dw,
        activation,
    };
    b.desc.push(format!("CONV_2D {:?}→{:?} k{kh}x{kw} s{sh}x{sw} d{dh}x{dw} {padding:?} {activation:?} bias={} pc={per_channel}", x.shape, y.shape, bias.is_some()));
    b.op(
        OpKind::Conv2D(o),
        vec![Some(x.t), Some(wt), bias],
        vec![y.t],
    );
    y
}

/// DEPTHWISE_CONV_2D on `x`.
pub fn depthwise(b: &mut Builder, rng: &mut Rng, x: &Act, out_q: Option<Q>) -> Act {
    let [_, h, w, ic] = x.shape[..] else {
        unreachable!()
    };
    let m = if out_q.is_some() {
        1
    } else {
        rng.pick(&[1, 1, 2, 3])
    };
    let oc = ic * m;
    let (kh, kw) = (rng.range(1, 5) as usize, rng.range(1, 5) as usize);
    let (sh, sw) = if out_q.is_some() {
        (1, 1)
    } else {
        (rng.range(1, 3) as usize, rng.range(1, 3) as usize)
    };
    let (dh, dw) = if rng.range(0, 3) == 0 {
        (rng.range(1, 3) as usize, rng.range(1, 3) as usize)
    } else {
        (1, 1)
    };
    let mut padding = if out_q.is_some() {
        Padding::Same
    } else {
        rand_padding(rng)
    };
    if out_size(padding, h, kh, sh, dh) == 0 || out_size(padding, w, kw, sw, dw) == 0 {
        padding = Padding::Same;
    }
    let per_channel = rng.range(0, 4) != 0;
    let (scales, base) = weight_scales(rng, oc, per_channel);
    let taps = kh * kw;
    let wt = b.const_i8(&[1, kh, kw, oc], &rng.i8s(taps * oc), scales.clone(), 3);
    let bias = bias(b, rng, x.q.scale, &scales, oc, taps);
    let q = out_q.unwrap_or_else(|| conv_out_q(rng, x.q.scale, base, taps));
    let y = b.act(
        &[
            1,
            out_size(padding, h, kh, sh, dh),
            out_size(padding, w, kw, sw, dw),
            oc,
        ],
        q,
    );
    let activation = rand_act_fn(rng);
    let o = DepthwiseConv2DOptions {
        padding,
        stride_h: sh,
        stride_w: sw,
        dilation_h: dh,
        dilation_w: dw,
        depth_multiplier: m,
        activation,
    };
    b.desc.push(format!("DEPTHWISE {:?}→{:?} k{kh}x{kw} s{sh}x{sw} d{dh}x{dw} m{m} {padding:?} {activation:?} bias={} pc={per_channel}", x.shape, y.shape, bias.is_some()));
    b.op(
        OpKind::DepthwiseConv2D(o),
        vec![Some(x.t), Some(wt), bias],
        vec![y.t],
    );
    y
}

/// MAX_POOL_2D or AVERAGE_POOL_2D on `x` (output keeps the input quantization).
pub fn pool(b: &mut Builder, rng: &mut Rng, x: &Act, max: bool) -> Act {
    let [_, h, w, c] = x.shape[..] else {
        unreachable!()
    };
    let (fh, fw) = (rng.range(1, 4) as usize, rng.range(1, 4) as usize);
    let (sh, sw) = (rng.range(1, 3) as usize, rng.range(1, 3) as usize);
    let mut padding = rand_padding(rng);
    if out_size(padding, h, fh, sh, 1) == 0 || out_size(padding, w, fw, sw, 1) == 0 {
        padding = Padding::Same;
    }
    let y = b.act(
        &[
            1,
            out_size(padding, h, fh, sh, 1),
            out_size(padding, w, fw, sw, 1),
            c,
        ],
        x.q,
    );
    let activation = rand_act_fn(rng);
    let o = Pool2DOptions {
        padding,
        stride_h: sh,
        stride_w: sw,
        filter_h: fh,
        filter_w: fw,
        activation,
    };
    b.desc.push(format!(
        "{} {:?}→{:?} f{fh}x{fw} s{sh}x{sw} {padding:?} {activation:?}",
        if max { "MAX_POOL" } else { "AVG_POOL" },
        x.shape,
        y.shape
    ));
    b.op(
        if max {
            OpKind::MaxPool2D(o)
        } else {
            OpKind::AveragePool2D(o)
        },
        vec![Some(x.t)],
        vec![y.t],
    );
    y
}

/// RESIZE_NEAREST_NEIGHBOR to a random (integer or non-integer) scale.
pub fn resize(b: &mut Builder, rng: &mut Rng, x: &Act) -> Act {
    let [_, h, w, c] = x.shape[..] else {
        unreachable!()
    };
    let (oh, ow) = if rng.range(0, 1) == 0 {
        (h * rng.range(1, 3) as usize, w * rng.range(1, 3) as usize)
    } else {
        (
            rng.range(1, 2 * h as i64 + 3) as usize,
            rng.range(1, 2 * w as i64 + 3) as usize,
        )
    };
    let (ac, hp) = match rng.range(0, 2) {
        0 => (false, false),
        1 => (true, false),
        _ => (false, true),
    };
    let size = b.const_i32(&[2], &[oh as i32, ow as i32], None);
    let y = b.act(&[1, oh, ow, c], x.q);
    b.desc.push(format!(
        "RESIZE_NEAREST {:?}→{:?} align_corners={ac} half_pixel={hp}",
        x.shape, y.shape
    ));
    b.op(
        OpKind::ResizeNearestNeighbor(ResizeNearestOptions {
            align_corners: ac,
            half_pixel_centers: hp,
        }),
        vec![Some(x.t), Some(size)],
        vec![y.t],
    );
    y
}

/// ADD of `x` and `other` (same shape or broadcastable), random output quantization.
pub fn add(b: &mut Builder, rng: &mut Rng, x: &Act, other: &Act) -> Act {
    let shape: Vec<usize> = x
        .shape
        .iter()
        .zip(&other.shape)
        .map(|(&a, &c)| a.max(c))
        .collect();
    let q = Q {
        scale: (x.q.scale.max(other.q.scale) as f64 * rng.log_uniform(0.5, 3.0)) as f32,
        zp: rng.range(-128, 127),
    };
    let y = b.act(&shape, q);
    let activation = rand_act_fn(rng);
    b.desc.push(format!(
        "ADD {:?}+{:?} {activation:?}",
        x.shape, other.shape
    ));
    b.op(
        OpKind::Add { activation },
        vec![Some(x.t), Some(other.t)],
        vec![y.t],
    );
    y
}

/// CONCATENATION of activations sharing one quantization.
pub fn concat(b: &mut Builder, xs: &[&Act], axis: usize) -> Act {
    let mut shape = xs[0].shape.clone();
    shape[axis] = xs.iter().map(|a| a.shape[axis]).sum();
    let y = b.act(&shape, xs[0].q);
    b.desc
        .push(format!("CONCAT axis {axis} of {} → {shape:?}", xs.len()));
    b.op(
        OpKind::Concatenation {
            axis: axis as i32,
            activation: Activation::None,
        },
        xs.iter().map(|a| Some(a.t)).collect(),
        vec![y.t],
    );
    y
}

/// PAD with random amounts on H, W, C.
pub fn pad(b: &mut Builder, rng: &mut Rng, x: &Act) -> Act {
    let p: Vec<i32> = (0..8)
        .map(|i| if i < 2 { 0 } else { rng.range(0, 3) as i32 })
        .collect();
    let pads = b.const_i32(&[4, 2], &p, None);
    let shape: Vec<usize> = (0..4)
        .map(|d| x.shape[d] + (p[2 * d] + p[2 * d + 1]) as usize)
        .collect();
    let y = b.act(&shape, x.q);
    b.desc.push(format!("PAD {:?} by {p:?}", x.shape));
    b.op(OpKind::Pad, vec![Some(x.t), Some(pads)], vec![y.t]);
    y
}

/// QUANTIZE int8 → int8 (requantization).
pub fn requantize(b: &mut Builder, rng: &mut Rng, x: &Act) -> Act {
    let q = Q {
        scale: (x.q.scale as f64 * rng.log_uniform(0.1, 10.0)) as f32,
        zp: rng.range(-128, 127),
    };
    let y = b.act(&x.shape, q);
    b.desc.push(format!("QUANTIZE int8→int8 {:?}→{:?}", x.q, q));
    b.op(OpKind::Quantize, vec![Some(x.t)], vec![y.t]);
    y
}

/// RESHAPE `x` to a flat [1, n] tensor.
pub fn flatten(b: &mut Builder, x: &Act) -> Act {
    let n: usize = x.shape.iter().product();
    let shape = b.const_i32(&[2], &[1, n as i32], None);
    let y = b.act(&[1, n], x.q);
    b.desc.push(format!("RESHAPE {:?}→[1, {n}]", x.shape));
    b.op(
        OpKind::Reshape {
            new_shape: Some(vec![1, n as i32]),
        },
        vec![Some(x.t), Some(shape)],
        vec![y.t],
    );
    y
}

/// FULLY_CONNECTED over the last dim of a 2-D `x`.
pub fn fully_connected(b: &mut Builder, rng: &mut Rng, x: &Act) -> Act {
    let [rows, k] = x.shape[..] else {
        unreachable!()
    };
    let n = rng.range(1, 16) as usize;
    let (scales, base) = weight_scales(rng, n, false);
    let wt = b.const_i8(&[n, k], &rng.i8s(n * k), scales.clone(), 0);
    let bias = bias(b, rng, x.q.scale, &scales, n, k);
    let q = conv_out_q(rng, x.q.scale, base, k);
    let y = b.act(&[rows, n], q);
    let activation = rand_act_fn(rng);
    b.desc.push(format!(
        "FULLY_CONNECTED [{rows}, {k}]→[{rows}, {n}] {activation:?} bias={}",
        bias.is_some()
    ));
    b.op(
        OpKind::FullyConnected {
            activation,
            keep_num_dims: false,
        },
        vec![Some(x.t), Some(wt), bias],
        vec![y.t],
    );
    y
}

/// A random NHWC input activation.
pub fn input(b: &mut Builder, rng: &mut Rng, max_hw: i64, max_c: i64) -> Act {
    let shape = [
        1,
        rng.range(1, max_hw) as usize,
        rng.range(1, max_hw) as usize,
        rng.range(1, max_c) as usize,
    ];
    let q = rand_q(rng);
    b.act(&shape, q)
}

/// LOGISTIC (output fixed by TFLite at scale 1/256, zero point -128).
pub fn logistic(b: &mut Builder, x: &Act) -> Act {
    let y = b.act(
        &x.shape,
        Q {
            scale: 1.0 / 256.0,
            zp: -128,
        },
    );
    b.desc.push(format!("LOGISTIC {:?} {:?}", x.shape, x.q));
    b.op(OpKind::Logistic, vec![Some(x.t)], vec![y.t]);
    y
}

/// SOFTMAX over the innermost axis.
pub fn softmax(b: &mut Builder, rng: &mut Rng, x: &Act) -> Act {
    let beta = rng.pick(&[0.5f32, 1.0, 2.0]);
    let y = b.act(
        &x.shape,
        Q {
            scale: 1.0 / 256.0,
            zp: -128,
        },
    );
    b.desc
        .push(format!("SOFTMAX {:?} beta {beta} {:?}", x.shape, x.q));
    b.op(OpKind::Softmax { beta }, vec![Some(x.t)], vec![y.t]);
    y
}
