//! x86-64 only: which vector extensions the running CPU and OS provide.

pub(crate) mod detect;
