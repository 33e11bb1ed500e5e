//! nanou-flex-ops: the operations that dominate a training step, faster on burn's CPU (`flex`)
//! backend, as backend extensions (burn's pattern for a backend's own kernels). Every op is a
//! drop-in for burn's: on other backends (CUDA) it is burn's operation unchanged.
//!
//! * [`conv`]: depthwise and pointwise convolutions, forward and gradients.
//! * [`batch_norm`]: training batch norm (+ ReLU), fused.
//! * [`resample`]: 2×2 max-pool, nearest upsample + concat.
//!
//! They work on [`nchw`] slices, reduce in fixed [`lanes`] (results independent of the thread
//! count) and run AVX2 builds picked at run time ([`simd`]). [`allocator`] keeps the many large
//! freed tensors in the process.

pub mod allocator;
pub mod batch_norm;
pub mod conv;
pub mod lanes;
pub mod nchw;
pub mod resample;
pub mod simd;
