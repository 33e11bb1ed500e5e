//! The ONE preprocessing path: resize, normalize, quantize.
//!
//! Training, calibration, the host runtime and the device all call these functions, so an
//! INT8 input is exactly what training saw, quantized.
//!
//! **Resize.** Separable resampling with integer weights, per axis:
//! * shrinking an axis uses *area* (box) weights: each output pixel is the exact area-weighted
//!   mean of the source pixels it covers (fractional coverage included);
//! * enlarging an axis uses *bilinear* (tent) weights with half-pixel centres, edges clamped.
//!
//! All sums are exact integers and the final division rounds half up, so every platform gets
//! the same bytes. Area averaging is chosen for downscaling because it does not alias (bilinear
//! at 24× reduction samples 4 pixels out of 576) and models how a small sensor integrates light.
//!
//! **Masks.** Class labels are resampled by an area-weighted *majority vote* when shrinking and
//! by nearest neighbour (half-pixel centres) when enlarging; ties go to the lowest label value,
//! i.e. to "not traversable" (0) before "traversable" (1) before "ignore" (255): conservative.
//!
//! **Normalize.** `x = (rgb/255 − 0.5)/0.5` in f32: [`nanou_kernels::input::normalize_rgb8`].
//!
//! **Quantize.** [`nanou_kernels::input::quantize_rgb8`], the function the generated code calls.

use nanou_kernels::input::quantize_rgb8;
use nanou_kernels::quant::QuantParams;

/// Integer resampling weights for one output index along one axis.
#[derive(Clone, Debug)]
struct Taps {
    /// `(source index, weight)`; weights of one output sum to the axis denominator.
    taps: Vec<(usize, u64)>,
}

/// Weights for every output index of an axis, plus their common sum.
#[derive(Clone, Debug)]
struct AxisWeights {
    outputs: Vec<Taps>,
    denominator: u64,
}

/// Area (box) weights for shrinking `src` samples to `dst` (`dst <= src`).
///
/// Coordinates are scaled by `dst`: source pixel `i` spans `[i·dst, (i+1)·dst)` and output
/// pixel `o` spans `[o·src, (o+1)·src)`, so overlaps are integers summing to `src`.
fn area_weights(src: usize, dst: usize) -> AxisWeights {
    let outputs = (0..dst)
        .map(|o| {
            let (lo, hi) = (o * src, (o + 1) * src);
            let first = lo / dst;
            let last = (hi - 1) / dst;
            let taps = (first..=last)
                .map(|i| {
                    let overlap = hi.min((i + 1) * dst) - lo.max(i * dst);
                    (i, overlap as u64)
                })
                .filter(|&(_, w)| w > 0)
                .collect();
            Taps { taps }
        })
        .collect();
    AxisWeights { outputs, denominator: src as u64 }
}

/// Bilinear weights with half-pixel centres for enlarging `src` samples to `dst` (`dst > src`).
///
/// The source coordinate of output `o` is `(o + 0.5)·src/dst − 0.5`; scaled by `2·dst` it is
/// the integer `(2o + 1)·src − dst`, clamped at the edges.
fn bilinear_weights(src: usize, dst: usize) -> AxisWeights {
    let d = 2 * dst as i64;
    let outputs = (0..dst)
        .map(|o| {
            let num = ((2 * o as i64 + 1) * src as i64 - dst as i64).max(0);
            let i0 = (num / d) as usize;
            let frac = (num % d) as u64;
            let i1 = (i0 + 1).min(src - 1);
            let mut taps = vec![(i0, d as u64 - frac)];
            if frac > 0 {
                taps.push((i1, frac));
            }
            Taps { taps }
        })
        .collect();
    AxisWeights { outputs, denominator: d as u64 }
}

/// Nearest-neighbour selection with half-pixel centres: source `floor((o + 0.5)·src/dst)`.
fn nearest_weights(src: usize, dst: usize) -> AxisWeights {
    let outputs = (0..dst)
        .map(|o| Taps { taps: vec![(((2 * o + 1) * src) / (2 * dst), 1)] })
        .collect();
    AxisWeights { outputs, denominator: 1 }
}

fn image_axis(src: usize, dst: usize) -> AxisWeights {
    if dst <= src { area_weights(src, dst) } else { bilinear_weights(src, dst) }
}

fn mask_axis(src: usize, dst: usize) -> AxisWeights {
    if dst <= src { area_weights(src, dst) } else { nearest_weights(src, dst) }
}

fn check_dims(len: usize, w: usize, h: usize, channels: usize, out_w: usize, out_h: usize) {
    assert!(w > 0 && h > 0 && out_w > 0 && out_h > 0, "resize: zero dimension ({w}x{h} -> {out_w}x{out_h})");
    assert_eq!(len, w * h * channels, "resize: buffer of {len} bytes is not {w}x{h}x{channels}");
}

/// Resizes an RGB8 image (HWC, row-major) from `w`×`h` to `out_w`×`out_h`.
///
/// Area average when shrinking an axis, bilinear when enlarging; see the module docs.
///
/// # Panics
/// If a dimension is zero or `rgb.len() != w * h * 3` (a caller bug, not bad data).
pub fn resize_rgb(rgb: &[u8], w: usize, h: usize, out_w: usize, out_h: usize) -> Vec<u8> {
    check_dims(rgb.len(), w, h, 3, out_w, out_h);
    if (w, h) == (out_w, out_h) {
        return rgb.to_vec();
    }
    let wx = image_axis(w, out_w);
    let wy = image_axis(h, out_h);
    // Horizontal pass keeps exact (unnormalised) sums; one rounding at the very end.
    let mut rows = vec![0u64; h * out_w * 3];
    for y in 0..h {
        let src = &rgb[y * w * 3..(y + 1) * w * 3];
        for (ox, t) in wx.outputs.iter().enumerate() {
            let mut acc = [0u64; 3];
            for &(i, wgt) in &t.taps {
                for c in 0..3 {
                    acc[c] += wgt * src[i * 3 + c] as u64;
                }
            }
            rows[(y * out_w + ox) * 3..(y * out_w + ox) * 3 + 3].copy_from_slice(&acc);
        }
    }
    let total = wx.denominator * wy.denominator;
    let mut out = vec![0u8; out_h * out_w * 3];
    for (oy, t) in wy.outputs.iter().enumerate() {
        for ox in 0..out_w {
            for c in 0..3 {
                let sum: u64 = t.taps.iter().map(|&(y, wgt)| wgt * rows[(y * out_w + ox) * 3 + c]).sum();
                out[(oy * out_w + ox) * 3 + c] = ((sum + total / 2) / total) as u8;
            }
        }
    }
    out
}

/// Resizes a label mask (one byte per pixel) by area-weighted majority vote when shrinking and
/// nearest neighbour when enlarging. Ties go to the lowest label (0 before 1 before 255).
///
/// # Panics
/// If a dimension is zero or `mask.len() != w * h`.
pub fn resize_mask(mask: &[u8], w: usize, h: usize, out_w: usize, out_h: usize) -> Vec<u8> {
    check_dims(mask.len(), w, h, 1, out_w, out_h);
    if (w, h) == (out_w, out_h) {
        return mask.to_vec();
    }
    let wx = mask_axis(w, out_w);
    let wy = mask_axis(h, out_h);
    let mut out = vec![0u8; out_w * out_h];
    let mut votes = [0u64; 256];
    for (oy, ty) in wy.outputs.iter().enumerate() {
        for (ox, tx) in wx.outputs.iter().enumerate() {
            let mut seen: Vec<u8> = Vec::with_capacity(4);
            for &(y, wy_) in &ty.taps {
                for &(x, wx_) in &tx.taps {
                    let label = mask[y * w + x];
                    if votes[label as usize] == 0 {
                        seen.push(label);
                    }
                    votes[label as usize] += wy_ * wx_;
                }
            }
            seen.sort_unstable();
            let mut best = seen[0];
            for &l in &seen {
                if votes[l as usize] > votes[best as usize] {
                    best = l;
                }
            }
            for &l in &seen {
                votes[l as usize] = 0;
            }
            out[oy * out_w + ox] = best;
        }
    }
    out
}

/// Normalizes one channel value: the model contract's one normalisation.
pub use nanou_kernels::input::normalize_rgb8 as normalize_value;

/// Normalizes RGB8 bytes to the network's float input, `x = (rgb/255 − 0.5)/0.5` ∈ [−1, 1].
pub fn normalize(rgb: &[u8]) -> Vec<f32> {
    rgb.iter().map(|&v| normalize_value(v)).collect()
}

/// Quantizes RGB8 bytes for an INT8 model input with parameters `q`
/// ([`nanou_kernels::input::quantize_rgb8`]), so the INT8 input equals the float input, quantized.
pub fn quantize_input(rgb: &[u8], q: QuantParams) -> Vec<i8> {
    // Only 256 distinct inputs: a table of the same function is the same path.
    let table: Vec<i8> = (0..=255u8).map(|v| quantize_rgb8(v, q)).collect();
    rgb.iter().map(|&v| table[v as usize]).collect()
}

/// Maps a normalized float back to the nearest RGB8 byte (inverse of [`normalize_value`],
/// rounded and clamped). Used to write augmented or synthetic images.
#[inline]
pub fn denormalize_value(x: f32) -> u8 {
    ((x * 0.5 + 0.5) * 255.0).round().clamp(0.0, 255.0) as u8
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn area_downscale_by_three_is_block_mean_rounded_half_up() {
        // 3x3 -> 1x1 of one channel replicated: mean of 0..9 = 4 (36/9).
        let vals: Vec<u8> = (0..9).flat_map(|v| [v * 10, v * 10 + 1, 255 - v]).collect();
        let out = resize_rgb(&vals, 3, 3, 1, 1);
        // Hand sums: 0+10+..+80 = 360 → 40; 1+11+..+81 = 369 → 41; 255*9-36 = 2259 → 251.
        assert_eq!(out, vec![40, 41, 251]);
    }

    #[test]
    fn area_fractional_coverage_hand_case() {
        // 3 px -> 2 px in x: out0 = (2·a + 1·b)/3, out1 = (1·b + 2·c)/3.
        let rgb = [0, 0, 0, 30, 30, 30, 90, 90, 90];
        let out = resize_rgb(&rgb, 3, 1, 2, 1);
        // (0+30)/3 = 10; (30 + 180)/3 = 70.
        assert_eq!(out, vec![10, 10, 10, 70, 70, 70]);
    }

    #[test]
    fn bilinear_upscale_hand_case() {
        // 2 px -> 4 px: source coords -0.25, 0.25, 0.75, 1.25 → 0, 0.25, 0.75, 1 of the way.
        let rgb = [0, 0, 0, 100, 100, 100];
        let out = resize_rgb(&rgb, 2, 1, 4, 1);
        let r: Vec<u8> = out.chunks(3).map(|p| p[0]).collect();
        assert_eq!(r, vec![0, 25, 75, 100]);
    }

    #[test]
    fn constant_image_stays_constant_any_size() {
        for &(w, h, ow, oh) in &[(17, 9, 80, 60), (240, 180, 80, 60), (7, 5, 3, 11), (640, 480, 80, 60)] {
            let rgb = vec![123u8; w * h * 3];
            assert!(resize_rgb(&rgb, w, h, ow, oh).iter().all(|&v| v == 123), "{w}x{h}->{ow}x{oh}");
        }
    }

    #[test]
    fn mask_majority_and_conservative_ties() {
        // 2x1 -> 1x1: one 0 and one 1 → tie → 0.
        assert_eq!(resize_mask(&[1, 0], 2, 1, 1, 1), vec![0]);
        // 3x1 -> 1x1: two 1s beat one 0.
        assert_eq!(resize_mask(&[1, 0, 1], 3, 1, 1, 1), vec![1]);
        // ignore wins only with a plurality.
        assert_eq!(resize_mask(&[255, 255, 1], 3, 1, 1, 1), vec![255]);
        // enlarging is nearest: 2 -> 4 repeats each label twice.
        assert_eq!(resize_mask(&[0, 1], 2, 1, 4, 1), vec![0, 0, 1, 1]);
    }

    #[test]
    fn normalize_endpoints() {
        assert_eq!(normalize(&[0, 255]), vec![-1.0, 1.0]);
        assert!((normalize_value(128) - 0.003_921_628).abs() < 1e-6);
        for v in 0..=255u8 {
            assert_eq!(denormalize_value(normalize_value(v)), v);
        }
    }

    #[test]
    fn quantize_input_is_within_half_a_step_of_the_float_input() {
        // With the reference params (scale 1/127.5, zp 0) every byte lands exactly on a rounding
        // tie (q = v − 127.5), so only the error bound and the clamped ends are checkable by hand.
        for q in [
            QuantParams { scale: 1.0 / 127.5, zero_point: 0 },
            QuantParams { scale: 0.0078, zero_point: -3 },
            QuantParams { scale: 0.02, zero_point: 10 },
        ] {
            let bytes: Vec<u8> = (0..=255).collect();
            let out = quantize_input(&bytes, q);
            for (&v, &qi) in bytes.iter().zip(&out) {
                let real = (v as f64 / 255.0 - 0.5) / 0.5;
                let ideal = real / q.scale as f64 + q.zero_point as f64;
                if (-128.0..=127.0).contains(&ideal) {
                    assert!((qi as f64 - ideal).abs() <= 0.5 + 1e-4, "v={v} q={qi} ideal={ideal}");
                } else {
                    assert_eq!(qi as f64, ideal.clamp(-128.0, 127.0).round(), "v={v}");
                }
            }
        }
        // 1/127.5 is not exact in f32: −1/scale = −127.49999…, so black maps to −127, not −128;
        // white saturates at 127 either way.
        let q = QuantParams { scale: 1.0 / 127.5, zero_point: 0 };
        assert_eq!(quantize_input(&[255], q), vec![127]);
    }
}
