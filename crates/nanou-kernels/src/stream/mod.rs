//! Row streaming: chains of row stages over caller-provided line buffers, so that
//! full-resolution intermediates never exist.
//!
//! A consumer asks for output row `r`; each stage knows which input rows that needs
//! ([`depthwise_input_rows`]) and pulls them into a [`LineBuffer`] of `k` rows (3 for a
//! 3×3 depthwise conv). RESIZE_NEAREST_NEIGHBOR is addressing: row `r` of the upsampled map
//! is row [`nearest_index`](crate::resize_nearest::nearest_index)`(r)` of the source, its
//! columns likewise, so the upsampled tensor is never stored whole. Either [`upsample_row`]
//! writes upsampled rows into the consumer's line buffer, or a 3×3 depthwise consumer reads
//! the source rows through the maps ([`depthwise_row_3x3_upsampled`]) and no upsampled row
//! exists at all.
//!
//! The arithmetic is the kernels' own: [`depthwise_row`] runs the depthwise kernel's row
//! function on a one-row window placed over the buffered rows, [`pointwise_row`] the 1×1
//! conv's pixel loop. Results are therefore bit-identical to the unfused ops (checked in
//! this module's tests against the whole-tensor kernels, which the single-op oracle tests
//! check against LiteRT).

mod compact;
mod fixed;
mod line_buffer;
mod per_op;
mod shift_down;
mod rows;
mod upsample;

#[cfg(test)]
mod chain_tests;

pub use compact::{depthwise_row_3x3_compact, depthwise_row_compact, max_pool_row_compact, pointwise_row_compact, upsample_row_compact};
pub use fixed::{depthwise_row_3x3, depthwise_row_3x3_table, depthwise_row_3x3_upsampled, max_pool_row_fixed, pointwise_row_fixed, pointwise_row_table, upsampled_depthwise_input_rows};
pub use line_buffer::LineBuffer;
pub use rows::{conv_input_rows, conv_row, depthwise_input_rows, depthwise_row, max_pool_row, pointwise_row, pool_input_rows};
pub use upsample::{upsample_row, upsample_row_fixed, upsampled_source_row};
