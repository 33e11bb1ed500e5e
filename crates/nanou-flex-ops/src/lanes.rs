//! Reductions in eight fixed lanes: they vectorize, and their summation order depends only on
//! the length, never on the thread count, so training stays bit-for-bit reproducible.

use crate::simd::wide_fn;

wide_fn! {
    /// `Σ_i f(a[i], b[i])` over the common length, lane `i % 8` first, then the lanes in order.
    pub fn lane_sum(a: &[f32], b: &[f32], f: impl Fn(f32, f32) -> f32) -> f32 {
        let len = a.len().min(b.len());
        let (a, b) = (&a[..len], &b[..len]);
        let mut lanes = [0.0f32; 8];
        let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
        let tail: f32 = ca.remainder().iter().zip(cb.remainder()).map(|(&x, &y)| f(x, y)).sum();
        for (x, y) in ca.zip(cb) {
            for l in 0..8 {
                lanes[l] += f(x[l], y[l]);
            }
        }
        lanes.iter().sum::<f32>() + tail
    }
}

/// Dot product (`lane_sum` of the products).
pub fn dot(a: &[f32], b: &[f32]) -> f32 {
    lane_sum(a, b, |x, y| x * y)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sums_every_pair_once() {
        for len in [0, 1, 7, 8, 9, 23] {
            let a: Vec<f32> = (0..len).map(|i| i as f32).collect();
            let b: Vec<f32> = (0..len).map(|i| (2 * i + 1) as f32).collect();
            let expected: f32 = (0..len).map(|i| (i * (2 * i + 1)) as f32).sum();
            assert_eq!(dot(&a, &b), expected, "len {len}");
            assert_eq!(lane_sum(&a, &a, |x, _| x), (0..len).map(|i| i as f32).sum::<f32>(), "len {len}");
        }
    }
}
