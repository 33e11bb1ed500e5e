//! One activation quantization point: observe (in QAT) and fake-quantize a tensor.

use burn::prelude::*;
use nanou_kernels::quant::QuantParams;

use crate::error::{Result, TrainError};
use crate::quant::fake_quant::{fake_quant, fake_quant_bias, fake_quant_weight, fake_requant_value, requant_factors, straight_through};
use crate::quant::observer::{QuantMode, QuantState};

/// The quantized conv that produced an activation: what the INT8 kernel's requantization
/// multiplier `s_in · s_w[c] / s_out` is made of.
pub struct ConvRequant {
    /// Scale of the conv's int8 input.
    pub input_scale: f32,
    /// Per-output-channel weight scales `[c]`.
    pub weight_scales: Tensor<1>,
}

/// The weight and bias a conv runs with in `mode`, and its requantization: unchanged in float
/// mode (or without an input quantization), else fake-quantized as the exporter writes them
/// (per-channel int8 weights, int32 bias at `s_in · s_w[c]`).
pub fn quantized_conv_parameters(
    weight: Tensor<4>,
    bias: Tensor<1>,
    mode: QuantMode,
    input_q: Option<QuantParams>,
) -> (Tensor<4>, Tensor<1>, Option<ConvRequant>) {
    match (mode, input_q) {
        (QuantMode::Float, _) | (_, None) => (weight, bias, None),
        (_, Some(q)) => {
            let (w, scales) = fake_quant_weight(weight);
            let b = fake_quant_bias(bias, q.scale, scales.clone());
            (w, b, Some(ConvRequant { input_scale: q.scale, weight_scales: scales }))
        }
    }
}

/// Passes `x` through the next quantization point of `qs`: in `Observe` mode the batch range
/// updates the observer first; in `Observe`/`Frozen` the tensor is fake-quantized with the
/// observer's parameters. Returns the tensor and its quantization (`None` in float mode).
///
/// With `requant`, `x` is a conv output `[n, c, h, w]` and is rounded as the INT8 kernel
/// requantizes its accumulator ([`fake_requant_value`]), not by a single rounding.
pub fn quantize_activation(
    x: Tensor<4>,
    qs: &mut QuantState,
    requant: Option<ConvRequant>,
) -> Result<(Tensor<4>, Option<QuantParams>)> {
    let index = qs.next_index();
    if qs.mode == QuantMode::Float {
        return Ok((x, None));
    }
    if qs.mode == QuantMode::Observe {
        let (lo, hi) = batch_range(&x);
        let momentum = qs.momentum;
        qs.observers[index].observe(lo, hi, momentum);
    }
    let q = qs.observers[index].qparams().ok_or(TrainError::UncalibratedObserver { index })?;
    let Some(r) = requant else { return Ok((fake_quant(x, q), Some(q))) };
    let scales = r.weight_scales.into_data().try_to_vec::<f32>().unwrap_or_default();
    let factors = requant_factors(r.input_scale, &scales, q.scale);
    let fq = fake_requant_value(x.clone().detach(), q, &factors);
    Ok((straight_through(x, fq), Some(q)))
}

/// Min and max of a tensor, read back in one transfer.
fn batch_range(x: &Tensor<4>) -> (f32, f32) {
    let flat = x.clone().detach().flatten::<1>(0, 3);
    let both = Tensor::cat(vec![flat.clone().min(), flat.max()], 0);
    let v = both.into_data().try_to_vec::<f32>().unwrap_or_default();
    (v.first().copied().unwrap_or(0.0), v.get(1).copied().unwrap_or(0.0))
}
