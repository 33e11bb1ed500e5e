//! FULLY_CONNECTED lowering: the kernels' [`FullyConnectedParams`] built once over the shared
//! [`FilterStep`]; the step runs [`nanou_kernels::fully_connected::fully_connected`] (LiteRT's
//! single-rounding requantization).

use nanou_kernels::KernelError;
use nanou_kernels::fully_connected::{FullyConnectedParams, fully_connected};
use nanou_tflite::Activation;

use super::ctx::OpCtx;
use super::filter::FilterStep;
use crate::error::Result;

/// Precomputed FULLY_CONNECTED.
#[derive(Clone, Debug, PartialEq)]
pub struct FullyConnectedStep {
    /// Input features.
    pub in_depth: usize,
    /// Weights `[out][in]`, bias and requantization.
    pub filter: FilterStep,
}

/// Builds the step from the operator's tensors (validated by [`crate::lower()`]).
pub fn lower(ctx: &OpCtx, activation: Activation) -> Result<FullyConnectedStep> {
    let [out_depth, in_depth] = ctx.dims(ctx.input_index(1)?)?;
    let ((), filter) = FilterStep::lower(ctx, out_depth, |qx, scales, qy, m| {
        // Weight zero points are 0 (the op rules reject others).
        let p = FullyConnectedParams::new(qx, scales, 0, qy, activation.into(), m)?;
        Ok(((), p.input_offset, p.output_offset, p.activation))
    })?;
    Ok(FullyConnectedStep { in_depth, filter })
}

impl FullyConnectedStep {
    /// `y = requant(W·x + b)` for every input row.
    pub fn run(&self, x: &[i8], y: &mut [i8]) -> std::result::Result<(), KernelError> {
        let f = &self.filter;
        let p = FullyConnectedParams {
            input_offset: f.input_offset,
            filter_offset: 0,
            output_offset: f.output_offset,
            multipliers: &f.multipliers,
            activation: f.range,
        };
        fully_connected(&p, self.in_depth, x, &f.weights, Some(&f.bias), y)
    }
}
