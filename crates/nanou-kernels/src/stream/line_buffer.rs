//! A line buffer: the last `k` rows of a streamed tensor, oldest first, in caller storage.

use crate::error::{KernelError, invalid};

const OP: &str = "LINE_BUFFER";

/// Holds rows `first .. first + len` of a tensor whose rows are `row_len` bytes, at most
/// `capacity` of them, contiguous and in order (so a kernel can read them as a small image).
#[derive(Debug)]
pub struct LineBuffer<'a> {
    storage: &'a mut [i8],
    row_len: usize,
    capacity: usize,
    first: usize,
    len: usize,
}

impl<'a> LineBuffer<'a> {
    /// A buffer of `capacity` rows of `row_len` bytes over `storage` (at least
    /// `capacity · row_len` bytes).
    pub fn new(storage: &'a mut [i8], row_len: usize, capacity: usize) -> Result<Self, KernelError> {
        if capacity == 0 || row_len == 0 {
            return Err(invalid(OP, "capacity", "a line buffer needs at least one non-empty row"));
        }
        let need = row_len.checked_mul(capacity).ok_or(invalid(OP, "capacity", "row_len · capacity overflows"))?;
        if storage.len() < need {
            return Err(KernelError::SizeMismatch { op: OP, field: "storage", expected: need, got: storage.len() });
        }
        Ok(Self { storage, row_len, capacity, first: 0, len: 0 })
    }

    /// Index of the oldest row held.
    pub fn first(&self) -> usize {
        self.first
    }

    /// Index one past the newest row held (the next row to push).
    pub fn end(&self) -> usize {
        self.first + self.len
    }

    /// Bytes per row.
    pub fn row_len(&self) -> usize {
        self.row_len
    }

    /// Forgets every row and restarts at row 0 (for the next image).
    pub fn reset(&mut self) {
        self.first = 0;
        self.len = 0;
    }

    /// Appends row [`end`](Self::end), written by `fill`; when full the oldest row is dropped.
    /// Shifting keeps the rows contiguous: `k - 1` row copies per push, small next to the
    /// `k²` multiply-adds per element of the consumer.
    pub fn push_with(&mut self, fill: impl FnOnce(&mut [i8])) {
        if self.len == self.capacity {
            super::shift_down::shift_down(&mut self.storage[..self.capacity * self.row_len], self.row_len);
            self.first += 1;
            self.len -= 1;
        }
        let slot = &mut self.storage[self.len * self.row_len..][..self.row_len];
        fill(slot);
        self.len += 1;
    }

    /// Rows `rows` as one contiguous slice, or an error naming `op` if they are not all held.
    pub fn rows(&self, op: &'static str, rows: core::ops::Range<usize>) -> Result<&[i8], KernelError> {
        if rows.start < self.first || rows.end > self.end() || rows.start > rows.end {
            return Err(invalid(op, "line_buffer", "the line buffer does not hold the rows this output row reads"));
        }
        let start = (rows.start - self.first) * self.row_len;
        Ok(&self.storage[start..start + rows.len() * self.row_len])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keeps_the_last_k_rows_in_order() {
        let mut storage = [0_i8; 6];
        let mut lb = LineBuffer::new(&mut storage, 2, 3).unwrap();
        for r in 0..5_i8 {
            lb.push_with(|s| s.fill(r));
        }
        // Rows 2, 3, 4 remain, oldest first.
        assert_eq!((lb.first(), lb.end()), (2, 5));
        assert_eq!(lb.rows("T", 2..5).unwrap(), &[2, 2, 3, 3, 4, 4]);
        assert_eq!(lb.rows("T", 3..4).unwrap(), &[3, 3]);
        assert!(lb.rows("T", 1..3).is_err());
        assert!(lb.rows("T", 4..6).is_err());
    }

    #[test]
    fn too_small_storage_is_an_error() {
        let mut storage = [0_i8; 5];
        assert!(matches!(LineBuffer::new(&mut storage, 2, 3), Err(KernelError::SizeMismatch { field: "storage", expected: 6, got: 5, .. })));
        assert!(LineBuffer::new(&mut storage, 2, 0).is_err());
    }
}
