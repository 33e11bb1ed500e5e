//! User-facing output that never panics. `println!` panics when stdout is a closed pipe
//! (`nanou inspect M | head`: Rust ignores SIGPIPE, so the write fails with EPIPE); these
//! return [`Closed`] instead, which `main` turns into a quiet exit with status 141, what a
//! shell reports for a program ended by SIGPIPE.

use std::fmt::Arguments;
use std::io::Write;

/// The reader of stdout or stderr went away.
#[derive(Debug)]
pub struct Closed;

impl std::fmt::Display for Closed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("output closed")
    }
}

impl std::error::Error for Closed {}

/// Writes one line to stdout.
pub fn out(args: Arguments<'_>) -> anyhow::Result<()> {
    line(&mut std::io::stdout().lock(), args, "stdout")
}

/// Writes one line to stderr.
pub fn err(args: Arguments<'_>) -> anyhow::Result<()> {
    line(&mut std::io::stderr().lock(), args, "stderr")
}

fn line(w: &mut impl Write, args: Arguments<'_>, name: &str) -> anyhow::Result<()> {
    match w.write_fmt(args).and_then(|()| w.write_all(b"\n")).and_then(|()| w.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Err(Closed.into()),
        // A full disk behind `> log` is a failure the user must hear about.
        Err(e) => Err(anyhow::Error::new(e).context(format!("writing to {name}"))),
    }
}

/// `println!` that returns an error instead of panicking.
macro_rules! outln {
    ($($t:tt)*) => { $crate::console::out(format_args!($($t)*)) };
}

/// `eprintln!` that returns an error instead of panicking.
macro_rules! errln {
    ($($t:tt)*) => { $crate::console::err(format_args!($($t)*)) };
}
