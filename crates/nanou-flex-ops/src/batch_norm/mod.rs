//! Batch normalization in training mode (batch statistics), optionally fused with the ReLU
//! after it.
//!
//! [`batch_norm`] behaves as burn's `BatchNorm::forward` (then `relu`): same output up to float
//! rounding, same running-statistics update. On the CPU (flex) backend in training it routes
//! through a backend extension whose forward and backward are the one-sweep [`kernels`];
//! burn's generic batch norm was a third of a teacher training step there. Other backends
//! (CUDA), inference and frozen layers use burn's module unchanged.

pub mod kernels;

use burn::backend::autodiff::checkpoint::base::Checkpointer;
use burn::backend::autodiff::checkpoint::strategy::CheckpointStrategy;
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
use burn::backend::tensor::FloatTensor;
use burn::backend::{Autodiff, Backend, Flex, backend_extension};
use burn::nn::BatchNorm;
use burn::prelude::*;

use crate::nchw::{Nchw, flex_tensor, on_cpu, values};
use kernels::Normalization;

/// `relu(bn(x))` when `relu`, else `bn(x)`, with `bn`'s batch statistics in training (and its
/// running statistics updated) or its running statistics otherwise, as burn's module.
pub fn batch_norm(bn: &BatchNorm, x: Tensor<4>, relu: bool) -> Tensor<4> {
    let device = x.device();
    if !(device.is_autodiff() && bn.training.is_enabled() && on_cpu(&device)) {
        let y = bn.forward(x);
        return if relu { burn::tensor::activation::relu(y) } else { y };
    }
    let (y, mean, var) = <burn::backend::Dispatch as TrainBatchNorm>::batch_norm_train_fused(
        x.into_dispatch(),
        bn.gamma.val().into_dispatch(),
        bn.beta.val().into_dispatch(),
        bn.epsilon,
        relu,
    );
    let update = |state: &burn::module::RunningState<Tensor<1>>, batch: FloatTensor<burn::backend::Dispatch>| {
        let batch = Tensor::<1>::from_dispatch(batch).detach();
        let running = state.value_sync().to_device(&device).mul_scalar(1.0 - bn.momentum);
        state.update(running.add(batch.mul_scalar(bn.momentum)).detach());
    };
    update(&bn.running_mean, mean);
    update(&bn.running_var, var);
    Tensor::from_dispatch(y)
}

/// Backend extension: batch norm with batch statistics (+ ReLU) and its backward. The defaults
/// are burn's generic ops; flex overrides them with the kernels, autodiff wires them into the
/// graph.
#[backend_extension(Flex, Autodiff)]
pub trait TrainBatchNorm: Backend {
    /// `(output, batch mean, biased batch variance)`.
    fn batch_norm_train_fused(
        x: FloatTensor<Self>,
        gamma: FloatTensor<Self>,
        beta: FloatTensor<Self>,
        epsilon: f64,
        relu: bool,
    ) -> (FloatTensor<Self>, FloatTensor<Self>, FloatTensor<Self>) {
        let r = Self::batch_norm_train(x, gamma, beta, epsilon);
        let y = if relu { Self::relu(r.output) } else { r.output };
        (y, r.mean, r.variance)
    }

    /// Gradients `(x, gamma, beta)` of `⟨gy, output⟩`, given the statistics the forward returned.
    #[allow(clippy::too_many_arguments)]
    fn batch_norm_train_fused_backward(
        x: FloatTensor<Self>,
        gamma: FloatTensor<Self>,
        beta: FloatTensor<Self>,
        mean: FloatTensor<Self>,
        variance: FloatTensor<Self>,
        epsilon: f64,
        relu: bool,
        gy: FloatTensor<Self>,
    ) -> (FloatTensor<Self>, FloatTensor<Self>, FloatTensor<Self>) {
        let gy = if relu {
            let y = Self::batch_norm(x.clone(), gamma.clone(), beta, mean.clone(), variance.clone(), epsilon);
            Self::relu_backward(Self::relu(y), gy)
        } else {
            gy
        };
        let g = Self::batch_norm_train_backward(x, gamma, mean, variance, epsilon, gy);
        (g.x_grad, g.gamma_grad, g.beta_grad)
    }
}

/// Runs `f` on the slices of the per-channel parameters.
fn with_norm<R>(
    [gamma, beta, mean, var]: [&FloatTensor<Flex>; 4],
    epsilon: f64,
    relu: bool,
    f: impl FnOnce(&Normalization) -> R,
) -> R {
    let (gamma, beta, mean, var) = (values(gamma), values(beta), values(mean), values(var));
    f(&Normalization { gamma: &gamma, beta: &beta, mean: &mean, var: &var, epsilon, relu })
}

impl TrainBatchNorm for Flex {
    fn batch_norm_train_fused(
        x: FloatTensor<Self>,
        gamma: FloatTensor<Self>,
        beta: FloatTensor<Self>,
        epsilon: f64,
        relu: bool,
    ) -> (FloatTensor<Self>, FloatTensor<Self>, FloatTensor<Self>) {
        let shape = Nchw::of(&x);
        let xs = values(&x);
        let (mean, var) = kernels::moments(shape, &xs);
        let (mean, var) = (flex_tensor(mean, vec![shape.c]), flex_tensor(var, vec![shape.c]));
        let y = with_norm([&gamma, &beta, &mean, &var], epsilon, relu, |norm| kernels::normalize(shape, &xs, norm));
        (flex_tensor(y, shape.dims()), mean, var)
    }

    fn batch_norm_train_fused_backward(
        x: FloatTensor<Self>,
        gamma: FloatTensor<Self>,
        beta: FloatTensor<Self>,
        mean: FloatTensor<Self>,
        variance: FloatTensor<Self>,
        epsilon: f64,
        relu: bool,
        gy: FloatTensor<Self>,
    ) -> (FloatTensor<Self>, FloatTensor<Self>, FloatTensor<Self>) {
        let shape = Nchw::of(&x);
        let (xs, g) = (values(&x), values(&gy));
        let (gx, gg, gb) = with_norm([&gamma, &beta, &mean, &variance], epsilon, relu, |norm| {
            kernels::normalize_backward(shape, &xs, norm, &g)
        });
        (flex_tensor(gx, shape.dims()), flex_tensor(gg, vec![shape.c]), flex_tensor(gb, vec![shape.c]))
    }
}

/// The graph node of [`TrainBatchNorm::batch_norm_train_fused`]: keeps the input, the
/// parameters and the batch statistics for the backward.
#[derive(Debug)]
struct BatchNormBackward {
    epsilon: f64,
    relu: bool,
}

impl<B: Backend + TrainBatchNorm> Backward<B, 3> for BatchNormBackward {
    type State = [FloatTensor<B>; 5];

    fn backward(self, ops: Ops<Self::State, 3>, grads: &mut Gradients, _: &mut Checkpointer) {
        let [node_x, node_gamma, node_beta] = ops.parents;
        let gy = grads.consume::<B>(&ops.node);
        let [x, gamma, beta, mean, var] = ops.state;
        let (gx, gg, gb) = B::batch_norm_train_fused_backward(x, gamma, beta, mean, var, self.epsilon, self.relu, gy);
        for (node, grad) in [(node_x, gx), (node_gamma, gg), (node_beta, gb)] {
            if let Some(node) = node {
                grads.register::<B>(node.id, grad);
            }
        }
    }
}

impl<B: Backend + TrainBatchNorm, C: CheckpointStrategy> TrainBatchNorm for Autodiff<B, C> {
    fn batch_norm_train_fused(
        x: FloatTensor<Self>,
        gamma: FloatTensor<Self>,
        beta: FloatTensor<Self>,
        epsilon: f64,
        relu: bool,
    ) -> (FloatTensor<Self>, FloatTensor<Self>, FloatTensor<Self>) {
        let (xp, gp, bp) = (x.primitive().clone(), gamma.primitive().clone(), beta.primitive().clone());
        let kind = BatchNormBackward { epsilon, relu }
            .prepare::<C>([x.node(), gamma.node(), beta.node()])
            .compute_bound()
            .stateful();
        let (y, mean, var) = B::batch_norm_train_fused(xp.clone(), gp.clone(), bp.clone(), epsilon, relu);
        let y = match kind {
            OpsKind::Tracked(prep) => prep.finish([xp, gp, bp, mean.clone(), var.clone()], y),
            OpsKind::UnTracked(prep) => prep.finish(y),
        };
        (y, FloatTensor::<Self>::new(mean), FloatTensor::<Self>::new(var))
    }
}

#[cfg(test)]
mod tests {
    use burn::nn::BatchNormConfig;
    use burn::tensor::Distribution;

    use super::*;

    /// burn's `BatchNorm` (+ `relu`) is the oracle: output, the three gradients and the
    /// running statistics, equal up to float rounding.
    #[test]
    fn matches_burns_batch_norm_module() {
        let device = Device::flex().autodiff();
        device.seed(11);
        for relu in [false, true] {
            let bn = BatchNormConfig::new(5).with_epsilon(1e-3).with_momentum(0.1).init(&device);
            let oracle = bn.clone();
            let x = Tensor::<4>::random([3, 5, 4, 6], Distribution::Normal(0.5, 2.0), &device).require_grad();
            let gy = Tensor::<4>::random([3, 5, 4, 6], Distribution::Normal(0.0, 1.0), &device);
            let fast = batch_norm(&bn, x.clone(), relu);
            let reference = {
                let y = oracle.forward(x.clone());
                if relu { burn::tensor::activation::relu(y) } else { y }
            };
            let grads_fast = (fast.clone() * gy.clone()).sum().backward();
            let grads_ref = (reference.clone() * gy.clone()).sum().backward();
            let vec = |t: Tensor<4>| t.into_data().try_to_vec::<f32>().unwrap();
            let vec1 = |t: Tensor<1>| t.into_data().try_to_vec::<f32>().unwrap();
            let pairs = [
                ("y", vec(fast), vec(reference)),
                ("grad x", vec(x.grad(&grads_fast).unwrap()), vec(x.grad(&grads_ref).unwrap())),
                ("grad gamma", vec1(bn.gamma.grad(&grads_fast).unwrap()), vec1(oracle.gamma.grad(&grads_ref).unwrap())),
                ("grad beta", vec1(bn.beta.grad(&grads_fast).unwrap()), vec1(oracle.beta.grad(&grads_ref).unwrap())),
                ("running mean", vec1(bn.running_mean.value()), vec1(oracle.running_mean.value())),
                ("running var", vec1(bn.running_var.value()), vec1(oracle.running_var.value())),
            ];
            for (what, a, b) in pairs {
                assert_eq!(a.len(), b.len(), "{what}");
                for (i, (p, q)) in a.iter().zip(&b).enumerate() {
                    assert!((p - q).abs() <= 1e-4 * (1.0 + q.abs()), "relu {relu}, {what}[{i}]: {p} vs {q}");
                }
            }
        }
    }

    /// Inference and frozen layers keep burn's path (running statistics, nothing updated).
    #[test]
    fn inference_uses_the_running_statistics() {
        let device = Device::flex();
        let mut bn = BatchNormConfig::new(2).init(&device);
        bn.running_mean = burn::module::RunningState::new(Tensor::from_floats([1.0, -1.0], &device));
        let x = Tensor::<4>::ones([1, 2, 1, 2], &device);
        let y = batch_norm(&bn, x, true).into_data().try_to_vec::<f32>().unwrap();
        let expected = [0.0, 0.0, 2.0, 2.0].map(|v: f32| v / (1.0f32 + 1e-5).sqrt());
        for (a, b) in y.iter().zip(expected) {
            assert!((a - b).abs() < 1e-6, "{y:?}");
        }
    }
}
