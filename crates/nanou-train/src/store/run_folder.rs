//! What a training run leaves in its `--out`, so that a start can tell a folder holding a run
//! (refused without `--resume` or `--force`) from one that is empty or holds only what a start
//! writes before its first checkpoint (a run killed that early has nothing to lose).

use std::path::{Path, PathBuf};

use crate::store::checkpoint::Checkpoint;
use crate::error::{Result, TrainError};

/// Top-level names a run folder may hold: the trainer's, `nanou train`'s and the restarts'.
const RUN_NAMES: &[&str] =
    &["last.ckpt", "best.ckpt", "metrics.csv", "curves.png", "manifest.json", "transfer.json", "teacher.json", "restarts.json", "restarts"];

/// What a prospective run folder holds.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum RunContents {
    /// Nothing worth keeping: absent, empty, or only files a fresh start rewrites.
    Nothing,
    /// A run `--resume` continues: `last.ckpt`, or restart candidates' checkpoints.
    Resumable(PathBuf),
    /// Checkpoints but no `last.ckpt` to continue from: a first epoch cut between its `best`
    /// and `last` saves, or a folder pruned by hand. Only `--force` (moving it aside) frees it.
    Stranded(PathBuf),
    /// A file or folder that training never writes: the folder is not a run folder.
    Foreign(PathBuf),
}

/// Looks at `dir` (the lock file and temporaries of `nanou_io` are not content).
pub fn run_contents(dir: &Path) -> Result<RunContents> {
    let io = |source| TrainError::Io { op: "read run folder", path: dir.to_path_buf(), source };
    let entries = match std::fs::read_dir(dir) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(RunContents::Nothing),
        r => r.map_err(io)?,
    };
    let mut checkpoints = Vec::new();
    for entry in entries {
        let path = entry.map_err(io)?.path();
        let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        if name == nanou_io::LOCK_FILE || nanou_io::is_temp_name(&name) {
            continue;
        }
        if !RUN_NAMES.contains(&name.as_str()) {
            return Ok(RunContents::Foreign(path));
        }
        if holds_checkpoint(&path) {
            checkpoints.push((name, path));
        }
    }
    checkpoints.sort();
    Ok(match checkpoints.iter().find(|(n, _)| n == "last.ckpt" || n == "restarts") {
        Some((_, p)) => RunContents::Resumable(p.clone()),
        None => checkpoints.pop().map_or(RunContents::Nothing, |(_, p)| RunContents::Stranded(p)),
    })
}

/// The `nanou train` flag that carries on with whatever a job's folder holds: `--resume` for
/// a run, `--force` for stranded checkpoints (moved aside, never deleted), none for a fresh
/// start. What `nanou cv` gives its jobs.
pub fn continue_flag(dir: &Path) -> Result<Option<&'static str>> {
    Ok(match run_contents(dir)? {
        RunContents::Resumable(_) => Some("--resume"),
        RunContents::Stranded(_) => Some("--force"),
        RunContents::Nothing | RunContents::Foreign(_) => None,
    })
}

/// Whether a job training into `dir` is done: its score file exists when it writes one (the
/// score is its last step), else `dir` holds a run that ended (`last.ckpt` says finished) with
/// a `best.ckpt`. What `nanou cv` skips and `nanou train --continue` exits on at once.
pub fn job_done(dir: &Path, score_out: Option<&Path>) -> Result<bool> {
    if let Some(score) = score_out {
        return Ok(score.is_file());
    }
    let last = dir.join("last.ckpt");
    Ok(last.is_file() && dir.join("best.ckpt").is_file() && Checkpoint::load(&last)?.state.finished)
}

/// A `.ckpt` file, or a folder with one anywhere inside (restart candidates).
fn holds_checkpoint(path: &Path) -> bool {
    if path.is_dir() {
        std::fs::read_dir(path).into_iter().flatten().filter_map(|e| e.ok()).any(|e| holds_checkpoint(&e.path()))
    } else {
        path.extension().is_some_and(|e| e == "ckpt")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checkpoints_make_a_run_and_unknown_names_a_foreign_folder() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        assert_eq!(run_contents(&d.join("missing")).unwrap(), RunContents::Nothing);
        std::fs::write(d.join(nanou_io::LOCK_FILE), b"1\n").unwrap();
        std::fs::write(d.join("transfer.json"), b"{}").unwrap();
        std::fs::write(d.join(".last.ckpt.tmp-7-0"), b"half").unwrap();
        std::fs::create_dir_all(d.join("restarts/seed-3")).unwrap();
        assert_eq!(run_contents(d).unwrap(), RunContents::Nothing, "a start killed before its first checkpoint");
        assert_eq!(continue_flag(d).unwrap(), None);
        std::fs::write(d.join("best.ckpt"), b"c").unwrap();
        assert_eq!(run_contents(d).unwrap(), RunContents::Stranded(d.join("best.ckpt")));
        assert_eq!(continue_flag(d).unwrap(), Some("--force"));
        std::fs::write(d.join("restarts/seed-3/last.ckpt"), b"c").unwrap();
        assert_eq!(run_contents(d).unwrap(), RunContents::Resumable(d.join("restarts")));
        std::fs::write(d.join("last.ckpt"), b"c").unwrap();
        assert_eq!(run_contents(d).unwrap(), RunContents::Resumable(d.join("last.ckpt")));
        assert_eq!(continue_flag(d).unwrap(), Some("--resume"));
        std::fs::write(d.join("notes.txt"), b"mine").unwrap();
        assert_eq!(run_contents(d).unwrap(), RunContents::Foreign(d.join("notes.txt")));
    }
}
