//! Fake quantization that matches the INT8 exporter: the per-tensor and per-channel rules, the
//! activation observers, and the quantized layers the student is built from.

pub mod fake_quant;
pub mod observer;
pub mod qconv_bn;
pub mod qconv_head;
pub mod quant_point;
