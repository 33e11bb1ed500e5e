//! The speed/flash choice of the generated row pipeline (`model!(…, optimize = speed|size)`).

/// Which kernel instances the row pipeline's stages call.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Optimize {
    /// One instance per layer shape, depths as const generics (`nanou_kernels::stream`'s fixed
    /// stages): the fewest instructions.
    #[default]
    Speed,
    /// One out-of-line instance per kernel kind, depths at run time
    /// (`nanou_kernels::stream::*_compact`): the least flash.
    Size,
}
