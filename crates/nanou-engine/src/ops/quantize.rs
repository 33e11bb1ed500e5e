//! QUANTIZE (float32 → int8, or int8 → int8 requantization) and DEQUANTIZE (int8 → float32)
//! lowering; the steps run `nanou_kernels::quantize` and `nanou_kernels::dequantize`.
//!
//! The arena holds bytes; float tensors are little-endian f32 at 4-aligned offsets (the plan
//! aligns every buffer to 16 bytes and the arena base to 8), so they are viewed in place.

use nanou_kernels::KernelError;
use nanou_kernels::dequantize::dequantize;
use nanou_kernels::quant::QuantParams;
use nanou_kernels::quantize::{RequantizeParams, quantize, requantize, requantize_in_place};
use nanou_tflite::DType;

use super::ctx::OpCtx;
use crate::error::Result;

/// float32 → int8 with the output's parameters (TFLite `AffineQuantize`).
#[derive(Clone, Debug, PartialEq)]
pub struct QuantizeStep {
    /// Output quantization.
    pub q: QuantParams,
}

/// int8 → int8 (TFLite `Requantize`: multiplier `s_in / s_out` in double).
#[derive(Clone, Debug, PartialEq)]
pub struct RequantizeStep {
    /// From `RequantizeParams::new`.
    pub params: RequantizeParams,
}

/// int8 → float32 with the input's parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct DequantizeStep {
    /// Input quantization.
    pub q: QuantParams,
}

/// What a QUANTIZE lowers to, by its input type.
pub enum Quantize {
    /// float32 → int8.
    FromFloat(QuantizeStep),
    /// int8 → int8.
    Requantize(RequantizeStep),
}

/// Float input gives a [`QuantizeStep`]; int8 input a [`RequantizeStep`]. (The op rules allow
/// int8 or float32 on either side; the engine runs these pairs.)
pub fn lower_quantize(ctx: &OpCtx) -> Result<Quantize> {
    let (x_t, y_t) = (ctx.input_index(0)?, ctx.output_index(0)?);
    ctx.expect_dtype(y_t, DType::Int8)?;
    let qy = ctx.quant(y_t)?;
    match ctx.tensor(x_t)?.dtype {
        DType::Float32 => Ok(Quantize::FromFloat(QuantizeStep { q: qy })),
        _ => Ok(Quantize::Requantize(RequantizeStep {
            params: RequantizeParams::new(ctx.quant(x_t)?, qy),
        })),
    }
}

/// DEQUANTIZE of an int8 tensor to float32.
pub fn lower_dequantize(ctx: &OpCtx) -> Result<DequantizeStep> {
    let (x_t, y_t) = (ctx.input_index(0)?, ctx.output_index(0)?);
    ctx.expect_dtype(x_t, DType::Int8)?;
    ctx.expect_dtype(y_t, DType::Float32)?;
    Ok(DequantizeStep { q: ctx.quant(x_t)? })
}

/// `bytes` as f32 values, when aligned and sized for them.
fn as_f32(bytes: &[u8]) -> std::result::Result<&[f32], KernelError> {
    // SAFETY: every bit pattern is a valid f32; align_to only yields the aligned middle.
    match unsafe { bytes.align_to::<f32>() } {
        ([], v, []) => Ok(v),
        _ => Err(KernelError::InvalidParam {
            op: "QUANTIZE",
            field: "input",
            reason: "float buffer is not 4-byte aligned",
        }),
    }
}

fn as_f32_mut(bytes: &mut [u8]) -> std::result::Result<&mut [f32], KernelError> {
    // SAFETY: as above.
    match unsafe { bytes.align_to_mut::<f32>() } {
        ([], v, []) => Ok(v),
        _ => Err(KernelError::InvalidParam {
            op: "DEQUANTIZE",
            field: "output",
            reason: "float buffer is not 4-byte aligned",
        }),
    }
}

impl QuantizeStep {
    /// Quantizes f32 (native = little-endian on every supported host) into int8.
    pub fn run(&self, x: &[u8], y: &mut [i8]) -> std::result::Result<(), KernelError> {
        quantize(self.q, as_f32(x)?, y)
    }
}

impl RequantizeStep {
    /// `y = requant(x)`.
    pub fn run(&self, x: &[i8], y: &mut [i8]) -> std::result::Result<(), KernelError> {
        requantize(&self.params, x, y)
    }

    /// `xy = requant(xy)` when the plan aliases output and input.
    pub fn run_in_place(&self, xy: &mut [i8]) -> std::result::Result<(), KernelError> {
        requantize_in_place(&self.params, xy);
        Ok(())
    }
}

impl DequantizeStep {
    /// Dequantizes int8 into f32.
    pub fn run(&self, x: &[i8], y: &mut [u8]) -> std::result::Result<(), KernelError> {
        dequantize(self.q, x, as_f32_mut(y)?)
    }
}
