//! The model contract: what a nanou `.tflite` takes, what it returns, and the metadata that
//! says so. The exporter writes the `ModelMetadata`; the data crate, training, the CLI's readers
//! and the generated code all take the shape, the input rule and the output domain from here.
//!
//! The normalisation itself is [`nanou_kernels::input`] (no_std, so generated code and firmware
//! call the same function); this module names it as part of the contract. The metadata types
//! need JSON and sit behind the `metadata` feature, so the proc macro (and with it every
//! firmware build) reads graphs without `serde_json`.

#[cfg(feature = "metadata")]
mod metadata;
mod tensors;

#[cfg(feature = "metadata")]
pub use metadata::*;
pub use tensors::*;

