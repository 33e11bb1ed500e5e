//! Fast path of DEPTHWISE_CONV_2D for 3×3, stride 1, dilation 1, depth multiplier 1 — the
//! depthwise layer of every Nano-U block.
//!
//! Same arithmetic as the general kernel. With the channel count `C` known at compile time
//! the 9 taps unroll into vector multiply-adds over channels. Interior pixels (all taps
//! inside the image) use the input offset folded into the bias; TFLite skips padded taps
//! rather than reading them, so border pixels either add the offset per tap (x86-64) or read
//! a window whose outside taps hold the input zero point (Cortex-M), where `x + offset` is 0.
//! RISC-V has no border pixels: every row slides whole, an outside tap's `zp · w` folded into
//! the bias (rows) or known without a read (columns; [`Outside`]).
//!
//! On the Arm DSP extension, depths divisible by 4 run four channels per word
//! ([`crate::dual16`]); elsewhere the interior runs channel by channel (MCUs) or in pixel
//! blocks that vectorize across channels (x86-64). [`depthwise_3x3_upsampled`] is the same
//! conv over a nearest-upsampled image read through the upsampling's row and column maps.

use core::ops::Range;

use super::general::DepthwiseParams;
use crate::dual16::{pack, quad_tap, quad_window_3x3};
use crate::quant::doubled;
use crate::quant::quadrupled::Quadrupled;
use crate::quant::{ChannelRequant, LaneRequant, requant_form};
use crate::shape::{Shape4, Window, valid_taps};

/// Interior output pixels computed together. Their products `x · w` (both int8, offset
/// folded into the bias) are at most 128·127 in magnitude, so they are formed in i16.
const PIXELS: usize = 4;

/// Runs the 3×3 depthwise conv if `c` has a specialisation; returns `false` otherwise.
pub(crate) fn try_depthwise_3x3(p: &DepthwiseParams<'_>, s: Shape4, input: &[i8], filter: &[i8], bias: Option<&[i32]>, rows: Range<usize>, output: &mut [i8]) -> bool {
    match s.c {
        1 => depthwise_3x3::<1, { requant_form::EITHER }>(p, s, input, filter, bias, rows, output),
        2 => depthwise_3x3::<2, { requant_form::EITHER }>(p, s, input, filter, bias, rows, output),
        3 => depthwise_3x3::<3, { requant_form::EITHER }>(p, s, input, filter, bias, rows, output),
        4 => depthwise_3x3::<4, { requant_form::EITHER }>(p, s, input, filter, bias, rows, output),
        8 => depthwise_3x3::<8, { requant_form::EITHER }>(p, s, input, filter, bias, rows, output),
        16 => depthwise_3x3::<16, { requant_form::EITHER }>(p, s, input, filter, bias, rows, output),
        32 => depthwise_3x3::<32, { requant_form::EITHER }>(p, s, input, filter, bias, rows, output),
        _ => return false,
    }
    true
}

crate::cpu::dispatch_simd! {
    /// The 3×3 kernel for exactly `C` channels (any `C`; the stream stages call it directly),
    /// with the requantization variants `FORM` ([`requant_form`]; the caller has checked that
    /// the parameters take a fixed one). Inlined into the MCUs' row stages: out of line, the
    /// RV32 build ran 4 % more instructions.
    #[cfg_attr(not(target_arch = "x86_64"), inline(always))]
    pub(crate) fn depthwise_3x3<const C: usize, const FORM: u8>(p: &DepthwiseParams<'_>, s: Shape4, input: &[i8], filter: &[i8], bias: Option<&[i32]>, rows: Range<usize>, output: &mut [i8]) => depthwise_3x3_impl;
}

/// Whether interior pixels run channel by channel ([`interior_channel_major`]): on cores
/// without wide SIMD (Cortex-M, RISC-V) one channel's 9 weights and one accumulator stay in
/// registers, where the pixel-block form below spills `PIXELS · C` accumulators to the stack.
/// x86-64 keeps the pixel-block form, which vectorizes across channels. Integer wrapping
/// addition is associative, so both orders give identical results (tested).
const CHANNEL_MAJOR: bool = cfg!(not(target_arch = "x86_64"));

/// Interior output pixels `cols` of one row (all 9 taps inside the image), channel by channel.
/// `taps` holds the 3 input rows (`row_len` bytes each) the output row reads; the input
/// offset is folded into `folded_bias`, so each tap is a plain `x · w`. (Measured on the M4: a
/// sliding-window variant that keeps two columns in registers spills more and runs slower.)
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn interior_channel_major<const C: usize, const BYTE_FLOORED: bool>(taps: &[i8], row_len: usize, w: &[[i16; C]; 9], folded_bias: &[i32; C], requant: &ChannelRequant<C>, cols: Range<usize>, pad_left: usize, out_row: &mut [i8]) {
    let (r0, rest) = taps.split_at(row_len);
    let (r1, r2) = rest.split_at(row_len);
    for c in 0..C {
        let wc: [i32; 9] = core::array::from_fn(|t| w[t][c] as i32);
        let lane = requant.lane(c);
        for ox in cols.clone() {
            let at = (ox - pad_left) * C + c;
            // One bounds check per row: the three taps lie within 2·C + 1 bytes.
            let (a, b, d) = (&r0[at..at + 2 * C + 1], &r1[at..at + 2 * C + 1], &r2[at..at + 2 * C + 1]);
            let mut acc = folded_bias[c];
            acc = acc.wrapping_add(a[0] as i32 * wc[0] + a[C] as i32 * wc[1] + a[2 * C] as i32 * wc[2]);
            acc = acc.wrapping_add(b[0] as i32 * wc[3] + b[C] as i32 * wc[4] + b[2 * C] as i32 * wc[5]);
            acc = acc.wrapping_add(d[0] as i32 * wc[6] + d[C] as i32 * wc[7] + d[2 * C] as i32 * wc[8]);
            out_row[ox * C + c] = lane.apply_as::<BYTE_FLOORED>(acc);
        }
    }
}

/// Whether every row runs whole through [`interior_sliding`] (no interior/border split): on
/// RISC-V, whose 31 registers hold the window; the Cortex-M4 spills it (measured slower there).
const SLIDING: bool = cfg!(target_arch = "riscv32");

/// [`interior_channel_major`] as a window sliding along the row, each input column read once:
/// column `j`'s three column sums go to outputs `j`, `j - 1` and `j - 2`, and two running
/// partial sums carry them (as `by_channel_3x3`). Two partials instead of the last two columns'
/// six values free the registers that the nine weights need on RV32 (TinyAgri: 16.69 M →
/// 15.86 M instructions with the pointer walk below). Byte-floored channels whose accumulators
/// stay below 2^29 requantize in the 32-bit [`quadrupled`] form.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn interior_sliding<const C: usize, const BYTE_FLOORED: bool>(rows: [&[i8]; 3], w: &[[i16; C]; 9], folded_bias: &[i32; C], requant: &ChannelRequant<C>, cols: Range<usize>, pad_left: usize, outside: Outside, out_row: &mut [i8]) {
    if cols.is_empty() || C == 0 {
        return;
    }
    let start = (cols.start + outside.left as usize - pad_left) * C;
    let width = outside.real_columns(cols.len()) * C;
    let rows = rows.map(|r| &r[start..start + width]);
    let out_row = &mut out_row[cols.start * C..cols.end * C];
    for c in 0..C {
        let (wc, bias) = outside.fold(core::array::from_fn(|t| w[t][c] as i32), folded_bias[c]);
        let edges = outside.edges(&wc);
        match requant.quadrupled(c).filter(|_| BYTE_FLOORED && doubled::bounded(bias, wc.into_iter())) {
            Some(q) => slide_channel::<C>(rows, &wc, bias, c, cols.len(), edges, out_row, |acc| q.apply(acc), Some((q, false))),
            None if !BYTE_FLOORED => {
                let lane = requant.lane(c);
                slide_channel::<C>(rows, &wc, bias, c, cols.len(), edges, out_row, |acc| lane.apply_as::<false>(acc), None);
            }
            None => floored_slide_in_64_bits::<C>(rows, &wc, bias, c, cols.len(), edges, out_row, requant.lane(c)),
        }
    }
}

/// What of one output row's windows lies outside the image, for [`interior_sliding`]: window
/// rows (`rows[t]`) and a column left of the first output's window and right of the last's.
/// Their taps hold the input zero point `zp` (TFLite skips them; `zp + input_offset` is 0),
/// so an outside row's weights become zero with `zp` times them folded into the bias, and an
/// outside column's sums are `zp` times the weights, known without reading it.
#[derive(Clone, Copy)]
struct Outside {
    rows: [bool; 3],
    left: bool,
    right: bool,
    zp: i32,
}

/// One channel's sums of an outside column for window columns 0, 1 and 2, and whether such a
/// column stands left and right of the row's real ones.
#[derive(Clone, Copy)]
struct Edges {
    sums: [i32; 3],
    left: bool,
    right: bool,
}

impl Outside {
    /// Every tap inside: the interior (what the tests slide over).
    #[cfg(test)]
    const NONE: Self = Self { rows: [false; 3], left: false, right: false, zp: 0 };

    /// The row's window over an image `w` columns wide (3×3, stride 1) when the row runs whole
    /// through [`interior_sliding`]: at most one outside column on either side. `None` for
    /// other paddings, or a row with no window row inside.
    fn of_row(win: &Window, w: usize, rows: (usize, usize), zp: i32) -> Option<Self> {
        let last = (win.out_w + 1).checked_sub(win.pad_left)?;
        (win.pad_left <= 1 && last <= w && win.out_w > 0 && rows.0 < rows.1).then(|| Self {
            rows: core::array::from_fn(|t| !(rows.0..rows.1).contains(&t)),
            left: win.pad_left == 1,
            right: last == w,
            zp,
        })
    }

    /// The input columns `n` outputs read.
    fn real_columns(&self, n: usize) -> usize {
        n + 2 - self.left as usize - self.right as usize
    }

    /// One channel's weights and folded bias with the outside rows' taps moved into the bias.
    fn fold(&self, mut wc: [i32; 9], mut bias: i32) -> ([i32; 9], i32) {
        for (t, wt) in wc.iter_mut().enumerate() {
            if self.rows[t / 3] {
                bias = bias.wrapping_add(self.zp.wrapping_mul(*wt));
                *wt = 0;
            }
        }
        (wc, bias)
    }

    /// The outside column's sums under the (folded) weights `wc`.
    fn edges(&self, wc: &[i32; 9]) -> Edges {
        let sums = core::array::from_fn(|k| self.zp.wrapping_mul(wc[k] + wc[k + 3] + wc[k + 6]));
        Edges { sums, left: self.left, right: self.right }
    }
}

/// [`slide_channel`] of a byte-floored channel in the 64-bit form, for accumulators that could
/// reach 2^29 (no real layer's): out of line, so the loop is not compiled twice into every
/// call site.
#[allow(clippy::too_many_arguments)]
#[inline(never)]
fn floored_slide_in_64_bits<const C: usize>(rows: [&[i8]; 3], wc: &[i32; 9], bias: i32, c: usize, n: usize, edges: Edges, out_row: &mut [i8], lane: LaneRequant) {
    slide_channel::<C>(rows, wc, bias, c, n, edges, out_row, |acc| lane.apply_as::<true>(acc), None);
}

/// Channel `c` of [`interior_sliding`]'s `n` outputs, each accumulator requantized by
/// `requant`. The rows hold the real columns ([`Outside::real_columns`]); an outside column
/// `edges` puts beside them is its sums, read from no memory. `quadrupled`: `requant` is that
/// form (of doubled sums, the weights and bias being doubled, if the flag says so), which RV32
/// runs in assembly.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn slide_channel<const C: usize>(rows: [&[i8]; 3], wc: &[i32; 9], bias: i32, c: usize, n: usize, edges: Edges, out_row: &mut [i8], requant: impl Fn(i32) -> i8, quadrupled: Option<(Quadrupled, bool)>) {
    let real = n + 2 - edges.left as usize - edges.right as usize;
    let width = real * C;
    // Column sums of window column 0, 1, 2 for one input column.
    let sums = |a: i8, b: i8, d: i8| {
        let (a, b, d) = (a as i32, b as i32, d as i32);
        [a * wc[0] + b * wc[3] + d * wc[6], a * wc[1] + b * wc[4] + d * wc[7], a * wc[2] + b * wc[5] + d * wc[8]]
    };
    assert!(c < C && n >= 1 && real >= 1 && rows.iter().all(|r| r.len() >= width) && out_row.len() >= n * C);
    // Window columns 0 and 1 of output 0 (real column `j` is window column `j + left`).
    let skip = edges.left as usize;
    let column = |j: usize| sums(rows[0][j * C + c], rows[1][j * C + c], rows[2][j * C + c]);
    let (q, q1) = (if edges.left { edges.sums } else { column(0) }, column(1 - skip));
    // `pend1`: bias + the sums output `o` has from its window columns 0 and 1;
    // `pend0`: bias + what output `o + 1` has from its window column 0.
    let mut pend1 = bias.wrapping_add(q[0]).wrapping_add(q1[1]);
    let mut pend0 = bias.wrapping_add(q1[0]);
    // Output `o < loop_n` reads real column `o + first` for its window column 2: bytes at
    // `c + (o + first)·C` in the three rows, and writes `c + o·C`. The loop walks one pointer
    // into each, with no index, bounds check or counter (the output pointer ends it), which
    // keeps the nine weights and the partials in registers.
    let (first, loop_n) = (2 - skip, n - edges.right as usize);
    if loop_n > 0 {
        let [p0, p1, p2] = rows.map(|r| r[first * C + c..].as_ptr());
        let out = out_row[c..].as_mut_ptr();
        // Outputs RV32's assembly has done: all but an odd last one.
        #[cfg(target_arch = "riscv32")]
        let done = match quadrupled {
            Some((q, doubled)) if loop_n >= 2 => {
                let mut pend = [pend1, pend0];
                let (fours, two) = (loop_n / 4, loop_n % 4 / 2);
                let (rows, later) = ([p0, p1, p2], 4 * fours * C);
                // SAFETY (each): outputs `o < 4·fours + 2·two ≤ loop_n`, which the loop below
                // may read and write; `quadrupled` is only given for accumulators below 2^29
                // (doubled: 2^30).
                unsafe {
                    use super::rv32_slide::slide;
                    match (doubled, fours > 0) {
                        (true, true) => slide::<C, 1, 4>(rows, out, fours, wc, bias, &mut pend, q),
                        (false, true) => slide::<C, 2, 4>(rows, out, fours, wc, bias, &mut pend, q),
                        _ => {}
                    }
                    if two > 0 {
                        // Output `4·fours`'s bytes: within the rows and the output row.
                        let (rows, out) = (rows.map(|r| r.add(later)), out.add(later));
                        match doubled {
                            true => slide::<C, 1, 2>(rows, out, 1, wc, bias, &mut pend, q),
                            false => slide::<C, 2, 2>(rows, out, 1, wc, bias, &mut pend, q),
                        }
                    }
                }
                [pend1, pend0] = pend;
                4 * fours + 2 * two
            }
            _ => 0,
        };
        #[cfg(not(target_arch = "riscv32"))]
        let done = {
            let _ = quadrupled;
            0
        };
        for o in done..loop_n {
            debug_assert!((o + first) * C + c < width && o * C + c < n * C);
            // SAFETY: `(o + first)·C + c < width` (the last real column is `loop_n - 1 + first
            // = real - 1`), within all three rows, and `o·C + c < n·C`, within `out_row`
            // (asserted above).
            let q = unsafe { sums(*p0.add(o * C), *p1.add(o * C), *p2.add(o * C)) };
            unsafe { *out.add(o * C) = requant(pend1.wrapping_add(q[2])) };
            pend1 = pend0.wrapping_add(q[1]);
            pend0 = bias.wrapping_add(q[0]);
        }
    }
    if edges.right {
        out_row[(n - 1) * C + c] = requant(pend1.wrapping_add(edges.sums[2]));
    }
}

/// Whether interior pixels of depths divisible by 4 take [`interior_quads`]: on cores with the
/// Arm DSP extension one word load and two SXTB16 feed four single-instruction 16-bit
/// multiply-accumulates, where the channel-major loop spends a load per byte.
const QUADS: bool = cfg!(nanou_dsp);

/// Widest depth [`interior_quads`] takes (the packed weights live on the stack).
const MAX_QUAD_C: usize = 16;

/// Per four-channel group and window row, the 3 taps' weights as lane pairs (g, g+2) and
/// (g+1, g+3), the order SXTB16 splits a word into.
type QuadWeights = [[[u32; 6]; 3]; MAX_QUAD_C / 4];

/// Packs `w` for [`quad_window_3x3`] (`C.is_multiple_of(4)`, `C <= MAX_QUAD_C`).
fn pack_quads<const C: usize>(w: &[[i16; C]; 9]) -> QuadWeights {
    let mut wq = [[[0; 6]; 3]; MAX_QUAD_C / 4];
    for (q, rows) in wq.iter_mut().enumerate().take(C / 4) {
        for (ty, row) in rows.iter_mut().enumerate() {
            for (i, v) in row.iter_mut().enumerate() {
                let (t, c) = (ty * 3 + i / 2, 4 * q + i % 2);
                *v = pack(w[t][c], w[t][c + 2]);
            }
        }
    }
    wq
}

/// Channels `g..g + 4` of the output pixel whose 3×3 window starts at `taps[at..]` (rows
/// `row_len` apart), requantized into `out[g..g + 4]`. `BYTE_FLOORED` is
/// [`ChannelRequant::byte_floored`].
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn quad_group<const C: usize, const BYTE_FLOORED: bool>(taps: &[i8], at: usize, row_len: usize, wq: &QuadWeights, g: usize, folded_bias: &[i32; C], requant: &ChannelRequant<C>, out: &mut [i8]) {
    let mut acc = [folded_bias[g], folded_bias[g + 1], folded_bias[g + 2], folded_bias[g + 3]];
    quad_window_3x3::<C>(&mut acc, taps, at, row_len, &wq[g / 4]);
    store_quad::<C, BYTE_FLOORED>(requant, g, acc, out);
}

/// Requantizes the accumulators of channels `g..g + 4` into `out[g..g + 4]`.
#[inline(always)]
fn store_quad<const C: usize, const BYTE_FLOORED: bool>(requant: &ChannelRequant<C>, g: usize, acc: [i32; 4], out: &mut [i8]) {
    if BYTE_FLOORED {
        requant.store_byte_floored_quad(g, acc, &mut out[g..]);
        return;
    }
    for (k, o) in out[g..g + 4].iter_mut().enumerate() {
        *o = requant.apply_lane_as::<false>(g + k, acc[k]);
    }
}

/// Interior output pixels `cols` of one row, four channels per step (`C.is_multiple_of(4)`): the same
/// sums as [`interior_channel_major`], with the channels of a tap split into even and odd
/// 16-bit lanes ([`crate::dual16`]).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn interior_quads<const C: usize, const BYTE_FLOORED: bool>(taps: &[i8], row_len: usize, wq: &QuadWeights, folded_bias: &[i32; C], requant: &ChannelRequant<C>, cols: Range<usize>, pad_left: usize, out_row: &mut [i8]) {
    let out_row = &mut out_row[cols.start * C..cols.end * C];
    for (ox, out) in cols.zip(out_row.chunks_exact_mut(C)) {
        for g in (0..C).step_by(4) {
            quad_group::<C, BYTE_FLOORED>(taps, (ox - pad_left) * C + g, row_len, wq, g, folded_bias, requant, out);
        }
    }
}

/// One output pixel from its 3×3 window `taps`, in which the taps outside the image hold the
/// input zero point: then `x + input_offset` is 0 there, exactly TFLite's skipped tap, so the
/// folded bias applies as in the interior. Few pixels take it, so it stays out of line.
#[inline(never)]
fn border_pixel<const C: usize>(taps: &[[i8; C]; 9], w: &[[i16; C]; 9], wq: &QuadWeights, folded_bias: &[i32; C], requant: &ChannelRequant<C>, out: &mut [i8]) {
    if QUADS && C.is_multiple_of(4) && C <= MAX_QUAD_C {
        return border_quads::<C>(taps, wq, folded_bias, requant, out);
    }
    for (c, o) in out.iter_mut().enumerate().take(C) {
        let mut acc = folded_bias[c];
        for (x, wt) in taps.iter().zip(w) {
            acc = acc.wrapping_add(x[c] as i32 * wt[c] as i32);
        }
        *o = requant.apply_lane(c, acc);
    }
}

/// [`border_pixel`] four channels per step, as the interior ([`quad_group`] on the window).
#[inline(always)]
fn border_quads<const C: usize>(taps: &[[i8; C]; 9], wq: &QuadWeights, folded_bias: &[i32; C], requant: &ChannelRequant<C>, out: &mut [i8]) {
    for g in (0..C).step_by(4) {
        quad_group::<C, false>(taps.as_flattened(), g, 3 * C, wq, g, folded_bias, requant, out);
    }
}

/// What every output row of one call needs: the weights per tap (i16: products of two
/// i16-range values let SSE2 use 16-bit multiplies), the bias with the input offset folded
/// in, the requantization lanes, and, when the four-channel path runs (`quads`), the weights
/// packed for it.
struct Layer<const C: usize> {
    w: [[i16; C]; 9],
    folded_bias: [i32; C],
    requant: ChannelRequant<C>,
    quads: bool,
    wq: QuadWeights,
}

impl<const C: usize> Layer<C> {
    /// The layer for `filter` (`9 · C`, tap-major) and `bias`; `quads` asks for the
    /// four-channel path where the depth allows it.
    #[inline(always)]
    fn new(p: &DepthwiseParams<'_>, filter: &[i8], bias: Option<&[i32]>, quads: bool) -> Self {
        let (mut w, mut bias_c, mut folded_bias) = ([[0_i16; C]; 9], [0_i32; C], [0_i32; C]);
        Self::weights(p, filter, bias, &mut w, &mut bias_c, &mut folded_bias);
        let requant = ChannelRequant::<C>::new(p.multipliers, p.output_offset, p.activation);
        let quads = quads && C.is_multiple_of(4) && C <= MAX_QUAD_C;
        let wq = if quads { pack_quads::<C>(&w) } else { [[[0; 6]; 3]; MAX_QUAD_C / 4] };
        Self { w, folded_bias, requant, quads, wq }
    }

    /// Fills the weights per tap, the bias, and the bias with the input offset folded in.
    /// (Out-parameters: returned as a tuple, the arrays cost the M4 build 1.2 KB of flash.)
    #[inline(always)]
    fn weights(p: &DepthwiseParams<'_>, filter: &[i8], bias: Option<&[i32]>, w: &mut [[i16; C]; 9], bias_c: &mut [i32; C], folded_bias: &mut [i32; C]) {
        for c in 0..C {
            let mut sum = 0_i32;
            for (t, wt) in w.iter_mut().enumerate() {
                wt[c] = filter[t * C + c] as i16;
                sum += wt[c] as i32;
            }
            bias_c[c] = bias.map_or(0, |b| b[c]);
            folded_bias[c] = bias_c[c].wrapping_add(p.input_offset.wrapping_mul(sum));
        }
    }
}

/// One output row of the 3×3 depthwise conv (stride 1, multiplier 1) of a nearest-upsampled
/// image, read through the upsampling so that the upsampled rows never exist: window row `t`
/// reads source row `rows[t]` (`None` outside the image: skipped, as a padded tap), upsampled
/// column `ix` reads source column `cols[ix]`. `out_row` holds `cols.len()` pixels (SAME).
pub(crate) fn depthwise_3x3_upsampled<const C: usize, const FORM: u8>(p: &DepthwiseParams<'_>, rows: [Option<&[i8]>; 3], cols: &[u16], filter: &[i8], bias: Option<&[i32]>, out_row: &mut [i8]) {
    upsampled_row::<C, FORM>(&Layer::<C>::new(p, filter, bias, QUADS), p, rows, cols, out_row);
}

/// [`depthwise_3x3_upsampled`] with the layer prepared (tests pick the four-channel path).
#[inline(always)]
fn upsampled_row<const C: usize, const FORM: u8>(l: &Layer<C>, p: &DepthwiseParams<'_>, rows: [Option<&[i8]>; 3], cols: &[u16], out_row: &mut [i8]) {
    let zero_point = (-p.input_offset) as i8;
    let byte_floored = l.requant.takes_byte_floored::<FORM>();
    // Window rows reading the same source row share one load: rows `0..kr` and `kr..3`.
    let kr = match rows {
        [Some(a), Some(b), Some(c)] => runs_of_two(core::ptr::eq(a, b), core::ptr::eq(b, c)),
        _ => None,
    };
    let merged = match kr {
        Some(kr) if l.quads => Some(merge_taps(l.w.as_flattened(), C, kr)),
        _ => None,
    };
    for (x, out) in out_row.chunks_exact_mut(C).enumerate().take(cols.len()) {
        let ix0 = x as isize - p.window.pad_left as isize;
        let (fx0, fx1) = valid_taps(ix0, 3, 1, cols.len());
        let interior = fx0 == 0 && fx1 == 3;
        let at = |tx: usize| cols[ix0 as usize + tx] as usize * C;
        let kc = if interior { runs_of_two(cols[ix0 as usize] == cols[ix0 as usize + 1], cols[ix0 as usize + 1] == cols[ix0 as usize + 2]) } else { None };
        if let (Some(merged), Some(kr), Some(kc)) = (&merged, kr, kc) {
            // At most 2×2 distinct source pixels: one tap each, with the weights of the
            // window taps that read it summed (exact: integer sums of products).
            let src_rows = [rows[0].unwrap_or_default(), rows[kr % 3].unwrap_or_default()];
            let src_cols = [at(0), at(kc % 3)];
            let (nr, nc) = (1 + (kr < 3) as usize, 1 + (kc < 3) as usize);
            for g in (0..C).step_by(4) {
                let mut acc = [l.folded_bias[g], l.folded_bias[g + 1], l.folded_bias[g + 2], l.folded_bias[g + 3]];
                let w = &merged[kc - 1][g / 4];
                for (rg, row) in src_rows.iter().enumerate().take(nr) {
                    for (cg, &col) in src_cols.iter().enumerate().take(nc) {
                        quad_tap(&mut acc, &row[col + g..], w[rg][cg]);
                    }
                }
                store_upsampled_quad::<C>(&l.requant, byte_floored, g, acc, out);
            }
            continue;
        }
        // Border pixels, depths without the four-channel path, and windows over three distinct
        // source rows or columns (upsampling by less than 2): the gathered window, its outside
        // taps at the input zero point.
        let mut taps = [[zero_point; C]; 9];
        for (ty, row) in rows.iter().enumerate() {
            let Some(row) = row else { continue };
            for tx in fx0..fx1 {
                let at = cols[(ix0 + tx as isize) as usize] as usize * C;
                taps[ty * 3 + tx].copy_from_slice(&row[at..at + C]);
            }
        }
        border_pixel::<C>(&taps, &l.w, &l.wq, &l.folded_bias, &l.requant, out);
    }
}

/// [`store_quad`] with the variant chosen per call.
#[inline(always)]
fn store_upsampled_quad<const C: usize>(requant: &ChannelRequant<C>, byte_floored: bool, g: usize, acc: [i32; 4], out: &mut [i8]) {
    if byte_floored {
        store_quad::<C, true>(requant, g, acc, out);
    } else {
        store_quad::<C, false>(requant, g, acc, out);
    }
}

/// Where three window taps (rows or columns) that read monotonic source indices split into
/// at most two runs of equal sources, given whether taps 0 = 1 and 1 = 2: the first run is
/// `0..k` and the second `k..3` (`k = 3`: one run). `None`: three distinct sources.
fn runs_of_two(first_two: bool, last_two: bool) -> Option<usize> {
    match (first_two, last_two) {
        (true, true) => Some(3),
        (true, false) => Some(2),
        (false, true) => Some(1),
        (false, false) => None,
    }
}

/// The window taps' weights summed per (row run, column run) pair ([`runs_of_two`]: rows
/// `0..kr` / `kr..3`, columns `0..kc` / `kc..3`), indexed `[kc - 1][group][row run][column
/// run]` and packed as lane pairs for [`quad_tap`]. Sums of at most 9 int8 weights fit the
/// 16-bit lanes. Once per row, out of line.
type MergedTaps = [[[[[u32; 2]; 2]; 2]; MAX_QUAD_C / 4]; 3];

#[inline(never)]
fn merge_taps(w: &[i16], c: usize, kr: usize) -> MergedTaps {
    // Run-time depth (`w` is 9 taps of `c` weights, `c <= MAX_QUAD_C`): one instance for
    // every depth, since it runs once per row.
    // Rows first: per row run and window column, the sum over the run's rows.
    let mut by_rows = [[[0_i16; MAX_QUAD_C]; 3]; 2];
    for (t, wt) in w.chunks_exact(c).enumerate().take(9) {
        let (ty, tx) = (t / 3, t % 3);
        for (sum, &v) in by_rows[(ty >= kr) as usize][tx].iter_mut().zip(wt) {
            *sum += v;
        }
    }
    let mut merged = [[[[[0; 2]; 2]; 2]; MAX_QUAD_C / 4]; 3];
    for (kc_idx, per_kc) in merged.iter_mut().enumerate() {
        for (rg, cols) in by_rows.iter().enumerate() {
            let mut sums = [[0_i16; MAX_QUAD_C]; 2];
            for (tx, col) in cols.iter().enumerate() {
                for (sum, &v) in sums[(tx > kc_idx) as usize].iter_mut().zip(col) {
                    *sum += v;
                }
            }
            for (q, group) in per_kc.iter_mut().enumerate().take(c / 4) {
                for (cg, s) in sums.iter().enumerate() {
                    group[rg][cg] = [pack(s[4 * q], s[4 * q + 2]), pack(s[4 * q + 1], s[4 * q + 3])];
                }
            }
        }
    }
    merged
}

/// Output row `out_row` (of `rows`, the image `s`) of a layer tabled for the Arm DSP kernel
/// ([`super::dsp_3x3::table`]), on RV32, `channel(c)` reading channel `c` of the table
/// ([`super::dsp_3x3::channel`]): the table's doubled weights and bias slide as the filter's
/// would (every sum doubled, which the bound of 2^29 on the undoubled sums leaves within i32),
/// and its lanes give the quadrupled requantization, so a row reads each channel's constants
/// once and checks no bound. `false` (nothing written) for a window that does not fold
/// ([`Outside::of_row`]).
#[cfg(any(target_arch = "riscv32", test))]
pub(crate) fn table_row<const C: usize>(channel: impl Fn(usize) -> ([i32; 9], i32, [u32; 3]), p: &DepthwiseParams<'_>, s: Shape4, input: &[i8], out_row: &mut [i8]) -> bool {
    let win = &p.window;
    let iy0 = -(win.pad_top as isize);
    let (fy0, fy1) = valid_taps(iy0, 3, 1, s.h);
    let Some(outside) = Outside::of_row(win, s.w, (fy0, fy1), -p.input_offset) else { return false };
    let row_len = s.w * C;
    let rows = core::array::from_fn(|t| {
        let iy = iy0 + if outside.rows[t] { fy0 } else { t } as isize;
        &input[iy as usize * row_len..][..row_len]
    });
    let width = outside.real_columns(win.out_w) * C;
    let rows = rows.map(|r| &r[..width]);
    let out_row = &mut out_row[..win.out_w * C];
    for c in 0..C {
        let (w2, b2, [m, _, rs]) = channel(c);
        let (w2, b2) = outside.fold(w2, b2);
        let q = Quadrupled::of_lane(m, rs);
        slide_channel::<C>(rows, &w2, b2, c, win.out_w, outside.edges(&w2), out_row, |acc2| q.apply(acc2 >> 1), Some((q, true)));
    }
    true
}

/// Output row `r` by the general kernel: out of line, as no Nano-U layer takes it.
#[inline(never)]
fn general_row(p: &DepthwiseParams<'_>, s: Shape4, input: &[i8], filter: &[i8], bias: Option<&[i32]>, r: usize, out_row: &mut [i8]) {
    super::general::depthwise_rows(p, s, input, filter, bias, s.c, r..r + 1, out_row);
}

#[inline(always)]
fn depthwise_3x3_impl<const C: usize, const FORM: u8>(p: &DepthwiseParams<'_>, s: Shape4, input: &[i8], filter: &[i8], bias: Option<&[i32]>, rows: Range<usize>, output: &mut [i8]) {
    let (mut w, mut bias_c, mut folded_bias) = ([[0_i16; C]; 9], [0_i32; C], [0_i32; C]);
    Layer::<C>::weights(p, filter, bias, &mut w, &mut bias_c, &mut folded_bias);
    let requant = ChannelRequant::<C>::new(p.multipliers, p.output_offset, p.activation);
    let quads = QUADS && C.is_multiple_of(4) && C <= MAX_QUAD_C;
    let wq = if quads { pack_quads::<C>(&w) } else { [[[0; 6]; 3]; MAX_QUAD_C / 4] };
    let win = &p.window;
    let row_len = s.w * C;
    let out_row_len = win.out_w * C;
    let mut out_rows = output.chunks_exact_mut(out_row_len);
    // Output columns whose 3 taps all lie inside the input.
    let x_lo = win.pad_left.min(win.out_w);
    let x_hi = (s.w + win.pad_left).saturating_sub(2).clamp(x_lo, win.out_w);
    // x86-64: byte-floored layers run their interiors over the flattened row (`crate::x86`).
    #[cfg(target_arch = "x86_64")]
    let row_pattern = if requant.takes_byte_floored::<FORM>() { crate::x86::depthwise_3x3::RowPattern::new::<C>(&w, &folded_bias, &requant) } else { None };
    for r in rows {
        let (b, oy) = (r / win.out_h, r % win.out_h);
        {
            let iy0 = oy as isize - win.pad_top as isize;
            let (fy0, fy1) = valid_taps(iy0, 3, 1, s.h);
            let out_row = out_rows.next().unwrap_or_default();
            let full_rows = fy0 == 0 && fy1 == 3;
            // RISC-V: every row slides whole, its outside taps folded in (no border pixels); a
            // padding that cannot fold runs the general kernel, so no other path is linked.
            if SLIDING && !quads {
                match Outside::of_row(win, s.w, (fy0, fy1), -p.input_offset) {
                    Some(outside) => {
                        let rows = core::array::from_fn(|t| {
                            let iy = iy0 + if outside.rows[t] { fy0 } else { t } as isize;
                            &input[s.offset(b, iy as usize, 0, 0)..][..row_len]
                        });
                        if requant.takes_byte_floored::<FORM>() {
                            interior_sliding::<C, true>(rows, &w, &folded_bias, &requant, 0..win.out_w, win.pad_left, outside, out_row);
                        } else {
                            interior_sliding::<C, false>(rows, &w, &folded_bias, &requant, 0..win.out_w, win.pad_left, outside, out_row);
                        }
                    }
                    None => general_row(p, s, input, filter, bias, r, out_row),
                }
                continue;
            }
            // The pixels the x86-64 row kernels wrote (the interior, or with AVX2 every pixel).
            #[cfg(target_arch = "x86_64")]
            let done = row_pattern.as_ref().and_then(|pat| crate::x86::depthwise_3x3::row::<C>(pat, input, s, b, iy0, (-p.input_offset) as i8, x_lo..x_hi, win.out_w, win.pad_left, out_row));
            #[cfg(not(target_arch = "x86_64"))]
            let done: Option<Range<usize>> = None;
            let mut ox = 0;
            while ox < win.out_w {
                if let Some(d) = &done
                    && ox == d.start
                    && d.end > ox
                {
                    ox = d.end;
                    continue;
                }
                if CHANNEL_MAJOR && full_rows && ox == x_lo && x_hi > x_lo {
                    let base = s.offset(b, iy0 as usize, 0, 0);
                    let taps = &input[base..base + 3 * row_len];
                    if quads && requant.takes_byte_floored::<FORM>() {
                        interior_quads::<C, true>(taps, row_len, &wq, &folded_bias, &requant, x_lo..x_hi, win.pad_left, out_row);
                    } else if quads {
                        interior_quads::<C, false>(taps, row_len, &wq, &folded_bias, &requant, x_lo..x_hi, win.pad_left, out_row);
                    } else if requant.takes_byte_floored::<FORM>() {
                        interior_channel_major::<C, true>(taps, row_len, &w, &folded_bias, &requant, x_lo..x_hi, win.pad_left, out_row);
                    } else {
                        interior_channel_major::<C, false>(taps, row_len, &w, &folded_bias, &requant, x_lo..x_hi, win.pad_left, out_row);
                    }
                    ox = x_hi;
                    continue;
                }
                if CHANNEL_MAJOR {
                    // Cortex-M: everything but the interior is border.
                    let ix0 = ox as isize - win.pad_left as isize;
                    let (fx0, fx1) = valid_taps(ix0, 3, 1, s.w);
                    let mut taps = [[(-p.input_offset) as i8; C]; 9];
                    for ty in fy0..fy1 {
                        for tx in fx0..fx1 {
                            let at = s.offset(b, (iy0 + ty as isize) as usize, (ix0 + tx as isize) as usize, 0);
                            taps[ty * 3 + tx].copy_from_slice(&input[at..at + C]);
                        }
                    }
                    border_pixel::<C>(&taps, &w, &wq, &folded_bias, &requant, &mut out_row[ox * C..][..C]);
                    ox += 1;
                    continue;
                }
                if full_rows && ox >= x_lo && ox + PIXELS <= x_hi {
                    // PIXELS interior pixels: one contiguous input run per tap.
                    let mut acc = [folded_bias; PIXELS];
                    let base = s.offset(b, iy0 as usize, ox - win.pad_left, 0);
                    for ty in 0..3 {
                        let run = &input[base + ty * row_len..][..(PIXELS + 2) * C];
                        for tx in 0..3 {
                            let wt = &w[ty * 3 + tx];
                            for (px, a) in acc.iter_mut().enumerate() {
                                let x = &run[(px + tx) * C..][..C];
                                for c in 0..C {
                                    a[c] = a[c].wrapping_add((x[c] as i16 * wt[c]) as i32);
                                }
                            }
                        }
                    }
                    for (px, a) in acc.iter().enumerate() {
                        requant.apply(a, &mut out_row[(ox + px) * C..][..C]);
                    }
                    ox += PIXELS;
                    continue;
                }
                let ix0 = ox as isize - win.pad_left as isize;
                let (fx0, fx1) = valid_taps(ix0, 3, 1, s.w);
                let mut acc;
                if full_rows && fx0 == 0 && fx1 == 3 {
                    acc = folded_bias;
                    let base = s.offset(b, iy0 as usize, ix0 as usize, 0);
                    for ty in 0..3 {
                        let px = &input[base + ty * row_len..][..3 * C];
                        for tx in 0..3 {
                            let wt = &w[ty * 3 + tx];
                            let x = &px[tx * C..][..C];
                            for c in 0..C {
                                acc[c] = acc[c].wrapping_add((x[c] as i16 * wt[c]) as i32);
                            }
                        }
                    }
                } else {
                    acc = bias_c;
                    for ty in fy0..fy1 {
                        let iy = (iy0 + ty as isize) as usize;
                        for tx in fx0..fx1 {
                            let ix = (ix0 + tx as isize) as usize;
                            let x = &input[s.offset(b, iy, ix, 0)..][..C];
                            let wt = &w[ty * 3 + tx];
                            for c in 0..C {
                                acc[c] = acc[c].wrapping_add((x[c] as i32 + p.input_offset) * wt[c] as i32);
                            }
                        }
                    }
                }
                requant.apply(&acc, &mut out_row[ox * C..][..C]);
                ox += 1;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use std::vec;
    use std::vec::Vec;

    use super::*;
    use crate::test_bytes::bytes;
    use crate::quant::{FixedMultiplier, FusedActivation, QuantParams};
    use crate::shape::{Padding, WindowSpec};


    /// What the interior and border forms take, from a layer's filter (tap-major), bias and
    /// parameters: the weights per tap, the bias with the input offset folded in, the lanes.
    fn unpacked<const C: usize>(p: &DepthwiseParams<'_>, filter: &[i8], bias: &[i32]) -> ([[i16; C]; 9], [i32; C], ChannelRequant<C>) {
        let wt = core::array::from_fn(|t| core::array::from_fn(|c| filter[t * C + c] as i16));
        let folded = core::array::from_fn(|c| bias[c] + p.input_offset * (0..9).map(|t| filter[t * C + c] as i32).sum::<i32>());
        (wt, folded, ChannelRequant::<C>::new(p.multipliers, p.output_offset, p.activation))
    }

    /// The channel-major, sliding and four-channel interiors (what Cortex-M and RISC-V run) equal the
    /// kernel's output on every interior pixel, whichever form the host build runs.
    fn check<const C: usize>(h: usize, w: usize, seed: u32, out_zero_point: i32) {
        check_with::<C>(h, w, seed, out_zero_point, 0);
    }

    /// [`check`] with `big` added to channel 0's bias, and its scale made small enough to keep
    /// its outputs in range: a `big` near 2^29 takes RV32's 32-bit requantization out.
    fn check_with<const C: usize>(h: usize, w: usize, seed: u32, out_zero_point: i32, big: i32) {
        let s = Shape4::new(1, h, w, C);
        let x = bytes(seed, s.len());
        let filter = bytes(seed ^ 0xabcd, 9 * C);
        let bias: Vec<i32> = (0..C).map(|c| c as i32 * 211 - 900 + if c == 0 { big } else { 0 }).collect();
        let scales: Vec<f32> = (0..C).map(|c| if c == 0 && big != 0 { 1e-8 } else { 0.003 + c as f32 * 2e-4 }).collect();
        let mut m = vec![FixedMultiplier::default(); C];
        let qi = QuantParams { scale: 0.05, zero_point: -11 };
        let qo = QuantParams { scale: 0.2, zero_point: out_zero_point };
        let p = DepthwiseParams::new(WindowSpec::new(Padding::Same, 3, 3, 1, 1), 1, s, qi, &scales, qo, FusedActivation::Relu, &mut m).unwrap();
        let mut want = vec![0_i8; s.len()];
        depthwise_3x3_impl::<C, { requant_form::EITHER }>(&p, s, &x, &filter, Some(&bias), 0..h, &mut want);

        let (wt, folded, requant) = unpacked::<C>(&p, &filter, &bias);
        let row_len = w * C;
        for oy in 1..h - 1 {
            let mut got = want[oy * row_len..][..row_len].to_vec();
            got[C..row_len - C].fill(0x55);
            let taps = &x[(oy - 1) * row_len..][..3 * row_len];
            interior_channel_major::<C, false>(taps, row_len, &wt, &folded, &requant, 1..w - 1, 1, &mut got);
            assert_eq!(&got[..], &want[oy * row_len..][..row_len], "C={C} row {oy}");
            if requant.byte_floored() {
                got[C..row_len - C].fill(0x55);
                interior_channel_major::<C, true>(taps, row_len, &wt, &folded, &requant, 1..w - 1, 1, &mut got);
                assert_eq!(&got[..], &want[oy * row_len..][..row_len], "byte-floored C={C} row {oy}");
            }
            let rows = [&taps[..row_len], &taps[row_len..2 * row_len], &taps[2 * row_len..]];
            got[C..row_len - C].fill(0x55);
            interior_sliding::<C, false>(rows, &wt, &folded, &requant, 1..w - 1, 1, Outside::NONE, &mut got);
            assert_eq!(&got[..], &want[oy * row_len..][..row_len], "sliding C={C} row {oy}");
            if requant.byte_floored() {
                got[C..row_len - C].fill(0x55);
                interior_sliding::<C, true>(rows, &wt, &folded, &requant, 1..w - 1, 1, Outside::NONE, &mut got);
                assert_eq!(&got[..], &want[oy * row_len..][..row_len], "sliding byte-floored C={C} row {oy}");
            }
            if C.is_multiple_of(4) {
                if requant.byte_floored() {
                    got[C..row_len - C].fill(0x55);
                    interior_quads::<C, true>(taps, row_len, &pack_quads(&wt), &folded, &requant, 1..w - 1, 1, &mut got);
                    assert_eq!(&got[..], &want[oy * row_len..][..row_len], "quads C={C} row {oy}");
                }
                got[C..row_len - C].fill(0x55);
                interior_quads::<C, false>(taps, row_len, &pack_quads(&wt), &folded, &requant, 1..w - 1, 1, &mut got);
                assert_eq!(&got[..], &want[oy * row_len..][..row_len], "quads (two roundings) C={C} row {oy}");
            }
        }
    }

    /// The zero-point-padded border pixel (what Cortex-M runs off the interior)
    /// equals the kernel on every border pixel, padding on all four sides.
    fn check_border<const C: usize>(h: usize, w: usize, seed: u32) {
        let s = Shape4::new(1, h, w, C);
        let x = bytes(seed, s.len());
        let filter = bytes(seed ^ 0x1234, 9 * C);
        let bias: Vec<i32> = (0..C).map(|c| c as i32 * 97 - 300).collect();
        let scales: Vec<f32> = (0..C).map(|c| 0.004 + c as f32 * 3e-4).collect();
        let mut m = vec![FixedMultiplier::default(); C];
        let qi = QuantParams { scale: 0.05, zero_point: 9 };
        let qo = QuantParams { scale: 0.2, zero_point: -3 };
        let p = DepthwiseParams::new(WindowSpec::new(Padding::Same, 3, 3, 1, 1), 1, s, qi, &scales, qo, FusedActivation::None, &mut m).unwrap();
        let mut want = vec![0_i8; s.len()];
        depthwise_3x3_impl::<C, { requant_form::EITHER }>(&p, s, &x, &filter, Some(&bias), 0..h, &mut want);
        let (wt, folded, requant) = unpacked::<C>(&p, &filter, &bias);
        for oy in 0..h {
            for ox in (0..w).filter(|&ox| oy == 0 || oy == h - 1 || ox == 0 || ox == w - 1) {
                let mut taps = [[qi.zero_point as i8; C]; 9];
                for (t, tap) in taps.iter_mut().enumerate() {
                    let (iy, ix) = ((oy + t / 3) as isize - 1, (ox + t % 3) as isize - 1);
                    if (0..h as isize).contains(&iy) && (0..w as isize).contains(&ix) {
                        tap.copy_from_slice(&x[(iy as usize * w + ix as usize) * C..][..C]);
                    }
                }
                let mut got = vec![0_i8; C];
                border_pixel::<C>(&taps, &wt, &pack_quads(&wt), &folded, &requant, &mut got);
                assert_eq!(got, want[(oy * w + ox) * C..][..C], "C={C} pixel ({oy}, {ox})");
                if C.is_multiple_of(4) {
                    got.fill(0x55);
                    border_quads::<C>(&taps, &pack_quads(&wt), &folded, &requant, &mut got);
                    assert_eq!(got, want[(oy * w + ox) * C..][..C], "quads C={C} pixel ({oy}, {ox})");
                }
            }
        }
    }

    /// Whole rows through the sliding window (what RISC-V runs), outside rows and columns
    /// folded in, equal the kernel on every pixel: SAME and VALID, images 1 to 5 wide and
    /// tall, both requantization forms.
    fn check_rows<const C: usize>(h: usize, w: usize, padding: Padding, seed: u32, out_zero_point: i32) {
        let s = Shape4::new(1, h, w, C);
        let x = bytes(seed, s.len());
        let filter = bytes(seed ^ 0x4321, 9 * C);
        let bias: Vec<i32> = (0..C).map(|c| c as i32 * 131 - 500).collect();
        let scales: Vec<f32> = (0..C).map(|c| 0.004 + c as f32 * 3e-4).collect();
        let mut m = vec![FixedMultiplier::default(); C];
        let qi = QuantParams { scale: 0.05, zero_point: 13 };
        let qo = QuantParams { scale: 0.2, zero_point: out_zero_point };
        let p = DepthwiseParams::new(WindowSpec::new(padding, 3, 3, 1, 1), 1, s, qi, &scales, qo, FusedActivation::Relu, &mut m).unwrap();
        let win = p.window;
        let mut want = vec![0_i8; win.out_h * win.out_w * C];
        depthwise_3x3_impl::<C, { requant_form::EITHER }>(&p, s, &x, &filter, Some(&bias), 0..win.out_h, &mut want);
        let (wt, folded, requant) = unpacked::<C>(&p, &filter, &bias);
        for oy in 0..win.out_h {
            let iy0 = oy as isize - win.pad_top as isize;
            let (fy0, fy1) = valid_taps(iy0, 3, 1, h);
            let outside = Outside::of_row(&win, w, (fy0, fy1), -p.input_offset).expect("a 3×3 SAME or VALID row");
            let row = |t: usize| {
                let iy = (iy0 + if outside.rows[t] { fy0 } else { t } as isize) as usize;
                &x[iy * w * C..][..w * C]
            };
            let rows = [row(0), row(1), row(2)];
            let want = &want[oy * win.out_w * C..][..win.out_w * C];
            let mut got = vec![0x55_i8; win.out_w * C];
            interior_sliding::<C, false>(rows, &wt, &folded, &requant, 0..win.out_w, win.pad_left, outside, &mut got);
            assert_eq!(got, want, "C={C} {h}×{w} {padding:?} row {oy}");
            if requant.byte_floored() {
                got.fill(0x55);
                interior_sliding::<C, true>(rows, &wt, &folded, &requant, 0..win.out_w, win.pad_left, outside, &mut got);
                assert_eq!(got, want, "byte-floored C={C} {h}×{w} {padding:?} row {oy}");
            }
        }
    }

    #[test]
    fn whole_rows_sliding_equal_the_kernel() {
        for zp in [-128, 4] {
            for (h, w) in [(1, 1), (1, 4), (2, 2), (3, 5), (5, 3), (4, 7)] {
                check_rows::<1>(h, w, Padding::Same, 1, zp);
                check_rows::<3>(h, w, Padding::Same, 2, zp);
                check_rows::<8>(h, w, Padding::Same, 3, zp);
            }
            check_rows::<4>(3, 3, Padding::Valid, 4, zp);
            check_rows::<4>(5, 6, Padding::Valid, 5, zp);
            check_rows::<16>(4, 4, Padding::Same, 6, zp);
        }
    }

    /// The four-channel gather over an upsampled source (what Cortex-M4 runs), with the taps
    /// that read one source pixel merged or not, equals the gathered-window path, which
    /// `stream::fixed`'s tests tie to resize + depthwise.
    fn check_upsampled_quads<const C: usize>(seed: u32, zp: i32) {
        let (src_w, up_w) = (4, 12);
        let data: Vec<Vec<i8>> = (0..3).map(|r| bytes(seed + r, src_w * C)).collect();
        let (a, b, c) = (Some(&data[0][..]), Some(&data[1][..]), Some(&data[2][..]));
        let filter = bytes(seed ^ 0x99, 9 * C);
        let bias: Vec<i32> = (0..C).map(|c| c as i32 * 41 - 200).collect();
        let scales: Vec<f32> = (0..C).map(|c| 0.003 + c as f32 * 2e-4).collect();
        let mut m = vec![FixedMultiplier::default(); C];
        let (qi, qo) = (QuantParams { scale: 0.05, zero_point: 3 }, QuantParams { scale: 0.2, zero_point: zp });
        let p = DepthwiseParams::new(WindowSpec::new(Padding::Same, 3, 3, 1, 1), 1, Shape4::new(1, 3, up_w, C), qi, &scales, qo, FusedActivation::Relu, &mut m).unwrap();
        // Column maps of ×3, ×2 (padded to the width) and ×1 (no two taps share a pixel).
        let maps: [Vec<u16>; 3] = [(0..up_w).map(|ix| (ix / 3) as u16).collect(), (0..up_w).map(|ix| (ix / 2).min(src_w - 1) as u16).collect(), (0..up_w).map(|ix| (ix % src_w) as u16).collect()];
        for rows in [[a, a, b], [a, b, b], [a, a, a], [a, b, c], [None, a, a]] {
            for cols in &maps {
                let (mut want, mut got) = (vec![0_i8; up_w * C], vec![0x55_i8; up_w * C]);
                upsampled_row::<C, { requant_form::EITHER }>(&Layer::<C>::new(&p, &filter, Some(&bias), false), &p, rows, cols, &mut want);
                upsampled_row::<C, { requant_form::EITHER }>(&Layer::<C>::new(&p, &filter, Some(&bias), true), &p, rows, cols, &mut got);
                assert_eq!(got, want, "C={C} zero point {zp} cols {cols:?}");
            }
        }
    }

    #[test]
    fn upsampled_quads_equal_the_gathered_window() {
        for zp in [-128, 6] {
            check_upsampled_quads::<4>(1, zp);
            check_upsampled_quads::<8>(2, zp);
            check_upsampled_quads::<16>(3, zp);
        }
    }

    #[test]
    fn border_pixels_equal_the_kernel() {
        check_border::<1>(3, 4, 7);
        check_border::<3>(5, 6, 8);
        check_border::<4>(3, 5, 11);
        check_border::<8>(4, 3, 9);
        check_border::<16>(2, 2, 10);
    }

    #[test]
    fn interiors_beyond_the_32_bit_bound_equal_the_kernel() {
        // Channel 0's accumulators could pass 2^29 in magnitude: the 64-bit form.
        for big in [(1 << 29) - 1000, -(1 << 29) + 1000] {
            check_with::<4>(4, 6, 7, -128, big);
            check_with::<8>(3, 5, 8, -128, big);
        }
    }

    #[test]
    fn channel_major_interior_equals_the_kernel() {
        // Zero point -128 with ReLU takes the byte-floored form; 4 the general one.
        for zp in [-128, 4] {
            check::<1>(4, 5, 1, zp);
            check::<3>(5, 9, 2, zp);
            check::<4>(6, 7, 3, zp);
            check::<8>(4, 12, 4, zp);
            check::<16>(5, 6, 5, zp);
        }
    }
}
