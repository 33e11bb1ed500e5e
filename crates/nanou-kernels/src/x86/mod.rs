//! x86-64 only: which vector extensions the running CPU and OS provide, and kernel bodies laid
//! out for wide vectors (compiled into every SIMD build by the fast paths' dispatch).

pub(crate) mod detect;
#[cfg(feature = "fast-paths")]
pub(crate) mod depthwise_3x3;
#[cfg(feature = "fast-paths")]
pub(crate) mod pointwise_vnni;
#[cfg(feature = "fast-paths")]
pub(crate) mod floored16;
#[cfg(feature = "fast-paths")]
pub(crate) mod floored8;
#[cfg(feature = "fast-paths")]
pub(crate) mod pointwise_avx2;
#[cfg(feature = "fast-paths")]
pub(crate) mod max_pool_2x2;
