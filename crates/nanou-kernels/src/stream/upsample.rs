//! RESIZE_NEAREST_NEIGHBOR as addressing: one upsampled row, made from one source row.

use crate::error::{KernelError, check_size, invalid};
use crate::resize_nearest::{ResizeNearestParams, nearest_index};

const OP: &str = "RESIZE_NEAREST_NEIGHBOR";

/// The source row that upsampled row `out_row` copies (TFLite's nearest rule).
pub fn upsampled_source_row(p: ResizeNearestParams, out_row: usize, in_h: usize, out_h: usize) -> usize {
    nearest_index(p, out_row, in_h, out_h)
}

/// Writes one upsampled row (`out_w · c` bytes) from one source row (`in_w · c` bytes),
/// column `x` copying source column `nearest_index(x)`, exactly as the whole-tensor kernel.
pub fn upsample_row(p: ResizeNearestParams, c: usize, in_w: usize, src_row: &[i8], out_w: usize, out: &mut [i8]) -> Result<(), KernelError> {
    check_size(OP, "input_row", in_w * c, src_row.len())?;
    check_size(OP, "output_row", out_w * c, out.len())?;
    if c == 0 || out_w == 0 {
        return Ok(());
    }
    if in_w == 0 {
        return Err(invalid(OP, "input.w", "cannot upsample an empty row"));
    }
    for (x, px) in out.chunks_exact_mut(c).enumerate() {
        let ix = nearest_index(p, x, in_w, out_w);
        px.copy_from_slice(&src_row[ix * c..][..c]);
    }
    Ok(())
}

/// [`upsample_row`] over exactly `C` channels, column `x` copying source column `cols[x]`:
/// the code generator tabulates TFLite's rule ([`nearest_index`]) once, so no row evaluates it
/// (it is float arithmetic, in software on cores without an FPU).
pub fn upsample_row_fixed<const C: usize>(cols: &[u16], src_row: &[i8], out: &mut [i8]) -> Result<(), KernelError> {
    upsample_row_mapped(cols, C, src_row, out)
}

/// [`upsample_row_fixed`] over `c` channels given at run time: one instance for every depth
/// ([`super::compact`]); inlined into the fixed form, where `c` is a constant.
#[inline(always)]
pub(super) fn upsample_row_mapped(cols: &[u16], c: usize, src_row: &[i8], out: &mut [i8]) -> Result<(), KernelError> {
    check_size(OP, "output_row", cols.len() * c, out.len())?;
    if c == 0 {
        return Ok(());
    }
    for (&ix, px) in cols.iter().zip(out.chunks_exact_mut(c)) {
        let at = ix as usize * c;
        let Some(src) = src_row.get(at..at + c) else {
            return Err(invalid(OP, "column_map", "a source column past the source row"));
        };
        px.copy_from_slice(src);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    extern crate std;
    use std::vec;
    use std::vec::Vec;

    use super::*;
    use crate::test_bytes::bytes;

    /// The tabulated row equals the one that evaluates the rule, for each form of the rule and
    /// a non-integer ratio; a map past the source row is an error, not a panic.
    #[test]
    fn fixed_row_equals_the_rule() {
        let (in_w, out_w) = (7, 17);
        let src = bytes(3, in_w * 4);
        for (align_corners, half_pixel_centers) in [(false, false), (true, false), (false, true)] {
            let p = ResizeNearestParams { align_corners, half_pixel_centers };
            let cols: Vec<u16> = (0..out_w).map(|x| nearest_index(p, x, in_w, out_w) as u16).collect();
            let (mut want, mut got) = (vec![0_i8; out_w * 4], vec![0x55_i8; out_w * 4]);
            upsample_row(p, 4, in_w, &src, out_w, &mut want).unwrap();
            upsample_row_fixed::<4>(&cols, &src, &mut got).unwrap();
            assert_eq!(got, want, "{p:?}");
        }
        assert!(upsample_row_fixed::<4>(&[0, 7], &src, &mut [0; 8]).is_err());
    }
}
