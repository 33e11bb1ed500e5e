//! Fast path of CONV_2D for pointwise (1×1, stride 1) convolutions, the bulk of Nano-U.
//!
//! Same arithmetic as the general kernel ([`super::general`]); only the loop structure differs: the filter
//! is transposed onto the stack so each input channel updates all `CO` accumulators with
//! one vector multiply-add, and the input offset is folded into the bias
//! (`Σ (x + off)·w = Σ x·w + off·Σ w`, exact in wrapping i32 arithmetic). A 1×1 window
//! never touches padding, so the fold is valid for every pixel.

use super::general::{ConvParams, dot_with_offset, finish};
#[cfg(feature = "fast-paths")]
use crate::quant::doubled;
#[cfg(feature = "fast-paths")]
use crate::quant::quadrupled::Quadrupled;
#[cfg(feature = "fast-paths")]
use crate::quant::{ChannelRequant, requant_form};

/// Widest input depth the stack-transposed filter supports.
#[cfg(feature = "fast-paths")]
const MAX_IN_C: usize = 64;

/// Pixels computed together in the main loop.
#[cfg(feature = "fast-paths")]
const PIXELS: usize = 4;

/// Pointwise conv of `input` (pixels × `in_c`) into `output` (pixels × `out_c`); sizes are
/// checked by the callers.
pub(crate) fn pointwise(p: &ConvParams<'_>, in_c: usize, out_c: usize, input: &[i8], filter: &[i8], bias: Option<&[i32]>, output: &mut [i8]) {
    #[cfg(feature = "fast-paths")]
    if try_pointwise(p, in_c, out_c, input, filter, bias, output) {
        return;
    }
    pointwise_general(p, in_c, out_c, input, filter, bias, output);
}

/// Depths without a specialisation, and the stream stages built for flash
/// (`stream::compact`): a plain dot product per output channel, one instance for every depth.
pub(crate) fn pointwise_general(p: &ConvParams<'_>, in_c: usize, out_c: usize, input: &[i8], filter: &[i8], bias: Option<&[i32]>, output: &mut [i8]) {
    for (x, out) in input.chunks_exact(in_c).zip(output.chunks_exact_mut(out_c)) {
        for (oc, (o, w)) in out.iter_mut().zip(filter.chunks_exact(in_c)).enumerate() {
            let acc = dot_with_offset(x, w, p.input_offset);
            *o = finish(acc, bias.map_or(0, |b| b[oc]), p.multipliers[oc], p.output_offset, p.activation);
        }
    }
}

/// Runs the pointwise conv if `out_c` has a specialisation; returns `false` otherwise.
#[cfg(feature = "fast-paths")]
fn try_pointwise(p: &ConvParams<'_>, in_c: usize, out_c: usize, input: &[i8], filter: &[i8], bias: Option<&[i32]>, output: &mut [i8]) -> bool {
    if in_c > MAX_IN_C || in_c == 0 {
        return false;
    }
    if fixed_depth(p, in_c, out_c, input, filter, bias, output) {
        return true;
    }
    match out_c {
        1 => pointwise_co::<1>(p, in_c, input, filter, bias, output),
        2 => pointwise_co::<2>(p, in_c, input, filter, bias, output),
        3 => pointwise_co::<3>(p, in_c, input, filter, bias, output),
        4 => pointwise_co::<4>(p, in_c, input, filter, bias, output),
        8 => pointwise_co::<8>(p, in_c, input, filter, bias, output),
        16 => pointwise_co::<16>(p, in_c, input, filter, bias, output),
        32 => pointwise_co::<32>(p, in_c, input, filter, bias, output),
        _ => return false,
    }
    true
}

/// Both depths known at compile time for the shapes Nano-U uses: the whole filter sits in
/// registers and the channel loops unroll completely.
#[cfg(feature = "fast-paths")]
fn fixed_depth(p: &ConvParams<'_>, in_c: usize, out_c: usize, input: &[i8], filter: &[i8], bias: Option<&[i32]>, output: &mut [i8]) -> bool {
    macro_rules! table {
        ($(($ci:literal, $co:literal)),*) => {
            match (in_c, out_c) {
                $(($ci, $co) => pointwise_fixed::<$ci, $co, { requant_form::EITHER }>(p, input, filter, bias, output),)*
                _ => return false,
            }
        };
    }
    table!((3, 4), (4, 4), (4, 8), (8, 8), (8, 16), (16, 16), (16, 8), (8, 4), (4, 1), (3, 8), (16, 4), (8, 1));
    true
}

#[cfg(feature = "fast-paths")]
crate::cpu::dispatch_simd! {
    /// The pointwise conv for exactly `CI → CO` channels (any depths; the stream stages call it
    /// directly for the shapes a compiled model has), with the requantization variants `FORM`
    /// ([`requant_form`]; the caller has checked that the parameters take a fixed one). The filter is transposed onto the stack:
    /// `CI · CO · 2` bytes.
    pub(crate) fn pointwise_fixed<const CI: usize, const CO: usize, const FORM: u8>(p: &ConvParams<'_>, input: &[i8], filter: &[i8], bias: Option<&[i32]>, output: &mut [i8]) => pointwise_fixed_impl;
}

#[inline(always)]
#[cfg(feature = "fast-paths")]
fn pointwise_fixed_impl<const CI: usize, const CO: usize, const FORM: u8>(p: &ConvParams<'_>, input: &[i8], filter: &[i8], bias: Option<&[i32]>, output: &mut [i8]) {
    let mut wt = [[0_i16; CO]; CI];
    let mut folded_bias = [0_i32; CO];
    for (oc, row) in filter.chunks_exact(CI).enumerate().take(CO) {
        let mut sum = 0_i32;
        for (ic, &w) in row.iter().enumerate() {
            wt[ic][oc] = w as i16;
            sum += w as i32;
        }
        folded_bias[oc] = bias.map_or(0, |b| b[oc]).wrapping_add(p.input_offset.wrapping_mul(sum));
    }
    let requant = ChannelRequant::<CO>::new(p.multipliers, p.output_offset, p.activation);
    if DUAL && CI.is_multiple_of(4) && CI <= 16 {
        if requant.takes_byte_floored::<FORM>() {
            pointwise_pairs::<CI, CO, true>(input, filter, &folded_bias, &requant, output);
        } else {
            pointwise_pairs::<CI, CO, false>(input, filter, &folded_bias, &requant, output);
        }
        return;
    }
    #[cfg(target_arch = "x86_64")]
    if crate::x86::pointwise_vnni::try_pointwise::<CI, CO>(input, filter, &folded_bias, &requant, requant.takes_byte_floored::<FORM>(), output) {
        return;
    }
    // AVX2: the whole 32-byte steps by VPMADDWD; the pixels left over take the loops below.
    #[cfg(target_arch = "x86_64")]
    let (input, output) = {
        let done = crate::x86::pointwise_avx2::try_pointwise::<CI, CO>(input, filter, &folded_bias, &requant, requant.takes_byte_floored::<FORM>(), output);
        (&input[done * CI..], &mut output[done * CO..])
    };
    if DOTS || (DUAL && !CI.is_multiple_of(4)) {
        if requant.takes_byte_floored::<FORM>() {
            pointwise_dots::<CI, CO, true>(input, filter, &folded_bias, &requant, output);
        } else {
            pointwise_dots::<CI, CO, false>(input, filter, &folded_bias, &requant, output);
        }
        return;
    }
    if requant.takes_byte_floored::<FORM>() {
        pointwise_channels::<CI, CO, true>(input, &wt, &folded_bias, &requant, output);
    } else {
        pointwise_channels::<CI, CO, false>(input, &wt, &folded_bias, &requant, output);
    }
}

/// Whether [`pointwise_fixed`] runs as [`pointwise_dots`]: on RISC-V, which has no SIMD but
/// registers enough for a whole pixel, where the loop over the transposed filter keeps `CO`
/// accumulators and spills them (8.8 instructions a multiply-accumulate at 16 → 16). The
/// Cortex-M4 takes it too for input depths the lane pairs do not (TinyAgri's 3 → 4: 1 KB
/// less flash, 0.3 % fewer instructions).
#[cfg(feature = "fast-paths")]
const DOTS: bool = cfg!(target_arch = "riscv32");

/// [`pointwise_fixed`] as one dot product per output channel: the pixel's `CI` values are read
/// once into registers, each channel's weights straight from `filter` (`CO × CI`).
/// `BYTE_FLOORED` as in [`pointwise_channels`].
#[inline(always)]
#[cfg(feature = "fast-paths")]
fn pointwise_dots<const CI: usize, const CO: usize, const BYTE_FLOORED: bool>(input: &[i8], filter: &[i8], folded_bias: &[i32; CO], requant: &ChannelRequant<CO>, output: &mut [i8]) {
    let filter = &filter[..CI * CO];
    // Byte-floored layers whose accumulators stay below 2^29 requantize in the 32-bit form.
    let quads: [Option<Quadrupled>; CO] = core::array::from_fn(|oc| requant.quadrupled(oc).filter(|_| doubled::bounded(folded_bias[oc], filter[oc * CI..][..CI].iter().map(|&w| w as i32))));
    if BYTE_FLOORED && quads.iter().all(Option::is_some) {
        let quads = quads.map(Option::unwrap_or_default);
        return dots::<CI, CO>(input, filter, folded_bias, output, |oc, acc| quads[oc].apply(acc));
    }
    if !BYTE_FLOORED {
        return dots::<CI, CO>(input, filter, folded_bias, output, |oc, acc| requant.apply_lane_as::<false>(oc, acc));
    }
    floored_dots_in_64_bits::<CO>(CI, input, filter, folded_bias, requant, output);
}

/// [`pointwise_dots`] of a byte-floored layer in the 64-bit form, for accumulators that could
/// reach 2^29 (no real layer's): one loop over a run-time input depth, out of line, so the
/// unrolled loop is not compiled twice into every layer.
#[inline(never)]
#[cfg(feature = "fast-paths")]
fn floored_dots_in_64_bits<const CO: usize>(ci: usize, input: &[i8], filter: &[i8], folded_bias: &[i32; CO], requant: &ChannelRequant<CO>, output: &mut [i8]) {
    for (x, out) in input.chunks_exact(ci).zip(output.chunks_exact_mut(CO)) {
        for (oc, (o, w)) in out.iter_mut().zip(filter.chunks_exact(ci)).enumerate() {
            let acc = x.iter().zip(w).fold(folded_bias[oc], |acc, (&x, &w)| acc.wrapping_add(x as i32 * w as i32));
            *o = requant.apply_lane_as::<true>(oc, acc);
        }
    }
}

/// [`pointwise_dots`]'s unrolled loop, each channel `oc`'s accumulator requantized by
/// `requant(oc, acc)`.
#[inline(always)]
#[cfg(feature = "fast-paths")]
pub(crate) fn dots<const CI: usize, const CO: usize>(input: &[i8], filter: &[i8], folded_bias: &[i32; CO], output: &mut [i8], requant: impl Fn(usize, i32) -> i8) {
    for (x, out) in input.chunks_exact(CI).zip(output.chunks_exact_mut(CO)) {
        let x: [i32; CI] = core::array::from_fn(|i| x[i] as i32);
        for (oc, (o, w)) in out.iter_mut().zip(filter.chunks_exact(CI)).enumerate() {
            let mut acc = folded_bias[oc];
            for i in 0..CI {
                acc = acc.wrapping_add(x[i] * w[i] as i32);
            }
            *o = requant(oc, acc);
        }
    }
}

/// [`pointwise_fixed`]'s portable loop over the transposed filter `wt`, requantizing in the
/// byte-floored form when `BYTE_FLOORED` ([`ChannelRequant::byte_floored`] must hold then).
#[inline(always)]
#[cfg(feature = "fast-paths")]
fn pointwise_channels<const CI: usize, const CO: usize, const BYTE_FLOORED: bool>(input: &[i8], wt: &[[i16; CO]; CI], folded_bias: &[i32; CO], requant: &ChannelRequant<CO>, output: &mut [i8]) {
    for (x, out) in input.chunks_exact(CI).zip(output.chunks_exact_mut(CO)) {
        let x: &[i8; CI] = match x.try_into() {
            Ok(x) => x,
            Err(_) => return,
        };
        let mut acc = *folded_bias;
        for ic in 0..CI {
            // |x · w| <= 128 · 127 fits i16 (the offset is folded into the bias).
            let xv = x[ic] as i16;
            for oc in 0..CO {
                acc[oc] = acc[oc].wrapping_add((xv * wt[ic][oc]) as i32);
            }
        }
        requant.apply_as::<BYTE_FLOORED>(&acc, out);
    }
}

/// Whether depths divisible by 4 (up to 16) take [`pointwise_pairs`]: with the Arm DSP
/// extension, SMLAD does two multiply-accumulates of packed 16-bit lanes per instruction.
#[cfg(feature = "fast-paths")]
const DUAL: bool = cfg!(nanou_dsp);

/// [`pointwise_fixed`] as dot products of 16-bit lane pairs ([`crate::dual16`]): each input
/// word of four channels splits into its even and odd bytes, and each output channel sums
/// `CI / 2` SMLADs against its weights packed the same way. `BYTE_FLOORED` is
/// [`ChannelRequant::byte_floored`].
#[inline(always)]
#[cfg(feature = "fast-paths")]
fn pointwise_pairs<const CI: usize, const CO: usize, const BYTE_FLOORED: bool>(input: &[i8], filter: &[i8], folded_bias: &[i32; CO], requant: &ChannelRequant<CO>, output: &mut [i8]) {
    use crate::dual16::{dot2, even_bytes, odd_bytes, pack, word};
    let pairs = CI / 2;
    let mut wp = [[0_u32; 8]; CO];
    for (row, w) in wp.iter_mut().zip(filter.chunks_exact(CI)) {
        for (j, v) in row.iter_mut().enumerate().take(pairs) {
            *v = pack(w[j / 2 * 4 + j % 2] as i16, w[j / 2 * 4 + j % 2 + 2] as i16);
        }
    }
    // Opaque to the optimiser: with the filter a constant, LLVM would otherwise rebuild every
    // packed weight with two move-immediates per use instead of one load.
    let wp = core::hint::black_box(&wp);
    for (x, out) in input.chunks_exact(CI).zip(output.chunks_exact_mut(CO)) {
        let mut xp = [0_u32; 8];
        for k in 0..CI / 4 {
            let v = word(&x[4 * k..]);
            (xp[2 * k], xp[2 * k + 1]) = (even_bytes(v), odd_bytes(v));
        }
        // Measured on TinyAgri: a win from 8 → 8 up; at four output channels (or four input
        // channels), the loop's set-up per pixel costs more than LLVM's spills.
        #[cfg(nanou_dsp)]
        if BYTE_FLOORED && CI >= 8 && CO >= 8 {
            crate::dual16::pointwise_pixel_byte_floored::<CI, CO>(&xp, wp, folded_bias, requant, out);
            continue;
        }
        for (oc, o) in out.iter_mut().enumerate() {
            let mut acc = folded_bias[oc];
            for j in 0..pairs {
                acc = dot2(acc, xp[j], wp[oc][j]);
            }
            *o = requant.apply_lane_as::<BYTE_FLOORED>(oc, acc);
        }
    }
}

#[cfg(feature = "fast-paths")]
crate::cpu::dispatch_simd! {
    fn pointwise_co<const CO: usize>(p: &ConvParams<'_>, in_c: usize, input: &[i8], filter: &[i8], bias: Option<&[i32]>, output: &mut [i8]) => pointwise_impl;
}

#[inline(always)]
#[cfg(feature = "fast-paths")]
fn pointwise_impl<const CO: usize>(p: &ConvParams<'_>, in_c: usize, input: &[i8], filter: &[i8], bias: Option<&[i32]>, output: &mut [i8]) {
    let mut wt = [[0_i16; CO]; MAX_IN_C];
    let mut folded_bias = [0_i32; CO];
    for (oc, row) in filter.chunks_exact(in_c).enumerate().take(CO) {
        let mut sum = 0_i32;
        for (ic, &w) in row.iter().enumerate() {
            wt[ic][oc] = w as i16;
            sum += w as i32;
        }
        folded_bias[oc] = bias.map_or(0, |b| b[oc]).wrapping_add(p.input_offset.wrapping_mul(sum));
    }
    let wt = &wt[..in_c];
    let requant = ChannelRequant::<CO>::new(p.multipliers, p.output_offset, p.activation);
    // Four pixels per step: independent accumulator chains and 4·CO lanes of work.
    let mut x_blocks = input.chunks_exact(PIXELS * in_c);
    let mut out_blocks = output.chunks_exact_mut(PIXELS * CO);
    for (x, out) in (&mut x_blocks).zip(&mut out_blocks) {
        let mut acc = [folded_bias; PIXELS];
        for (ic, w) in wt.iter().enumerate() {
            for (px, a) in acc.iter_mut().enumerate() {
                let xv = x[px * in_c + ic] as i16 as i32;
                for oc in 0..CO {
                    a[oc] = a[oc].wrapping_add(xv * w[oc] as i32);
                }
            }
        }
        for (a, o) in acc.iter().zip(out.chunks_exact_mut(CO)) {
            requant.apply(a, o);
        }
    }
    for (x, out) in x_blocks.remainder().chunks_exact(in_c).zip(out_blocks.into_remainder().chunks_exact_mut(CO)) {
        let mut acc = folded_bias;
        for (&xv, w) in x.iter().zip(wt) {
            let xv = xv as i16 as i32;
            for oc in 0..CO {
                acc[oc] = acc[oc].wrapping_add(xv * w[oc] as i32);
            }
        }
        requant.apply(&acc, out);
    }
}

#[cfg(all(test, feature = "fast-paths"))]
mod tests {
    extern crate std;
    use std::vec;
    use std::vec::Vec;

    use super::*;
    use crate::test_bytes::bytes;
    use crate::quant::{FixedMultiplier, FusedActivation, QuantParams};
    use crate::shape::{Padding, Shape4, WindowSpec};


    /// The lane-pair form (what Cortex-M4 runs) and the dot products (RISC-V) equal the plain
    /// dot product per output channel, for both requantization forms (ReLU at zero point -128: byte-floored; otherwise general).
    fn check<const CI: usize, const CO: usize>(seed: u32) {
        check_with::<CI, CO>(seed, 0);
    }

    /// [`check`] with `big` added to channel 0's bias, and its scale made small enough to keep
    /// its outputs in range: a `big` near 2^29 takes RV32's 32-bit requantization out.
    fn check_with<const CI: usize, const CO: usize>(seed: u32, big: i32) {
        let pixels = 7;
        let s = Shape4::new(1, 1, pixels, CI);
        let x = bytes(seed, pixels * CI);
        let filter = bytes(seed ^ 0x5a5a, CO * CI);
        let bias: Vec<i32> = (0..CO).map(|c| c as i32 * 131 - 700 + if c == 0 { big } else { 0 }).collect();
        let scales: Vec<f32> = (0..CO).map(|c| if c == 0 && big != 0 { 1e-8 } else { 0.002 + c as f32 * 1e-4 }).collect();
        for act in [FusedActivation::Relu, FusedActivation::None] {
            let mut m = vec![FixedMultiplier::default(); CO];
            let qi = QuantParams { scale: 0.05, zero_point: -128 };
            let qo = QuantParams { scale: 0.04, zero_point: -128 + (act == FusedActivation::None) as i32 * 100 };
            let p = ConvParams::new(WindowSpec::new(Padding::Valid, 1, 1, 1, 1), s, qi, &scales, qo, act, &mut m).unwrap();
            let want: Vec<i8> = x
                .chunks_exact(CI)
                .flat_map(|px| {
                    (0..CO).map(|oc| finish(dot_with_offset(px, &filter[oc * CI..][..CI], p.input_offset), bias[oc], p.multipliers[oc], p.output_offset, p.activation)).collect::<Vec<_>>()
                })
                .collect();
            let folded: [i32; CO] = core::array::from_fn(|oc| bias[oc] + p.input_offset * filter[oc * CI..][..CI].iter().map(|&w| w as i32).sum::<i32>());
            let requant = ChannelRequant::<CO>::new(p.multipliers, p.output_offset, p.activation);
            let mut got = vec![0x55_i8; pixels * CO];
            assert_eq!(requant.byte_floored(), act == FusedActivation::Relu, "both forms are covered");
            // The lane pairs take whole words of four channels.
            if CI.is_multiple_of(4) {
                if requant.byte_floored() {
                    pointwise_pairs::<CI, CO, true>(&x, &filter, &folded, &requant, &mut got);
                } else {
                    pointwise_pairs::<CI, CO, false>(&x, &filter, &folded, &requant, &mut got);
                }
                assert_eq!(got, want, "{CI}→{CO} {act:?}");
                got.fill(0x55);
            }
            if requant.byte_floored() {
                pointwise_dots::<CI, CO, true>(&x, &filter, &folded, &requant, &mut got);
            } else {
                pointwise_dots::<CI, CO, false>(&x, &filter, &folded, &requant, &mut got);
            }
            assert_eq!(got, want, "dots {CI}→{CO} {act:?}");
        }
    }

    #[test]
    fn dots_beyond_the_32_bit_bound_equal_the_dot_product() {
        // Channel 0's accumulators could pass 2^29 in magnitude: the 64-bit form.
        for big in [(1 << 29) - 1000, -(1 << 29) + 1000] {
            check_with::<8, 4>(11, big);
            check_with::<16, 16>(12, big);
        }
    }

    #[test]
    fn lane_pairs_and_dots_equal_the_dot_product() {
        check::<4, 1>(1);
        check::<4, 8>(2);
        check::<8, 16>(3);
        check::<16, 16>(4);
        check::<16, 4>(5);
        check::<3, 4>(6);
        check::<3, 8>(7);
    }
}
