//! Seeded INT8 graphs with random weights, built on the IR (write them with
//! `nanou_tflite::write`): the Nano-U topology at any resolution (for the resolution-scaling
//! measurements) and random streamable chains (for the compile-time engine's row-pipeline
//! tests). Weights and quantization are random but plausible: output scales follow the
//! accumulator's typical spread, so activations are neither all saturated nor all zero.

use nanou_kernels::shape::output_size;
use nanou_tflite::{
    Activation, Conv2DOptions, DType, DepthwiseConv2DOptions, Graph, OpKind, Operator, Padding,
    Pool2DOptions, Quantization, ResizeNearestOptions, Tensor,
};

/// xorshift32: deterministic across platforms, no dependency.
#[derive(Clone, Debug)]
pub struct Rng(u32);

impl Rng {
    /// A generator; seed 0 is mapped to 1 (xorshift's fixed point).
    pub fn new(seed: u32) -> Self {
        Self(seed.max(1))
    }

    fn next(&mut self) -> u32 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 17;
        self.0 ^= self.0 << 5;
        self.0
    }

    /// Uniform in `lo..=hi`.
    fn range(&mut self, lo: usize, hi: usize) -> usize {
        lo + self.next() as usize % (hi - lo + 1)
    }

    /// Uniform in `[lo, hi)` on a log scale.
    fn log_uniform(&mut self, lo: f32, hi: f32) -> f32 {
        let t = (self.next() >> 8) as f32 / (1u32 << 24) as f32;
        lo * (hi / lo).powf(t)
    }
}

/// An activation handle while building.
#[derive(Clone, Copy, Debug)]
struct Act {
    t: usize,
    h: usize,
    w: usize,
    c: usize,
    scale: f32,
    zp: i64,
}

/// A graph under construction.
struct Builder {
    g: Graph,
    rng: Rng,
}

impl Builder {
    fn tensor(&mut self, t: Tensor) -> usize {
        self.g.tensors.push(t);
        self.g.tensors.len() - 1
    }

    fn act(&mut self, h: usize, w: usize, c: usize, scale: f32, zp: i64) -> Act {
        let name = format!("t{}", self.g.tensors.len());
        let t = self.tensor(Tensor { name, shape: vec![1, h, w, c], dtype: DType::Int8, quant: Some(Quantization::per_tensor(scale, zp)), data: None });
        Act { t, h, w, c, scale, zp }
    }

    /// Weights (`shape`, per-channel on `axis`) and an int32 bias, both constant.
    fn weights(&mut self, shape: &[usize], axis: usize, channels: usize, s_in: f32) -> (usize, usize, f32) {
        let n: usize = shape.iter().product();
        let data: Vec<u8> = (0..n).map(|_| (self.rng.range(0, 254) as i32 - 127) as i8 as u8).collect();
        let base = self.rng.log_uniform(1e-3, 1e-1);
        let scales: Vec<f32> = (0..channels).map(|_| base * self.rng.log_uniform(0.5, 2.0)).collect();
        let q = Quantization { scale: scales.clone(), zero_point: vec![0; channels], axis };
        let w = self.tensor(Tensor { name: format!("w{}", self.g.tensors.len()), shape: shape.to_vec(), dtype: DType::Int8, quant: Some(q), data: Some(data) });
        let bias: Vec<u8> = (0..channels).flat_map(|_| (self.rng.range(0, 4000) as i32 - 2000).to_le_bytes()).collect();
        let bq = Quantization { scale: scales.iter().map(|s| s * s_in).collect(), zero_point: vec![0; channels], axis: 0 };
        let b = self.tensor(Tensor { name: format!("b{}", self.g.tensors.len()), shape: vec![channels], dtype: DType::Int32, quant: Some(bq), data: Some(bias) });
        (w, b, base)
    }

    /// Output quantization for an accumulator over `taps` int8 products: a typical value
    /// lands some tens of LSB from the zero point.
    fn out_quant(&mut self, s_in: f32, s_w: f32, taps: usize, act: Activation) -> (f32, i64) {
        let scale = (taps as f32).sqrt() * s_in * s_w * 60.0 * 70.0 / 40.0 * self.rng.log_uniform(0.5, 2.0);
        let zp = if act == Activation::Relu { -128 } else { self.rng.range(0, 60) as i64 - 30 };
        (scale, zp)
    }

    fn op(&mut self, kind: OpKind, inputs: Vec<Option<usize>>, output: usize) {
        self.g.operators.push(Operator { kind, inputs, outputs: vec![output] });
    }

    #[allow(clippy::too_many_arguments)]
    fn depthwise(&mut self, x: Act, k: (usize, usize), stride: usize, dilation: usize, mult: usize, padding: Padding, act: Activation) -> Act {
        let oc = x.c * mult;
        let (w, b, s_w) = self.weights(&[1, k.0, k.1, oc], 3, oc, x.scale);
        let (scale, zp) = self.out_quant(x.scale, s_w, k.0 * k.1, act);
        let y = self.act(out_size(padding, x.h, k.0, stride, dilation), out_size(padding, x.w, k.1, stride, dilation), oc, scale, zp);
        let o = DepthwiseConv2DOptions { padding, stride_h: stride, stride_w: stride, dilation_h: dilation, dilation_w: dilation, depth_multiplier: mult, activation: act };
        self.op(OpKind::DepthwiseConv2D(o), vec![Some(x.t), Some(w), Some(b)], y.t);
        y
    }

    fn conv(&mut self, x: Act, oc: usize, k: usize, stride: usize, padding: Padding, act: Activation) -> Act {
        let (w, b, s_w) = self.weights(&[oc, k, k, x.c], 0, oc, x.scale);
        let (scale, zp) = self.out_quant(x.scale, s_w, k * k * x.c, act);
        let y = self.act(out_size(padding, x.h, k, stride, 1), out_size(padding, x.w, k, stride, 1), oc, scale, zp);
        let o = Conv2DOptions { padding, stride_h: stride, stride_w: stride, dilation_h: 1, dilation_w: 1, activation: act };
        self.op(OpKind::Conv2D(o), vec![Some(x.t), Some(w), Some(b)], y.t);
        y
    }

    fn max_pool(&mut self, x: Act, f: (usize, usize), padding: Padding) -> Act {
        let y = self.act(out_size(padding, x.h, f.0, f.0, 1), out_size(padding, x.w, f.1, f.1, 1), x.c, x.scale, x.zp);
        let o = Pool2DOptions { padding, stride_h: f.0, stride_w: f.1, filter_h: f.0, filter_w: f.1, activation: Activation::None };
        self.op(OpKind::MaxPool2D(o), vec![Some(x.t)], y.t);
        y
    }

    fn average_pool(&mut self, x: Act, f: (usize, usize)) -> Act {
        let y = self.act(out_size(Padding::Same, x.h, f.0, 1, 1), out_size(Padding::Same, x.w, f.1, 1, 1), x.c, x.scale, x.zp);
        let o = Pool2DOptions { padding: Padding::Same, stride_h: 1, stride_w: 1, filter_h: f.0, filter_w: f.1, activation: Activation::None };
        self.op(OpKind::AveragePool2D(o), vec![Some(x.t)], y.t);
        y
    }

    fn resize(&mut self, x: Act, f: (usize, usize), o: ResizeNearestOptions) -> Act {
        let (oh, ow) = (x.h * f.0, x.w * f.1);
        let size: Vec<u8> = [oh as i32, ow as i32].iter().flat_map(|v| v.to_le_bytes()).collect();
        let s = self.tensor(Tensor { name: format!("size{}", self.g.tensors.len()), shape: vec![2], dtype: DType::Int32, quant: None, data: Some(size) });
        let y = self.act(oh, ow, x.c, x.scale, x.zp);
        self.op(OpKind::ResizeNearestNeighbor(o), vec![Some(x.t), Some(s)], y.t);
        y
    }

    fn finish(mut self, input: Act, output: Act) -> Graph {
        self.g.inputs = vec![input.t];
        self.g.outputs = vec![output.t];
        self.g
    }
}

/// TFLite's output size of a window (the kernels' rule); 0 where a VALID window does not fit.
fn out_size(p: Padding, input: usize, k: usize, stride: usize, dilation: usize) -> usize {
    output_size(p.into(), input, k, stride, dilation).unwrap_or(0)
}

const HALF_PIXEL: ResizeNearestOptions = ResizeNearestOptions { align_corners: false, half_pixel_centers: true };

/// The Nano-U student (SPEC §2: two DWSep blocks per stage, max-pools 2×2, 2×2, 3×2, nearest
/// upsampling 3×2, 2×2, 2×2, 1×1 output conv with bias) at `h × w` RGB input, random
/// weights. `h` must be a multiple of 12 and `w` of 8 so the pools divide exactly.
pub fn nano_u(h: usize, w: usize, seed: u32) -> Graph {
    let mut b = Builder { g: Graph::default(), rng: Rng::new(seed) };
    let input = b.act(h, w, 3, 1.0 / 127.5, 0);
    let mut x = input;
    let dwsep = |b: &mut Builder, x: Act, c: usize| {
        let d = b.depthwise(x, (3, 3), 1, 1, 1, Padding::Same, Activation::Relu);
        b.conv(d, c, 1, 1, Padding::Valid, Activation::Relu)
    };
    for (c, pool) in [(4, (2, 2)), (8, (2, 2)), (16, (3, 2))] {
        x = dwsep(&mut b, x, c);
        x = dwsep(&mut b, x, c);
        x = b.max_pool(x, pool, Padding::Valid);
    }
    x = dwsep(&mut b, x, 16);
    x = dwsep(&mut b, x, 16);
    for (c, up) in [(16, (3, 2)), (8, (2, 2)), (4, (2, 2))] {
        x = b.resize(x, up, HALF_PIXEL);
        x = dwsep(&mut b, x, c);
        x = dwsep(&mut b, x, c);
    }
    let out = b.conv(x, 1, 1, 1, Padding::Valid, Activation::None);
    b.finish(input, out)
}

/// A random chain of 2–7 streamable ops (depthwise and regular convs of assorted windows,
/// strides, dilations and paddings, max-pools, integer nearest upsampling with each flag
/// combination) on a small random input: what the row pipeline must run exactly.
pub fn random_chain(seed: u32) -> Graph {
    let mut b = Builder { g: Graph::default(), rng: Rng::new(seed) };
    let (h, w, c) = (b.rng.range(3, 12), b.rng.range(3, 12), b.rng.range(1, 9));
    let (scale, zp) = (b.rng.log_uniform(0.01, 0.1), b.rng.range(0, 40) as i64 - 20);
    let input = b.act(h, w, c, scale, zp);
    let mut x = input;
    let ops = b.rng.range(2, 7);
    let acts = [Activation::None, Activation::Relu, Activation::Relu6, Activation::ReluN1To1];
    for _ in 0..ops {
        let act = acts[b.rng.range(0, 3)];
        let padding = if b.rng.range(0, 2) == 0 { Padding::Valid } else { Padding::Same };
        // VALID windows must fit: fall back to SAME when the map is too small.
        let fits = |k: usize, d: usize, x: &Act| (k - 1) * d < x.h.min(x.w);
        x = match b.rng.range(0, 5) {
            0 | 1 => {
                let (k, d) = ((b.rng.range(1, 3), b.rng.range(1, 3)), b.rng.range(1, 2));
                let p = if fits(k.0.max(k.1), d, &x) { padding } else { Padding::Same };
                let (s, m) = (b.rng.range(1, 2), b.rng.range(1, 2));
                b.depthwise(x, k, s, d, m, p, act)
            }
            2 => {
                let (k, s) = (b.rng.range(1, 3), b.rng.range(1, 2));
                let p = if fits(k, 1, &x) { padding } else { Padding::Same };
                let oc = b.rng.range(1, 9);
                b.conv(x, oc, k, s, p, act)
            }
            3 if x.h >= 2 && x.w >= 2 => {
                let f = (b.rng.range(1, 3).min(x.h), b.rng.range(1, 2).min(x.w));
                b.max_pool(x, f, padding)
            }
            _ => {
                let f = (b.rng.range(1, 3), b.rng.range(1, 3));
                let flags = [(false, false), (true, false), (false, true)][b.rng.range(0, 2)];
                b.resize(x, f, ResizeNearestOptions { align_corners: flags.0, half_pixel_centers: flags.1 })
            }
        };
    }
    b.finish(input, x)
}

/// [`random_chain`] with an AVERAGE_POOL_2D (which has no row stage) appended: a model the
/// compile-time engine must run in its whole-tensor form.
pub fn random_whole_tensor(seed: u32) -> Graph {
    let mut b = Builder { g: random_chain(seed), rng: Rng::new(seed ^ 0x5a5a) };
    let out = b.g.outputs[0];
    let t = &b.g.tensors[out];
    let q = t.quant.clone().expect("int8 output");
    let x = Act { t: out, h: t.shape[1], w: t.shape[2], c: t.shape[3], scale: q.scale[0], zp: q.zero_point[0] };
    let y = b.average_pool(x, (2, 2));
    b.g.outputs = vec![y.t];
    b.g
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stream_plan::row_pipeline;

    #[test]
    fn nano_u_has_the_reference_topology_and_runs_as_one_pipeline() {
        let g = nano_u(60, 80, 1);
        // SPEC §5: 14 depthwise, 15 conv, 3 max-pool, 3 resize.
        let count = |f: fn(&OpKind) -> bool| g.operators.iter().filter(|o| f(&o.kind)).count();
        assert_eq!(count(|k| matches!(k, OpKind::DepthwiseConv2D(_))), 14);
        assert_eq!(count(|k| matches!(k, OpKind::Conv2D(_))), 15);
        assert_eq!(count(|k| matches!(k, OpKind::MaxPool2D(_))), 3);
        assert_eq!(count(|k| matches!(k, OpKind::ResizeNearestNeighbor(_))), 3);
        let bytes = nanou_tflite::write(&g).unwrap();
        let p = crate::lower(&nanou_tflite::read(&bytes).unwrap()).unwrap();
        assert_eq!(p.buffers[p.outputs[0]].shape, vec![1, 60, 80, 1]);
        assert!(row_pipeline(&p).is_some());
    }

    #[test]
    fn random_chains_are_valid_pipelines() {
        for seed in 1..40 {
            let g = random_chain(seed);
            let bytes = nanou_tflite::write(&g).unwrap();
            let p = crate::lower(&nanou_tflite::read(&bytes).unwrap()).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
            assert!(row_pipeline(&p).is_some(), "seed {seed}");
            let g = random_whole_tensor(seed);
            let p = crate::lower(&nanou_tflite::read(&nanou_tflite::write(&g).unwrap()).unwrap()).unwrap();
            assert!(row_pipeline(&p).is_none(), "seed {seed}: average pool has no row stage");
        }
    }
}
