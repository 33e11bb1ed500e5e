//! Tensor shapes and sliding-window geometry (TFLite's padding rules).

use crate::error::{KernelError, invalid};

/// A 4-D NHWC shape. Lower-rank tensors use leading 1s (TFLite's `RuntimeShape::ExtendedShape`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct Shape4 {
    /// Batch.
    pub n: usize,
    /// Height (rows).
    pub h: usize,
    /// Width (columns).
    pub w: usize,
    /// Channels (innermost, contiguous).
    pub c: usize,
}

impl Shape4 {
    /// `Shape4 { n, h, w, c }`.
    pub const fn new(n: usize, h: usize, w: usize, c: usize) -> Self {
        Self { n, h, w, c }
    }

    /// Number of elements (saturating, so absurd shapes fail size checks instead of
    /// overflowing).
    pub const fn len(&self) -> usize {
        self.n.saturating_mul(self.h).saturating_mul(self.w).saturating_mul(self.c)
    }

    /// True when the shape holds no element.
    pub const fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Dimensions as an array, outermost first.
    pub const fn dims(&self) -> [usize; 4] {
        [self.n, self.h, self.w, self.c]
    }

    /// Builds a shape from dimensions, outermost first.
    pub const fn from_dims(d: [usize; 4]) -> Self {
        Self { n: d[0], h: d[1], w: d[2], c: d[3] }
    }

    /// Flat offset of element `(n, y, x, c)`.
    #[inline(always)]
    pub const fn offset(&self, n: usize, y: usize, x: usize, c: usize) -> usize {
        ((n * self.h + y) * self.w + x) * self.c + c
    }
}

/// TFLite's `Padding` option.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Padding {
    /// Output size `ceil(in / stride)`; the window is zero-padded, extra row/column at the
    /// bottom/right.
    #[default]
    Same,
    /// No padding: output size `floor((in - effective_kernel) / stride) + 1`.
    Valid,
}

/// A sliding-window specification along both spatial axes (conv, depthwise conv, pooling).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct WindowSpec {
    /// SAME or VALID.
    pub padding: Padding,
    /// Kernel rows.
    pub kernel_h: usize,
    /// Kernel columns.
    pub kernel_w: usize,
    /// Row stride.
    pub stride_h: usize,
    /// Column stride.
    pub stride_w: usize,
    /// Row dilation (1 = dense).
    pub dilation_h: usize,
    /// Column dilation (1 = dense).
    pub dilation_w: usize,
}

impl WindowSpec {
    /// A dense (dilation 1) window.
    pub const fn new(padding: Padding, kernel_h: usize, kernel_w: usize, stride_h: usize, stride_w: usize) -> Self {
        Self { padding, kernel_h, kernel_w, stride_h, stride_w, dilation_h: 1, dilation_w: 1 }
    }

    /// The same window with dilation.
    pub const fn with_dilation(mut self, dilation_h: usize, dilation_w: usize) -> Self {
        self.dilation_h = dilation_h;
        self.dilation_w = dilation_w;
        self
    }
}

/// A window placed on a concrete input: output size and leading padding, as TFLite's
/// `ComputePaddingHeightWidth` computes them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Window {
    /// Kernel rows.
    pub kernel_h: usize,
    /// Kernel columns.
    pub kernel_w: usize,
    /// Row stride.
    pub stride_h: usize,
    /// Column stride.
    pub stride_w: usize,
    /// Row dilation.
    pub dilation_h: usize,
    /// Column dilation.
    pub dilation_w: usize,
    /// Padding rows above the input (the extra odd row goes below).
    pub pad_top: usize,
    /// Padding columns left of the input (the extra odd column goes right).
    pub pad_left: usize,
    /// Output rows.
    pub out_h: usize,
    /// Output columns.
    pub out_w: usize,
}

/// Extent of a dilated kernel, `(kernel - 1) · dilation + 1` (saturating).
fn effective_kernel(kernel: usize, dilation: usize) -> usize {
    kernel.saturating_sub(1).saturating_mul(dilation).saturating_add(1)
}

/// Output size along one axis (TFLite's `ComputeOutSize`): SAME gives ⌈in / stride⌉, VALID
/// ⌈(in − k_eff + 1) / stride⌉ with the dilated kernel `k_eff = (k − 1)·dilation + 1`. `None`
/// when VALID's window is larger than the input, or for a zero kernel or stride or an
/// overflowing kernel. The one place the rule is written: the validator, the engine and the
/// test-model builders all call it.
pub fn output_size(padding: Padding, input: usize, kernel: usize, stride: usize, dilation: usize) -> Option<usize> {
    let effective = kernel.checked_sub(1)?.checked_mul(dilation)?.checked_add(1)?;
    if stride == 0 {
        return None;
    }
    match padding {
        Padding::Same => Some(input.div_ceil(stride)),
        Padding::Valid => Some((input.checked_sub(effective)? + 1).div_ceil(stride)),
    }
}

/// Leading padding along one axis: `total = max((out-1)*stride + eff - in, 0)`, `total / 2`
/// before (TFLite's `ComputePaddingWithOffset`; the odd remainder goes after).
pub fn pad_before(input: usize, output: usize, kernel: usize, stride: usize, dilation: usize) -> usize {
    let effective = effective_kernel(kernel, dilation);
    let needed = output.saturating_sub(1).saturating_mul(stride).saturating_add(effective);
    needed.saturating_sub(input) / 2
}

impl Window {
    /// Places `spec` on an `in_h × in_w` input.
    pub fn plan(op: &'static str, spec: WindowSpec, in_h: usize, in_w: usize) -> Result<Self, KernelError> {
        if spec.kernel_h == 0 || spec.kernel_w == 0 {
            return Err(invalid(op, "kernel", "kernel size must be at least 1"));
        }
        if spec.stride_h == 0 || spec.stride_w == 0 {
            return Err(invalid(op, "stride", "stride must be at least 1"));
        }
        if spec.dilation_h == 0 || spec.dilation_w == 0 {
            return Err(invalid(op, "dilation", "dilation must be at least 1"));
        }
        // Keeps every window coordinate comfortably inside isize arithmetic.
        const LIMIT: usize = 1 << 20;
        let dims = [spec.kernel_h, spec.kernel_w, spec.stride_h, spec.stride_w, spec.dilation_h, spec.dilation_w, in_h, in_w];
        if dims.iter().any(|&d| d > LIMIT) {
            return Err(invalid(op, "window", "kernel, stride, dilation and input sizes must be at most 2^20"));
        }
        // The checks above leave only a VALID window wider than the input to give `None`: it
        // has no output positions (the validator rejects such files; the kernels run empty).
        let out_h = output_size(spec.padding, in_h, spec.kernel_h, spec.stride_h, spec.dilation_h).unwrap_or(0);
        let out_w = output_size(spec.padding, in_w, spec.kernel_w, spec.stride_w, spec.dilation_w).unwrap_or(0);
        Ok(Self {
            kernel_h: spec.kernel_h,
            kernel_w: spec.kernel_w,
            stride_h: spec.stride_h,
            stride_w: spec.stride_w,
            dilation_h: spec.dilation_h,
            dilation_w: spec.dilation_w,
            pad_top: pad_before(in_h, out_h, spec.kernel_h, spec.stride_h, spec.dilation_h),
            pad_left: pad_before(in_w, out_w, spec.kernel_w, spec.stride_w, spec.dilation_w),
            out_h,
            out_w,
        })
    }
}

/// Kernel taps `[start, end)` along one axis whose input coordinate
/// `origin + tap * dilation` lies inside `[0, input)`. TFLite skips the other taps, which is
/// the same as reading the input zero point there (its offset-corrected value is 0).
#[inline(always)]
pub(crate) fn valid_taps(origin: isize, kernel: usize, dilation: usize, input: usize) -> (usize, usize) {
    let d = dilation as isize;
    let start = if origin < 0 { ((-origin + d - 1) / d) as usize } else { 0 };
    let limit = input as isize - origin; // taps need tap*d < limit
    let end = if limit <= 0 { 0 } else { (((limit + d - 1) / d) as usize).min(kernel) };
    (start.min(end), end)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_padding_puts_the_odd_row_bottom_right() {
        // in 5, k 3, stride 2: out = ceil(5/2) = 3; total = (3-1)*2 + 3 - 5 = 2 → 1 before, 1 after.
        assert_eq!(output_size(Padding::Same, 5, 3, 2, 1), Some(3));
        assert_eq!(pad_before(5, 3, 3, 2, 1), 1);
        // in 4, k 3, stride 2: out = 2; total = 2 + 3 - 4 = 1 → 0 before, 1 after (bottom/right).
        assert_eq!(output_size(Padding::Same, 4, 3, 2, 1), Some(2));
        assert_eq!(pad_before(4, 2, 3, 2, 1), 0);
        // in 4, k 4, stride 1: out = 4; total = 3 + 4 - 4 = 3 → 1 before, 2 after.
        assert_eq!(pad_before(4, 4, 4, 1, 1), 1);
        // dilation 2 on k 3 is an effective 5-wide window: in 6, stride 1 → total 4 → 2 before.
        assert_eq!(pad_before(6, 6, 3, 1, 2), 2);
    }

    #[test]
    fn valid_padding_sizes() {
        // (10 - 3) / 2 + 1 = 4; effective 5 with dilation 2: (10 - 5) / 1 + 1 = 6.
        assert_eq!(output_size(Padding::Valid, 10, 3, 2, 1), Some(4));
        assert_eq!(output_size(Padding::Valid, 10, 3, 1, 2), Some(6));
        // A window wider than the input has no position; a plan of it runs an empty output.
        assert_eq!(output_size(Padding::Valid, 2, 3, 1, 1), None);
        assert_eq!(Window::plan("CONV_2D", WindowSpec::new(Padding::Valid, 3, 3, 1, 1), 2, 2).unwrap().out_h, 0);
        // MaxPool 3×2 with stride 3×2 on 15×20 (Nano-U enc3): 5×10, no padding.
        let w = Window::plan("MAX_POOL_2D", WindowSpec::new(Padding::Valid, 3, 2, 3, 2), 15, 20).unwrap();
        assert_eq!((w.out_h, w.out_w, w.pad_top, w.pad_left), (5, 10, 0, 0));
    }

    #[test]
    fn same_padding_rounds_up() {
        // 60 / 2 = 30; 15 / 2 = 7.5 → 8; stride 1 keeps the size whatever the kernel.
        assert_eq!(output_size(Padding::Same, 60, 3, 2, 1), Some(30));
        assert_eq!(output_size(Padding::Same, 15, 3, 2, 1), Some(8));
        assert_eq!(output_size(Padding::Same, 5, 7, 1, 1), Some(5));
    }

    #[test]
    fn valid_padding_counts_whole_windows() {
        // 15 rows, 3-row pool, stride 3 → 5 (the reference model's enc3 pool).
        assert_eq!(output_size(Padding::Valid, 15, 3, 3, 1), Some(5));
        // 7 wide, 3 kernel, stride 2 → positions 0, 2, 4 → 3.
        assert_eq!(output_size(Padding::Valid, 7, 3, 2, 1), Some(3));
        // Dilation 2 makes a 3-tap kernel span 5.
        assert_eq!(output_size(Padding::Valid, 5, 3, 1, 2), Some(1));
        assert_eq!(output_size(Padding::Valid, 4, 3, 1, 2), None);
        // No kernel or stride, or a kernel whose span overflows: no size.
        assert_eq!(output_size(Padding::Same, 4, 0, 1, 1), None);
        assert_eq!(output_size(Padding::Same, 4, 3, 0, 1), None);
        assert_eq!(output_size(Padding::Valid, 4, usize::MAX, 1, 2), None);
    }

    #[test]
    fn valid_taps_clip_to_the_input() {
        // origin -1, k 3, d 1, in 4: taps 1,2 (coords 0,1) and tap 0 is padding.
        assert_eq!(valid_taps(-1, 3, 1, 4), (1, 3));
        // origin 3, k 3, in 4: only tap 0 (coord 3).
        assert_eq!(valid_taps(3, 3, 1, 4), (0, 1));
        // origin -3, k 3, d 2: coords -3,-1,1 → only tap 2.
        assert_eq!(valid_taps(-3, 3, 2, 4), (2, 3));
        // window entirely outside: an empty range.
        let (s, e) = valid_taps(5, 2, 1, 4);
        assert_eq!(s, e);
        let (s, e) = valid_taps(-5, 2, 1, 4);
        assert_eq!(s, e);
    }

    #[test]
    fn zero_stride_is_an_error() {
        let e = Window::plan("CONV_2D", WindowSpec::new(Padding::Same, 3, 3, 0, 1), 4, 4).unwrap_err();
        assert!(matches!(e, KernelError::InvalidParam { field: "stride", .. }));
    }
}
