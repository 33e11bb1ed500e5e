//! CPU kernels of batch normalization with batch statistics, optionally followed by ReLU, on
//! contiguous NCHW slices: the statistics, the normalization, and its backward.
//!
//! Per channel `c` over its `N = n·h·w` values: `μ = Σx/N`, `σ² = Σ(x−μ)²/N` (biased, as the
//! running statistics take it), `x̂ = (x−μ)/√(σ²+ε)`, `y = γ·x̂ + β`, then `max(y, 0)` when
//! fused. The backward, with `g` the output gradient masked where `y ≤ 0` when fused:
//! `∂β = Σg`, `∂γ = Σg·x̂`, `∂x = γ/√(σ²+ε) · (g − ∂β/N − x̂·∂γ/N)`.
//!
//! Reductions run one channel per task (the channel's planes in batch order, f64 across
//! planes); element-wise passes one plane per task. Each is one sweep, where burn's generic
//! batch norm makes a dozen passes and transposed copies.

use rayon::prelude::*;

use crate::lanes::lane_sum;
use crate::nchw::{Nchw, par_planes};
use crate::simd::wide_fn;

/// Per-channel parameters of a normalization: `γ`, `β`, the batch statistics and `ε`.
#[derive(Clone, Copy, Debug)]
pub struct Normalization<'a> {
    /// Scale γ, one per channel.
    pub gamma: &'a [f32],
    /// Shift β, one per channel.
    pub beta: &'a [f32],
    /// Batch mean μ.
    pub mean: &'a [f32],
    /// Biased batch variance σ².
    pub var: &'a [f32],
    /// ε added to the variance.
    pub epsilon: f64,
    /// Whether ReLU follows.
    pub relu: bool,
}

/// The channel's normalization as `y = x·scale + shift` (pre-activation), and `1/√(σ²+ε)`.
#[derive(Clone, Copy, Debug)]
struct Affine {
    scale: f32,
    shift: f32,
    inv_std: f32,
    mean: f32,
}

impl Normalization<'_> {
    fn affine(&self, c: usize) -> Affine {
        let inv_std = (1.0 / (self.var[c] as f64 + self.epsilon).sqrt()) as f32;
        let scale = self.gamma[c] * inv_std;
        Affine { scale, shift: self.beta[c] - self.mean[c] * scale, inv_std, mean: self.mean[c] }
    }

    /// The output gradient that reaches the normalization: zero where the ReLU clamped (as
    /// burn's `relu_backward`, which masks where the output is ≤ 0). The pre-activation is
    /// recomputed with the forward's exact operations, so the mask agrees with it.
    #[inline(always)]
    fn through_relu(&self, a: Affine, x: f32, g: f32) -> f32 {
        if self.relu && x * a.scale + a.shift <= 0.0 { 0.0 } else { g }
    }
}

/// The planes of channel `c`, in batch order.
fn planes(x: Nchw, values: &[f32], c: usize) -> impl Iterator<Item = &[f32]> {
    (0..x.n).map(move |n| &values[(n * x.c + c) * x.plane()..][..x.plane()])
}

/// Per-channel `Σ_planes f(x, g)`: each plane in fixed lanes, the planes added in f64.
fn channel_sum(x: Nchw, input: &[f32], other: &[f32], c: usize, f: impl Fn(f32, f32) -> f32 + Copy) -> f64 {
    planes(x, input, c).zip(planes(x, other, c)).map(|(a, b)| lane_sum(a, b, f) as f64).sum()
}

/// Batch mean and biased variance of every channel (two passes, for accuracy).
pub fn moments(x: Nchw, input: &[f32]) -> (Vec<f32>, Vec<f32>) {
    let count = (x.n * x.plane()) as f64;
    (0..x.c)
        .into_par_iter()
        .map(|c| {
            let mean = (channel_sum(x, input, input, c, |v, _| v) / count) as f32;
            let var = (channel_sum(x, input, input, c, |v, _| (v - mean) * (v - mean)) / count) as f32;
            (mean, var)
        })
        .unzip()
}

/// `y = γ·x̂ + β`, then ReLU when fused.
pub fn normalize(x: Nchw, input: &[f32], norm: &Normalization) -> Vec<f32> {
    let affine: Vec<Affine> = (0..x.c).map(|c| norm.affine(c)).collect();
    let plane = x.plane().max(1);
    par_planes(x.len(), (plane, plane), |_| 0.0, |i, y| {
        normalize_plane(y, &input[i * plane..][..y.len()], affine[i % x.c], norm.relu);
    })
}

wide_fn! {
    /// One plane of [`normalize`].
    fn normalize_plane(y: &mut [f32], xs: &[f32], a: Affine, relu: bool) {
        for (y, &v) in y.iter_mut().zip(xs) {
            let pre = v * a.scale + a.shift;
            // `<=` keeps a NaN (burn's ReLU does too), so a diverged run still shows in the loss.
            *y = if relu && pre <= 0.0 { 0.0 } else { pre };
        }
    }
}

wide_fn! {
    /// One plane of the input gradient: `γ/√(σ²+ε) · (g − mean(g) − x̂·mean(g·x̂))`.
    fn input_grad_plane(gx: &mut [f32], xs: &[f32], gy: &[f32], norm: &Normalization, a: Affine, means: [f32; 2]) {
        let [mean_g, mean_gx] = means;
        for ((gx, &v), &g) in gx.iter_mut().zip(xs).zip(gy) {
            let xhat = (v - a.mean) * a.inv_std;
            *gx = a.scale * (norm.through_relu(a, v, g) - mean_g - xhat * mean_gx);
        }
    }
}

/// Gradients with respect to `x`, `γ` and `β` of `⟨gy, normalize(x)⟩`, with the statistics
/// depending on `x`.
pub fn normalize_backward(x: Nchw, input: &[f32], norm: &Normalization, gy: &[f32]) -> (Vec<f32>, Vec<f32>, Vec<f32>) {
    let affine: Vec<Affine> = (0..x.c).map(|c| norm.affine(c)).collect();
    let (gamma_grad, beta_grad): (Vec<f32>, Vec<f32>) = (0..x.c)
        .into_par_iter()
        .map(|c| {
            let a = affine[c];
            let beta_grad = channel_sum(x, input, gy, c, |v, g| norm.through_relu(a, v, g));
            let gamma_grad = channel_sum(x, input, gy, c, |v, g| norm.through_relu(a, v, g) * ((v - a.mean) * a.inv_std));
            (gamma_grad as f32, beta_grad as f32)
        })
        .unzip();
    let count = (x.n * x.plane()) as f32;
    let plane = x.plane().max(1);
    let gx = par_planes(x.len(), (plane, plane), |_| 0.0, |i, gx| {
        let (c, at) = (i % x.c, i * plane..i * plane + gx.len());
        input_grad_plane(gx, &input[at.clone()], &gy[at], norm, affine[c], [beta_grad[c] / count, gamma_grad[c] / count]);
    });
    (gx, gamma_grad, beta_grad)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn values(len: usize, seed: u32) -> Vec<f32> {
        (0..len as u32).map(|i| ((i.wrapping_mul(2_654_435_761).wrapping_add(seed) >> 20) as f32) / 4096.0 - 0.5).collect()
    }

    /// The statistics and the normalization against their definitions, in f64.
    #[test]
    fn forward_equals_the_definition() {
        let x = Nchw { n: 3, c: 2, h: 5, w: 7 };
        let input = values(x.len(), 1);
        let (gamma, beta) = ([1.5f32, -0.5], [0.25f32, 2.0]);
        let (mean, var) = moments(x, &input);
        for relu in [false, true] {
            let norm = Normalization { gamma: &gamma, beta: &beta, mean: &mean, var: &var, epsilon: 1e-3, relu };
            let y = normalize(x, &input, &norm);
            for c in 0..x.c {
                let of_c: Vec<(usize, f64)> =
                    (0..x.len()).filter(|i| (i / x.plane()) % x.c == c).map(|i| (i, input[i] as f64)).collect();
                let m = of_c.iter().map(|(_, v)| v).sum::<f64>() / of_c.len() as f64;
                let v = of_c.iter().map(|(_, v)| (v - m).powi(2)).sum::<f64>() / of_c.len() as f64;
                assert!((mean[c] as f64 - m).abs() < 1e-6 && (var[c] as f64 - v).abs() < 1e-6, "channel {c}");
                for &(i, xi) in &of_c {
                    let pre = gamma[c] as f64 * (xi - m) / (v + 1e-3).sqrt() + beta[c] as f64;
                    let expected = if relu { pre.max(0.0) } else { pre };
                    assert!((y[i] as f64 - expected).abs() < 1e-5, "y[{i}] = {} vs {expected}", y[i]);
                }
            }
        }
    }

    /// Properties of the batch-norm input gradient that hold for any output gradient: per
    /// channel, `Σ ∂x = 0` and `Σ ∂x·x̂ = 0` (the statistics absorb a shift and a scale of x;
    /// the second holds exactly for ε = 0).
    #[test]
    fn input_gradient_is_orthogonal_to_shift_and_scale() {
        let x = Nchw { n: 4, c: 3, h: 3, w: 6 };
        let (input, gy) = (values(x.len(), 2), values(x.len(), 3));
        let (mean, var) = moments(x, &input);
        let (gamma, beta) = ([0.7f32, 1.3, -2.0], [0.1f32, -0.2, 0.0]);
        let norm = Normalization { gamma: &gamma, beta: &beta, mean: &mean, var: &var, epsilon: 0.0, relu: false };
        let (gx, _, _) = normalize_backward(x, &input, &norm, &gy);
        for c in 0..x.c {
            let idx = (0..x.len()).filter(|i| (i / x.plane()) % x.c == c);
            let (sum, along): (f64, f64) = idx.fold((0.0, 0.0), |(s, a), i| {
                (s + gx[i] as f64, a + gx[i] as f64 * (input[i] - mean[c]) as f64)
            });
            assert!(sum.abs() < 1e-4 && along.abs() < 1e-4, "channel {c}: Σ∂x {sum}, Σ∂x·x̂ {along}");
        }
    }

    /// The backward against central finite differences of `⟨gy, normalize(x)⟩` in f64.
    #[test]
    fn gradients_match_finite_differences() {
        let x = Nchw { n: 2, c: 2, h: 3, w: 4 };
        let (input, gy) = (values(x.len(), 4), values(x.len(), 5));
        let (gamma, beta) = ([1.2f32, 0.8], [0.05f32, -0.1]);
        // The loss in f64 from the definitions, so the differences are not f32 noise.
        let loss = |input: &[f64], gamma: &[f64], beta: &[f64], relu: bool| -> f64 {
            (0..x.c)
                .map(|c| {
                    let idx: Vec<usize> = (0..x.len()).filter(|i| (i / x.plane()) % x.c == c).collect();
                    let m = idx.iter().map(|&i| input[i]).sum::<f64>() / idx.len() as f64;
                    let v = idx.iter().map(|&i| (input[i] - m).powi(2)).sum::<f64>() / idx.len() as f64;
                    idx.iter()
                        .map(|&i| {
                            let y = gamma[c] * (input[i] - m) / (v + 1e-3).sqrt() + beta[c];
                            gy[i] as f64 * if relu { y.max(0.0) } else { y }
                        })
                        .sum::<f64>()
                })
                .sum()
        };
        let wide = |v: &[f32]| v.iter().map(|&x| x as f64).collect::<Vec<_>>();
        let (mean, var) = moments(x, &input);
        for relu in [false, true] {
            let norm = Normalization { gamma: &gamma, beta: &beta, mean: &mean, var: &var, epsilon: 1e-3, relu };
            let (gx, gg, gb) = normalize_backward(x, &input, &norm, &gy);
            let numeric = |which: usize, i: usize| {
                let h = 1e-5;
                let mut args = [wide(&input), wide(&gamma), wide(&beta)];
                args[which][i] += h;
                let up = loss(&args[0], &args[1], &args[2], relu);
                args[which][i] -= 2.0 * h;
                (up - loss(&args[0], &args[1], &args[2], relu)) / (2.0 * h)
            };
            for (which, grad) in [(0, &gx), (1, &gg), (2, &gb)] {
                for (i, &g) in grad.iter().enumerate() {
                    let n = numeric(which, i);
                    assert!((g as f64 - n).abs() < 1e-3 * (1.0 + n.abs()), "relu {relu}, arg {which}[{i}]: {g} vs {n}");
                }
            }
        }
    }
}
