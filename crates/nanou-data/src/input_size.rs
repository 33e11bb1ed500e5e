//! The network input size every loader and generator resizes to. Its own file so that the
//! modules using it need not reach into `lib.rs`, which re-exports them.

/// Network input height in pixels.
pub const INPUT_H: usize = 60;
/// Network input width in pixels.
pub const INPUT_W: usize = 80;
