//! Grouped cross-validation of the distillation hyper-parameters (T, α).
//!
//! The folds themselves are data (`nanou_data::folds`, `nanou_data::fold_datasets`); this module
//! holds what the `nanou cv` verb needs beyond them, one concern per file:
//! * [`grid`]: a (T, α) point and its stable name (`T4_a0.5`);
//! * [`layout`]: where everything lives under the CV output folder;
//! * [`jobs`]: the job list — one teacher per fold, then one student per (point, fold) that
//!   reuses its fold's teacher — each job one `nanou train` command line;
//! * [`slurm`]: the job list as Slurm job arrays with their dependencies;
//! * [`result`]: one persisted, atomically written score file per (point, fold);
//! * [`ranking`]: mean F0.5 over folds, mIoU as the tie-break.

pub mod grid;
pub mod jobs;
pub mod paths;
pub mod ranking;
pub mod result;
pub mod slurm;

pub use grid::GridPoint;
pub use jobs::{Job, JobKind, plan_jobs};
pub use paths::CvPaths;
pub use ranking::{RankedPoint, rank, ranking_table};
pub use result::{FoldResult, path_from};
pub use slurm::{Script, SlurmResources, slurm_scripts};
