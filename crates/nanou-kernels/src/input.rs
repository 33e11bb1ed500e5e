//! The network's input rule, RGB8 → int8: the one normalisation every path uses.
//!
//! Training normalises RGB8 bytes with [`normalize_rgb8`]; the host preprocessing, the code the
//! engine generates (`predict_rgb8`) and so the firmware quantize with [`quantize_rgb8`], which
//! applies that same f32 function before TFLite's `AffineQuantize`. One function, so an INT8
//! input is exactly what training saw, quantized.

use crate::quant::{QuantParams, quantize_f32};

/// How [`normalize_rgb8`] maps a byte, as the `.tflite` metadata states it.
pub const NORMALIZATION: &str = "x = (rgb/255 - 0.5)/0.5";

/// Normalises one RGB8 channel value to the network's float input in [−1, 1]: see
/// [`NORMALIZATION`], computed in f32 in exactly that order of operations (other orders round
/// differently, and training saw these floats).
#[inline]
pub fn normalize_rgb8(v: u8) -> f32 {
    (v as f32 / 255.0 - 0.5) / 0.5
}

/// Quantizes one RGB8 channel value for an INT8 input with parameters `q`:
/// [`quantize_f32`] of [`normalize_rgb8`].
#[inline]
pub fn quantize_rgb8(v: u8, q: QuantParams) -> i8 {
    quantize_f32(normalize_rgb8(v), q)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantize_rgb8_matches_the_written_out_formula_for_every_byte() {
        // The oracle is the formula as the generated code and the host preprocessing wrote it
        // inline before this function existed.
        for q in [
            QuantParams { scale: 1.0 / 127.5, zero_point: 0 },
            QuantParams { scale: 0.0078, zero_point: -3 },
            QuantParams { scale: 0.02, zero_point: 10 },
        ] {
            for v in 0..=255u8 {
                let oracle = quantize_f32((v as f32 / 255.0 - 0.5) / 0.5, q);
                assert_eq!(quantize_rgb8(v, q), oracle, "v={v} q={q:?}");
            }
        }
    }

    #[test]
    fn reference_input_params_hand_cases() {
        let q = QuantParams { scale: 1.0 / 127.5, zero_point: 0 };
        // 1/127.5 is not exact in f32: black is −127.49999… steps, so −127 (not −128); white +127.49999… → 127.
        assert_eq!((quantize_rgb8(0, q), quantize_rgb8(255, q)), (-127, 127));
        assert_eq!((normalize_rgb8(0), normalize_rgb8(255)), (-1.0, 1.0));
    }
}
