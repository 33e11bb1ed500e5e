//! The model's input and output tensors: shape, input rule and quantization, output meaning.

use nanou_kernels::quant::QuantParams;
use serde::{Deserialize, Serialize};

pub use nanou_kernels::input::{NORMALIZATION, normalize_rgb8, quantize_rgb8};

/// Network input height in pixels.
pub const INPUT_H: usize = 60;
/// Network input width in pixels.
pub const INPUT_W: usize = 80;
/// Input tensor shape, NHWC: one RGB image.
pub const INPUT_SHAPE: [usize; 4] = [1, INPUT_H, INPUT_W, 3];
/// Output tensor shape, NHWC: one value per pixel.
pub const OUTPUT_SHAPE: [usize; 4] = [1, INPUT_H, INPUT_W, 1];

/// Quantization of the network input: [`NORMALIZATION`] stored with scale 1/127.5 and zero
/// point 0 (SPEC §1), as the reference models.
pub const INPUT_QUANT: QuantParams = QuantParams { scale: 1.0 / 127.5, zero_point: 0 };

/// TFLite's fixed LOGISTIC int8 output quantization: the signature of a probability output.
pub const LOGISTIC_OUTPUT: QuantParams = QuantParams { scale: 1.0 / 256.0, zero_point: -128 };

/// What an int8 output tensor holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum OutputDomain {
    /// Logits (Nano-U's final 1×1 conv is linear): p = sigmoid(dequantized value).
    Logit,
    /// Probabilities (a LOGISTIC op at the end, usually scale 1/256, zero point −128).
    Probability,
}
