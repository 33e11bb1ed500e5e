//! The model's buffer table, shared by the tensor and metadata readers.

use crate::error::ReadError;
use crate::schema::{BufferRef, ModelRef};

/// The model's buffer table, with checked access to each buffer's bytes.
pub(super) struct Buffers<'a> {
    table: Option<planus::Vector<'a, planus::Result<BufferRef<'a>>>>,
}

impl<'a> Buffers<'a> {
    pub(super) fn new(model: &ModelRef<'a>) -> Result<Self, ReadError> {
        let table = model
            .buffers()
            .map_err(|e| ReadError::flatbuffer("Model.buffers", e))?;
        Ok(Self { table })
    }

    /// Number of buffers.
    pub(super) fn len(&self) -> usize {
        self.table.map_or(0, |t| t.len())
    }

    /// Bytes of buffer `index` (empty when the buffer has no data), or `None` when out of range.
    pub(super) fn data(&self, index: u32) -> Result<Option<&'a [u8]>, ReadError> {
        let Some(table) = self.table else {
            return Ok(None);
        };
        let Some(buffer) = table.get(index as usize) else {
            return Ok(None);
        };
        let context = || format!("buffer {index}");
        let buffer = buffer.map_err(|e| ReadError::flatbuffer(context(), e))?;
        // Buffers over 2 GiB live outside the flatbuffer (offset/size); offset 1 is TFLite's
        // "not set" marker.
        let offset = buffer
            .offset()
            .map_err(|e| ReadError::flatbuffer(context(), e))?;
        if offset > 1 {
            return Err(ReadError::Missing {
                what: format!("buffer {index} data (external offset/size data is unsupported)"),
            });
        }
        let data = buffer
            .data()
            .map_err(|e| ReadError::flatbuffer(context(), e))?;
        Ok(Some(data.unwrap_or(&[])))
    }
}
