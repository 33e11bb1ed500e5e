//! The single home of TFLite's integer rounding rules.
//!
//! Every requantization in the project (kernels, exporter, fake-quant training, evaluator)
//! goes through these functions, so that host, device and TFLite agree to the bit.
//! The rules follow TFLite's `quantization_util.cc` and `common.h` with double rounding
//! (TFLite's default build, i.e. without `TFLITE_SINGLE_ROUNDING`).

pub(crate) mod doubled;
#[cfg(feature = "fast-paths")]
pub(crate) mod quadrupled;
pub mod gemmlowp;

/// Per-tensor affine quantization: `real = scale * (q - zero_point)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QuantParams {
    /// Real value of one quantization step.
    pub scale: f32,
    /// Quantized value that represents real zero.
    pub zero_point: i32,
}

/// A real multiplier encoded as a Q0.31 fixed-point value and a power-of-two exponent,
/// `real ≈ multiplier * 2^(shift - 31)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct FixedMultiplier {
    /// Q0.31 mantissa in [2^30, 2^31) for non-zero multipliers.
    pub multiplier: i32,
    /// Left shift if positive, right shift if negative.
    pub shift: i32,
}

impl FixedMultiplier {
    /// Encodes `real` as TFLite's `QuantizeMultiplier` does.
    pub fn from_real(real: f64) -> Self {
        let (multiplier, shift) = quantize_multiplier(real);
        Self { multiplier, shift }
    }

    /// `x * real`, rounded as TFLite's `MultiplyByQuantizedMultiplier`.
    #[inline(always)]
    pub fn apply(self, x: i32) -> i32 {
        multiply_by_quantized_multiplier(x, self.multiplier, self.shift)
    }

    /// `x * real`, rounded once as TFLite's 64-bit `MultiplyByQuantizedMultiplier(int64_t, ..)`
    /// (see [`multiply_by_quantized_multiplier_single_rounding`]).
    #[inline(always)]
    pub fn apply_single_rounding(self, x: i64) -> i32 {
        multiply_by_quantized_multiplier_single_rounding(x, self.multiplier, self.shift)
    }
}

/// Rounds half away from zero, like C's `round` (TFLite's `TfLiteRound`).
/// `core` has no `f64::round`, and the cast-based form is exact for |x| < 2^62.
#[inline]
pub fn round_half_away_f64(x: f64) -> f64 {
    if x.is_nan() || x.abs() >= 4.611_686_018_427_388e18 {
        return x; // already integral (or NaN/inf): nothing to round
    }
    let i = x as i64;
    let frac = x - i as f64;
    let r = if frac >= 0.5 {
        i + 1
    } else if frac <= -0.5 {
        i - 1
    } else {
        i
    };
    r as f64
}

/// `roundf`: half away from zero in single precision (TFLite quantizes in f32).
#[inline]
pub fn round_half_away_f32(x: f32) -> f32 {
    if x.is_nan() || x.abs() >= 8_388_608.0 {
        return x; // |x| >= 2^23 is already integral in f32
    }
    let i = x as i32;
    let frac = x - i as f32;
    let r = if frac >= 0.5 {
        i + 1
    } else if frac <= -0.5 {
        i - 1
    } else {
        i
    };
    r as f32
}

/// `frexp`: splits `x` into a mantissa in [0.5, 1) (same sign as `x`) and an exponent.
fn frexp(x: f64) -> (f64, i32) {
    if x == 0.0 || !x.is_finite() {
        return (x, 0);
    }
    let bits = x.to_bits();
    let raw_exp = ((bits >> 52) & 0x7ff) as i32;
    if raw_exp == 0 {
        // Subnormal: scale into the normal range first.
        let (m, e) = frexp(x * 18_014_398_509_481_984.0); // 2^54
        return (m, e - 54);
    }
    let exp = raw_exp - 1022;
    let mantissa_bits = (bits & !(0x7ff_u64 << 52)) | (1022_u64 << 52);
    (f64::from_bits(mantissa_bits), exp)
}

/// TFLite's `QuantizeMultiplier`: returns `(q, shift)` with `real ≈ q * 2^(shift - 31)`.
pub fn quantize_multiplier(real: f64) -> (i32, i32) {
    if real == 0.0 {
        return (0, 0);
    }
    let (q, mut shift) = frexp(real);
    let mut q_fixed = round_half_away_f64(q * (1_i64 << 31) as f64) as i64;
    if q_fixed == 1_i64 << 31 {
        q_fixed /= 2;
        shift += 1;
    }
    if shift < -31 {
        shift = 0;
        q_fixed = 0;
    }
    (q_fixed as i32, shift)
}

/// gemmlowp's `SaturatingRoundingDoublingHighMul`: `round(a * b / 2^31)`, saturating the
/// single overflow case `i32::MIN * i32::MIN`.
///
/// gemmlowp adds a nudge of `2^30` (non-negative products) or `1 - 2^30` (negative ones) and
/// truncates toward zero. Both cases equal `(a·b + 2^30) >> 31` with an arithmetic shift
/// (for negative products, truncation is `floor(y + 2^31 - 1)`), i.e. ties round up. The
/// branch-free form lets the compiler vectorize it across channels.
#[inline(always)]
pub fn saturating_rounding_doubling_high_mul(a: i32, b: i32) -> i32 {
    let v = ((a as i64 * b as i64 + (1_i64 << 30)) >> 31) as i32;
    if a == i32::MIN && b == i32::MIN { i32::MAX } else { v }
}

/// gemmlowp's `RoundingDivideByPOT`: `x / 2^exponent`, rounding half away from zero.
#[inline(always)]
pub fn rounding_divide_by_pot(x: i32, exponent: i32) -> i32 {
    debug_assert!((0..=31).contains(&exponent));
    let mask = ((1_i64 << exponent) - 1) as i32;
    let remainder = x & mask;
    let threshold = (mask >> 1) + (x < 0) as i32;
    (x >> exponent) + (remainder > threshold) as i32
}

/// TFLite's `MultiplyByQuantizedMultiplier` (double-rounding form).
#[inline(always)]
pub fn multiply_by_quantized_multiplier(x: i32, multiplier: i32, shift: i32) -> i32 {
    let left_shift = if shift > 0 { shift } else { 0 };
    let right_shift = if shift > 0 { 0 } else { -shift };
    rounding_divide_by_pot(
        saturating_rounding_doubling_high_mul(x.wrapping_mul(1 << left_shift), multiplier),
        right_shift,
    )
}

/// TFLite's 64-bit `MultiplyByQuantizedMultiplier(int64_t x, int32_t m, int shift)`: a single
/// rounding, half up (ties toward +∞), of `x · m · 2^(shift - 31)`.
///
/// LiteRT 2.3's int8 FULLY_CONNECTED reference kernel requantizes through this form; TFLM's
/// uses the double-rounding int32 form ([`multiply_by_quantized_multiplier`]), so the two
/// differ by at most 1 LSB near ties. TFLite requires `-31 <= shift <= 30` (a DCHECK); outside
/// that the shift is clamped here, and the result saturates to `i32` instead of wrapping.
#[inline(always)]
pub fn multiply_by_quantized_multiplier_single_rounding(x: i64, multiplier: i32, shift: i32) -> i32 {
    let total_shift = (31 - shift as i64).clamp(1, 62);
    let round = 1_i64 << (total_shift - 1);
    // Exact for every i32 accumulator (|x · m| < 2^62); saturates where TFLite's would overflow.
    let product = x.saturating_mul(multiplier as i64).saturating_add(round);
    (product >> total_shift).clamp(i32::MIN as i64, i32::MAX as i64) as i32
}

/// Float → int8 as TFLite's reference `AffineQuantize`: `round(x / scale) + zero_point`,
/// computed in f32 and clamped to the int8 range.
#[inline]
pub fn quantize_f32(x: f32, q: QuantParams) -> i8 {
    let scaled = round_half_away_f32(x / q.scale);
    // Saturating float→int cast maps NaN to 0 and ±inf to the i32 limits.
    let v = (scaled as i32).saturating_add(q.zero_point);
    v.clamp(-128, 127) as i8
}

/// Int8 → float as TFLite's reference `Dequantize`: `scale * (q - zero_point)` in f64, then f32.
#[inline]
pub fn dequantize_i8(v: i8, q: QuantParams) -> f32 {
    (q.scale as f64 * (v as i32 - q.zero_point) as f64) as f32
}

/// Fused activation bounds in the quantized domain (TFLite's `CalculateActivationRangeQuantized`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ActivationRange {
    /// Lowest representable output.
    pub min: i32,
    /// Highest representable output.
    pub max: i32,
}

/// A fused activation function, as in TFLite's `ActivationFunctionType`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum FusedActivation {
    /// No clamping beyond the int8 range.
    #[default]
    None,
    /// max(0, x).
    Relu,
    /// clamp(x, -1, 1).
    ReluN1To1,
    /// clamp(x, 0, 6).
    Relu6,
}

impl ActivationRange {
    /// The int8 range clamped by `act`, for an output quantized with `out`.
    /// Bounds are quantized with TFLite's `round(real / scale) + zero_point` in f32.
    pub fn int8(act: FusedActivation, out: QuantParams) -> Self {
        let quant = |real: f32| out.zero_point + round_half_away_f32(real / out.scale) as i32;
        let (lo, hi) = (-128, 127);
        let (min, max) = match act {
            FusedActivation::None => (lo, hi),
            FusedActivation::Relu => (lo.max(quant(0.0)), hi),
            FusedActivation::Relu6 => (lo.max(quant(0.0)), hi.min(quant(6.0))),
            FusedActivation::ReluN1To1 => (lo.max(quant(-1.0)), hi.min(quant(1.0))),
        };
        Self { min, max }
    }

    /// Clamps an accumulator-derived value into the range. Written as max-then-min (TFLite's
    /// order) so an inconsistent hand-built range cannot panic like `i32::clamp` would.
    #[inline(always)]
    pub fn clamp(self, v: i32) -> i32 {
        v.max(self.min).min(self.max)
    }
}

/// Fills `out` with one multiplier per output channel, as TFLite's
/// `PopulateConvolutionQuantizationParams`: `(double)s_in * (double)s_w[c] / (double)s_out`
/// then `QuantizeMultiplier`. A single filter scale (per-tensor weights) is broadcast to every
/// channel. Returns `false` when `filter_scales` is neither of length 1 nor `out.len()`.
pub fn per_channel_multipliers(
    input_scale: f32,
    filter_scales: &[f32],
    output_scale: f32,
    out: &mut [FixedMultiplier],
) -> bool {
    let per_tensor = filter_scales.len() == 1;
    if !per_tensor && filter_scales.len() != out.len() {
        return false;
    }
    for (c, m) in out.iter_mut().enumerate() {
        let filter_scale = filter_scales[if per_tensor { 0 } else { c }];
        let effective = input_scale as f64 * filter_scale as f64 / output_scale as f64;
        *m = FixedMultiplier::from_real(effective);
    }
    true
}

/// One lane of [`ChannelRequant::store_byte_floored_quad`] in assembly: the lane's nudge,
/// multiplier and shift at `{s}` + `$at`, accumulator `$acc`, replaced by the result plus 128
/// (0..=255).
#[cfg(nanou_dsp)]
macro_rules! floored_lane {
    ($at:literal, $acc:literal) => {
        concat!(
            "ldrd {lo}, {hi}, [{s}, #{nudge}", $at, "]\n",
            "ldr {m}, [{s}, #{mult}", $at, "]\n",
            "ldr {sh}, [{s}, #{shift}", $at, "]\n",
            "smlal {lo}, {hi}, ", $acc, ", {m}\n",
            "asr {hi}, {hi}, {sh}\n",
            "usat ", $acc, ", #8, {hi}"
        )
    };
}

/// Where the floored form's parameters lie in each lane of [`ChannelRequant::lanes_ptr`], and
/// the lane size, for assembly elsewhere in the crate.
#[cfg(nanou_dsp)]
pub(crate) mod lane_layout {
    use super::LaneScale;
    use core::mem::{offset_of, size_of};

    pub(crate) const NUDGE: usize = offset_of!(LaneScale, nudge);
    pub(crate) const MULTIPLIER: usize = offset_of!(LaneScale, multiplier);
    pub(crate) const HIGH_SHIFT: usize = offset_of!(LaneScale, high_shift);
    pub(crate) const SIZE: usize = size_of::<LaneScale>();
}

/// Requantization of `C` channel accumulators at once (bias already added): the same
/// arithmetic as [`FixedMultiplier::apply`] + output offset + activation clamp. The per-channel
/// scale and the layer's output clamp are stored apart, so a loop over channels reads the
/// clamp once.
///
/// Most lanes take the *floored form*: one multiply-add and one shift,
/// `(acc·m + 2^30 + 2^(30+rs)) >> (31 + rs)`, instead of the two roundings. It applies when
/// the multiplier is a right shift (`rs ≥ 1`, `m ≥ 0`) and the activation floor is at or
/// above the output zero point (ReLU-family layers; int8 outputs with zero point -128):
/// - for a non-negative rounded product, `floor((floor(y) + k) / 2^rs)` equals
///   `floor((y + k) / 2^rs)`, so TFLite's ties-up high multiply followed by its
///   half-up division by `2^rs` is exactly this single floor;
/// - for a negative one, both forms give a value ≤ 0, which the clamp maps to `min`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ChannelRequant<const C: usize> {
    scales: [LaneScale; C],
    clamp: OutputClamp,
    byte_floored: bool,
}

impl<const C: usize> ChannelRequant<C> {
    /// Lanes from per-channel multipliers (`multipliers.len() == C`, checked by the caller).
    pub fn new(multipliers: &[FixedMultiplier], output_offset: i32, act: ActivationRange) -> Self {
        let clamp = OutputClamp { output_offset, min: act.min, max: act.max };
        let byte_floored = requant_form::of(&multipliers[..C], output_offset, act) == requant_form::BYTE_FLOORED;
        Self { scales: core::array::from_fn(|c| LaneScale::new(multipliers[c], clamp)), clamp, byte_floored }
    }

    /// Requantizes `acc` into `out`.
    #[inline(always)]
    pub fn apply(&self, acc: &[i32; C], out: &mut [i8]) {
        let out: &mut [i8; C] = match out.try_into() {
            Ok(o) => o,
            Err(_) => return,
        };
        for c in 0..C {
            out[c] = self.apply_lane(c, acc[c]);
        }
    }

    /// [`Self::apply`] with the form fixed at compile time (as [`Self::apply_lane_as`]).
    #[inline(always)]
    pub fn apply_as<const BYTE_FLOORED: bool>(&self, acc: &[i32; C], out: &mut [i8]) {
        let out: &mut [i8; C] = match out.try_into() {
            Ok(o) => o,
            Err(_) => return,
        };
        for c in 0..C {
            out[c] = self.apply_lane_as::<BYTE_FLOORED>(c, acc[c]);
        }
    }

    /// Requantizes one accumulator of lane `c` (`c < C`).
    #[inline(always)]
    pub fn apply_lane(&self, c: usize, acc: i32) -> i8 {
        self.clamp.apply(self.scales[c].rescale(acc))
    }

    /// Whether every lane takes the floored form (see [`ChannelRequant`]) and the output is
    /// the whole int8 range from zero point -128 up (ReLU or no activation, the usual int8
    /// layer): then [`Self::apply_lane_as`]`::<true>` needs no per-value branch and clamps
    /// with one saturation (`clamp(v, 0, 255) - 128`, USAT on Arm).
    pub fn byte_floored(&self) -> bool {
        self.byte_floored
    }

    /// Whether a fast path compiled for `FORM` ([`requant_form`]) runs its byte-floored
    /// variant: fixed by `FORM`, or [`Self::byte_floored`] for [`requant_form::EITHER`].
    #[inline(always)]
    pub fn takes_byte_floored<const FORM: u8>(&self) -> bool {
        match FORM {
            requant_form::BYTE_FLOORED => true,
            requant_form::GENERAL => false,
            _ => self.byte_floored,
        }
    }

    /// [`Self::apply_lane`], with the form fixed at compile time: `BYTE_FLOORED` must only be
    /// `true` when [`Self::byte_floored`] is.
    #[inline(always)]
    pub fn apply_lane_as<const BYTE_FLOORED: bool>(&self, c: usize, acc: i32) -> i8 {
        let s = &self.scales[c];
        if BYTE_FLOORED { (s.floored(acc).clamp(0, 255) - 128) as i8 } else { self.clamp.apply(s.rescale(acc)) }
    }

    /// Requantizes lanes `g..g + 4` into `out` in the byte-floored form
    /// ([`Self::byte_floored`] must hold; `g + 4 <= C`).
    ///
    /// On the DSP extension this is 29 instructions for the four values, every parameter read
    /// straight from the lane table and the four bytes stored as one word (three ORRs and one
    /// EOR of 0x80808080 instead of four EORs and four STRBs); left to itself, LLVM hoists the
    /// 16 parameters of a four-lane group into stack slots and reloads them anyway.
    #[inline(always)]
    pub fn store_byte_floored_quad(&self, g: usize, acc: [i32; 4], out: &mut [i8]) {
        let out = &mut out[..4];
        #[cfg(nanou_dsp)]
        let lanes = &self.scales[g..g + 4];
        #[cfg(nanou_dsp)]
        // SAFETY: reads the four `LaneScale`s of `lanes` (in bounds, `repr(C)`, offsets from
        // `offset_of!`) and writes `out[0..4]` (in bounds); the rest is registers.
        unsafe {
            core::arch::asm!(
                floored_lane!("", "{a0}"),
                floored_lane!(" + {size}", "{a1}"),
                floored_lane!(" + 2 * {size}", "{a2}"),
                floored_lane!(" + 3 * {size}", "{a3}"),
                "orr {a0}, {a0}, {a1}, lsl #8",
                "orr {a0}, {a0}, {a2}, lsl #16",
                "orr {a0}, {a0}, {a3}, lsl #24",
                "eor {a0}, {a0}, #0x80808080",
                // Unaligned word stores are allowed on ARMv7E-M.
                "str {a0}, [{o}]",
                s = in(reg) lanes.as_ptr(),
                o = in(reg) out.as_mut_ptr(),
                a0 = inout(reg) acc[0] => _,
                a1 = inout(reg) acc[1] => _,
                a2 = inout(reg) acc[2] => _,
                a3 = inout(reg) acc[3] => _,
                nudge = const core::mem::offset_of!(LaneScale, nudge),
                mult = const core::mem::offset_of!(LaneScale, multiplier),
                shift = const core::mem::offset_of!(LaneScale, high_shift),
                size = const core::mem::size_of::<LaneScale>(),
                lo = out(reg) _,
                hi = out(reg) _,
                m = out(reg) _,
                sh = out(reg) _,
                options(nostack, preserves_flags),
            );
        }
        #[cfg(not(nanou_dsp))]
        for (k, o) in out.iter_mut().enumerate() {
            *o = self.apply_lane_as::<true>(g + k, acc[k]);
        }
    }

    /// The lane table for assembly that walks it ([`lane_layout`] gives the field offsets).
    #[cfg(nanou_dsp)]
    #[inline(always)]
    pub(crate) fn lanes_ptr(&self) -> *const u8 {
        self.scales.as_ptr().cast()
    }

    /// Lane `c`'s floored-form parameters `(multiplier, nudge, shift)`, for vector kernels that
    /// lay lanes out in their own order: when [`Self::byte_floored`] holds,
    /// `apply_lane_as::<true>(c, acc)` is
    /// `((((acc as i64 · multiplier + nudge) >> 32) as i32 >> shift).clamp(0, 255) - 128) as i8`.
    #[cfg(all(target_arch = "x86_64", feature = "fast-paths"))]
    pub(crate) fn floored_params(&self, c: usize) -> (i32, i64, u32) {
        let s = &self.scales[c];
        (s.multiplier, s.nudge, s.high_shift.max(0) as u32)
    }

    /// Lane `c`'s parameters on their own, for loops that requantize one channel many times
    /// (they stay in registers instead of being re-read from the per-lane arrays).
    #[inline(always)]
    pub fn lane(&self, c: usize) -> LaneRequant {
        LaneRequant { scale: self.scales[c], clamp: self.clamp }
    }
}

/// Which requantization variants a fast path compiles in: its `FORM` const argument. The code
/// generator knows each layer's parameters, so it asks for the one variant the layer takes and
/// the firmware links one instance per layer shape instead of two.
pub mod requant_form {
    use super::{ActivationRange, FixedMultiplier};

    /// Both variants, chosen per call by [`super::ChannelRequant::byte_floored`].
    pub const EITHER: u8 = 0;
    /// Only the byte-floored variant: the stages reject parameters that do not take it.
    pub const BYTE_FLOORED: u8 = 1;
    /// Only the general variant (right for any parameters).
    pub const GENERAL: u8 = 2;

    /// The variant a layer with these parameters takes: [`BYTE_FLOORED`] when the output is
    /// the full int8 range from zero point -128 and every multiplier is a right shift (see
    /// [`super::ChannelRequant`]), else [`GENERAL`].
    pub fn of(multipliers: &[FixedMultiplier], output_offset: i32, act: ActivationRange) -> u8 {
        let full_byte = output_offset == -128 && act.min == -128 && act.max == 127;
        if full_byte && multipliers.iter().all(|m| m.shift <= -1 && m.multiplier >= 0) { BYTE_FLOORED } else { GENERAL }
    }
}

/// One channel of [`ChannelRequant`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LaneRequant {
    scale: LaneScale,
    clamp: OutputClamp,
}

impl LaneRequant {
    /// The lane for multiplier `m`, `output_offset` and `act`.
    pub fn new(m: FixedMultiplier, output_offset: i32, act: ActivationRange) -> Self {
        let clamp = OutputClamp { output_offset, min: act.min, max: act.max };
        Self { scale: LaneScale::new(m, clamp), clamp }
    }

    /// Requantizes one accumulator.
    #[inline(always)]
    pub fn apply(&self, acc: i32) -> i8 {
        self.clamp.apply(self.scale.rescale(acc))
    }

    /// [`Self::apply`], in the byte-floored form when `BYTE_FLOORED` (as
    /// [`ChannelRequant::apply_lane_as`]: only for a lane of a [`ChannelRequant::byte_floored`]
    /// layer).
    #[inline(always)]
    pub fn apply_as<const BYTE_FLOORED: bool>(&self, acc: i32) -> i8 {
        if BYTE_FLOORED { (self.scale.floored(acc).clamp(0, 255) - 128) as i8 } else { self.apply(acc) }
    }
}

/// A layer's output offset and activation bounds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct OutputClamp {
    output_offset: i32,
    min: i32,
    max: i32,
}

impl OutputClamp {
    #[inline(always)]
    fn apply(self, v: i32) -> i8 {
        v.wrapping_add(self.output_offset).max(self.min).min(self.max) as i8
    }
}

/// One channel's [`multiply_by_quantized_multiplier`], with the per-value work reduced to
/// what the channel needs. `repr(C)`: the Cortex-M4 path reads the fields from assembly.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(C)]
struct LaneScale {
    multiplier: i32,
    left_shift: u32,
    right_shift: u32,
    /// `2^right_shift - 1`: [`rounding_divide_by_pot`]'s mask, computed once here rather
    /// than per value (on a 32-bit MCU it is a 64-bit variable shift).
    mask: i32,
    /// The floored form's rounding constant, `2^30 + 2^(30 + right_shift)`.
    nudge: i64,
    /// `right_shift - 1` when the floored form applies (see [`ChannelRequant`]), else -1.
    high_shift: i32,
}

impl LaneScale {
    /// The floored form: the high word of the 64-bit sum, then the rest of the shift.
    #[inline(always)]
    fn floored(&self, acc: i32) -> i32 {
        let high = ((acc as i64 * self.multiplier as i64 + self.nudge) >> 32) as i32;
        debug_assert!((0..31).contains(&self.high_shift));
        // SAFETY: floored lanes have `high_shift = right_shift - 1` in 0..=30 (`LaneScale::new`);
        // the unchecked shift spares the range mask a checked `>>` costs per value.
        unsafe { high.unchecked_shr(self.high_shift as u32) }
    }

    /// The lane's form: floored where it applies (see [`ChannelRequant`]).
    fn new(m: FixedMultiplier, clamp: OutputClamp) -> Self {
        let right_shift = (-m.shift).clamp(0, 31) as u32;
        let floored = right_shift >= 1 && m.multiplier >= 0 && clamp.min >= clamp.output_offset;
        Self {
            multiplier: m.multiplier,
            left_shift: m.shift.max(0) as u32,
            right_shift,
            // 32-bit arithmetic only: the lanes are rebuilt per row on the MCU, where a 64-bit
            // variable shift is a handful of instructions. `right_shift <= 31`, so neither
            // shift overflows; `2^(30 + rs)` is `2^(rs - 2)` in the high word, or `2^31` in
            // the low one for rs = 1 (and rs = 0 lanes never use the nudge).
            mask: (1_u32 << right_shift).wrapping_sub(1) as i32,
            nudge: match right_shift {
                0 => 1 << 30,
                1 => 3 << 30,
                rs => ((1_u32 << (rs - 2)) as i64) << 32 | 1 << 30,
            },
            high_shift: if floored { right_shift as i32 - 1 } else { -1 },
        }
    }

    /// `acc · m`, rounded as TFLite (before the output offset and clamp).
    #[inline(always)]
    fn rescale(&self, acc: i32) -> i32 {
        if self.high_shift >= 0 {
            self.floored(acc)
        } else {
            let v = saturating_rounding_doubling_high_mul(acc.wrapping_shl(self.left_shift), self.multiplier);
            let threshold = (self.mask >> 1) + (v < 0) as i32;
            (v >> self.right_shift) + ((v & self.mask) > threshold) as i32
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A xorshift64 stream from `seed` (non-zero), for the sweeps.
    fn xorshift64(mut s: u64) -> impl FnMut() -> u64 {
        move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            s
        }
    }


    #[test]
    fn single_rounding_rounds_ties_up_once() {
        // m = 2^30 is ×0.5. Shift 0: 3 → 1.5 → 2 and -3 → -1.5 → -1 (ties toward +∞).
        let half = 1 << 30;
        assert_eq!(multiply_by_quantized_multiplier_single_rounding(3, half, 0), 2);
        assert_eq!(multiply_by_quantized_multiplier_single_rounding(-3, half, 0), -1);
        // Shift -2 (×0.125 in all): 20 → 2.5 → 3. 11 → 1.375 → 1 rounded once, while the
        // double-rounding form rounds 5.5 → 6 first, then 6 / 4 = 1.5 → 2: the 1 LSB by which
        // TFLM's FULLY_CONNECTED differs from LiteRT's.
        assert_eq!(multiply_by_quantized_multiplier_single_rounding(20, half, -2), 3);
        assert_eq!(multiply_by_quantized_multiplier_single_rounding(11, half, -2), 1);
        assert_eq!(multiply_by_quantized_multiplier(11, half, -2), 2);
        // Positive shift: 5 · 0.5 · 2^3 = 20 exactly.
        assert_eq!(multiply_by_quantized_multiplier_single_rounding(5, half, 3), 20);
    }

    #[test]
    fn quantize_multiplier_hand_cases() {
        // 0.5 = 2^30 * 2^(0-31)  → mantissa 0.5, exponent 0.
        assert_eq!(quantize_multiplier(0.5), (1 << 30, 0));
        // 1.0 → frexp gives (0.5, 1).
        assert_eq!(quantize_multiplier(1.0), (1 << 30, 1));
        // 0.75 → 0.75 * 2^31 = 1610612736, shift 0.
        assert_eq!(quantize_multiplier(0.75), (1_610_612_736, 0));
        // 0.1 → frexp (0.8, -3); 0.8 * 2^31 = 1717986918.4 → 1717986918.
        assert_eq!(quantize_multiplier(0.1), (1_717_986_918, -3));
        assert_eq!(quantize_multiplier(0.0), (0, 0));
        // Below 2^-32 the multiplier flushes to zero.
        assert_eq!(quantize_multiplier(1e-12), (0, 0));
    }

    #[test]
    fn rounding_divide_rounds_half_away_from_zero() {
        assert_eq!(rounding_divide_by_pot(5, 1), 3); // 2.5 → 3
        assert_eq!(rounding_divide_by_pot(-5, 1), -3); // -2.5 → -3
        assert_eq!(rounding_divide_by_pot(7, 2), 2); // 1.75 → 2
        assert_eq!(rounding_divide_by_pot(-6, 2), -2); // -1.5 → -2
        assert_eq!(rounding_divide_by_pot(9, 0), 9);
    }

    #[test]
    fn doubling_high_mul_hand_cases() {
        assert_eq!(saturating_rounding_doubling_high_mul(i32::MIN, i32::MIN), i32::MAX);
        // (2^30 * 2^30) / 2^31 = 2^29.
        assert_eq!(saturating_rounding_doubling_high_mul(1 << 30, 1 << 30), 1 << 29);
        // 3 * 2^30 / 2^31 = 1.5 → 2. For negatives gemmlowp's nudge is 1 - 2^30, so -1.5
        // gives (-3·2^30 + 1 - 2^30) / 2^31 = -1.99… which truncates to -1.
        assert_eq!(saturating_rounding_doubling_high_mul(3, 1 << 30), 2);
        assert_eq!(saturating_rounding_doubling_high_mul(-3, 1 << 30), -1);
    }

    #[test]
    fn multiply_by_multiplier_approximates_real_product() {
        for &real in &[0.001, 0.0123, 0.37, 0.5, 0.99, 1.5, 3.75] {
            let m = FixedMultiplier::from_real(real);
            for x in [-100_000, -1234, -1, 0, 1, 77, 5000, 123_456] {
                let exact = x as f64 * real;
                let got = m.apply(x) as f64;
                assert!((got - exact).abs() <= 1.0, "x={x} real={real} got={got} exact={exact}");
            }
        }
    }

    #[test]
    fn quantize_rounds_half_away_and_saturates() {
        let q = QuantParams { scale: 0.5, zero_point: -3 };
        assert_eq!(quantize_f32(0.25, q), -2); // 0.5 → 1
        assert_eq!(quantize_f32(-0.25, q), -4); // -0.5 → -1
        assert_eq!(quantize_f32(1000.0, q), 127);
        assert_eq!(quantize_f32(-1000.0, q), -128);
        assert_eq!(quantize_f32(f32::NAN, q), -3);
        assert_eq!(dequantize_i8(-1, q), 1.0);
    }

    #[test]
    fn relu6_range_is_quantized_bounds() {
        let r = ActivationRange::int8(FusedActivation::Relu6, QuantParams { scale: 0.05, zero_point: -128 });
        assert_eq!(r, ActivationRange { min: -128, max: -8 });
    }

    /// gemmlowp's literal definition, as the reference for the branch-free form.
    fn srdhm_reference(a: i32, b: i32) -> i32 {
        if a == b && a == i32::MIN {
            return i32::MAX;
        }
        let ab = a as i64 * b as i64;
        let nudge: i64 = if ab >= 0 { 1 << 30 } else { 1 - (1 << 30) };
        ((ab + nudge) / (1_i64 << 31)) as i32
    }

    #[test]
    fn branch_free_high_mul_equals_gemmlowp_definition() {
        let edges = [i32::MIN, i32::MIN + 1, -(1 << 30), -3, -1, 0, 1, 3, 1 << 30, i32::MAX - 1, i32::MAX];
        for &a in &edges {
            for &b in &edges {
                assert_eq!(saturating_rounding_doubling_high_mul(a, b), srdhm_reference(a, b), "{a} {b}");
            }
        }
        // A deterministic sweep (xorshift) over the whole range.
        let mut s = 0x2545_f491_4f6c_dd1d_u64;
        for _ in 0..200_000 {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            let (a, b) = (s as i32, (s >> 32) as i32);
            assert_eq!(saturating_rounding_doubling_high_mul(a, b), srdhm_reference(a, b), "{a} {b}");
        }
    }

    #[test]
    fn channel_requant_equals_scalar_requant() {
        let ms = [FixedMultiplier::from_real(0.37), FixedMultiplier::from_real(3.5), FixedMultiplier::from_real(1e-5), FixedMultiplier::from_real(0.5)];
        let act = ActivationRange { min: -100, max: 90 };
        let lanes = ChannelRequant::<4>::new(&ms, -7, act);
        for acc in [[0, 1, -1, 5], [-5, 12345, -99999, 1 << 20], [i32::MAX, i32::MIN, 77, -77]] {
            let mut out = [0_i8; 4];
            lanes.apply(&acc, &mut out);
            for c in 0..4 {
                assert_eq!(out[c] as i32, act.clamp(ms[c].apply(acc[c]) - 7), "lane {c} acc {}", acc[c]);
            }
        }
    }

    #[test]
    fn channel_requant_equals_scalar_requant_on_a_sweep() {
        // Every shift the exporter can produce (left and right), random accumulators and
        // multipliers, including the saturating corner (x = m = i32::MIN).
        let mut next = xorshift64(0x9e37_79b9_7f4a_7c15_u64);
        let act = ActivationRange { min: -128, max: 127 };
        for round in 0..4000 {
            let ms: [FixedMultiplier; 4] = core::array::from_fn(|c| {
                let r = next();
                let multiplier = if round == 0 && c == 0 { i32::MIN } else { (r as i32 & 0x7fff_ffff) | (1 << 30) };
                FixedMultiplier { multiplier, shift: (r >> 40) as i32 % 32 - 24 }
            });
            let offset = (next() % 256) as i32 - 128;
            let lanes = ChannelRequant::<4>::new(&ms, offset, act);
            let acc: [i32; 4] = core::array::from_fn(|c| if round == 0 && c == 0 { i32::MIN } else { (next() as i32) >> (next() % 24) });
            let mut out = [0_i8; 4];
            lanes.apply(&acc, &mut out);
            for c in 0..4 {
                let want = act.clamp(multiply_by_quantized_multiplier(acc[c], ms[c].multiplier, ms[c].shift).wrapping_add(offset));
                assert_eq!(out[c] as i32, want, "lane {c} acc {} {:?}", acc[c], ms[c]);
            }
        }
    }

    #[test]
    fn floored_lanes_equal_scalar_requant_on_a_sweep() {
        // ReLU-family ranges (floor at or above the zero point) take the single-shift form:
        // every right shift, multipliers over [2^30, 2^31), accumulators of every magnitude
        // and sign, ties included (acc = 2^k).
        let mut next = xorshift64(0x2545_f491_4f6c_dd1d_u64);
        for round in 0..20_000 {
            let shift = -(round % 31) - 1;
            // m = 2^30 (×0.5) puts both roundings on exact ties for odd accumulators.
            let multiplier = if round % 5 == 0 { 1 << 30 } else { (next() as i32 & 0x3fff_ffff) | (1 << 30) };
            let m = FixedMultiplier { multiplier, shift };
            let offset = (next() % 256) as i32 - 128;
            let act = ActivationRange { min: offset.max(-128) + (next() % 3) as i32, max: 127 - (next() % 40) as i32 };
            let lane = LaneRequant::new(m, offset, act);
            assert!(lane.scale.high_shift >= 0, "{m:?} takes the floored form");
            let r = next();
            let acc = match r % 5 {
                0 => (r >> 32) as i32,
                1 => ((r >> 32) as i32) >> (r % 31),
                2 => 1 << (r % 31),
                3 => -(1 << (r % 31)),
                _ => (((r >> 32) as i32) >> (r % 31)) | 1 << (r % 7),
            };
            let want = act.clamp(multiply_by_quantized_multiplier(acc, multiplier, shift).wrapping_add(offset));
            assert_eq!(lane.apply(acc) as i32, want, "acc {acc} {m:?} offset {offset} {act:?}");
        }
    }

    #[test]
    fn per_channel_multipliers_use_double_products() {
        // 0.5 * 0.25 / 0.125 = 1.0 → (2^30, 1); 0.5 * 0.1 / 0.125 = 0.4 → 0.8 * 2^-1.
        let mut out = [FixedMultiplier::default(); 2];
        assert!(per_channel_multipliers(0.5, &[0.25, 0.1], 0.125, &mut out));
        assert_eq!(out[0], FixedMultiplier { multiplier: 1 << 30, shift: 1 });
        // 0.1f32 as f64 = 0.100000001490116..., *0.5/0.125 = 0.40000000596 → 0.8000000119 * 2^31.
        assert_eq!(out[1], FixedMultiplier { multiplier: 1_717_986_944, shift: -1 });
        assert!(per_channel_multipliers(0.5, &[0.25], 0.125, &mut out));
        assert_eq!(out[1], out[0]);
        assert!(!per_channel_multipliers(0.5, &[0.25, 0.1, 0.2], 0.125, &mut out));
    }

    #[test]
    fn frexp_matches_definition() {
        for &x in &[1e-300, 3.0e-310, 0.3, 1.0, 7.5, 1e200] {
            let (m, e) = frexp(x);
            assert!((0.5..1.0).contains(&m), "{x}");
            // Compare at a shifted exponent so subnormal inputs don't underflow the check.
            assert_eq!(m * 2f64.powi(e + 200), x * 2f64.powi(200));
        }
    }
}
