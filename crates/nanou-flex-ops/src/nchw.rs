//! The NCHW activation layout the CPU kernels work on, and the conversions between flex tensors
//! and the contiguous `f32` slices they take.

use std::borrow::Cow;
use std::mem::MaybeUninit;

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
pub fn on_cpu(device: &Device) -> bool {
    matches!(device.as_dispatch().clone().inner(), DispatchDevice::Flex(_))
}

/// `len` floats made in parallel tasks of `task` elements each (the last may be shorter): every
/// plane of `plane` elements starts at `start(plane index)`, then `f(task index, elements)`
/// updates the task's elements in place.
///
/// The same as filling a `vec![0.0; len]` and then the planes, without the allocator's separate
/// zeroing pass over the whole buffer (5–9 % of a teacher forward): each plane is written right
/// before `f` works on it, while it is in cache.
pub(crate) fn par_planes(
    len: usize,
    (plane, task): (usize, usize),
    start: impl Fn(usize) -> f32 + Sync,
    f: impl Fn(usize, &mut [f32]) + Sync,
) -> Vec<f32> {
    assert!(plane > 0 && task % plane == 0, "tasks of whole planes ({task} by {plane})");
    let write = |t: usize, chunk: &mut [MaybeUninit<f32>]| {
        for (p, slots) in chunk.chunks_mut(plane).enumerate() {
            let value = start(t * (task / plane) + p);
            slots.iter_mut().for_each(|slot| {
                slot.write(value);
            });
        }
        // SAFETY: every element of `chunk` was written just above.
        f(t, unsafe { assume_written(chunk) });
    };
    // SAFETY: `write` initializes every element of its chunk.
    unsafe { par_tasks_written(len, task, write) }
}

/// `len` floats made in parallel tasks of `task` elements each (the last may be shorter) by
/// `f(task index, memory)`, with no zeroing at all: for outputs that a kernel overwrites.
///
/// # Safety
/// `f` must initialize every element of the memory it is given.
pub(crate) unsafe fn par_tasks_written(len: usize, task: usize, f: impl Fn(usize, &mut [MaybeUninit<f32>]) + Sync) -> Vec<f32> {
    use rayon::prelude::*;

    let mut values: Vec<f32> = Vec::with_capacity(len);
    values.spare_capacity_mut()[..len].par_chunks_mut(task.max(1)).enumerate().for_each(|(t, chunk)| f(t, chunk));
    // SAFETY: the chunks cover `0..len` and the caller's `f` initialized each of them.
    unsafe { values.set_len(len) };
    values
}

/// The floats of memory that has been written.
///
/// # Safety
/// Every element of `memory` must be initialized.
pub(crate) unsafe fn assume_written(memory: &mut [MaybeUninit<f32>]) -> &mut [f32] {
    // SAFETY: `MaybeUninit<f32>` has the layout of `f32`, and the caller guarantees each element
    // is initialized.
    unsafe { &mut *(memory as *mut [MaybeUninit<f32>] as *mut [f32]) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_plane_starts_at_its_value_before_the_task_runs() {
        // 3 tasks of 2 planes of 2 (the last task holds one short plane).
        let v = par_planes(9, (2, 4), |p| p as f32 * 10.0, |t, xs| xs.iter_mut().for_each(|x| *x += t as f32));
        assert_eq!(v, [0.0, 0.0, 10.0, 10.0, 21.0, 21.0, 31.0, 31.0, 42.0]);
        assert!(par_planes(0, (3, 3), |_| 1.0, |_, _| unreachable!()).is_empty());
    }
}
