//! INT8 kernels with TensorFlow Lite's exact integer arithmetic.
//!
//! `no_std` and allocation-free: kernels take plain parameter structs and raw slices
//! (like TFLite's `reference/integer_ops`), so the host runtime, the compile-time engine
//! and the firmware all run the very same code.
//!
//! Every op module has an `XxxParams` struct whose constructor computes the fixed-point
//! parameters from float scales exactly as TFLite's `Prepare` does, and a kernel function
//! over NHWC slices that checks all sizes up front and returns [`KernelError`] instead of
//! panicking. Per-channel multipliers are written into caller-provided storage (no heap).
//!
//! | module | TFLite op(s) | kernel function(s) |
//! |---|---|---|
//! | [`quant`] | rounding rules, `QuantizeMultiplier`, gemmlowp fixed point | — |
//! | [`shape`] | `Shape4`, SAME/VALID geometry | — |
//! | [`conv`] | CONV_2D | [`conv::conv_2d`] |
//! | [`depthwise_conv`] | DEPTHWISE_CONV_2D | [`depthwise_conv::depthwise_conv_2d`] |
//! | [`dwsep`] | DEPTHWISE_CONV_2D → CONV_2D 1×1, fused and row-streamed | [`dwsep::depthwise_separable`] |
//! | [`pool`] | MAX_POOL_2D, AVERAGE_POOL_2D | [`pool::max_pool_2d`], [`pool::average_pool_2d`] |
//! | [`resize_nearest`] | RESIZE_NEAREST_NEIGHBOR | [`resize_nearest::resize_nearest`] |
//! | [`logistic`] | LOGISTIC (TFLM fixed point; LiteRT table) | [`logistic::logistic`], [`logistic::logistic_table`] |
//! | [`fully_connected`] | FULLY_CONNECTED (per-tensor, per-channel) | [`fully_connected::fully_connected`] |
//! | [`softmax`] | SOFTMAX | [`softmax::softmax`] |
//! | [`add`] | ADD (4-D broadcasting) | [`add::add`] |
//! | [`concat`](mod@concat) | CONCATENATION | [`concat::concatenation`] |
//! | [`pad`] | PAD, PADV2 | [`pad::pad`] |
//! | [`quantize`] | QUANTIZE (f32 → int8, int8 → int8) | [`quantize::quantize`], [`quantize::requantize`] |
//! | [`dequantize`] | DEQUANTIZE | [`dequantize::dequantize`] |
//! | [`input`] | the model's RGB8 → int8 input rule | [`input::quantize_rgb8`] |
//!
//! Performance: 1×1 convs, 3×3 stride-1 depthwise convs and max pooling take const-generic fast paths
//! (channel counts 1, 2, 3, 4, 8, 16, 32). On x86-64 they also have AVX2 and AVX-512 builds chosen
//! at run time by CPUID (no `std` needed; [`simd_level`] says which runs, [`set_simd_level`] forces one). The fast paths sit behind the
//! default `fast-paths` feature (about 80 KB of Cortex-M4 code); without it every op runs
//! its general kernel, with identical results.
//!
//! RESHAPE needs no kernel: it is a copy (or nothing at all with a shared buffer).
//!
//! ```
//! use nanou_kernels::conv::{ConvParams, conv_2d};
//! use nanou_kernels::quant::{FixedMultiplier, FusedActivation, QuantParams};
//! use nanou_kernels::{Padding, Shape4, WindowSpec};
//!
//! // A 3×3 SAME conv, 1 → 2 channels, per-channel weight scales, fused ReLU.
//! let input_shape = Shape4::new(1, 4, 4, 1);
//! let input = [10_i8; 16];
//! let filter_shape = Shape4::new(2, 3, 3, 1); // OHWI
//! let filter = [1_i8; 18];
//! let bias = [0_i32, -50];
//! let mut multipliers = [FixedMultiplier::default(); 2]; // one per output channel
//! let params = ConvParams::new(
//!     WindowSpec::new(Padding::Same, 3, 3, 1, 1),
//!     input_shape,
//!     QuantParams { scale: 0.1, zero_point: 0 },
//!     &[0.01, 0.02],
//!     QuantParams { scale: 0.05, zero_point: -128 },
//!     FusedActivation::Relu,
//!     &mut multipliers,
//! )?;
//! let output_shape = Shape4::new(1, params.window.out_h, params.window.out_w, 2);
//! let mut output = [0_i8; 32];
//! conv_2d(&params, input_shape, &input, filter_shape, &filter, Some(&bias), output_shape, &mut output)?;
//! // Interior pixel, channel 0: 9 taps · 10 = 90, times 0.1 · 0.01 / 0.05 = 0.02 → 1.8 → 2.
//! assert_eq!(output[(4 + 1) * 2], -126); // 2 + zero point -128
//! # Ok::<(), nanou_kernels::KernelError>(())
//! ```
#![no_std]

pub mod add;
pub mod concat;
pub mod conv;
mod cpu;
pub mod depthwise_conv;
pub mod dequantize;
#[cfg(feature = "fast-paths")]
mod dual16;
pub mod dwsep;
pub mod error;
pub mod fully_connected;
pub mod input;
pub mod logistic;
pub mod pad;
pub mod pool;
pub mod quant;
pub mod quantize;
pub mod resize_nearest;
pub mod shape;
mod simd_level;
pub mod softmax;
pub mod stream;
#[cfg(test)]
mod test_bytes;
#[cfg(target_arch = "x86_64")]
mod x86;

pub use cpu::{SimdLevel, UnsupportedSimd, best_simd_level, fast_path_isa, set_avx2_enabled, set_simd_level, simd_level, simd_levels};
pub use error::KernelError;
pub use shape::{Padding, Shape4, Window, WindowSpec};
