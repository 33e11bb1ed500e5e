//! `--threads N`: the rayon pool that a command's parallel work (decoding a dataset, batches
//! through the engine) runs on.

use anyhow::{Context, bail};

/// The most threads `--threads` may ask for, per core.
const MAX_PER_CORE: usize = 16;

/// Runs `f` on a pool of `threads` threads, or on rayon's global pool (one thread per core,
/// `RAYON_NUM_THREADS` honoured) when not given.
pub fn with_threads<R: Send>(threads: Option<usize>, f: impl FnOnce() -> anyhow::Result<R> + Send) -> anyhow::Result<R> {
    let Some(n) = threads else { return f() };
    if n == 0 {
        bail!("--threads must be at least 1");
    }
    // Threads past a few per core only cost start-up (about 140 a second here) and memory:
    // a mistyped count would sit silent for minutes before the first image.
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    if n > MAX_PER_CORE * cores {
        bail!("--threads {n} is more than {MAX_PER_CORE} per core ({cores} cores here: at most {})", MAX_PER_CORE * cores);
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build()
        .context("starting the worker threads")?;
    pool.install(f)
}
