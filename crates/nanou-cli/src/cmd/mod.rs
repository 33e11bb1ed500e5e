//! One module per verb; each exposes `Args` (clap) and `run(args) -> anyhow::Result<()>`
//! (`threads` is the `--threads` pool that `run` and `eval` use).
pub mod inspect;
pub mod run;
pub mod threads;
pub mod cv;
pub mod eval;
pub mod export;
pub mod pipeline;
pub mod predict;
pub mod prepare;
pub mod synth;
pub mod train;
