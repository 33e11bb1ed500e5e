//! MAX_POOL_2D built for flash (`stream::max_pool_row_compact`): any depth at run time, one
//! value at a time, no accumulator block: the smallest loop, for a layer that is a few percent
//! of a model's instructions.

use super::PoolParams;
use crate::error::KernelError;
use crate::shape::Shape4;

/// MAX_POOL_2D of `input` (`s`) into `output` (`n · out_h · out_w · c`); sizes are checked by
/// the caller. Padded positions are excluded from the max, as in TFLite.
pub(crate) fn max_pool_by_channel(p: &PoolParams, s: Shape4, input: &[i8], output: &mut [i8]) -> Result<(), KernelError> {
    super::for_each_window(p, s, output, |b, iy0, ix0, (fy0, fy1, fx0, fx1), out| {
        for (c, o) in out.iter_mut().enumerate() {
            let mut m = i8::MIN;
            for fy in fy0..fy1 {
                for fx in fx0..fx1 {
                    m = m.max(input[s.offset(b, (iy0 + fy as isize) as usize, (ix0 + fx as isize) as usize, c)]);
                }
            }
            *o = p.activation.clamp(m as i32) as i8;
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    extern crate std;
    use std::vec;

    use super::*;
    use crate::pool::max_pool_2d_general;
    use crate::quant::{FusedActivation, QuantParams};
    use crate::shape::{Padding, WindowSpec};
    use crate::test_bytes::bytes;

    /// Equals the general kernel for tiling and overlapping windows, SAME (padded edges) and
    /// VALID, depths with and without a specialisation, with and without a clamp that bites.
    #[test]
    fn equals_the_general_kernel() {
        for (k, &(h, wd, c, kernel, stride)) in [(6, 8, 4, 2, 2), (5, 7, 3, 2, 2), (5, 5, 5, 3, 1), (4, 6, 16, 3, 2)].iter().enumerate() {
            let s = Shape4::new(1, h, wd, c);
            let x = bytes(k as u32 + 11, s.len());
            for padding in [Padding::Same, Padding::Valid] {
                for (act, zp) in [(FusedActivation::None, 0), (FusedActivation::Relu, 20)] {
                    let spec = WindowSpec::new(padding, kernel, kernel, stride, stride);
                    let p = PoolParams::new("MAX_POOL_2D", spec, s, QuantParams { scale: 0.1, zero_point: zp }, act).unwrap();
                    let n = p.window.out_h * p.window.out_w * c;
                    let (mut want, mut got) = (vec![0_i8; n], vec![0x55_i8; n]);
                    max_pool_2d_general(&p, s, &x, &mut want).unwrap();
                    max_pool_by_channel(&p, s, &x, &mut got).unwrap();
                    assert_eq!(got, want, "{h}×{wd}×{c} k{kernel} s{stride} {padding:?} {act:?}");
                }
            }
        }
    }
}
