//! The persisted score of one (T, α) point on one fold.

use std::path::{Component, Path, PathBuf};

use nanou_eval::Metrics;
use serde::{Deserialize, Serialize};

use crate::store::atomic_write::write_atomic;
use crate::error::{Result, TrainError};

/// What a student job records about itself once scored. Holds no wall-clock time and no
/// absolute path (paths are relative to the result's own folder, see [`path_from`]), so the
/// same training gives the same bytes wherever the run folder is: a cluster run and a local
/// one compare byte for byte.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FoldResult {
    /// Grid point name (`T4_a0.5`).
    pub point: String,
    /// Distillation temperature.
    pub temperature: f32,
    /// Distillation weight α.
    pub alpha: f32,
    /// The scored dataset (a fold folder; its `test` split was scored), relative to the
    /// result's folder.
    pub data: String,
    /// Images of the scored fold.
    pub images: usize,
    /// F0.5 on the scored fold (pixels pooled), the ranking metric.
    pub f05: f64,
    /// Binary mIoU on the scored fold, the tie-break.
    pub miou: f64,
    /// All scores on the scored fold.
    pub metrics: Metrics,
    /// Epoch selected by early stopping on the held-apart sequences.
    pub best_epoch: Option<usize>,
    /// Epochs trained.
    pub epochs: usize,
    /// The scored checkpoint, relative to the result's folder.
    pub checkpoint: String,
}

impl FoldResult {
    /// Writes the result atomically (pretty JSON).
    pub fn write(&self, path: &Path) -> Result<()> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|source| TrainError::Io { op: "create results folder", path: dir.into(), source })?;
        }
        let mut json = serde_json::to_vec_pretty(self)
            .map_err(|e| TrainError::Corrupt { what: "fold result", path: path.into(), reason: e.to_string() })?;
        json.push(b'\n');
        write_atomic(path, &json)
    }

    /// Reads a result file.
    pub fn read(path: &Path) -> Result<Self> {
        let bytes = std::fs::read(path).map_err(|source| TrainError::Io { op: "read fold result", path: path.into(), source })?;
        serde_json::from_slice(&bytes).map_err(|e| TrainError::Corrupt { what: "fold result", path: path.into(), reason: e.to_string() })
    }
}

/// `target` as a path from the folder that will hold `result_file` (created if missing), both
/// resolved through links first: `../folds/fold1` for a fold beside `results/`.
pub fn path_from(result_file: &Path, target: &Path) -> Result<String> {
    let dir = match result_file.parent().filter(|d| !d.as_os_str().is_empty()) {
        Some(d) => d,
        None => Path::new("."),
    };
    std::fs::create_dir_all(dir).map_err(|source| TrainError::Io { op: "create results folder", path: dir.into(), source })?;
    let canonical = |p: &Path| std::fs::canonicalize(p).map_err(|source| TrainError::Io { op: "resolve", path: p.into(), source });
    Ok(relative(&canonical(dir)?, &canonical(target)?).display().to_string())
}

/// The path from folder `from` to `to`, both absolute and free of `.`/`..`.
fn relative(from: &Path, to: &Path) -> PathBuf {
    let (a, b): (Vec<Component>, Vec<Component>) = (from.components().collect(), to.components().collect());
    let shared = a.iter().zip(&b).take_while(|(x, y)| x == y).count();
    let up = std::iter::repeat_n(Component::ParentDir, a.len() - shared);
    let rel: PathBuf = up.chain(b[shared..].iter().copied()).collect();
    if rel.as_os_str().is_empty() { PathBuf::from(".") } else { rel }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_are_written_from_the_results_folder() {
        assert_eq!(relative(Path::new("/r/results"), Path::new("/r/folds/fold1")), Path::new("../folds/fold1"));
        assert_eq!(relative(Path::new("/r/results"), Path::new("/r/results")), Path::new("."));
        assert_eq!(relative(Path::new("/a/b"), Path::new("/a/b/c.ckpt")), Path::new("c.ckpt"));
        assert_eq!(relative(Path::new("/x/y"), Path::new("/z")), Path::new("../../z"));
    }

    #[cfg(unix)]
    #[test]
    fn paths_are_resolved_through_links_and_the_results_folder_is_made() {
        let dir = tempfile::tempdir().unwrap();
        let run = dir.path().join("run");
        std::fs::create_dir_all(run.join("students/p/fold0")).unwrap();
        std::fs::write(run.join("students/p/fold0/best.ckpt"), b"").unwrap();
        std::os::unix::fs::symlink(&run, dir.path().join("link")).unwrap();
        let via_link = dir.path().join("link/results/p_fold0.json");
        assert_eq!(path_from(&via_link, &run.join("students/p/fold0/best.ckpt")).unwrap(), "../students/p/fold0/best.ckpt");
        assert!(run.join("results").is_dir());
        let err = path_from(&via_link, &run.join("missing")).unwrap_err().to_string();
        assert!(err.contains("missing"), "{err}");
    }

    #[test]
    fn round_trips_and_names_a_corrupt_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("results/T4_a0.5_fold1.json");
        let r = FoldResult {
            point: "T4_a0.5".into(),
            temperature: 4.0,
            alpha: 0.5,
            data: "out/folds/fold1".into(),
            images: 3,
            f05: 0.75,
            miou: 0.5,
            metrics: Metrics::default(),
            best_epoch: Some(0),
            epochs: 1,
            checkpoint: "x/best.ckpt".into(),
        };
        r.write(&path).unwrap();
        assert_eq!(FoldResult::read(&path).unwrap(), r);
        std::fs::write(&path, "{").unwrap();
        assert!(FoldResult::read(&path).unwrap_err().to_string().contains("T4_a0.5_fold1.json"));
    }
}
