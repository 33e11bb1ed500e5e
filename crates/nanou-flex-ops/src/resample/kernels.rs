//! CPU kernels of the U-Net's resampling in inference, on contiguous NCHW slices: the 2×2
//! max-pool between encoder stages, and the decoder's nearest 2× upsample written straight into
//! its concatenation with the skip (one pass, no intermediate tensor).

use crate::nchw::{Nchw, par_planes};

/// 2×2 max-pool with stride 2 (floor: a trailing odd row or column is dropped).
pub fn max_pool2(x: Nchw, input: &[f32]) -> Vec<f32> {
    let (h, w) = (x.h / 2, x.w / 2);
    if h * w == 0 {
        return vec![0.0; x.n * x.c * h * w];
    }
    par_planes(x.n * x.c * h * w, (h * w, h * w), |_| 0.0, |i, y| {
        let xs = &input[i * x.plane()..][..x.plane()];
        for (r, out) in y.chunks_exact_mut(w).enumerate() {
            let (top, bottom) = (&xs[2 * r * x.w..][..2 * w], &xs[(2 * r + 1) * x.w..][..2 * w]);
            for (s, o) in out.iter_mut().enumerate() {
                *o = top[2 * s].max(top[2 * s + 1]).max(bottom[2 * s].max(bottom[2 * s + 1]));
            }
        }
    })
}

/// `cat([up(x), skip], channels)` with `up` the nearest 2× upsample: `x` is `[n, c, h, w]`,
/// `skip` is `[n, cs, 2h, 2w]`, the result `[n, c + cs, 2h, 2w]`.
pub fn upsample2_cat(x: Nchw, input: &[f32], skip_channels: usize, skip: &[f32]) -> Vec<f32> {
    let (plane, w2) = (4 * x.plane(), 2 * x.w);
    let per_item = (x.c + skip_channels) * plane;
    if per_item == 0 {
        return Vec::new();
    }
    par_planes(x.n * per_item, (plane, per_item), |_| 0.0, |n, item| {
        let (up, rest) = item.split_at_mut(x.c * plane);
        for (c, out) in up.chunks_exact_mut(plane).enumerate() {
            let src = &input[(n * x.c + c) * x.plane()..][..x.plane()];
            for (r, row) in out.chunks_exact_mut(w2).enumerate() {
                let line = &src[(r / 2) * x.w..][..x.w];
                row.chunks_exact_mut(2).zip(line).for_each(|(pair, &v)| pair.fill(v));
            }
        }
        rest.copy_from_slice(&skip[n * skip_channels * plane..][..skip_channels * plane]);
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn max_pool_takes_each_windows_largest() {
        // 1×1×3×5: the odd row and column are dropped.
        let x = Nchw { n: 1, c: 1, h: 3, w: 5 };
        #[rustfmt::skip]
        let input = [
            1.0, 5.0, -2.0, -3.0, 9.0,
            4.0, 2.0, -1.0, -7.0, 9.0,
            8.0, 8.0, 8.0, 8.0, 8.0,
        ];
        assert_eq!(max_pool2(x, &input), vec![5.0, -1.0]);
    }

    #[test]
    fn upsample_repeats_each_pixel_and_the_skip_follows() {
        let x = Nchw { n: 2, c: 1, h: 1, w: 2 };
        let input = [1.0, 2.0, 3.0, 4.0];
        let skip: Vec<f32> = (0..2 * 8).map(|v| 10.0 + v as f32).collect();
        let item = |a: f32, b: f32, s: &[f32]| [[a, a, b, b, a, a, b, b].as_slice(), s].concat();
        let expected = [item(1.0, 2.0, &skip[..8]), item(3.0, 4.0, &skip[8..])].concat();
        assert_eq!(upsample2_cat(x, &input, 1, &skip), expected);
    }
}
