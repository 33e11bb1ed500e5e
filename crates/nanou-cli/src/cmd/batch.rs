//! A batch of samples through the host engine, split over threads (`--threads`).

use anyhow::{Context, bail};
use nanou_engine::Model;
use rayon::prelude::*;

/// Runs `input` (N samples back to back) into `output` on `threads` threads (default: every
/// core), each with its own copy of the model (its arena), in contiguous runs of samples.
pub fn run_batch(model: &Model, input: &[i8], output: &mut [i8], threads: Option<usize>) -> anyhow::Result<()> {
    let threads = threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    if threads == 0 {
        bail!("--threads must be at least 1");
    }
    let (isz, osz) = (model.input().byte_len(), model.output().byte_len());
    let n = input.len() / isz.max(1);
    if threads == 1 || n < 2 {
        model.clone().run_batch(input, output)?;
        return Ok(());
    }
    let per = n.div_ceil(threads);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("starting the batch threads")?;
    pool.install(|| {
        input
            .par_chunks(per * isz)
            .zip(output.par_chunks_mut(per * osz))
            .try_for_each_init(|| model.clone(), |m, (x, y)| m.run_batch(x, y).map(|_| ()))
    })?;
    Ok(())
}
