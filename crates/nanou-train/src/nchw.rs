//! The NCHW activation layout the CPU kernels work on, and the conversions between flex tensors
//! and the contiguous `f32` slices they take.

use std::borrow::Cow;

use burn::backend::tensor::FloatTensor;
use burn::backend::{DispatchDevice, Flex, TensorMetadata};
use burn::prelude::Device;
use burn::tensor::TensorData;

/// Shape of an NCHW activation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Nchw {
    /// Batch.
    pub n: usize,
    /// Channels.
    pub c: usize,
    /// Height.
    pub h: usize,
    /// Width.
    pub w: usize,
}

impl Nchw {
    /// Shape of a rank-4 flex tensor.
    pub fn of(t: &FloatTensor<Flex>) -> Self {
        let [n, c, h, w] = t.shape().dims();
        Self { n, c, h, w }
    }

    /// Pixels per channel plane.
    pub fn plane(&self) -> usize {
        self.h * self.w
    }

    /// Elements in all.
    pub fn len(&self) -> usize {
        self.n * self.c * self.plane()
    }

    /// Whether there are no elements.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The dims in burn's order.
    pub fn dims(&self) -> Vec<usize> {
        vec![self.n, self.c, self.h, self.w]
    }
}

/// Contiguous `f32` contents of a flex tensor (borrowed when it already is contiguous).
pub(crate) fn values(t: &FloatTensor<Flex>) -> Cow<'_, [f32]> {
    match t.as_slice::<f32>() {
        Some(s) => s.into(),
        None => t.to_contiguous().as_slice::<f32>().expect("contiguous f32").to_vec().into(),
    }
}

/// A flex tensor holding `values` in `shape`.
pub(crate) fn flex_tensor(values: Vec<f32>, shape: Vec<usize>) -> FloatTensor<Flex> {
    FloatTensor::<Flex>::from_data(TensorData::new(values, shape))
}

/// Whether `device` is the CPU (flex) backend, with or without autodiff: where the kernels run.
pub(crate) fn on_cpu(device: &Device) -> bool {
    matches!(device.as_dispatch().clone().inner(), DispatchDevice::Flex(_))
}
