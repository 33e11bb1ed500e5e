//! Rust source literals of the values a generated module holds: shapes, quantization,
//! windows, clamps and the `static` arrays of weights, biases and multipliers.

use std::fmt::Write as _;

use nanou_kernels::quant::{ActivationRange, FixedMultiplier, QuantParams};

use crate::ops::window::Window;

/// A `QuantParams` literal.
pub(super) fn quant_src(q: QuantParams) -> String {
    format!(
        "::nanou_kernels::quant::QuantParams {{ scale: {}f32, zero_point: {} }}",
        float_lit(q.scale),
        q.zero_point
    )
}

/// An f32 literal that round-trips exactly (`{:?}` prints the shortest exact form).
fn float_lit(x: f32) -> String {
    let s = format!("{x:?}");
    if s.contains(['.', 'e', 'E']) || s.contains("inf") || s.contains("NaN") {
        s
    } else {
        format!("{s}.0")
    }
}

/// A `static` array `name` of `values`, 32 a line.
pub(super) fn array<T: std::fmt::Display>(s: &mut String, name: &str, ty: &str, values: &[T]) {
    let _ = write!(s, "static {name}: [{ty}; {}] = [", values.len());
    for (i, v) in values.iter().enumerate() {
        if i % 32 == 0 {
            s.push('\n');
        }
        let _ = write!(s, "{v},");
    }
    s.push_str("\n];\n");
}

/// A `static` array `name` of fixed-point multipliers.
pub(super) fn multipliers(s: &mut String, name: &str, ms: &[FixedMultiplier]) {
    let _ = write!(
        s,
        "static {name}: [::nanou_kernels::quant::FixedMultiplier; {}] = [",
        ms.len()
    );
    for m in ms {
        let _ = write!(
            s,
            "\n::nanou_kernels::quant::FixedMultiplier {{ multiplier: {}, shift: {} }},",
            m.multiplier, m.shift
        );
    }
    s.push_str("\n];\n");
}

/// An `ActivationRange` literal.
pub(super) fn range_src(r: ActivationRange) -> String {
    format!(
        "::nanou_kernels::quant::ActivationRange {{ min: {}, max: {} }}",
        r.min, r.max
    )
}

/// The kernels' `Window` of an engine window.
pub(super) fn window_src(w: &Window) -> String {
    let k = w.kernel();
    format!(
        "::nanou_kernels::Window {{ kernel_h: {}, kernel_w: {}, stride_h: {}, stride_w: {}, \
         dilation_h: {}, dilation_w: {}, pad_top: {}, pad_left: {}, out_h: {}, out_w: {} }}",
        k.kernel_h, k.kernel_w, k.stride_h, k.stride_w, k.dilation_h, k.dilation_w, k.pad_top, k.pad_left, k.out_h, k.out_w
    )
}

/// A `Shape4` literal of NHWC dimensions.
pub(super) fn shape_src(d: [usize; 4]) -> String {
    format!(
        "::nanou_kernels::Shape4::new({}, {}, {}, {})",
        d[0], d[1], d[2], d[3]
    )
}

/// A shape as NHWC with leading 1s (TFLite's extended shape).
pub(super) fn nhwc(shape: &[usize]) -> [usize; 4] {
    let mut d = [1; 4];
    for (i, &v) in shape.iter().rev().take(4).enumerate() {
        d[3 - i] = v;
    }
    d
}
