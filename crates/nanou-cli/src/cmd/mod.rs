//! One module per verb; each exposes `Args` (clap) and `run(args) -> anyhow::Result<()>`
//! (`batch` is the threaded batch that `run` uses).
pub mod inspect;
pub mod run;
pub mod batch;
pub mod cv;
pub mod eval;
pub mod export;
pub mod pipeline;
pub mod predict;
pub mod prepare;
pub mod synth;
pub mod train;
