//! The U-Net's resampling: 2×2 max-pool down, nearest 2× upsample + concat with the skip up.
//!
//! As burn's `max_pool2d` and `interpolate` + `Tensor::cat` (same values), with one-pass
//! [`kernels`] in inference on the CPU (flex's pooling and concatenation were 15 % of a teacher
//! forward there). Training and other backends keep burn's ops, whose backward they need.

pub mod kernels;

use burn::backend::tensor::FloatTensor;
use burn::backend::{Backend, Flex, TensorMetadata, backend_extension};
use burn::prelude::*;
use burn::tensor::module::{interpolate, max_pool2d};
use burn::tensor::ops::{InterpolateMode, InterpolateOptions, MaxPoolOptions};

use crate::nchw::{Nchw, flex_tensor, on_cpu, values};

/// Whether the one-pass kernels apply: inference on the CPU.
fn fast(x: &Tensor<4>) -> bool {
    let device = x.device();
    on_cpu(&device) && !device.is_autodiff()
}

/// 2×2 max-pool, stride 2.
pub fn max_pool2(x: Tensor<4>) -> Tensor<4> {
    if !fast(&x) {
        return max_pool2d(x, MaxPoolOptions::new([2, 2]).with_stride([2, 2]));
    }
    Tensor::from_dispatch(<burn::backend::Dispatch as Resample>::max_pool2(x.into_dispatch()))
}

/// `cat([nearest(x, skip's size), skip], 1)`.
pub fn upsample_cat(x: Tensor<4>, skip: Tensor<4>) -> Tensor<4> {
    let ([_, _, h, w], [_, _, sh, sw]) = (x.dims(), skip.dims());
    if !(fast(&x) && sh == 2 * h && sw == 2 * w) {
        let up = interpolate(x, InterpolateOptions::new(InterpolateMode::Nearest).with_output_size([sh, sw]));
        return Tensor::cat(vec![up, skip], 1);
    }
    Tensor::from_dispatch(<burn::backend::Dispatch as Resample>::upsample2_cat(x.into_dispatch(), skip.into_dispatch()))
}

/// Backend extension: the two resamplings. The defaults are burn's ops; flex overrides them.
#[backend_extension(Flex)]
pub trait Resample: Backend {
    /// 2×2 max-pool, stride 2.
    fn max_pool2(x: FloatTensor<Self>) -> FloatTensor<Self> {
        Self::max_pool2d(x, [2, 2], [2, 2], [0, 0], [1, 1], false)
    }

    /// `cat([nearest 2× upsample of x, skip], 1)`.
    fn upsample2_cat(x: FloatTensor<Self>, skip: FloatTensor<Self>) -> FloatTensor<Self> {
        let [_, _, h, w] = x.shape().dims();
        let options = InterpolateOptions::new(InterpolateMode::Nearest);
        let up = Self::interpolate(x, [2 * h, 2 * w], options);
        Self::float_cat(vec![up, skip], 1)
    }
}

impl Resample for Flex {
    fn max_pool2(x: FloatTensor<Self>) -> FloatTensor<Self> {
        let shape = Nchw::of(&x);
        let y = kernels::max_pool2(shape, &values(&x));
        flex_tensor(y, vec![shape.n, shape.c, shape.h / 2, shape.w / 2])
    }

    fn upsample2_cat(x: FloatTensor<Self>, skip: FloatTensor<Self>) -> FloatTensor<Self> {
        let (shape, skip_shape) = (Nchw::of(&x), Nchw::of(&skip));
        let y = kernels::upsample2_cat(shape, &values(&x), skip_shape.c, &values(&skip));
        flex_tensor(y, vec![shape.n, shape.c + skip_shape.c, skip_shape.h, skip_shape.w])
    }
}

#[cfg(test)]
mod tests {
    use burn::tensor::Distribution;

    use super::*;

    /// burn's pooling, upsampling and concatenation are the oracle (exact: no arithmetic).
    #[test]
    fn matches_burns_ops() {
        let device = Device::flex();
        let x = Tensor::<4>::random([2, 3, 7, 9], Distribution::Normal(0.0, 1.0), &device);
        let reference = max_pool2d(x.clone(), MaxPoolOptions::new([2, 2]).with_stride([2, 2]));
        assert_eq!(max_pool2(x.clone()).into_data(), reference.into_data());
        let small = Tensor::<4>::random([2, 4, 3, 5], Distribution::Normal(0.0, 1.0), &device);
        let skip = Tensor::<4>::random([2, 3, 6, 10], Distribution::Normal(0.0, 1.0), &device);
        let up = interpolate(small.clone(), InterpolateOptions::new(InterpolateMode::Nearest).with_output_size([6, 10]));
        let reference = Tensor::cat(vec![up, skip.clone()], 1);
        assert_eq!(upsample_cat(small, skip).into_data(), reference.into_data());
    }
}
