//! Decision thresholds in the three domains a model output can live in: probabilities,
//! float logits, and int8-quantized logits or probabilities.
//!
//! A pixel is positive (traversable) when `p > t` (strict, as Nano-U's evaluator). For float
//! logits this is `z > logit(t)`, which avoids rounding in the sigmoid. For int8 outputs it is
//! one integer compare `q >= min_positive`, the form a microcontroller uses: the reference
//! firmware instead compared *dequantized logits* with 0.5 (SPEC §9.1), i.e. p > 0.62.

use nanou_kernels::quant::{QuantParams, dequantize_i8};
use serde::{Deserialize, Serialize};

use crate::error::{EvalError, Result};

/// The threshold `t` as a logit, `ln(t / (1 − t))`, in f64 so the compare is exact to f32 inputs.
pub fn logit_of(t: f32) -> f64 {
    let t = t as f64;
    (t / (1.0 - t)).ln()
}

/// Checks that `t` is strictly inside (0, 1).
pub fn check_threshold(t: f32) -> Result<()> {
    if t > 0.0 && t < 1.0 {
        Ok(())
    } else {
        Err(EvalError::InvalidThreshold(t))
    }
}

/// The 19 thresholds 0.05, 0.10, …, 0.95 of the Nano-U threshold sweep.
pub fn sweep_thresholds() -> Vec<f32> {
    // k/20 rather than 0.05·k, so 0.25, 0.5, 0.75 are exact.
    (1..=19).map(|k| k as f32 / 20.0).collect()
}

/// What an int8 output tensor holds (part of the model contract).
pub use nanou_tflite::contract::OutputDomain;

/// A threshold folded into the int8 domain: a pixel is positive iff `q >= min_positive`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Int8Threshold {
    /// Smallest int8 value that counts as positive; 128 means no value does, −128 that all do.
    pub min_positive: i16,
}

impl Int8Threshold {
    /// Folds probability threshold `t` into the quantized domain of an output with `params`.
    ///
    /// Dequantized values `s·(q − z)` grow with `q`, so `p > t` holds for all `q` above one cut
    /// `c = z + x/s` (x = logit(t) or t). The cut is computed analytically, then the two int8
    /// values around it are re-checked with the float predicate itself: at exact ties
    /// (`x/s` integral) the f32 rounding of the dequantized value decides, and the integer
    /// compare must agree with it bit for bit. (Measured: without the re-check, probability
    /// outputs with scale 1/255 or 0.0041 disagree at some sweep thresholds.)
    pub fn new(t: f32, params: QuantParams, domain: OutputDomain) -> Result<Self> {
        check_threshold(t)?;
        check_params(params)?;
        let real = match domain {
            OutputDomain::Logit => logit_of(t),
            OutputDomain::Probability => t as f64,
        };
        let cut = params.zero_point as f64 + real / params.scale as f64;
        let mut min_positive = (cut.floor() + 1.0).clamp(-128.0, 128.0) as i16;
        let passes = |q: i16| dequantized_passes(q as i8, t, params, domain);
        // Monotone predicate: step down while the value below still passes, up while this fails.
        while min_positive > -128 && passes(min_positive - 1) {
            min_positive -= 1;
        }
        while min_positive < 128 && !passes(min_positive) {
            min_positive += 1;
        }
        Ok(Self { min_positive })
    }

    /// Whether the int8 output value `q` is a positive pixel.
    #[inline]
    pub fn is_positive(self, q: i8) -> bool {
        q as i16 >= self.min_positive
    }

    /// The binary mask of a whole int8 output (for `overlay::mask_png` / `overlay_png`).
    pub fn mask(self, values: &[i8]) -> Vec<bool> {
        values.iter().map(|&q| self.is_positive(q)).collect()
    }
}

/// The binary mask `p > t` of probabilities.
pub fn mask_from_probs(probs: &[f32], t: f32) -> Result<Vec<bool>> {
    check_threshold(t)?;
    Ok(probs.iter().map(|&p| p > t).collect())
}

/// The binary mask `sigmoid(z) > t` of float logits, evaluated as `z > logit(t)`.
pub fn mask_from_logits(logits: &[f32], t: f32) -> Result<Vec<bool>> {
    check_threshold(t)?;
    let cut = logit_of(t);
    Ok(logits.iter().map(|&z| z as f64 > cut).collect())
}

/// The float decision for one int8 output: dequantize (TFLite's rule), then `p > t`
/// (for logits, `z > logit(t)`, equivalent to `sigmoid(z) > t` without sigmoid rounding).
pub fn dequantized_passes(q: i8, t: f32, params: QuantParams, domain: OutputDomain) -> bool {
    let v = dequantize_i8(q, params);
    match domain {
        OutputDomain::Logit => v as f64 > logit_of(t),
        OutputDomain::Probability => v > t,
    }
}

/// Checks that `params` describes an int8 tensor.
pub fn check_params(params: QuantParams) -> Result<()> {
    let ok =
        params.scale.is_finite() && params.scale > 0.0 && (-128..=127).contains(&params.zero_point);
    if ok {
        Ok(())
    } else {
        Err(EvalError::InvalidQuantization {
            scale: params.scale,
            zero_point: params.zero_point,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Independent reference: sigmoid computed in f32 on the dequantized f32 logit.
    fn sigmoid_f32(x: f32) -> f32 {
        1.0 / (1.0 + (-x).exp())
    }

    #[test]
    fn int8_compare_equals_dequantized_probability_compare() {
        // Includes the output quantization of the reference models (TinyAgri: 0.06743101, 0;
        // BotanicGarden: 0.08660414, −35, read with LiteRT).
        let scales = [
            0.01_f32,
            0.0123,
            0.05,
            0.0625,
            0.067_431_01,
            0.086_604_14,
            0.1,
            0.173,
            0.25,
            0.5,
        ];
        let zero_points = [-128, -77, -35, -10, 0, 3, 42, 127];
        let mut checked = 0;
        for &scale in &scales {
            for &zero_point in &zero_points {
                let params = QuantParams { scale, zero_point };
                for t in sweep_thresholds() {
                    let cut = Int8Threshold::new(t, params, OutputDomain::Logit).unwrap();
                    for q in -128..=127_i8 {
                        let p = sigmoid_f32(dequantize_i8(q, params));
                        assert_eq!(
                            cut.is_positive(q),
                            p > t,
                            "q={q} t={t} s={scale} z={zero_point} p={p}"
                        );
                        checked += 1;
                    }
                }
            }
        }
        assert_eq!(checked, scales.len() * zero_points.len() * 19 * 256);
    }

    #[test]
    fn int8_probability_outputs_fold_exactly() {
        // LOGISTIC int8 output quantization (TFLite fixes it to 1/256, −128), plus two others.
        for params in [
            QuantParams {
                scale: 1.0 / 256.0,
                zero_point: -128,
            },
            QuantParams {
                scale: 0.0041,
                zero_point: -120,
            },
            QuantParams {
                scale: 1.0 / 255.0,
                zero_point: -128,
            },
        ] {
            for t in sweep_thresholds() {
                let cut = Int8Threshold::new(t, params, OutputDomain::Probability).unwrap();
                for q in -128..=127_i8 {
                    let p = dequantize_i8(q, params);
                    assert_eq!(cut.is_positive(q), p > t, "q={q} t={t} {params:?}");
                }
            }
        }
    }

    #[test]
    fn half_threshold_on_logits_is_the_zero_point() {
        // p > 0.5 ⇔ logit > 0 ⇔ q > z: hand-derived, independent of the scale.
        for z in [-128, -5, 0, 17, 126] {
            let cut = Int8Threshold::new(
                0.5,
                QuantParams {
                    scale: 0.07,
                    zero_point: z,
                },
                OutputDomain::Logit,
            )
            .unwrap();
            assert_eq!(cut.min_positive, z as i16 + 1);
        }
        // z = 127: nothing is above it.
        let cut = Int8Threshold::new(
            0.5,
            QuantParams {
                scale: 0.07,
                zero_point: 127,
            },
            OutputDomain::Logit,
        )
        .unwrap();
        assert_eq!(cut.min_positive, 128);
        assert!(!cut.is_positive(127));
    }

    #[test]
    fn reference_firmware_threshold_is_stricter() {
        // SPEC §9.1: comparing dequantized logits with 0.5 means p > sigmoid(0.5) ≈ 0.622.
        let params = QuantParams {
            scale: 0.05,
            zero_point: 0,
        };
        let right = Int8Threshold::new(0.5, params, OutputDomain::Logit).unwrap();
        // logit 0.5 / 0.05 = 10 → q must exceed 10.
        let firmware = Int8Threshold { min_positive: 11 };
        assert_eq!(right.min_positive, 1);
        assert!(right.is_positive(5) && !firmware.is_positive(5));
    }

    #[test]
    fn bad_inputs_are_rejected() {
        let ok = QuantParams {
            scale: 0.1,
            zero_point: 0,
        };
        assert!(matches!(
            Int8Threshold::new(0.0, ok, OutputDomain::Logit),
            Err(EvalError::InvalidThreshold(_))
        ));
        assert!(matches!(
            Int8Threshold::new(1.0, ok, OutputDomain::Logit),
            Err(EvalError::InvalidThreshold(_))
        ));
        assert!(matches!(
            Int8Threshold::new(f32::NAN, ok, OutputDomain::Logit),
            Err(EvalError::InvalidThreshold(_))
        ));
        let bad = QuantParams {
            scale: 0.0,
            zero_point: 0,
        };
        assert!(matches!(
            Int8Threshold::new(0.5, bad, OutputDomain::Logit),
            Err(EvalError::InvalidQuantization { .. })
        ));
        let bad = QuantParams {
            scale: 0.1,
            zero_point: 200,
        };
        assert!(matches!(
            Int8Threshold::new(0.5, bad, OutputDomain::Logit),
            Err(EvalError::InvalidQuantization { .. })
        ));
    }

    #[test]
    fn masks_agree_across_domains() {
        let params = QuantParams {
            scale: 0.1,
            zero_point: -3,
        };
        let q: Vec<i8> = vec![-128, -4, -3, -2, 10, 127];
        let z: Vec<f32> = q.iter().map(|&v| dequantize_i8(v, params)).collect();
        let p: Vec<f32> = z.iter().map(|&v| sigmoid_f32(v)).collect();
        let cut = Int8Threshold::new(0.5, params, OutputDomain::Logit).unwrap();
        // Hand: positive iff q > z = -3.
        let expected = vec![false, false, false, true, true, true];
        assert_eq!(cut.mask(&q), expected);
        assert_eq!(mask_from_logits(&z, 0.5).unwrap(), expected);
        assert_eq!(mask_from_probs(&p, 0.5).unwrap(), expected);
        assert!(mask_from_probs(&p, 1.5).is_err());
    }

    #[test]
    fn sweep_has_19_thresholds() {
        let t = sweep_thresholds();
        assert_eq!(t.len(), 19);
        assert_eq!(t[0], 0.05);
        assert_eq!(t[9], 0.5);
        assert_eq!(t[18], 0.95);
    }
}
