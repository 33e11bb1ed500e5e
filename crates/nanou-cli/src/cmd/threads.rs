//! `--threads N`: the rayon pool that a command's parallel work (decoding a dataset, batches
//! through the engine) runs on.

use anyhow::{Context, bail};

/// Runs `f` on a pool of `threads` threads, or on rayon's global pool (one thread per core,
/// `RAYON_NUM_THREADS` honoured) when not given.
pub fn with_threads<R: Send>(threads: Option<usize>, f: impl FnOnce() -> anyhow::Result<R> + Send) -> anyhow::Result<R> {
    let Some(n) = threads else { return f() };
    if n == 0 {
        bail!("--threads must be at least 1");
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build()
        .context("starting the worker threads")?;
    pool.install(f)
}
