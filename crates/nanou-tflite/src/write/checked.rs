//! Index and size conversions to the schema's `i32`, checked, shared by the tensor and the
//! operator encoders.

use crate::error::WriteError;

/// A tensor index, checked against the tensor table.
pub(super) fn tensor_ref(
    index: usize,
    count: usize,
    context: impl FnOnce() -> String,
) -> Result<i32, WriteError> {
    if index >= count {
        return Err(WriteError::TensorIndex {
            context: context(),
            index,
            count,
        });
    }
    fits_i32(index, context)
}

/// `value` as the `i32` the schema stores, or an error naming `what`.
pub(super) fn fits_i32(value: usize, what: impl FnOnce() -> String) -> Result<i32, WriteError> {
    i32::try_from(value).map_err(|_| WriteError::OutOfRange {
        what: what(),
        value: value.to_string(),
    })
}
