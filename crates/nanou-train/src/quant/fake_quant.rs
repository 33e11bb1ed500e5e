//! Fake quantization that reproduces the exporter's INT8 arithmetic in float.
//!
//! The forward value of every function here equals what the INT8 model computes (TFLite's
//! `AffineQuantize` followed by `Dequantize`, as in [`nanou_kernels::quant`]); gradients pass
//! straight through (`x + (fq(x) - x).detach()` gives an exact identity Jacobian).

use burn::prelude::*;
use burn::tensor::TensorData;
use nanou_kernels::quant::QuantParams;

use nanou_flex_ops::wide_fn;
use rayon::prelude::*;

/// Lowest int8 value used by activations.
const QMIN: i32 = -128;
/// Highest int8 value.
const QMAX: i32 = 127;
/// Symmetric weight range: TFLite's per-channel weights use [-127, 127].
const WEIGHT_QMAX: f32 = 127.0;

/// Per-tensor asymmetric int8 parameters for an observed real range, with TFLite's nudging
/// (`GetAsymmetricQuantizationParams` in `tools/optimize/quantization_utils.cc`): the range is
/// widened to contain 0 so that real zero is exactly representable (ReLU outputs, zero padding),
/// the zero point is taken from whichever end gives the smaller error and rounded half away.
///
/// The single definition of activation quantization parameters: fake quantization during
/// training and the exporter both call it. A degenerate range (both ends 0) yields
/// `scale = 1, zero_point = 0`, for which every value in it is exact.
pub fn activation_qparams(min: f32, max: f32) -> QuantParams {
    let min = f64::from(min.min(0.0));
    let max = f64::from(max.max(0.0));
    if max == min {
        return QuantParams { scale: 1.0, zero_point: 0 };
    }
    let (qmin, qmax) = (f64::from(QMIN), f64::from(QMAX));
    let scale = (max - min) / (qmax - qmin);
    let zp_from_min = qmin - min / scale;
    let zp_from_max = qmax - max / scale;
    let err_min = qmin.abs() + (min / scale).abs();
    let err_max = qmax.abs() + (max / scale).abs();
    let zp = if err_min < err_max { zp_from_min } else { zp_from_max };
    let zero_point = if zp <= qmin {
        QMIN
    } else if zp >= qmax {
        QMAX
    } else {
        nanou_kernels::quant::round_half_away_f64(zp) as i32
    };
    QuantParams { scale: scale as f32, zero_point }
}

/// Rounds half away from zero element-wise (C's `roundf`), exactly.
///
/// burn's `round` rounds half to even, and `floor(|x| + 0.5)` is wrong just below ties
/// (0.49999997 + 0.5 rounds up to 1.0 in f32), so split off the exact fractional part instead.
pub fn round_half_away<const D: usize>(x: Tensor<D>) -> Tensor<D> {
    let whole = x.clone().trunc();
    // `x - trunc(x)` is exact in binary floating point.
    let frac = x - whole.clone();
    let up = frac.clone().greater_equal_elem(0.5).float();
    let down = frac.lower_equal_elem(-0.5).float();
    whole + up - down
}

/// Quantize → dequantize with per-tensor parameters, forward value only (no gradient).
///
/// Equals `dequantize_i8(quantize_f32(x, q), q)` bit for bit: `x / scale` in f32, round half
/// away, clamp so that `q + zero_point` stays in [-128, 127], multiply back by the scale (the
/// product of an f32 and a small integer rounds once, as the f64 product cast to f32 does).
pub fn fake_quant_value<const D: usize>(x: Tensor<D>, q: QuantParams) -> Tensor<D> {
    let (lo, hi) = code_range(q);
    round_half_away(x.div_scalar(q.scale)).clamp(lo, hi).mul_scalar(q.scale)
}

/// The codes `q − zero_point` can take, as floats.
fn code_range(q: QuantParams) -> (f32, f32) {
    ((QMIN - q.zero_point) as f32, (QMAX - q.zero_point) as f32)
}

/// Per-channel `2^right_shift` of the INT8 kernel's requantization multiplier
/// `s_in · s_w[c] / s_out`, encoded by the kernels' own [`quantize_multiplier`]
/// (`nanou_kernels::quant`); 1 where the multiplier shifts left.
///
/// [`quantize_multiplier`]: nanou_kernels::quant::quantize_multiplier
pub fn requant_factors(input_scale: f32, weight_scales: &[f32], output_scale: f32) -> Vec<f32> {
    weight_scales
        .iter()
        .map(|&sw| {
            let real = f64::from(input_scale) * f64::from(sw) / f64::from(output_scale);
            let (_, shift) = nanou_kernels::quant::quantize_multiplier(real);
            // 2^rs is exact in f32 for every shift TFLite accepts (rs ≤ 31).
            (2f32).powi((-shift).clamp(0, 31))
        })
        .collect()
}

/// Fake quantization of a conv output as the INT8 kernel requantizes its accumulator, forward
/// value only.
///
/// TFLite's `MultiplyByQuantizedMultiplier` rounds twice: `SaturatingRoundingDoublingHighMul`
/// rounds `acc · M · 2^rs` to an integer (ties up), then `RoundingDivideByPOT` divides by
/// `2^rs` rounding half away. The first rounding can push a value just below a half step over
/// it, so a single `round(x / s)` disagrees with the kernel by 1 LSB on a fraction of a percent
/// of pixels, and those flips compound through 29 layers. `factors` holds [`requant_factors`],
/// one per channel; `x / s_out` stands for `acc · M` (equal up to f32 rounding).
pub fn fake_requant_value(x: Tensor<4>, q: QuantParams, factors: &[f32]) -> Tensor<4> {
    let (lo, hi) = code_range(q);
    map_channels_on_cpu(&x, #[inline(always)] |c, v| requant_one(v, q.scale, (lo, hi), factors[c]))
        .unwrap_or_else(|| tensor_requant(x, q, factors))
}

/// [`fake_requant_value`] as tensor operations, for backends other than the CPU.
fn tensor_requant(x: Tensor<4>, q: QuantParams, factors: &[f32]) -> Tensor<4> {
    let (lo, hi) = code_range(q);
    let [_, c, _, _] = x.dims();
    let factors = Tensor::<1>::from_data(TensorData::new(factors.to_vec(), [c]), &x.device()).reshape([1, c, 1, 1]);
    // Clamping one step outside the range first keeps `v · 2^rs` within f32's exact integers
    // and leaves the clamped result unchanged.
    let v = x.div_scalar(q.scale).clamp(lo - 1.0, hi + 1.0) * factors.clone();
    let first = v.add_scalar(0.5).floor();
    round_half_away(first / factors).clamp(lo, hi).mul_scalar(q.scale)
}

/// [`fake_requant_value`] of one element of a channel with factor `f`: the same f32 operations
/// in the same order as the tensor version (`f32::round` rounds half away). Always inlined, so
/// that the AVX build of [`map_plane`] gets it.
#[inline(always)]
fn requant_one(x: f32, scale: f32, (lo, hi): (f32, f32), f: f32) -> f32 {
    let v = (x / scale).clamp(lo - 1.0, hi + 1.0) * f;
    ((v + 0.5).floor() / f).round().clamp(lo, hi) * scale
}

/// `f(channel, value)` over every element of an NCHW tensor in one parallel pass, on the CPU
/// backend, where the dozen tensor operations of the emulation would each be a pass of their
/// own; `None` on other backends. The result carries no gradient.
fn map_channels_on_cpu(x: &Tensor<4>, f: impl Fn(usize, f32) -> f32 + Sync) -> Option<Tensor<4>> {
    if !nanou_flex_ops::nchw::on_cpu(&x.device()) {
        return None;
    }
    let autodiff = x.device().is_autodiff();
    let plain = if autodiff { x.clone().detach().inner() } else { x.clone() };
    let [n, c, h, w] = plain.dims();
    let device = plain.device();
    let mut values = plain.into_data().try_into_vec::<f32>().ok()?;
    // `par_chunks_mut(0)` panics; an empty tensor has nothing to map.
    values.par_chunks_mut((h * w).max(1)).enumerate().for_each(|(plane, vs)| {
        let channel = plane % c;
        map_plane(vs, #[inline(always)] |v| f(channel, v));
    });
    let y = Tensor::<4>::from_data(TensorData::new(values, [n, c, h, w]), &device);
    Some(if autodiff { Tensor::from_inner(y) } else { y })
}

wide_fn! {
    /// `v ← f(v)` over one plane (with AVX, `floor` and `round` are single instructions rather
    /// than libm calls; both are exact, so the bits are the same).
    fn map_plane(values: &mut [f32], f: impl Fn(f32) -> f32) {
        for v in values {
            *v = f(*v);
        }
    }
}

/// Straight-through estimator: forward value `fq(x)`, gradient identity.
pub fn straight_through<const D: usize>(x: Tensor<D>, fq: Tensor<D>) -> Tensor<D> {
    let delta = fq.detach() - x.clone().detach();
    x + delta
}

/// Per-tensor activation fake quantization with a straight-through gradient.
pub fn fake_quant<const D: usize>(x: Tensor<D>, q: QuantParams) -> Tensor<D> {
    let fq = fake_quant_value(x.clone().detach(), q);
    straight_through(x, fq)
}

/// Per-output-channel symmetric scales `max|w[c]| / 127` of a conv weight `[out, in/g, kh, kw]`
/// (TFLite CONV_2D axis 0; for depthwise weights burn's axis 0 is TFLite's axis 3).
/// An all-zero channel gets scale 1 so that no division by zero occurs; its weights stay 0.
pub fn weight_scales(weight: Tensor<4>) -> Tensor<1> {
    let [out, ..] = weight.dims();
    let amax = weight.detach().abs().reshape([out as i32, -1]).max_dim(1).reshape([out]);
    let is_zero = amax.clone().equal_elem(0.0);
    amax.mask_fill(is_zero, WEIGHT_QMAX).div_scalar(WEIGHT_QMAX)
}

/// Per-channel symmetric int8 fake quantization of a conv weight, STE gradient.
/// Returns the fake-quantized weight and the per-channel scales.
pub fn fake_quant_weight(weight: Tensor<4>) -> (Tensor<4>, Tensor<1>) {
    let dims = weight.dims();
    let scales = weight_scales(weight.clone());
    let s4 = scales.clone().reshape([dims[0], 1, 1, 1]);
    let q = round_half_away(weight.clone().detach() / s4.clone()).clamp(-WEIGHT_QMAX, WEIGHT_QMAX);
    (straight_through(weight, q * s4), scales)
}

/// Int32 bias fake quantization with scale `s_in · s_w[c]`, zero point 0, STE gradient.
/// Saturation at the int32 limits is not modelled: no trained bias comes near 2^31 steps.
pub fn fake_quant_bias(bias: Tensor<1>, input_scale: f32, weight_scales: Tensor<1>) -> Tensor<1> {
    let s = weight_scales.detach().mul_scalar(input_scale);
    let q = round_half_away(bias.clone().detach() / s.clone());
    straight_through(bias, q * s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nanou_kernels::quant::{dequantize_i8, quantize_f32};

    fn device() -> Device {
        Device::flex()
    }

    fn to_vec<const D: usize>(t: Tensor<D>) -> Vec<f32> {
        t.into_data().try_to_vec::<f32>().expect("f32 data")
    }

    #[test]
    fn round_half_away_on_ties_and_near_ties() {
        let xs = [0.5, -0.5, 1.5, -1.5, 2.5, -2.5, 0.49999997, -0.49999997, 0.0, -0.0, 126.5, 3.2, -7.7];
        let got = to_vec(round_half_away(Tensor::<1>::from_floats(xs, &device())));
        let want: Vec<f32> = xs.iter().map(|x: &f32| x.round()).collect(); // std's round is half away
        assert_eq!(got, want);
    }

    #[test]
    fn fake_quant_equals_kernels_quantize_dequantize_bit_for_bit() {
        // Deterministic pseudo-random values over several ranges, plus exact ties k + 0.5 steps.
        let params = [
            QuantParams { scale: 0.0235, zero_point: -128 },
            QuantParams { scale: 1.0 / 127.5, zero_point: 0 },
            QuantParams { scale: 0.1, zero_point: 17 },
            QuantParams { scale: 3.3e-4, zero_point: 127 },
        ];
        let mut state = 0x9e37_79b9_u32;
        for q in params {
            let mut xs = Vec::new();
            for _ in 0..4000 {
                state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                let u = (state >> 8) as f32 / (1 << 24) as f32; // [0, 1)
                xs.push((u - 0.5) * 300.0 * q.scale);
            }
            for k in -140..140 {
                xs.push((k as f32 + 0.5) * q.scale);
                xs.push(k as f32 * q.scale);
            }
            xs.extend([1e9, -1e9, 0.0, -0.0]);
            let n = xs.len();
            let got = to_vec(fake_quant_value(Tensor::<1>::from_data(TensorData::new(xs.clone(), [n]), &device()), q));
            for (x, g) in xs.iter().zip(got) {
                let want = dequantize_i8(quantize_f32(*x, q), q);
                assert_eq!(g.to_bits(), want.to_bits(), "x={x} q={q:?} got={g} want={want}");
            }
        }
    }

    #[test]
    fn fake_requant_equals_kernels_multiply_by_quantized_multiplier() {
        use nanou_kernels::quant::FixedMultiplier;
        // Accumulators through the kernels' requantization, against the float emulation fed
        // with the real value acc · M. Multipliers cover right shifts 0..12 and a left shift.
        let out = QuantParams { scale: 0.02, zero_point: -128 };
        let input_scale = 0.01;
        let weight_scales = [0.05f32, 0.004, 0.0007, 0.00009, 0.000011, 0.6, 3.1];
        let factors = requant_factors(input_scale, &weight_scales, out.scale);
        let c = weight_scales.len();
        let mut state = 0x1234_5677_u32;
        let accs: Vec<i32> = (0..3000)
            .map(|_| {
                state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                (state >> 12) as i32 - (1 << 19)
            })
            .collect();
        let mut xs = vec![0f32; c * accs.len()];
        let mut want = vec![0f32; c * accs.len()];
        for (ci, &sw) in weight_scales.iter().enumerate() {
            let real = f64::from(input_scale) * f64::from(sw) / f64::from(out.scale);
            let m = FixedMultiplier::from_real(real);
            for (i, &acc) in accs.iter().enumerate() {
                // The exact real value of acc · M for the kernel's (31-bit) multiplier.
                let exact = acc as f64 * m.multiplier as f64 * 2f64.powi(m.shift - 31);
                xs[ci * accs.len() + i] = (exact * f64::from(out.scale)) as f32;
                let q = (m.apply(acc) + out.zero_point).clamp(-128, 127);
                want[ci * accs.len() + i] = (q - out.zero_point) as f32 * out.scale;
            }
        }
        let x = Tensor::<4>::from_data(TensorData::new(xs, [1, c, 1, accs.len()]), &device());
        let got = to_vec(fake_requant_value(x.clone(), out, &factors));
        // The one-pass CPU map and the tensor operations (other backends) agree bit for bit,
        // and the map hands every element its own channel.
        assert_eq!(got, to_vec(tensor_requant(x.clone(), out, &factors)));
        let channels = to_vec(map_channels_on_cpu(&x, |c, _| c as f32).expect("flex is the CPU backend"));
        assert!(channels.iter().enumerate().all(|(i, &c)| c as usize == i / accs.len()));
        let differ = got.iter().zip(&want).filter(|(g, w)| g != w).count();
        // f32 stands in for the exact product, so a value within ~1e-7 of a rounding boundary
        // may land on the other side; everything else is bit-equal.
        assert!(differ * 1000 <= got.len(), "{differ} of {} differ", got.len());
        let single = to_vec(fake_quant_value(
            Tensor::<4>::from_data(TensorData::new(want.clone(), [1, c, 1, accs.len()]), &device()),
            out,
        ));
        assert_eq!(single, want, "outputs are on the grid");
    }

    #[test]
    fn activation_qparams_hand_cases() {
        // [0, 2.55]: scale 0.01, real 0 at the lowest code.
        assert_eq!(activation_qparams(0.0, 2.55), QuantParams { scale: 0.01, zero_point: -128 });
        // The range is widened to contain 0: [1, 2.55] behaves as [0, 2.55].
        assert_eq!(activation_qparams(1.0, 2.55), QuantParams { scale: 0.01, zero_point: -128 });
        // Symmetric [-1.275, 1.275]: scale 0.01, zp from min = -128 + 127.5 = -0.5 → round half
        // away gives -1 (errors: 128 + 127.5 vs 127 + 127.5 → zp from max = 127 - 127.5 = -0.5).
        let q = activation_qparams(-1.275, 1.275);
        assert!((q.scale - 0.01).abs() < 1e-9);
        assert_eq!(q.zero_point, -1);
        // [-2.55, 0]: all-negative range puts zero at the top code.
        assert_eq!(activation_qparams(-2.55, -0.5).zero_point, 127);
        assert_eq!(activation_qparams(0.0, 0.0), QuantParams { scale: 1.0, zero_point: 0 });
    }

    #[test]
    fn weight_fake_quant_is_per_channel_symmetric() {
        // Channel 0: max 1.27 → scale 0.01; 0.005 is a tie → 1 step (away from zero).
        // Channel 1: all zero → scale 1, stays zero.
        let w = Tensor::<4>::from_data(TensorData::new(vec![1.27f32, -0.005, 0.0, 0.0], [2, 2, 1, 1]), &device());
        let (fq, scales) = fake_quant_weight(w);
        let s = to_vec(scales);
        assert!((s[0] - 0.01).abs() < 1e-9 && s[1] == 1.0);
        let v = to_vec(fq);
        assert_eq!(v[0], 127.0 * s[0]);
        assert_eq!(v[1], -s[0]);
        assert_eq!(&v[2..], &[0.0, 0.0]);
    }

    #[test]
    fn straight_through_gradient_is_identity() {
        let dev = device().autodiff();
        let x = Tensor::<1>::from_floats([0.013, -0.7, 0.5, 2.0, 40.0], &dev).require_grad();
        let q = QuantParams { scale: 0.1, zero_point: 0 };
        let weights = Tensor::<1>::from_floats([1.0, 2.0, 3.0, 4.0, 5.0], &dev);
        // d/dx sum(w * fq(x)) = w exactly, even where the forward saturates (x = 40 → 12.7).
        let loss = (fake_quant(x.clone(), q) * weights).sum();
        let grads = loss.backward();
        let g = to_vec(x.grad(&grads).expect("gradient"));
        assert_eq!(g, vec![1.0, 2.0, 3.0, 4.0, 5.0]);
    }
}
