//! LOGISTIC lowering: the kernels' [`LogisticTable`] (LiteRT's f32 sigmoid table) built once;
//! the step runs [`nanou_kernels::logistic::logistic_table`] (TFLM's fixed-point path can
//! differ by 1 LSB).

use nanou_kernels::KernelError;
use nanou_kernels::logistic::{LogisticTable, logistic_table, logistic_table_in_place};

use super::ctx::OpCtx;
use crate::error::Result;

/// Precomputed LOGISTIC.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LogisticStep {
    /// The 256-entry table (boxed: it would make every step 256 bytes larger).
    pub table: Box<LogisticTable>,
}

/// Builds the step from the operator's tensors (validated by [`crate::lower()`]).
pub fn lower(ctx: &OpCtx) -> Result<LogisticStep> {
    let (x_t, y_t) = (ctx.input_index(0)?, ctx.output_index(0)?);
    let t = LogisticTable::new(ctx.quant(x_t)?, ctx.quant(y_t)?).map_err(|e| ctx.kernel_error(e))?;
    Ok(LogisticStep { table: Box::new(t) })
}

impl LogisticStep {
    /// `y = σ(x)`.
    pub fn run(&self, x: &[i8], y: &mut [i8]) -> std::result::Result<(), KernelError> {
        logistic_table(&self.table, x, y)
    }

    /// `xy = σ(xy)` when the plan aliases output and input.
    pub fn run_in_place(&self, xy: &mut [i8]) -> std::result::Result<(), KernelError> {
        logistic_table_in_place(&self.table, xy);
        Ok(())
    }
}
