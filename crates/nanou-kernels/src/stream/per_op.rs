//! `op_fn!`: the attribute the generated row pipeline puts on each op's function. The choice is
//! made by a cfg of this crate, not of the crate that expands `model!`, so that crate needs no
//! cfg of its own.
//!
//! Normally every op function is inlined into its caller (no cost). With `--cfg nanou_per_op`
//! (`scripts/mcu-measure.sh --per-op`) each keeps a symbol of its own, so the executed
//! instructions can be attributed to ops by address.

/// `fn` items with the attribute above.
#[cfg(nanou_per_op)]
#[doc(hidden)]
#[macro_export]
macro_rules! op_fn {
    ($($item:tt)*) => { #[inline(never)] $($item)* };
}

/// `fn` items with the attribute above.
#[cfg(not(nanou_per_op))]
#[doc(hidden)]
#[macro_export]
macro_rules! op_fn {
    ($($item:tt)*) => { #[inline(always)] $($item)* };
}
