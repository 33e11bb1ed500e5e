//! What a run leaves on disk: checkpoints (and the one loader of their models), the run
//! record (`manifest.json`), `metrics.csv`, the run-folder rules, and the atomic, lossless writing they share.

pub mod atomic_write;
pub mod checkpoint;
pub mod lossless_float;
pub mod run_record;
pub mod metrics_csv;
pub mod model_record;
pub mod run_folder;
