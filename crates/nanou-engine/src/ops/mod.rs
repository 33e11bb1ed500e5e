//! One module per op: its precomputed step params and the lowering that builds them with the
//! kernels' `XxxParams` constructors. Every step runs a `nanou_kernels` op function.
//!
//! Shared by the ops: [`ctx`] (the operator being lowered), [`filter`] (the weights, bias and
//! requantization of CONV_2D, DEPTHWISE_CONV_2D and FULLY_CONNECTED) and [`window`] (the
//! sliding-window geometry).

pub mod add;
pub mod concat;
pub mod conv;
pub mod ctx;
pub mod depthwise;
pub mod filter;
pub mod fully_connected;
pub mod logistic;
pub mod pad;
pub mod pool;
pub mod quantize;
pub mod resize;
pub mod softmax;
pub mod window;
