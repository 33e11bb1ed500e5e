//! MAX_POOL_2D and AVERAGE_POOL_2D, as TFLite's `reference_integer_ops` pooling.
//!
//! Pooling keeps the input quantization: no requantization, only the fused activation clamp.
//! Padded positions are excluded (from the max and from the average's count).

pub(crate) mod by_channel;

use crate::error::{KernelError, check_size, invalid};
use crate::quant::{ActivationRange, FusedActivation, QuantParams};
use crate::shape::{Shape4, Window, WindowSpec, valid_taps};

/// Channels reduced together per output pixel (stack accumulators).
const CHANNEL_BLOCK: usize = 64;

/// Precomputed pooling parameters (shared by max and average pooling).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PoolParams {
    /// Geometry placed on the input (dilation is always 1).
    pub window: Window,
    /// Fused activation bounds (in the input's = output's quantization).
    pub activation: ActivationRange,
}

impl PoolParams {
    /// Places the pooling window on an input of shape `input_shape`.
    pub fn new(
        op: &'static str,
        spec: WindowSpec,
        input_shape: Shape4,
        output: QuantParams,
        activation: FusedActivation,
    ) -> Result<Self, KernelError> {
        if spec.dilation_h != 1 || spec.dilation_w != 1 {
            return Err(invalid(op, "dilation", "pooling has no dilation"));
        }
        Ok(Self { window: Window::plan(op, spec, input_shape.h, input_shape.w)?, activation: ActivationRange::int8(activation, output) })
    }
}

/// The size checks of a pooling call (also made by the stream stages built for flash).
pub(crate) fn check_pool_sizes(op: &'static str, p: &PoolParams, input_shape: Shape4, input: &[i8], output_shape: Shape4, output: &[i8]) -> Result<(), KernelError> {
    check_size(op, "input", input_shape.len(), input.len())?;
    check_size(op, "output", output_shape.len(), output.len())?;
    check_size(op, "output.n", input_shape.n, output_shape.n)?;
    check_size(op, "output.h", p.window.out_h, output_shape.h)?;
    check_size(op, "output.w", p.window.out_w, output_shape.w)?;
    check_size(op, "output.c", input_shape.c, output_shape.c)
}

/// Visits each output pixel with its valid window `(fy0, fy1, fx0, fx1)` and origin.
#[inline(always)]
fn for_each_window(
    p: &PoolParams,
    input_shape: Shape4,
    output: &mut [i8],
    mut body: impl FnMut(usize, isize, isize, (usize, usize, usize, usize), &mut [i8]) -> Result<(), KernelError>,
) -> Result<(), KernelError> {
    let w = &p.window;
    if output.is_empty() {
        return Ok(());
    }
    let mut out_px = output.chunks_exact_mut(input_shape.c);
    for b in 0..input_shape.n {
        for oy in 0..w.out_h {
            let iy0 = (oy * w.stride_h) as isize - w.pad_top as isize;
            let (fy0, fy1) = valid_taps(iy0, w.kernel_h, 1, input_shape.h);
            for ox in 0..w.out_w {
                let ix0 = (ox * w.stride_w) as isize - w.pad_left as isize;
                let (fx0, fx1) = valid_taps(ix0, w.kernel_w, 1, input_shape.w);
                body(b, iy0, ix0, (fy0, fy1, fx0, fx1), out_px.next().unwrap_or_default())?;
            }
        }
    }
    Ok(())
}

/// MAX_POOL_2D: per channel, the largest input in the window, clamped by the activation.
pub fn max_pool_2d(p: &PoolParams, input_shape: Shape4, input: &[i8], output_shape: Shape4, output: &mut [i8]) -> Result<(), KernelError> {
    const OP: &str = "MAX_POOL_2D";
    check_pool_sizes(OP, p, input_shape, input, output_shape, output)?;
    #[cfg(feature = "fast-paths")]
    {
        // Channel counts known at compile time: the per-pixel maxima unroll into vector ops.
        match input_shape.c {
            1 => return max_pool_fixed::<1>(p, input_shape, input, output),
            2 => return max_pool_fixed::<2>(p, input_shape, input, output),
            3 => return max_pool_fixed::<3>(p, input_shape, input, output),
            4 => return max_pool_fixed::<4>(p, input_shape, input, output),
            8 => return max_pool_fixed::<8>(p, input_shape, input, output),
            16 => return max_pool_fixed::<16>(p, input_shape, input, output),
            32 => return max_pool_fixed::<32>(p, input_shape, input, output),
            _ => {}
        }
    }
    max_pool_2d_general(p, input_shape, input, output)
}

/// MAX_POOL_2D for channel counts without a specialisation (sizes already checked).
pub(crate) fn max_pool_2d_general(p: &PoolParams, input_shape: Shape4, input: &[i8], output: &mut [i8]) -> Result<(), KernelError> {
    let c = input_shape.c;
    for_each_window(p, input_shape, output, |b, iy0, ix0, (fy0, fy1, fx0, fx1), out| {
        for c0 in (0..c).step_by(CHANNEL_BLOCK) {
            let len = CHANNEL_BLOCK.min(c - c0);
            let mut acc = [i8::MIN; CHANNEL_BLOCK];
            let acc = &mut acc[..len];
            for fy in fy0..fy1 {
                for fx in fx0..fx1 {
                    let px = input_shape.offset(b, (iy0 + fy as isize) as usize, (ix0 + fx as isize) as usize, c0);
                    for (a, &x) in acc.iter_mut().zip(&input[px..px + len]) {
                        *a = (*a).max(x);
                    }
                }
            }
            for (o, &a) in out[c0..c0 + len].iter_mut().zip(acc.iter()) {
                *o = p.activation.clamp(a as i32) as i8;
            }
        }
        Ok(())
    })
}

/// MAX_POOL_2D for exactly `C` channels (any `C`; the stream stages call it directly), with
/// the same size checks as [`max_pool_2d`].
pub(crate) fn max_pool_2d_fixed<const C: usize>(p: &PoolParams, input_shape: Shape4, input: &[i8], output_shape: Shape4, output: &mut [i8]) -> Result<(), KernelError> {
    check_pool_sizes("MAX_POOL_2D", p, input_shape, input, output_shape, output)?;
    check_size("MAX_POOL_2D", "input.c", C, input_shape.c)?;
    #[cfg(feature = "fast-paths")]
    return max_pool_fixed::<C>(p, input_shape, input, output);
    #[cfg(not(feature = "fast-paths"))]
    max_pool_2d(p, input_shape, input, output_shape, output)
}

/// MAX_POOL_2D with `C` channels (sizes already checked).
#[cfg(feature = "fast-paths")]
fn max_pool_fixed<const C: usize>(p: &PoolParams, input_shape: Shape4, input: &[i8], output: &mut [i8]) -> Result<(), KernelError> {
    let (lo, hi) = (p.activation.min.clamp(-128, 127) as i8, p.activation.max.clamp(-128, 127) as i8);
    #[cfg(target_arch = "x86_64")]
    if crate::x86::max_pool_2x2::try_max_pool::<C>(&p.window, lo, hi, input_shape, input, output) {
        return Ok(());
    }
    if WORDS && C.is_multiple_of(4) && C <= 4 * MAX_WORDS {
        return max_pool_words::<C>(p, input_shape, input, output, lo, hi);
    }
    for_each_window(p, input_shape, output, |b, iy0, ix0, (fy0, fy1, fx0, fx1), out| {
        let mut acc = [i8::MIN; C];
        for fy in fy0..fy1 {
            let row = input_shape.offset(b, (iy0 + fy as isize) as usize, 0, 0);
            for fx in fx0..fx1 {
                let x = &input[row + (ix0 + fx as isize) as usize * C..][..C];
                for c in 0..C {
                    acc[c] = acc[c].max(x[c]);
                }
            }
        }
        for (o, &a) in out.iter_mut().zip(acc.iter()) {
            *o = a.max(lo).min(hi);
        }
        Ok(())
    })
}

/// Whether [`max_pool_fixed`] takes four channels a word ([`max_pool_words`]): with the Arm DSP
/// extension a lane-wise byte maximum is two instructions.
#[cfg(feature = "fast-paths")]
const WORDS: bool = cfg!(nanou_dsp);

/// Deepest layer (in words of four channels) that [`max_pool_words`] takes.
#[cfg(feature = "fast-paths")]
const MAX_WORDS: usize = 16;

/// [`max_pool_fixed`] four channels a word (`C.is_multiple_of(4)`): the same maxima, the
/// activation clamp `lo..=hi` applied lane-wise.
#[cfg(feature = "fast-paths")]
fn max_pool_words<const C: usize>(p: &PoolParams, input_shape: Shape4, input: &[i8], output: &mut [i8], lo: i8, hi: i8) -> Result<(), KernelError> {
    use crate::dual16::{max_bytes, min_bytes, word};
    let (lo, hi) = (u32::from_le_bytes([lo as u8; 4]), u32::from_le_bytes([hi as u8; 4]));
    for_each_window(p, input_shape, output, |b, iy0, ix0, (fy0, fy1, fx0, fx1), out| {
        // Only the `C / 4` words in use start at -128: the whole array's fill was a `memset`
        // call per window (1.3 % of a TinyAgri inference).
        let mut acc = [0_u32; MAX_WORDS];
        for a in acc.iter_mut().take(C / 4) {
            *a = 0x8080_8080;
        }
        for fy in fy0..fy1 {
            let row = input_shape.offset(b, (iy0 + fy as isize) as usize, 0, 0);
            for fx in fx0..fx1 {
                let x = &input[row + (ix0 + fx as isize) as usize * C..][..C];
                for (q, a) in acc.iter_mut().enumerate().take(C / 4) {
                    *a = max_bytes(*a, word(&x[4 * q..]));
                }
            }
        }
        for (o, &a) in out.chunks_exact_mut(4).zip(&acc) {
            o.copy_from_slice(&min_bytes(max_bytes(a, lo), hi).to_le_bytes().map(|v| v as i8));
        }
        Ok(())
    })
}

/// TFLite's average rounding: `(sum ± count/2) / count`, i.e. half away from zero.
#[inline(always)]
fn rounded_average(sum: i32, count: i32) -> i32 {
    if sum > 0 { (sum + count / 2) / count } else { (sum - count / 2) / count }
}

/// AVERAGE_POOL_2D: per channel, the rounded mean of the valid (unpadded) inputs.
pub fn average_pool_2d(p: &PoolParams, input_shape: Shape4, input: &[i8], output_shape: Shape4, output: &mut [i8]) -> Result<(), KernelError> {
    const OP: &str = "AVERAGE_POOL_2D";
    check_pool_sizes(OP, p, input_shape, input, output_shape, output)?;
    let c = input_shape.c;
    for_each_window(p, input_shape, output, |b, iy0, ix0, (fy0, fy1, fx0, fx1), out| {
        let count = ((fy1 - fy0) * (fx1 - fx0)) as i32;
        if count == 0 {
            // TFLite's kernel fails the same way (AveragePool returns false).
            return Err(invalid(OP, "padding", "a pooling window covers no input pixel"));
        }
        for c0 in (0..c).step_by(CHANNEL_BLOCK) {
            let len = CHANNEL_BLOCK.min(c - c0);
            let mut acc = [0_i32; CHANNEL_BLOCK];
            let acc = &mut acc[..len];
            for fy in fy0..fy1 {
                for fx in fx0..fx1 {
                    let px = input_shape.offset(b, (iy0 + fy as isize) as usize, (ix0 + fx as isize) as usize, c0);
                    for (a, &x) in acc.iter_mut().zip(&input[px..px + len]) {
                        *a += x as i32;
                    }
                }
            }
            for (o, &a) in out[c0..c0 + len].iter_mut().zip(acc.iter()) {
                *o = p.activation.clamp(rounded_average(a, count)) as i8;
            }
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shape::Padding;

    const Q: QuantParams = QuantParams { scale: 1.0, zero_point: 0 };

    #[test]
    fn max_pool_2x2_valid() {
        // 1×2×4×1: rows [1, 5, -3, -7] and [2, 0, -8, -2] → windows max(1,5,2,0)=5,
        // max(-3,-7,-8,-2)=-2.
        let p = PoolParams::new("MAX_POOL_2D", WindowSpec::new(Padding::Valid, 2, 2, 2, 2), Shape4::new(1, 2, 4, 1), Q, FusedActivation::None)
            .unwrap();
        let mut out = [0_i8; 2];
        max_pool_2d(&p, Shape4::new(1, 2, 4, 1), &[1, 5, -3, -7, 2, 0, -8, -2], Shape4::new(1, 1, 2, 1), &mut out).unwrap();
        assert_eq!(out, [5, -2]);
    }

    #[test]
    fn max_pool_3x2_stride_3x2_and_relu() {
        // Nano-U enc3 shape of pooling on a 3×2×2 input, ReLU with zp 0 clamps -9 to 0.
        // ch0 = [1..=6] → 6; ch1 all negative, max -9 → 0.
        let input = [1_i8, -9, 2, -10, 3, -11, 4, -12, 5, -13, 6, -14];
        let p = PoolParams::new("MAX_POOL_2D", WindowSpec::new(Padding::Valid, 3, 2, 3, 2), Shape4::new(1, 3, 2, 2), Q, FusedActivation::Relu)
            .unwrap();
        let mut out = [0_i8; 2];
        max_pool_2d(&p, Shape4::new(1, 3, 2, 2), &input, Shape4::new(1, 1, 1, 2), &mut out).unwrap();
        assert_eq!(out, [6, 0]);
    }

    #[test]
    fn average_rounds_half_away_from_zero_and_excludes_padding() {
        // 1×1×3×1 = [1, 2, -4], pool 1×2 stride 2 SAME: out w = 2, total pad = 2+2-3 = 1
        // (right). Window 0: (1+2)/2 = 1.5 → (3+1)/2 = 2. Window 1: only -4 (pad excluded),
        // count 1 → -4.
        let s = Shape4::new(1, 1, 3, 1);
        let p = PoolParams::new("AVERAGE_POOL_2D", WindowSpec::new(Padding::Same, 1, 2, 1, 2), s, Q, FusedActivation::None).unwrap();
        let mut out = [0_i8; 2];
        average_pool_2d(&p, s, &[1, 2, -4], Shape4::new(1, 1, 2, 1), &mut out).unwrap();
        assert_eq!(out, [2, -4]);
        // Negative tie: (-1 + -2)/2 = -1.5 → (-3 - 1)/2 = -2; and -5/3 = -1.67 → (-5-1)/3 = -2;
        // -4/3 = -1.33 → (-4-1)/3 = -1 (truncating division).
        let s2 = Shape4::new(1, 1, 2, 1);
        let p2 = PoolParams::new("AVERAGE_POOL_2D", WindowSpec::new(Padding::Valid, 1, 2, 1, 2), s2, Q, FusedActivation::None).unwrap();
        average_pool_2d(&p2, s2, &[-1, -2], Shape4::new(1, 1, 1, 1), &mut out[..1]).unwrap();
        assert_eq!(out[0], -2);
        let s3 = Shape4::new(1, 1, 3, 1);
        let p3 = PoolParams::new("AVERAGE_POOL_2D", WindowSpec::new(Padding::Valid, 1, 3, 1, 3), s3, Q, FusedActivation::None).unwrap();
        average_pool_2d(&p3, s3, &[-1, -2, -2], Shape4::new(1, 1, 1, 1), &mut out[..1]).unwrap();
        assert_eq!(out[0], -2);
        average_pool_2d(&p3, s3, &[-1, -1, -2], Shape4::new(1, 1, 1, 1), &mut out[..1]).unwrap();
        assert_eq!(out[0], -1);
    }

    #[test]
    fn output_shape_must_match_the_window() {
        let s = Shape4::new(1, 2, 2, 1);
        let p = PoolParams::new("MAX_POOL_2D", WindowSpec::new(Padding::Valid, 2, 2, 2, 2), s, Q, FusedActivation::None).unwrap();
        let mut out = [0_i8; 4];
        let e = max_pool_2d(&p, s, &[0; 4], s, &mut out).unwrap_err();
        assert!(matches!(e, KernelError::SizeMismatch { field: "output.h", .. }));
    }

    /// Four channels a word (what Cortex-M4 runs) equals the byte-wise maxima, padded windows
    /// and a clamp on both sides (ReLU6 on a zero point of -100) included.
    #[cfg(feature = "fast-paths")]
    #[test]
    fn words_equal_the_byte_maxima() {
        let s = Shape4::new(1, 5, 7, 8);
        let x = crate::test_bytes::bytes(21, s.len());
        let q = QuantParams { scale: 0.05, zero_point: -100 };
        for act in [FusedActivation::None, FusedActivation::Relu6] {
            let p = PoolParams::new("MAX_POOL_2D", WindowSpec::new(Padding::Same, 3, 3, 2, 2), s, q, act).unwrap();
            let out_len = p.window.out_h * p.window.out_w * 8;
            let (mut want, mut got) = ([0_i8; 256], [0x55_i8; 256]);
            max_pool_fixed::<8>(&p, s, &x, &mut want[..out_len]).unwrap();
            let (lo, hi) = (p.activation.min.clamp(-128, 127) as i8, p.activation.max.clamp(-128, 127) as i8);
            max_pool_words::<8>(&p, s, &x, &mut got[..out_len], lo, hi).unwrap();
            assert_eq!(got[..out_len], want[..out_len], "{act:?}");
            assert!(act == FusedActivation::None || (lo > -128 && hi < 127), "the clamp is exercised");
        }
    }
}
