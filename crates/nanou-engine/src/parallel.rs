//! A batch split over the current rayon pool (feature `parallel`).
//!
//! Each worker takes one contiguous run of samples and its own copy of the model (the arena is
//! per copy), so the bytes are those of [`Model::run_batch`] whatever the thread count. The
//! pool is the caller's: run inside `ThreadPool::install` to choose the thread count.

use rayon::prelude::*;

use crate::{Model, Result};

impl Model {
    /// Runs a batch like [`Model::run_batch`], its samples spread over the current rayon pool.
    pub fn run_batch_parallel(&self, input: &[i8], output: &mut [i8]) -> Result<usize> {
        let n = self.batch_len(input, output)?;
        let threads = rayon::current_num_threads();
        if threads < 2 || n < 2 {
            return self.clone().run_batch(input, output);
        }
        let per = n.div_ceil(threads);
        let (isz, osz) = (self.input().byte_len(), self.output().byte_len());
        input
            .par_chunks(per * isz)
            .zip(output.par_chunks_mut(per * osz))
            .try_for_each_init(|| self.clone(), |m, (x, y)| m.run_batch(x, y).map(|_| ()))?;
        Ok(n)
    }
}
