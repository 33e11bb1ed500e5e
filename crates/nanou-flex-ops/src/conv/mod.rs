//! The convolutions of both networks: stride 1, SAME padding, either pointwise (1×1, one
//! group) or depthwise (one filter per channel).
//!
//! [`conv2d`] is burn's `conv2d`, faster on the CPU: on the `flex` backend it routes through a
//! backend extension whose forward and gradients come from [`kernels`] (in inference with the
//! bias and a following ReLU fused into the sweep, [`conv2d_relu`]). Other backends (CUDA) and
//! other conv shapes use burn's operation unchanged.

pub mod kernels;

use burn::backend::autodiff::checkpoint::base::Checkpointer;
use burn::backend::autodiff::checkpoint::strategy::CheckpointStrategy;
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
use burn::backend::ops::{ActivationOps, ModuleOps};
use burn::backend::tensor::FloatTensor;
use burn::backend::{Autodiff, Backend, Flex, TensorMetadata, backend_extension};
use burn::prelude::*;
use burn::tensor::module;
use burn::tensor::ops::ConvOptions;

use crate::nchw::{Nchw, flex_tensor, on_cpu, values};
use kernels::Epilogue;

/// SAME, stride-1 options for a weight `[out, in/groups, k, k]` applied to `channels` inputs.
fn options(channels: usize, weight: [usize; 4]) -> ConvOptions<2> {
    let pad = weight[2] / 2;
    ConvOptions::new([1, 1], [pad, pad], [1, 1], channels / weight[1])
}

/// The two layer kinds with a hand-written gradient; anything else is burn's.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    Pointwise,
    Depthwise { k: usize },
}

fn kind(channels: usize, weight: [usize; 4]) -> Option<Kind> {
    let [out, per_group, kh, kw] = weight;
    match (per_group, kh, kw) {
        (p, 1, 1) if p == channels => Some(Kind::Pointwise),
        (1, k, k2) if k == k2 && k % 2 == 1 && out == channels => Some(Kind::Depthwise { k }),
        _ => None,
    }
}

/// `conv2d(x, weight, bias)` with stride 1 and SAME padding (`weight` square and odd), as
/// `burn::tensor::module::conv2d` (equal up to float summation order), with the CPU kernels.
pub fn conv2d(x: Tensor<4>, weight: Tensor<4>, bias: Option<Tensor<1>>) -> Tensor<4> {
    conv2d_then(x, weight, bias, false)
}

/// `relu(conv2d(x, weight, bias))`; in inference on the CPU the bias and the ReLU run inside
/// the conv's sweep.
pub fn conv2d_relu(x: Tensor<4>, weight: Tensor<4>, bias: Option<Tensor<1>>) -> Tensor<4> {
    conv2d_then(x, weight, bias, true)
}

fn conv2d_then(x: Tensor<4>, weight: Tensor<4>, bias: Option<Tensor<1>>, relu: bool) -> Tensor<4> {
    let [_, channels, _, _] = x.dims();
    let dims = weight.dims();
    let fast = on_cpu(&x.device()) && kind(channels, dims).is_some();
    if let (true, false, Some(bias)) = (fast, x.device().is_autodiff(), &bias) {
        return Tensor::from_dispatch(<burn::backend::Dispatch as SameConv>::same_conv_inference(
            x.into_dispatch(),
            weight.into_dispatch(),
            bias.clone().into_dispatch(),
            relu,
        ));
    }
    let y = if fast {
        let y = Tensor::<4>::from_dispatch(<burn::backend::Dispatch as SameConv>::same_conv(
            x.into_dispatch(),
            weight.into_dispatch(),
        ));
        match bias {
            Some(b) => {
                let [c] = b.dims();
                y + b.reshape([1, c, 1, 1])
            }
            None => y,
        }
    } else {
        module::conv2d(x, weight, bias, options(channels, dims))
    };
    if relu { burn::tensor::activation::relu(y) } else { y }
}

/// Backend extension: the stride-1 SAME convolution and its two gradients. The defaults are
/// burn's generic ones; flex overrides them with the kernels, autodiff wires them into the graph.
#[backend_extension(Flex, Autodiff)]
pub trait SameConv: Backend {
    /// Forward (default: the backend's own convolution).
    fn same_conv(x: FloatTensor<Self>, weight: FloatTensor<Self>) -> FloatTensor<Self> {
        let options = options(x.shape().dims::<4>()[1], weight.shape().dims());
        Self::conv2d(x, weight, None, options)
    }

    /// Inference: `same_conv(x, weight) + bias`, then ReLU when `relu`, without a graph.
    fn same_conv_inference(x: FloatTensor<Self>, weight: FloatTensor<Self>, bias: FloatTensor<Self>, relu: bool) -> FloatTensor<Self> {
        let options = options(x.shape().dims::<4>()[1], weight.shape().dims());
        let y = Self::conv2d(x, weight, Some(bias), options);
        if relu { Self::relu(y) } else { y }
    }

    /// Gradient with respect to `x` of `⟨gy, same_conv(x, weight)⟩`.
    fn same_conv_input_grad(x: FloatTensor<Self>, weight: FloatTensor<Self>, gy: FloatTensor<Self>) -> FloatTensor<Self> {
        let options = options(x.shape().dims::<4>()[1], weight.shape().dims());
        Self::conv2d_x_backward(x, weight, gy, options)
    }

    /// Gradient with respect to `weight` of `⟨gy, same_conv(x, weight)⟩`.
    fn same_conv_weight_grad(x: FloatTensor<Self>, weight: FloatTensor<Self>, gy: FloatTensor<Self>) -> FloatTensor<Self> {
        let options = options(x.shape().dims::<4>()[1], weight.shape().dims());
        Self::conv2d_weight_backward(x, weight, gy, options)
    }
}

/// The flex forward of both ops: the kernels with the bias and ReLU fused into the sweep.
fn forward(x: FloatTensor<Flex>, weight: FloatTensor<Flex>, bias: Option<FloatTensor<Flex>>, relu: bool) -> FloatTensor<Flex> {
    let (shape, dims) = (Nchw::of(&x), weight.shape().dims::<4>());
    let (xs, w) = (values(&x), values(&weight));
    let bias_values = bias.as_ref().map(values);
    let epilogue = Epilogue { bias: bias_values.as_deref(), relu };
    let y = match kind(shape.c, dims) {
        Some(Kind::Pointwise) => kernels::pointwise_forward(shape, dims[0], &w, &xs, epilogue),
        Some(Kind::Depthwise { k }) => kernels::depthwise_forward(shape, k, &w, &xs, epilogue),
        None => {
            let y = Flex::conv2d(x, weight, bias, options(shape.c, dims));
            return if relu { Flex::relu(y) } else { y };
        }
    };
    flex_tensor(y, vec![shape.n, dims[0], shape.h, shape.w])
}

impl SameConv for Flex {
    fn same_conv(x: FloatTensor<Self>, weight: FloatTensor<Self>) -> FloatTensor<Self> {
        forward(x, weight, None, false)
    }

    fn same_conv_inference(x: FloatTensor<Self>, weight: FloatTensor<Self>, bias: FloatTensor<Self>, relu: bool) -> FloatTensor<Self> {
        forward(x, weight, Some(bias), relu)
    }

    fn same_conv_input_grad(x: FloatTensor<Self>, weight: FloatTensor<Self>, gy: FloatTensor<Self>) -> FloatTensor<Self> {
        let (shape, dims) = (Nchw::of(&x), weight.shape().dims::<4>());
        let (w, g) = (values(&weight), values(&gy));
        let gx = match kind(shape.c, dims) {
            Some(Kind::Pointwise) => kernels::pointwise_input_grad(shape, dims[0], &w, &g),
            Some(Kind::Depthwise { k }) => kernels::depthwise_input_grad(shape, k, &w, &g),
            None => return Self::conv2d_x_backward(x, weight, gy, options(shape.c, dims)),
        };
        flex_tensor(gx, vec![shape.n, shape.c, shape.h, shape.w])
    }

    fn same_conv_weight_grad(x: FloatTensor<Self>, weight: FloatTensor<Self>, gy: FloatTensor<Self>) -> FloatTensor<Self> {
        let (shape, dims) = (Nchw::of(&x), weight.shape().dims::<4>());
        let (xs, g) = (values(&x), values(&gy));
        let gw = match kind(shape.c, dims) {
            Some(Kind::Pointwise) => kernels::pointwise_weight_grad(shape, dims[0], &xs, &g),
            Some(Kind::Depthwise { k }) => kernels::depthwise_weight_grad(shape, k, &xs, &g),
            None => return Self::conv2d_weight_backward(x, weight, gy, options(shape.c, dims)),
        };
        flex_tensor(gw, dims.to_vec())
    }
}

/// The graph node of [`SameConv::same_conv`]: keeps `x` and `weight` for the gradients.
#[derive(Debug)]
struct SameConvBackward;

impl<B: Backend + SameConv> Backward<B, 2> for SameConvBackward {
    type State = (FloatTensor<B>, FloatTensor<B>);

    fn backward(self, ops: Ops<Self::State, 2>, grads: &mut Gradients, _: &mut Checkpointer) {
        let [node_x, node_weight] = ops.parents;
        let gy = grads.consume::<B>(&ops.node);
        let (x, weight) = ops.state;
        if let Some(node) = node_x {
            grads.register::<B>(node.id, B::same_conv_input_grad(x.clone(), weight.clone(), gy.clone()));
        }
        if let Some(node) = node_weight {
            grads.register::<B>(node.id, B::same_conv_weight_grad(x, weight, gy));
        }
    }
}

impl<B: Backend + SameConv, C: CheckpointStrategy> SameConv for Autodiff<B, C> {
    fn same_conv(x: FloatTensor<Self>, weight: FloatTensor<Self>) -> FloatTensor<Self> {
        let (xp, wp) = (x.primitive().clone(), weight.primitive().clone());
        match SameConvBackward.prepare::<C>([x.node(), weight.node()]).compute_bound().stateful() {
            OpsKind::Tracked(prep) => prep.finish((xp.clone(), wp.clone()), B::same_conv(xp, wp)),
            OpsKind::UnTracked(prep) => prep.finish(B::same_conv(xp, wp)),
        }
    }
}

#[cfg(test)]
mod tests {
    use burn::tensor::Distribution;

    use super::*;

    /// burn's own conv2d backward is the oracle: same forward values, gradients equal up to
    /// float summation order.
    #[test]
    fn gradients_match_burns_conv2d_backward() {
        let device = Device::flex().autodiff();
        for (n, c, out, h, w, k, depthwise) in
            [(3, 4, 6, 7, 9, 1, false), (2, 5, 5, 6, 4, 3, true), (1, 3, 3, 5, 5, 5, true), (4, 16, 16, 8, 10, 3, true)]
        {
            let x = Tensor::<4>::random([n, c, h, w], Distribution::Normal(0.0, 1.0), &device).require_grad();
            let per_group = if depthwise { 1 } else { c };
            let weight = Tensor::<4>::random([out, per_group, k, k], Distribution::Normal(0.0, 1.0), &device).require_grad();
            let bias = Tensor::<1>::random([out], Distribution::Normal(0.0, 1.0), &device).require_grad();
            let gy = Tensor::<4>::random([n, out, h, w], Distribution::Normal(0.0, 1.0), &device);
            let run = |fast: bool| {
                let y = if fast {
                    conv2d(x.clone(), weight.clone(), Some(bias.clone()))
                } else {
                    module::conv2d(x.clone(), weight.clone(), Some(bias.clone()), options(c, [out, per_group, k, k]))
                };
                let grads = (y.clone() * gy.clone()).sum().backward();
                let g = |t: &Tensor<4>| t.grad(&grads).expect("gradient").into_data().try_to_vec::<f32>().unwrap();
                (y.into_data().try_to_vec::<f32>().unwrap(), g(&x), g(&weight), bias.grad(&grads).unwrap().into_data().try_to_vec::<f32>().unwrap())
            };
            let (fast, reference) = (run(true), run(false));
            let close = |a: &[f32], b: &[f32], what: &str| {
                assert_eq!(a.len(), b.len(), "{what}");
                for (i, (p, q)) in a.iter().zip(b).enumerate() {
                    assert!((p - q).abs() <= 1e-4 * (1.0 + q.abs()), "{what}[{i}]: {p} vs {q} (k{k}, depthwise {depthwise})");
                }
            };
            close(&fast.0, &reference.0, "y");
            close(&fast.1, &reference.1, "grad x");
            close(&fast.2, &reference.2, "grad weight");
            close(&fast.3, &reference.3, "grad bias");
        }
    }

    /// Inference with the fused bias and ReLU against burn's conv2d followed by relu.
    #[test]
    fn fused_inference_matches_burns_conv_then_relu() {
        let device = Device::flex();
        for (c, out, k, depthwise) in [(4, 6, 1, false), (5, 5, 3, true), (3, 3, 5, true)] {
            let x = Tensor::<4>::random([2, c, 6, 7], Distribution::Normal(0.0, 1.0), &device);
            let per_group = if depthwise { 1 } else { c };
            let weight = Tensor::<4>::random([out, per_group, k, k], Distribution::Normal(0.0, 1.0), &device);
            let bias = Tensor::<1>::random([out], Distribution::Normal(0.0, 1.0), &device);
            let reference = module::conv2d(x.clone(), weight.clone(), Some(bias.clone()), options(c, [out, per_group, k, k]));
            for (relu, expected) in [(false, reference.clone()), (true, burn::tensor::activation::relu(reference))] {
                let fused = if relu { conv2d_relu(x.clone(), weight.clone(), Some(bias.clone())) } else { conv2d(x.clone(), weight.clone(), Some(bias.clone())) };
                let (a, b) = (fused.into_data().try_to_vec::<f32>().unwrap(), expected.into_data().try_to_vec::<f32>().unwrap());
                for (i, (p, q)) in a.iter().zip(&b).enumerate() {
                    assert!((p - q).abs() <= 1e-4 * (1.0 + q.abs()), "k{k} relu {relu} [{i}]: {p} vs {q}");
                }
            }
        }
    }

    #[test]
    fn only_pointwise_and_odd_depthwise_take_the_fast_path() {
        assert_eq!(kind(8, [16, 8, 1, 1]), Some(Kind::Pointwise));
        assert_eq!(kind(8, [8, 1, 3, 3]), Some(Kind::Depthwise { k: 3 }));
        assert_eq!(kind(8, [16, 8, 3, 3]), None, "full 3×3");
        assert_eq!(kind(8, [16, 1, 3, 3]), None, "depth multiplier 2");
        assert_eq!(kind(8, [8, 1, 2, 2]), None, "even kernel");
        assert_eq!(kind(8, [8, 4, 1, 1]), None, "grouped 1×1");
    }
}
