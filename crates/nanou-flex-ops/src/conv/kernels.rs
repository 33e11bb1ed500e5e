//! CPU kernels of the two convolutions the networks are made of, forward and gradients, on
//! contiguous NCHW `f32` slices: the pointwise (1×1, one group) and the depthwise (k×k, one
//! filter per channel, stride 1, SAME padding `k/2`).
//!
//! burn's generic backward builds the gradients from transposed and grouped convolutions, one
//! group at a time; on the CPU backend that costs 10–20 forward passes per layer. Here each pass
//! is one sweep: GEMMs for the pointwise conv, shifted multiply-adds over whole rows for the
//! depthwise, parallel over independent outputs. Every output element is summed in a fixed
//! order whatever the thread count, so training stays bit-for-bit reproducible.

use std::mem::MaybeUninit;

use rayon::prelude::*;

use crate::lanes::dot;
use crate::simd::wide_fn;
pub use crate::nchw::Nchw;
use crate::nchw::{assume_written, par_planes, par_tasks_written};

/// Batch items whose weight-gradient partials are summed together; fixed (not per thread) so
/// the summation order does not depend on the machine.
const BATCH_CHUNK: usize = 4;

/// Output floats per GEMM block when a ReLU follows (256 KB): the ReLU then reads the block
/// while it is still in L2, where a whole 1×1 output would not be.
const RELU_BLOCK: usize = 1 << 16;

/// `dst[m×n] (+)= lhs[m×k] · rhs[k×n]`; `dst` is given with its row stride, each operand by
/// (row stride, column stride).
fn gemm(
    dims: (usize, usize, usize),
    (dst, dst_rs): (&mut [f32], usize),
    accumulate: bool,
    lhs: (&[f32], (usize, usize)),
    rhs: (&[f32], (usize, usize)),
) {
    // SAFETY: `MaybeUninit<f32>` has the layout of `f32`, and the view only goes to gemm, which
    // writes floats through it (reading initialized floats when it accumulates).
    let dst = unsafe { &mut *(dst as *mut [f32] as *mut [MaybeUninit<f32>]) };
    gemm_raw(dims, (dst, dst_rs), accumulate, lhs, rhs);
}

/// `dst[m×n] = lhs[m×k] · rhs[k×n]` into memory not yet written: GEMM never reads `dst` when it
/// does not accumulate, and writes every element of the `m×n` block.
fn gemm_write(
    dims: (usize, usize, usize),
    dst: (&mut [MaybeUninit<f32>], usize),
    lhs: (&[f32], (usize, usize)),
    rhs: (&[f32], (usize, usize)),
) {
    gemm_raw(dims, dst, false, lhs, rhs);
}

fn gemm_raw(
    (m, n, k): (usize, usize, usize),
    (dst, dst_rs): (&mut [MaybeUninit<f32>], usize),
    accumulate: bool,
    (lhs, (lhs_rs, lhs_cs)): (&[f32], (usize, usize)),
    (rhs, (rhs_rs, rhs_cs)): (&[f32], (usize, usize)),
) {
    if m == 0 || n == 0 {
        return;
    }
    assert!(dst.len() >= (m - 1) * dst_rs + n && dst_rs >= n);
    assert!(k == 0 || lhs.len() > (m - 1) * lhs_rs + (k - 1) * lhs_cs);
    assert!(k == 0 || rhs.len() > (k - 1) * rhs_rs + (n - 1) * rhs_cs);
    // SAFETY: the asserts above bound every index gemm reads or writes; `dst` is exclusively
    // borrowed and does not alias the shared inputs; with `accumulate` false gemm does not read
    // it (its `read_dst`).
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            dst.as_mut_ptr().cast::<f32>(),
            1,
            dst_rs as isize,
            accumulate,
            lhs.as_ptr(),
            lhs_cs as isize,
            lhs_rs as isize,
            rhs.as_ptr(),
            rhs_cs as isize,
            rhs_rs as isize,
            1.0,
            1.0,
            false,
            false,
            false,
            gemm::Parallelism::None,
        );
    }
}

/// Sums per-chunk partials in chunk order (deterministic), each computed in parallel.
fn sum_over_batch(len: usize, n: usize, partial: impl Fn(usize, &mut [f32]) + Sync) -> Vec<f32> {
    let chunks: Vec<Vec<f32>> = (0..n.div_ceil(BATCH_CHUNK))
        .into_par_iter()
        .map(|chunk| {
            let mut acc = vec![0.0; len];
            for item in chunk * BATCH_CHUNK..((chunk + 1) * BATCH_CHUNK).min(n) {
                partial(item, &mut acc);
            }
            acc
        })
        .collect();
    let mut chunks = chunks.into_iter();
    let mut total = chunks.next().unwrap_or_else(|| vec![0.0; len]);
    for part in chunks {
        total.iter_mut().zip(&part).for_each(|(t, p)| *t += p);
    }
    total
}

/// What a forward adds after the sum, in the same sweep: a per-output-channel bias, then ReLU.
#[derive(Clone, Copy, Debug, Default)]
pub struct Epilogue<'a> {
    /// Bias, one per output channel.
    pub bias: Option<&'a [f32]>,
    /// Whether ReLU follows.
    pub relu: bool,
}

impl Epilogue<'_> {
    /// No bias, no activation: the plain linear map (what the gradients are adjoints of).
    pub const LINEAR: Epilogue<'static> = Epilogue { bias: None, relu: false };

    /// Applies the epilogue to values of output channel `channel`.
    fn apply(&self, channel: usize, values: &mut [f32]) {
        let bias = self.bias.map_or(0.0, |b| b[channel]);
        if self.bias.is_some() || self.relu {
            bias_relu_in_place(values, bias, self.relu);
        }
    }
}

wide_fn! {
    /// `v + bias`, then `max(·, 0)` when `relu`; `<=` keeps a NaN, so a diverged run still shows
    /// in the loss.
    fn bias_relu_in_place(values: &mut [f32], bias: f32, relu: bool) {
        for v in values {
            let b = *v + bias;
            *v = if relu && b <= 0.0 { 0.0 } else { b };
        }
    }
}

/// Pointwise conv `y[n, o, p] = Σ_i w[o, i] · x[n, i, p]` (+ epilogue); `weight` is `[out, in]`.
pub fn pointwise_forward(x: Nchw, out: usize, weight: &[f32], input: &[f32], epilogue: Epilogue) -> Vec<f32> {
    let p = x.plane();
    let cols = if epilogue.relu { (RELU_BLOCK / out.max(1)).clamp(64, p.max(64)) } else { p.max(1) };
    let item = |n: usize, y: &mut [MaybeUninit<f32>]| {
        let xn = &input[n * x.c * p..][..x.c * p];
        for j0 in (0..p).step_by(cols) {
            let j1 = (j0 + cols).min(p);
            gemm_write((out, j1 - j0, x.c), (&mut y[j0..], p), (weight, (x.c, 1)), (&xn[j0..], (p, 1)));
            for (o, row) in y.chunks_mut(p).enumerate() {
                // SAFETY: the GEMM just above wrote columns `j0..j1` of every row.
                epilogue.apply(o, unsafe { assume_written(&mut row[j0..j1]) });
            }
        }
    };
    // SAFETY: the blocks' GEMMs write every column of every row of an item.
    unsafe { par_tasks_written(x.n * out * p, out * p, item) }
}

/// Depthwise conv `y[n, c, r, s] = Σ_(a, b) w[c, a, b] · x[n, c, r + a − pad, s + b − pad]`
/// (zero outside, + epilogue), one plane per task.
pub fn depthwise_forward(x: Nchw, k: usize, weight: &[f32], input: &[f32], epilogue: Epilogue) -> Vec<f32> {
    let plane = x.plane().max(1);
    par_planes(x.len(), (plane, plane), |_| 0.0, |i, y| {
        let c = i % x.c;
        let (taps, xs) = (&weight[c * k * k..][..k * k], &input[i * plane..][..y.len()]);
        if k == 3 {
            depthwise3_plane(x.w, taps, xs, y);
        } else {
            depthwise_plane(x.h, x.w, k, taps, xs, y);
        }
        epilogue.apply(c, y);
    })
}

wide_fn! {
    /// One plane of any odd `k`: one tap at a time over whole rows.
    fn depthwise_plane(h: usize, w: usize, k: usize, taps: &[f32], xs: &[f32], y: &mut [f32]) {
        let pad = k / 2;
        for a in 0..k {
            let (r0, r1) = tap_range(a, pad, h);
            for b in 0..k {
                let (c0, c1) = tap_range(b, pad, w);
                let tap = taps[a * k + b];
                for r in r0..r1 {
                    let u = r + a - pad;
                    let src = &xs[u * w + c0 + b - pad..u * w + c1 + b - pad];
                    let dst = &mut y[r * w + c0..r * w + c1];
                    dst.iter_mut().zip(src).for_each(|(d, s)| *d += tap * s);
                }
            }
        }
    }
}

wide_fn! {
    /// One plane of the 3×3 conv, a row at a time. A row with both neighbours takes its three
    /// input rows in one pass (the output is read and written once instead of nine times); the
    /// first and last rows take theirs one pass each. Both sum in the same order.
    fn depthwise3_plane(w: usize, taps: &[f32], xs: &[f32], y: &mut [f32]) {
        let h = y.len() / w;
        let taps = |a: usize| [taps[3 * a], taps[3 * a + 1], taps[3 * a + 2]];
        for (r, out) in y.chunks_exact_mut(w).enumerate() {
            let rows = [0, 1, 2].map(|a| (r + a).checked_sub(1).filter(|&u| u < h).map(|u| &xs[u * w..(u + 1) * w]));
            match rows {
                [Some(above), Some(row), Some(below)] if w >= 2 => {
                    three_rows(out, [above, row, below], [taps(0), taps(1), taps(2)]);
                }
                _ => {
                    for (a, row) in rows.iter().enumerate() {
                        if let Some(row) = row {
                            one_row(out, row, taps(a));
                        }
                    }
                }
            }
        }
    }
}

/// The contribution of one tap `t0 t1 t2` to an output row: `out[s] += t0·x[s−1] + t1·x[s] +
/// t2·x[s+1]` (zero outside the row).
#[inline(always)]
fn one_row(out: &mut [f32], row: &[f32], [t0, t1, t2]: [f32; 3]) {
    let w = out.len();
    if w == 1 {
        out[0] += t1 * row[0];
        return;
    }
    let last = w - 1;
    out[0] += t1 * row[0] + t2 * row[1];
    let interior = out[1..last].iter_mut().zip(row[..last - 1].iter().zip(&row[1..last]).zip(&row[2..]));
    interior.for_each(|(o, ((l, m), r))| *o += t0 * l + t1 * m + t2 * r);
    out[last] += t0 * row[last - 1] + t1 * row[last];
}

/// [`one_row`] for three rows at once (`w ≥ 2`), with the same sums in the same order.
#[inline(always)]
fn three_rows(out: &mut [f32], rows: [&[f32]; 3], taps: [[f32; 3]; 3]) {
    let (w, last) = (out.len(), out.len() - 1);
    let rows = rows.map(|row| &row[..w]);
    for (row, [_, t1, t2]) in rows.iter().zip(taps) {
        out[0] += t1 * row[0] + t2 * row[1];
    }
    let n = w - 2;
    let [[a0, a1, a2], [b0, b1, b2], [c0, c1, c2]] = rows.map(|row| [&row[..n], &row[1..n + 1], &row[2..n + 2]]);
    let [ta, tb, tc] = taps;
    for (i, o) in out[1..last].iter_mut().enumerate() {
        let a = ta[0] * a0[i] + ta[1] * a1[i] + ta[2] * a2[i];
        let b = tb[0] * b0[i] + tb[1] * b1[i] + tb[2] * b2[i];
        let c = tc[0] * c0[i] + tc[1] * c1[i] + tc[2] * c2[i];
        *o = ((*o + a) + b) + c;
    }
    for (row, [t0, t1, _]) in rows.iter().zip(taps) {
        out[last] += t0 * row[last - 1] + t1 * row[last];
    }
}

/// Input gradient of `y = W·x` per pixel: `gx[n, i, p] = Σ_o w[o, i] · gy[n, o, p]`.
/// `weight` is `[out, in]`, `gy` has `out` channels, the result has `x.c` channels.
pub fn pointwise_input_grad(x: Nchw, out: usize, weight: &[f32], gy: &[f32]) -> Vec<f32> {
    let p = x.plane();
    let item = |n: usize, gx: &mut [MaybeUninit<f32>]| {
        // gx[i×p] = Wᵀ[i×o] · gy[o×p]
        gemm_write((x.c, p, out), (gx, p), (weight, (1, x.c)), (&gy[n * out * p..][..out * p], (p, 1)));
    };
    // SAFETY: each item's GEMM writes all of its `x.c × p` elements.
    unsafe { par_tasks_written(x.len(), x.c * p, item) }
}

/// Weight gradient of the pointwise conv: `gw[o, i] = Σ_n Σ_p gy[n, o, p] · x[n, i, p]`.
pub fn pointwise_weight_grad(x: Nchw, out: usize, input: &[f32], gy: &[f32]) -> Vec<f32> {
    let p = x.plane();
    sum_over_batch(out * x.c, x.n, |n, acc| {
        let gy = &gy[n * out * p..(n + 1) * out * p];
        let xn = &input[n * x.c * p..(n + 1) * x.c * p];
        // acc[o×i] += gy[o×p] · xᵀ[p×i]
        gemm((out, x.c, p), (acc, x.c), true, (gy, (p, 1)), (xn, (1, p)));
    })
}

/// The overlap of a kernel tap `d` (offset `d − pad`) with `len` positions: the output range
/// `lo..hi` whose input `o + d − pad` is in bounds.
fn tap_range(d: usize, pad: usize, len: usize) -> (usize, usize) {
    let lo = pad.saturating_sub(d);
    let hi = (len + pad).saturating_sub(d).min(len);
    (lo, hi.max(lo))
}

/// Input gradient of the depthwise conv: its adjoint is the same SAME conv with every filter
/// rotated by 180° (tap `(a, b)` ↔ `(k−1−a, k−1−b)`, since `pad = (k−1)/2`).
pub fn depthwise_input_grad(x: Nchw, k: usize, weight: &[f32], gy: &[f32]) -> Vec<f32> {
    let rotated: Vec<f32> = weight.chunks(k * k).flat_map(|taps| taps.iter().rev().copied()).collect();
    depthwise_forward(x, k, &rotated, gy, Epilogue::LINEAR)
}

/// Weight gradient of the depthwise conv: `gw[c, a, b] = Σ_n Σ_(r, s) gy[n, c, r, s] ·
/// x[n, c, r + a − pad, s + b − pad]`, one channel per task.
pub fn depthwise_weight_grad(x: Nchw, k: usize, input: &[f32], gy: &[f32]) -> Vec<f32> {
    let (h, w, pad, plane) = (x.h, x.w, k / 2, x.plane());
    let mut gw = vec![0.0; x.c * k * k];
    gw.par_chunks_mut(k * k).enumerate().for_each(|(c, taps)| {
        for n in 0..x.n {
            let offset = (n * x.c + c) * plane;
            let (xs, gy) = (&input[offset..offset + plane], &gy[offset..offset + plane]);
            for a in 0..k {
                let (r0, r1) = tap_range(a, pad, h);
                for b in 0..k {
                    let (c0, c1) = tap_range(b, pad, w);
                    let mut sum = 0.0f32;
                    for r in r0..r1 {
                        let g = &gy[r * w + c0..r * w + c1];
                        let u = r + a - pad;
                        let xr = &xs[u * w + c0 + b - pad..u * w + c1 + b - pad];
                        sum += dot(g, xr);
                    }
                    taps[a * k + b] += sum;
                }
            }
        }
    });
    gw
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Direct definition of the depthwise conv, the oracle of the sweeps. Every gradient is the
    /// adjoint of a linear map, so `⟨gy, f(x)⟩ = ⟨grad_x, x⟩` must hold as well.
    fn depthwise_direct(x: Nchw, k: usize, weight: &[f32], input: &[f32]) -> Vec<f32> {
        let pad = k as isize / 2;
        let mut y = vec![0.0; x.len()];
        for n in 0..x.n {
            for c in 0..x.c {
                for r in 0..x.h {
                    for s in 0..x.w {
                        let mut acc = 0.0;
                        for a in 0..k {
                            for b in 0..k {
                                let (u, v) = (r as isize + a as isize - pad, s as isize + b as isize - pad);
                                if u >= 0 && v >= 0 && (u as usize) < x.h && (v as usize) < x.w {
                                    acc += weight[c * k * k + a * k + b]
                                        * input[((n * x.c + c) * x.h + u as usize) * x.w + v as usize];
                                }
                            }
                        }
                        y[((n * x.c + c) * x.h + r) * x.w + s] = acc;
                    }
                }
            }
        }
        y
    }

    fn pointwise_direct(x: Nchw, out: usize, weight: &[f32], input: &[f32]) -> Vec<f32> {
        let p = x.plane();
        let mut y = vec![0.0; x.n * out * p];
        for n in 0..x.n {
            for o in 0..out {
                for i in 0..x.c {
                    for q in 0..p {
                        y[(n * out + o) * p + q] += weight[o * x.c + i] * input[(n * x.c + i) * p + q];
                    }
                }
            }
        }
        y
    }

    /// Small integers: every product and sum is exact in f32, so the checks are equalities.
    fn ints(len: usize, seed: u32) -> Vec<f32> {
        (0..len as u32).map(|i| ((i.wrapping_mul(2_654_435_761).wrapping_add(seed) >> 27) as f32) - 16.0).collect()
    }

    fn inner(a: &[f32], b: &[f32]) -> f64 {
        a.iter().zip(b).map(|(x, y)| *x as f64 * *y as f64).sum()
    }

    /// The gradient of `L = ⟨gy, f(x)⟩` for a linear `f` is its adjoint applied to `gy`:
    /// `grad[i] = ⟨gy, f(e_i)⟩` for every unit vector `e_i`, checked against the definition.
    fn assert_adjoint(grad: &[f32], gy: &[f32], f: impl Fn(&[f32]) -> Vec<f32>, what: &str) {
        for probe in 0..grad.len() {
            let mut e = vec![0.0; grad.len()];
            e[probe] = 1.0;
            assert_eq!(inner(gy, &f(&e)), grad[probe] as f64, "{what}[{probe}]");
        }
    }

    #[test]
    fn depthwise_gradients_are_the_adjoint_of_the_forward() {
        for (shape, k) in [(Nchw { n: 2, c: 3, h: 5, w: 7 }, 3), (Nchw { n: 5, c: 2, h: 4, w: 3 }, 5), (Nchw { n: 1, c: 1, h: 1, w: 9 }, 3)] {
            let (input, weight, gy) = (ints(shape.len(), 1), ints(shape.c * k * k, 2), ints(shape.len(), 3));
            let gx = depthwise_input_grad(shape, k, &weight, &gy);
            assert_adjoint(&gx, &gy, |e| depthwise_direct(shape, k, &weight, e), &format!("{shape:?} k{k} x"));
            let gw = depthwise_weight_grad(shape, k, &input, &gy);
            assert_adjoint(&gw, &gy, |e| depthwise_direct(shape, k, e, &input), &format!("{shape:?} k{k} w"));
        }
    }

    #[test]
    fn pointwise_gradients_are_the_adjoint_of_the_forward() {
        for (shape, out) in [(Nchw { n: 6, c: 3, h: 2, w: 5 }, 4), (Nchw { n: 1, c: 5, h: 3, w: 1 }, 1)] {
            let (input, weight, gy) = (ints(shape.len(), 4), ints(out * shape.c, 5), ints(shape.n * out * shape.plane(), 6));
            let gx = pointwise_input_grad(shape, out, &weight, &gy);
            assert_adjoint(&gx, &gy, |e| pointwise_direct(shape, out, &weight, e), &format!("{shape:?} x"));
            let gw = pointwise_weight_grad(shape, out, &input, &gy);
            assert_adjoint(&gw, &gy, |e| pointwise_direct(shape, out, e, &input), &format!("{shape:?} w"));
        }
    }

    /// The sweeps against the definitions, on small integers (exact in f32).
    #[test]
    fn forwards_equal_the_definitions() {
        let shapes = [
            (Nchw { n: 2, c: 3, h: 5, w: 7 }, 3),
            (Nchw { n: 3, c: 2, h: 4, w: 3 }, 5),
            (Nchw { n: 1, c: 1, h: 1, w: 9 }, 1),
            // The 3×3 rows at their edges: one column, two columns, one row.
            (Nchw { n: 1, c: 2, h: 3, w: 1 }, 3),
            (Nchw { n: 2, c: 1, h: 3, w: 2 }, 3),
            (Nchw { n: 1, c: 2, h: 1, w: 4 }, 3),
        ];
        for (shape, k) in shapes {
            let (input, weight) = (ints(shape.len(), 7), ints(shape.c * k * k, 8));
            assert_eq!(depthwise_forward(shape, k, &weight, &input, Epilogue::LINEAR), depthwise_direct(shape, k, &weight, &input), "{shape:?} k{k}");
            let out = k + 1;
            let weight = ints(out * shape.c, 9);
            assert_eq!(pointwise_forward(shape, out, &weight, &input, Epilogue::LINEAR), pointwise_direct(shape, out, &weight, &input), "{shape:?} out {out}");
        }
    }

    /// The epilogue is the definition's `relu(conv + bias)`, channel by channel.
    #[test]
    fn epilogue_adds_the_bias_then_clamps() {
        let shape = Nchw { n: 2, c: 3, h: 4, w: 5 };
        let (input, weight, bias) = (ints(shape.len(), 10), ints(shape.c * 9, 11), ints(shape.c, 12));
        let epilogue = |relu| Epilogue { bias: Some(&bias), relu };
        let with_bias = |y: Vec<f32>, channels: usize, relu: bool| -> Vec<f32> {
            let per = shape.plane();
            y.iter().enumerate().map(|(i, v)| v + bias[(i / per) % channels]).map(|v| if relu { v.max(0.0) } else { v }).collect()
        };
        for relu in [false, true] {
            let dw = depthwise_direct(shape, 3, &weight, &input);
            assert_eq!(depthwise_forward(shape, 3, &weight, &input, epilogue(relu)), with_bias(dw, shape.c, relu), "depthwise relu {relu}");
            let pw_weight = ints(3 * shape.c, 13);
            let pw = pointwise_direct(shape, 3, &pw_weight, &input);
            assert_eq!(pointwise_forward(shape, 3, &pw_weight, &input, epilogue(relu)), with_bias(pw, 3, relu), "pointwise relu {relu}");
        }
    }

    /// A 1×1 output larger than one ReLU block is computed block by block, seams included.
    #[test]
    fn pointwise_relu_blocks_cover_the_whole_plane() {
        let (shape, out) = (Nchw { n: 2, c: 2, h: 150, w: 160 }, 3);
        assert!(shape.plane() > RELU_BLOCK / out, "more than one block");
        let (input, weight, bias) = (ints(shape.len(), 14), ints(out * shape.c, 15), ints(out, 16));
        let expected: Vec<f32> = pointwise_direct(shape, out, &weight, &input)
            .iter()
            .enumerate()
            .map(|(i, v)| (v + bias[(i / shape.plane()) % out]).max(0.0))
            .collect();
        assert_eq!(pointwise_forward(shape, out, &weight, &input, Epilogue { bias: Some(&bias), relu: true }), expected);
    }

    #[test]
    fn tap_ranges_cover_exactly_the_in_bounds_outputs() {
        for len in 1..6 {
            for k in [1, 3, 5] {
                let pad = k / 2;
                for d in 0..k {
                    let (lo, hi) = tap_range(d, pad, len);
                    let expected: Vec<usize> = (0..len).filter(|&o| (o + d).checked_sub(pad).is_some_and(|i| i < len)).collect();
                    assert_eq!((lo..hi).collect::<Vec<_>>(), expected, "len {len} k {k} d {d}");
                }
            }
        }
    }
}
