//! Where a cross-validation run keeps its files.
//!
//! ```text
//! OUT/cv.json                         what the run is (data, k, seed of the fold split)
//! OUT/folds/fold<i>/                  fold datasets (train / val = early stop / test = scored)
//! OUT/teachers/fold<i>/               one teacher per fold, shared by every (T, α)
//! OUT/students/<T_a>/fold<i>/         one student per (T, α) and fold
//! OUT/results/<T_a>_fold<i>.json      its score on the fold (written last, atomically)
//! OUT/ranking.json                    the (T, α) points ranked by mean F0.5, then mIoU
//! OUT/slurm/                          `--plan --format slurm`: sbatch scripts and submit.sh
//! OUT/logs/<job id>.log               each Slurm job's output
//! ```

use std::path::{Path, PathBuf};

use crate::cv::grid::GridPoint;

/// [`CvPaths::run_file`]'s name.
pub const RUN_FILE: &str = "cv.json";
/// [`CvPaths::folds`]'s name.
pub const FOLDS_DIR: &str = "folds";

/// Paths of one CV run rooted at `root`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CvPaths {
    /// The output folder.
    pub root: PathBuf,
}

impl CvPaths {
    /// Layout rooted at `root`.
    pub fn new(root: &Path) -> Self {
        Self { root: root.to_path_buf() }
    }

    /// The run description.
    pub fn run_file(&self) -> PathBuf {
        self.root.join(RUN_FILE)
    }

    /// Parent of the fold datasets.
    pub fn folds(&self) -> PathBuf {
        self.root.join(FOLDS_DIR)
    }

    /// Dataset of fold `i`.
    pub fn fold_data(&self, i: usize) -> PathBuf {
        self.folds().join(format!("fold{i}"))
    }

    /// Teacher training folder of fold `i`.
    pub fn teacher_dir(&self, i: usize) -> PathBuf {
        self.root.join("teachers").join(format!("fold{i}"))
    }

    /// The teacher checkpoint students of fold `i` distil from.
    pub fn teacher_checkpoint(&self, i: usize) -> PathBuf {
        self.teacher_dir(i).join("best.ckpt")
    }

    /// Student training folder of point `p`, fold `i`.
    pub fn student_dir(&self, p: &GridPoint, i: usize) -> PathBuf {
        self.root.join("students").join(p.id()).join(format!("fold{i}"))
    }

    /// Folder of the per-(point, fold) results.
    pub fn results(&self) -> PathBuf {
        self.root.join("results")
    }

    /// Result file of point `p`, fold `i`.
    pub fn result(&self, p: &GridPoint, i: usize) -> PathBuf {
        self.results().join(format!("{}_fold{i}.json", p.id()))
    }

    /// The ranking.
    pub fn ranking(&self) -> PathBuf {
        self.root.join("ranking.json")
    }

    /// The Slurm script set.
    pub fn slurm(&self) -> PathBuf {
        self.root.join("slurm")
    }

    /// Where Slurm jobs write their output.
    pub fn logs(&self) -> PathBuf {
        self.root.join("logs")
    }
}
